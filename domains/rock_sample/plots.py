"""A picture of a RockSample plan: the grid, the rocks (coloured by how likely they are good) and
the plan's first steps, every branch drawn with the probability of reaching it.

Drawn with matplotlib's Agg backend; :meth:`RockSample.plot_plan
<domains.rock_sample.RockSample.plot_plan>` calls :func:`plot_plan`
(``beliefplan plan rock-sample --plot FILE``).
"""

from __future__ import annotations

from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from beliefplan import DiscreteBelief
from beliefplan.plans import DecisionNode

__all__ = ["plot_plan", "draw_grid"]

#: How deep into the plan the steps are drawn.
MAX_STEPS = 12


def draw_grid(ax: Any, problem: Any, good: np.ndarray) -> None:
    """The grid, the exit on the east side, the start and the rocks with ``P(good)``."""
    n = problem.n
    for i in range(n + 1):
        ax.plot([-0.5, n - 0.5], [i - 0.5, i - 0.5], color="0.85", lw=0.8, zorder=0)
        ax.plot([i - 0.5, i - 0.5], [-0.5, n - 0.5], color="0.85", lw=0.8, zorder=0)
    ax.add_patch(plt.Rectangle((n - 0.5, -0.5), 0.35, n, color="tab:green", alpha=0.35, zorder=0))
    ax.text(n - 0.32, n / 2 - 0.5, "exit +10", rotation=90, va="center", ha="center", fontsize=8)
    cmap = plt.get_cmap("RdYlGn")
    for i, (x, y) in enumerate(problem.rocks):
        ax.add_patch(plt.Circle((x, y), 0.32, color=cmap(float(good[i])), ec="k", lw=0.8, zorder=2))
        ax.text(x, y, str(i), ha="center", va="center", fontsize=8, zorder=3)
    sx, sy = problem.start_cell
    ax.plot(sx, sy, "ks", ms=10, mfc="none", mew=1.5, zorder=4, label="start")


def plot_plan(problem: Any, plan: Any, path: str) -> None:
    """Draw the grid, the rocks (colour: P(good) at the start) and the plan's first steps.

    Each move is an arrow, each check a dashed line to the rock it senses,
    each sample a star; line width and opacity follow the probability of
    reaching the step.  Written as PNG (or any format matplotlib writes) at 110 dpi.
    """
    n = problem.n
    fig, ax = plt.subplots(figsize=(6.5, 6.2))
    root = plan.root
    draw_grid(ax, problem, problem.good_probabilities(np.asarray(root.belief.probs)))
    checks = _checks(problem)
    stack = [(root, 1.0, 0)]
    while stack:
        node, p, depth = stack.pop()
        if not isinstance(node, DecisionNode) or depth >= MAX_STEPS or node.belief is None:
            continue
        assert isinstance(node.belief, DiscreteBelief)  # a POMDP's belief
        here = problem.robot_cell(np.asarray(node.belief.probs))
        if here is None:
            continue
        name = node.action.name
        w, alpha = 0.6 + 2.4 * p, 0.25 + 0.75 * p
        if name.startswith("am"):
            dx, dy = {"n": (0, 1), "e": (1, 0), "s": (0, -1), "w": (-1, 0)}[name[2]]
            ax.annotate("", xy=(here[0] + 0.8 * dx, here[1] + 0.8 * dy), xytext=here,
                        arrowprops=dict(arrowstyle="->", color="tab:blue", lw=w, alpha=alpha), zorder=5)
        elif name.startswith("ac"):
            rx, ry = problem.rocks[checks[int(name[2:])]]
            ax.plot([here[0], rx], [here[1], ry], ls="--", color="tab:purple", lw=w * 0.6, alpha=alpha,
                    zorder=4)
            ax.plot(here[0] - 0.22, here[1] + 0.22, marker="$?$", color="tab:purple", ms=9, alpha=alpha,
                    zorder=6)  # seen also when the rock is on the rover's own cell
        else:  # sample
            ax.plot(*here, "*", color="tab:orange", ms=10 + 8 * p, alpha=alpha, zorder=6)
        for b in node.branches:
            stack.append((b.node, p * b.probability, depth + 1))
    ax.plot([], [], color="tab:blue", label="move")
    ax.plot([], [], ls="--", marker="$?$", color="tab:purple", label="check")
    ax.plot([], [], "*", color="tab:orange", ls="none", label="sample")
    ax.set_xlim(-0.6, n - 0.1)
    ax.set_ylim(-0.6, n - 0.4)
    ax.set_aspect("equal")
    ax.set_xticks(range(n))
    ax.set_yticks(range(n))
    ax.set_xlabel("x")
    ax.set_ylabel("y")
    steps = min(MAX_STEPS, int(root.horizon))
    ax.set_title(f"{problem.name}: plan's first {steps} steps, expected reward "
                 f"{plan.expected_reward:.3f}\nrocks coloured by P(good) at the start (red 0, green 1)",
                 fontsize=9)
    ax.legend(loc="upper left", fontsize=7, framealpha=0.8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _checks(problem: Any) -> list[int]:
    """The rock each check action senses (the diagonal unless the problem was built otherwise)."""
    return list(getattr(problem, "checks", range(len(problem.rocks))))
