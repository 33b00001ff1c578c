"""Pictures of the two-box world: the plan (Fig. 12), the uncertainty map (Fig. 4), the belief (Fig. 8).

All figures are drawn with matplotlib's Agg backend and written atomically
(a temporary file in the target directory, then :func:`os.replace`).
"""

from __future__ import annotations

from collections import defaultdict
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.patches import Rectangle  # noqa: E402

from beliefplan import GaussianBelief
from beliefplan.plans import DecisionNode, LeafNode
from beliefplan.plugins import save_figure  # noqa: E402

from .belief import cov_matrix  # noqa: E402

__all__ = ["draw_world", "plot_plan", "plot_uncertainty_map", "plot_distributions", "plot_calibration",
           "plan_paths", "wrong_report_probability"]


def _save(fig: Any, path: str) -> None:
    try:
        save_figure(fig, path, dpi=110, bbox_inches="tight")
    finally:
        plt.close(fig)


def plan_paths(plan: Any) -> list[dict[str, Any]]:
    """The plan's possible paths grouped by (surviving hypothesis, decision), with probabilities.

    Each entry has ``hypothesis``, ``decision``, ``probability``, ``points`` (the
    observation points along the path), ``pose`` (where the final motion starts)
    and ``conditions``: the last branch's condition text of every path in the
    group (one for a compressed plan, as the text rendering prints it).
    """
    groups: dict[tuple, dict[str, Any]] = defaultdict(lambda: {"probability": 0.0, "conditions": []})

    def walk(n: Any, p: float, hyp: str, text: str, points: tuple) -> None:
        if isinstance(n, LeafNode):
            key = (hyp, None if n.decision is None else n.decision.name, points)
            g = groups[key]
            g.update(hypothesis=hyp, decision=key[1], points=list(points), pose=n.pose)
            g["probability"] += p
            if text not in g["conditions"]:
                g["conditions"].append(text)
            return
        assert isinstance(n, DecisionNode)
        for b in n.branches:
            reported = b.condition.hypothesis if b.condition is not None else None
            walk(b.node, p * b.probability, reported or b.label.split(" ")[0], b.text,
                 points + (n.action.target,))

    walk(plan.root, 1.0, "", "", ())
    return sorted(groups.values(), key=lambda g: -g["probability"])


#: Paths listed by name on the plan's picture, likeliest first (the rest share one line).
_LISTED_PATHS = 12


def xy(points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The columns of ``points`` (N, 2): ``ax.scatter(*xy(points))`` (two arguments, for the type checker)."""
    return points[:, 0], points[:, 1]


def draw_world(ax: Any, problem: Any) -> None:
    """The scenario on ``ax``: boxes, passage, start, destination (shared by the plan and the figures)."""
    s = problem.scenario
    for side in ("left", "right"):
        x0, x1 = getattr(s, f"{side}_box_x_min"), getattr(s, f"{side}_box_x_max")
        z0, z1 = getattr(s, f"{side}_box_z_min"), getattr(s, f"{side}_box_z_max")
        ax.add_patch(Rectangle((x0, z0), x1 - x0, z1 - z0, fc="#c8a26b", ec="k", zorder=3))
    ax.add_patch(Rectangle((s.search_x_min, s.search_z_min), s.search_x_max - s.search_x_min,
                           s.search_z_max - s.search_z_min, fill=False, ec="tab:blue", ls="--",
                           lw=1.2, label="search area"))
    ax.plot([s.passage_x, s.passage_x], [s.passage_z_min, s.passage_z_max], color="tab:green",
            lw=6, alpha=0.35, solid_capstyle="butt", label="passageway")
    ax.plot(s.start_x, s.start_z, "ks", ms=8, label="start", zorder=5)
    ax.plot(s.destination_x, s.destination_z, "k*", ms=14, label="destination", zorder=5)


def plot_plan(problem: Any, plan: Any, path: str) -> None:
    """Fig. 12: boxes, destination, passageway, search area, excluded areas, observation points, paths."""
    fig, ax = plt.subplots(figsize=(7.5, 8.5))
    draw_world(ax, problem)
    vp = problem.viewpoints
    g = vp.grid_points
    # with pans, a point is excluded when every heading is (its marks: the first test that fails)
    excluded = vp.at_every_pan(~vp.allowed)
    amb = excluded & vp.at_every_pan(vp.ambiguous)
    ax.scatter(*xy(g[amb]), marker="x", c="tab:red", s=28, label="excluded: may not resolve")
    ax.scatter(*xy(g[excluded & ~amb]), marker="x", c="tab:purple", s=28,
               label="excluded: occlusion / out of view or disparity range")
    ax.scatter(*xy(g[~excluded]), marker=".", c="tab:blue", s=10, label="observation grid")
    for mix in (problem.view.left_mixture, problem.view.right_mixture):
        for lab, c in zip(mix.labels, mix.components):
            ax.plot(*c.mean, "o", mfc="none", mec="k", ms=6, zorder=6)
            ax.annotate(lab, c.mean, textcoords="offset points", xytext=(4, -10), fontsize=8)
    colors = {"pass": "tab:orange", "detour": "tab:green"}
    r = problem.roadmap
    start = np.array([problem.scenario.start_x, problem.scenario.start_z])
    paths = plan_paths(plan)
    for k, pth in enumerate(paths):
        pts = [start] + [np.asarray(p[:2]) for p in pth["points"]]
        dec = pth["decision"] or "stop"
        tail = r.polyline(pth["pose"], dec) if dec in colors else np.array([pth["pose"]])
        poly = np.vstack([np.array(pts), tail[1:]])
        off = (k - len(paths) / 2) * 0.012
        ax.plot(poly[:, 0] + off, poly[:, 1], color=colors.get(dec, "gray"), lw=1.6, alpha=0.85)
        if k >= _LISTED_PATHS:
            continue
        # the branch's condition as the text prints it; the hypothesis where several bins are drawn as one
        what = pth["conditions"][0] if len(pth["conditions"]) == 1 else pth["hypothesis"]
        ax.text(0.02, 0.98 - 0.035 * k, f"{what} -> {dec}: p = {pth['probability']:.3f}",
                transform=ax.transAxes, fontsize=8.5, va="top", color=colors.get(dec, "gray"),
                bbox=dict(fc="white", ec="none", alpha=0.8, pad=1))
    if len(paths) > _LISTED_PATHS:  # the rest in one line: the list stays inside the axes
        rest = paths[_LISTED_PATHS:]
        ax.text(0.02, 0.98 - 0.035 * _LISTED_PATHS,
                f"... {len(rest)} more paths: p = {sum(g['probability'] for g in rest):.3f}",
                transform=ax.transAxes, fontsize=8.5, va="top", color="0.3",
                bbox=dict(fc="white", ec="none", alpha=0.8, pad=1))
    obs = sorted({tuple(p) for pth in paths for p in pth["points"]})
    for p in obs:
        ax.plot(*p[:2], "D", color="tab:red", ms=9, zorder=7)
        # the heading of the look: towards the gap's centre, turned by its pan
        i = vp.index_of(p)
        h = float(vp.poses[i, 2])
        ax.annotate("", xy=(p[0] + 0.3 * np.sin(h), p[1] + 0.3 * np.cos(h)), xytext=p[:2],
                    arrowprops=dict(arrowstyle="->", color="tab:red", lw=1.2), zorder=7)
    title = f"two-box plan (Fig. 12): E[time] = {plan.expected_cost:.3f} s"
    if obs:
        title += "\nobservation at " + ", ".join(
            f"({p[0]:.2f}, {p[1]:.2f})" + (f" pan {p[2]:+g}°" if len(p) > 2 else "") for p in obs)
    ax.set_title(title, fontsize=10)
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("z (m)")
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.07), ncol=3, fontsize=7,
              framealpha=0.9)
    ax.grid(alpha=0.2)
    _save(fig, path)


def plot_uncertainty_map(problem: Any, path: str, *, hypothesis: str = "L1-R1") -> None:
    """Fig. 4 for this scenario: spread of the distance after one more look from each viewpoint."""
    from sensors.stereo import uncertainty_map

    h = next(x for x in problem.initial_belief.hypotheses if x.label == hypothesis)
    s = problem.scenario
    xs = np.linspace(s.search_x_min - 0.5, s.search_x_max + 0.5, 81)
    zs = np.linspace(max(0.05, s.search_z_min - 0.5), s.search_z_max + 0.5, 61)
    prior = (GaussianBelief(h.left_mean, cov_matrix(h.left_cov)),
             GaussianBelief(h.right_mean, cov_matrix(h.right_cov)))
    um = uncertainty_map(h.left_mean, h.right_mean, xs, zs, problem.viewpoints.rig, prior=prior)
    fig, ax = plt.subplots(figsize=(7, 5.5))
    im = ax.imshow(um.width95 * 1000, origin="lower", cmap="gray_r",
                   extent=(xs[0], xs[-1], zs[0], zs[-1]), aspect="equal")
    fig.colorbar(im, ax=ax, label="95 % width of the fused distance (mm)")
    draw_world(ax, problem)
    ax.set_title(f"Fig. 4: distance uncertainty after a second look ({hypothesis})", fontsize=10)
    ax.set_ylim(zs[0], max(zs[-1], s.destination_z + 0.3))
    _save(fig, path)


def plot_distributions(problem: Any, path: str) -> None:
    """Fig. 8 for this scenario: the mixtures of the two feature positions after the first look."""
    fig, axes = plt.subplots(1, 2, figsize=(10, 4.5))
    for ax, mix, name in zip(axes, (problem.view.left_mixture, problem.view.right_mixture),
                             ("left feature", "right feature")):
        means = np.array([c.mean for c in mix.components])
        lo, hi = means.min(0) - 0.08, means.max(0) + 0.08
        gx, gz = np.meshgrid(np.linspace(lo[0], hi[0], 200), np.linspace(lo[1], hi[1], 300))
        dens = mix.pdf(np.stack([gx, gz], -1))
        ax.contourf(gx, gz, np.log10(dens + 1e-3), levels=20, cmap="Greys")
        for lab, w, c in zip(mix.labels, mix.weights, mix.components):
            ax.annotate(f"{lab} (w={w:.2f})", c.mean, textcoords="offset points", xytext=(6, 6),
                        color="tab:red")
        ax.set_title(f"Fig. 8: {name}", fontsize=10)
        ax.set_xlabel("x (m)")
        ax.set_ylabel("z (m)")
    _save(fig, path)


def wrong_report_probability(problem: Any) -> np.ndarray:
    """Per allowed viewpoint, the calibrated probability that the second look reports a wrong combination.

    Weighted by the initial belief: :math:`1 - \\sum_h w_h P(o = h \\mid h)`.
    """
    b = problem.initial_belief
    w = np.array([h.weight for h in b.hypotheses])
    out = np.empty(len(problem.viewpoints.points))
    for i in range(len(out)):
        labels, q = problem.sensor.report_probs(b, i)
        out[i] = 1.0 - float(sum(w[k] * q[k, labels.index(h.label)]
                                 for k, h in enumerate(b.hypotheses)))
    return out


def plot_calibration(problem: Any, path: str, *, plan: Any = None) -> None:
    """Where the real second look goes wrong: the calibrated wrong-report probability per viewpoint.

    Allowed viewpoints are coloured by :func:`wrong_report_probability`;
    excluded ones are crossed; ``plan``'s observation points are marked.
    """
    if problem.calibration is None:
        raise ValueError("the problem has no calibration (the ideal sensor): nothing to draw")
    fig, ax = plt.subplots(figsize=(7.5, 5.2))
    s = problem.scenario
    err = wrong_report_probability(problem)
    vp = problem.viewpoints
    ax.scatter(*xy(vp.grid_points[vp.at_every_pan(~vp.allowed)]), marker="x", c="0.6", s=22,
               label="excluded")
    sc = ax.scatter(*xy(vp.points), c=100 * err, cmap="magma_r", vmin=0,
                    vmax=max(10.0, float(np.ceil(100 * err.max()))), s=150, marker="s",
                    edgecolors="k", linewidths=0.3, zorder=4)
    fig.colorbar(sc, ax=ax, label="P(wrong combination reported) (%)")
    for x, z, e in zip(*vp.points.T, err):
        ax.text(x, z, f"{100 * e:.0f}", ha="center", va="center", fontsize=6,
                color="white" if e > 0.3 else "black", zorder=5)
    draw_world(ax, problem)
    if plan is not None:
        for pth in plan_paths(plan):
            for p in pth["points"]:
                ax.plot(*p, "D", mfc="none", mec="tab:blue", ms=14, mew=2, zorder=6)
    cal = problem.calibration
    ax.set_title(f"the second look on the real matcher: {cal.worlds_per_combination} worlds per "
                 f"combination per viewpoint", fontsize=10)
    ax.set_xlim(s.search_x_min - 0.4, s.search_x_max + 0.4)
    ax.set_ylim(min(s.start_z, s.search_z_min) - 0.3,
                max(s.left_box_z_max, s.right_box_z_max) + 0.2)
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("z (m)")
    ax.legend(loc="upper left", fontsize=7, framealpha=0.9)
    _save(fig, path)
