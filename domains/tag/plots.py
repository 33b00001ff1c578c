"""A picture of a Tag plan: the 29-cell map, where the opponent may be, and the plan's first steps.

The robot does not know its start cell; its first observation tells it.  So
the picture shows, for every cell the robot may find itself in after the
first action, the action the plan takes there (an arrow, or ``T`` for a tag),
over the opponent's start belief.  Drawn with matplotlib's Agg backend;
:meth:`Tag.plot_plan <domains.tag.Tag.plot_plan>` calls :func:`plot_plan`
(``beliefplan plan tag --plot FILE``).
"""

from __future__ import annotations

from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from beliefplan import DiscreteBelief
from beliefplan.plans import DecisionNode

__all__ = ["plot_plan", "draw_map"]

_ARROWS = {"North": (0, 0.35), "South": (0, -0.35), "East": (0.35, 0), "West": (-0.35, 0)}


def draw_map(ax: Any, cells: Any, heat: np.ndarray | None = None) -> None:
    """The map's cells (row v0 at the top), shaded by ``heat`` (one number per cell) when given."""
    cmap = plt.get_cmap("Reds")
    top = max(v for v, _ in cells)
    # a uniform belief is a light shade: the scale reaches at least three times uniform
    scale = max(float(heat.max()), 3.0 / len(cells)) if heat is not None else 1.0
    for i, (v, h) in enumerate(cells):
        color = cmap(0.8 * float(heat[i]) / scale) if heat is not None else "0.95"
        ax.add_patch(plt.Rectangle((h - 0.5, top - v - 0.5), 1, 1, fc=color, ec="0.4", lw=0.8, zorder=0))
        ax.text(h - 0.45, top - v + 0.32, f"v{v}h{h}", fontsize=5, color="0.35", zorder=1)


def plot_plan(problem: Any, plan: Any, path: str) -> None:
    """Draw the map, the opponent's start belief and the plan's action in each cell after the first step."""
    from . import CELLS

    fig, ax = plt.subplots(figsize=(8, 4.6))
    root = plan.root
    heat = None
    if root.belief is not None:
        heat = problem.cells_of(np.asarray(root.belief.probs))[1][: len(CELLS)]
    draw_map(ax, CELLS, heat)
    top = max(v for v, _ in CELLS)
    first = root.action.name if isinstance(root, DecisionNode) else "-"
    after_same = "-"
    if isinstance(root, DecisionNode):
        for b in root.branches:
            node = b.node
            if not isinstance(node, DecisionNode) or node.belief is None:
                continue
            if b.label == "same":  # the robot's cell is not what it saw: said in the title
                after_same = node.action.name
                continue
            assert isinstance(node.belief, DiscreteBelief)  # a POMDP's belief
            robot = problem.cells_of(np.asarray(node.belief.probs))[0]
            c = int(np.argmax(robot))
            v, h = CELLS[c]
            x, y = h, top - v
            name = node.action.name
            if name in _ARROWS:
                dx, dy = _ARROWS[name]
                ax.annotate("", xy=(x + dx, y + dy), xytext=(x - dx * 0.3, y - dy * 0.3),
                            arrowprops=dict(arrowstyle="->", color="tab:blue", lw=1.8))
            else:
                ax.text(x, y, "T", ha="center", va="center", fontsize=12, color="tab:green", weight="bold")
    ax.set_xlim(-0.7, 9.7)
    ax.set_ylim(-0.7, top + 0.7)
    ax.set_aspect("equal")
    ax.axis("off")
    value = plan.expected_reward if plan.expected_reward is not None else -plan.expected_cost
    ax.set_title(f"{problem.name}: first action {first}; then, in each cell the robot sees itself in, "
                 f"the plan's next action (after 'same': {after_same})\nshading: where the opponent may be "
                 f"at the start; expected reward {value:.3f} over {root.horizon} steps", fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
