"""Pictures of a gap field: the roadmap, the gaps with their beliefs, and a plan's likeliest run.

:func:`plot_field` draws the certain roadmap (grey), each gap's two walls
and its passage (dashed), coloured by the belief's :math:`P(w \\ge W)` and
labelled with it, the viewpoints from which some gap may be looked at,
start and goal; with a plan, its likeliest run from the root (following the
most probable branch after each look, and ``open`` after a crossing): the
routes driven (blue), each look as a line of sight to its gap (dashed), each
crossing, and the final motion.  A plan made as it is reached is made along
that run only.
"""

from __future__ import annotations

from typing import Any, cast

import numpy as np

from beliefplan.plans import DecisionNode, LeafNode

__all__ = ["plot_field", "likeliest_run"]

#: Most decisions of a plan drawn.
MAX_STEPS = 40


def likeliest_run(plan: Any, *, max_steps: int = MAX_STEPS) -> list[Any]:
    """The nodes of the plan's likeliest run: ``open`` after a crossing, else the likeliest outcome."""
    out: list[Any] = []
    n = plan.root
    while len(out) < max_steps:
        out.append(n)
        if isinstance(n, LeafNode):
            break
        branches = list(n.branches)
        opened = [b for b in branches if b.label == "open"]
        b = opened[0] if opened else max(branches, key=lambda b: b.probability)
        n = b.node
    return out


def _path(problem: Any, a: int, b: int) -> np.ndarray:
    """The certain roadmap's shortest path from node ``a`` to node ``b`` as points."""
    pred = problem.predecessors
    nodes = [b]
    while nodes[-1] != a and pred[a, nodes[-1]] >= 0:
        nodes.append(int(pred[a, nodes[-1]]))
    return problem.positions[nodes[::-1]]


def plot_field(problem: Any, path: str, *, plan: Any = None, title: str | None = None) -> None:
    """Draw the field (and ``plan``'s likeliest run) to ``path`` (any format matplotlib writes)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    pos = problem.positions
    fig, ax = plt.subplots(figsize=(8.5, 7.0))
    edges = problem.sketch.edges
    dense = len(edges) > 6 * len(pos)  # a free area joined by straight segments (the two-box grid)
    for u, v in edges:
        ax.plot(*pos[[u, v]].T, color="0.8", lw=0.3 if dense else 0.8, alpha=0.25 if dense else 1.0, zorder=1)
    belief = problem.initial_belief
    if plan is not None and getattr(plan.root, "belief", None) is not None:
        belief = plan.root.belief
    cmap = plt.get_cmap("RdYlGn")
    seen: set[int] = set()
    for g in problem.gaps:
        part = belief.gaps[g.index]
        p = part.p_wide(problem.W) if part.live else (1.0 if part.done == "passed" else 0.0)
        colour = cmap(p)
        for wall in g.walls:
            ax.fill(*wall.T, color=colour, ec="k", lw=0.5, zorder=3)
        a, b = g.mouths
        ax.plot(*pos[[a, b]].T, ls="--", color=colour, lw=1.5, zorder=2)
        c = g.sketch.centre
        text = f"{g.name} {p:.2f}" if part.live else f"{g.name} {part.done}"
        ax.annotate(text, c, fontsize=6, xytext=(3, 3), textcoords="offset points", zorder=6)
        seen.update(g.viewpoints)
    views = sorted(seen)
    if views:
        xs, zs = pos[views].T
        ax.scatter(xs, zs, s=6, color="tab:purple", zorder=4, label="viewpoints")
    s, t = problem.sketch.start, problem.sketch.goal
    ax.scatter(pos[s][0], pos[s][1], marker="^", s=90, color="tab:green", zorder=7, label="start")
    ax.scatter(pos[t][0], pos[t][1], marker="*", s=140, color="tab:red", zorder=7, label="goal")
    if plan is not None:
        _draw_run(problem, ax, plan)
    sm = plt.cm.ScalarMappable(cmap=cmap, norm=plt.Normalize(0, 1))
    fig.colorbar(sm, ax=ax, fraction=0.035, label="P(w >= W): the gap is wide enough")
    head = title or f"gap-field ({problem.params.layout}, {len(problem.gaps)} gaps)"
    if plan is not None:
        bound = plan.bound
        head += f": expected cost {plan.expected_cost:.4g}" + (f", bound {bound:.3g}" if bound else "")
    ax.set_title(head, fontsize=10)
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("z (m)")
    ax.legend(loc="best", fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def _draw_run(problem: Any, ax: Any, plan: Any) -> None:
    run = likeliest_run(plan)
    pos = problem.positions
    drove = False
    for n in run:
        x = int(n.pose) if n.pose is not None else problem.sketch.start
        if isinstance(n, LeafNode):
            d = n.decision
            if d is not None:
                kind, i, j = ("detour", -1, -1) if d.name == "detour" else problem.parse(d)
                if kind == "pass":
                    start, end, _, _ = problem.crossing(i, j)
                    seg = np.vstack([_path(problem, x, start), pos[[end]],
                                     _path(problem, end, problem.sketch.goal)])
                else:
                    seg = _path(problem, x, problem.sketch.goal)
                ax.plot(*seg.T, color="tab:orange", lw=2.2, zorder=5, label=f"then {d.name}")
            break
        assert isinstance(n, DecisionNode)
        a = n.action
        kind, i, j = problem.parse(a)
        if kind == "look":
            seg = _path(problem, x, int(cast(int, a.target)))
            ax.plot(*seg.T, color="tab:blue", lw=2.0, zorder=5, label=None if drove else "driven")
            drove = True
            c = problem.gaps[i].sketch.centre
            ax.plot([pos[a.target][0], c[0]], [pos[a.target][1], c[1]], ls=":", color="tab:blue", lw=1.0,
                    zorder=5)
            ax.scatter(*pos[a.target], marker="o", s=30, facecolor="white", edgecolor="tab:blue", zorder=8)
        else:
            start, end, _, _ = problem.crossing(i, j)
            seg = np.vstack([_path(problem, x, start), pos[[end]]])
            ax.plot(*seg.T, color="tab:blue", lw=2.0, zorder=5, label=None if drove else "driven")
            drove = True
