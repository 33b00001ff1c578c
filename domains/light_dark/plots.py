"""A picture of a light-dark plan: the light, the viewpoints and the most likely path.

Drawn with matplotlib's Agg backend; :meth:`LightDark.plot_plan
<domains.light_dark.problem.LightDark.plot_plan>` calls :func:`plot_plan`
(``beliefplan plan light-dark --plot FILE``).
"""

from __future__ import annotations

import math
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.patches import Ellipse  # noqa: E402

from beliefplan import Belief, GaussianBelief  # noqa: E402
from beliefplan.plans import DecisionNode  # noqa: E402

__all__ = ["plot_plan"]


def _cov(belief: Belief | None) -> np.ndarray:
    assert isinstance(belief, GaussianBelief)  # the plan's beliefs are Gaussian
    return belief.cov


def _ellipse(ax: Any, center: np.ndarray, cov: np.ndarray, color: str) -> None:
    """The 2-sigma ellipse of ``cov`` around ``center``."""
    lam, vec = np.linalg.eigh(cov)
    ang = math.degrees(math.atan2(vec[1, 1], vec[0, 1]))
    w, h = 4.0 * np.sqrt(np.maximum(lam[::-1], 1e-12))
    ax.add_patch(Ellipse(tuple(center), w, h, angle=ang, fill=False, color=color, lw=1.5))


def plot_plan(problem: Any, plan: Any, path: str) -> None:
    """Draw the light, the viewpoints and the plan's most likely path with 2-sigma ellipses.

    Parameters
    ----------
    problem : LightDark
        The problem the plan is for.
    plan : Plan
        Its plan; the most likely branch is followed from the root.
    path : str
        The image file to write (PNG at 110 dpi).
    """
    xmin, xmax, ymin, ymax = problem.bounds
    start, goal = problem.start, problem.goal
    lo_x, hi_x = min(xmin, start[0], goal[0]) - 1, max(xmax, start[0], goal[0]) + 1
    lo_y, hi_y = min(ymin, start[1], goal[1]) - 1, max(ymax, start[1], goal[1]) + 1
    fig, ax = plt.subplots(figsize=(7, 5))
    gx = np.linspace(lo_x, hi_x, 200)
    sd = np.array([problem.noise_sd(v) for v in gx])
    ax.imshow(np.log(np.tile(sd, (2, 1))), extent=(lo_x, hi_x, lo_y, hi_y), origin="lower",
              aspect="auto", cmap="gray_r", alpha=0.6)
    ax.axvline(problem.light_x, color="gold", lw=3, label="light")
    ax.plot(*problem.viewpoints.T, ".", color="0.5", ms=3, label="viewpoints")
    ax.plot(*start, "bs", label="start")
    ax.plot(*goal, "g*", ms=14, label="goal")

    node = plan.root
    est = problem.estimate(node.belief, node.pose)
    _ellipse(ax, est, node.belief.cov, "b")
    while isinstance(node, DecisionNode):
        br = max(node.branches, key=lambda b: b.probability)
        nxt = np.asarray(node.action.target, float)
        ax.annotate("", (nxt[0], nxt[1]), est, arrowprops=dict(arrowstyle="->", color="r", lw=1.5))
        for b in node.branches:
            _ellipse(ax, problem.estimate(b.node.belief, b.node.pose), _cov(b.node.belief), "0.6")
        node = br.node
        est = problem.estimate(node.belief, node.pose)
        _ellipse(ax, est, _cov(node.belief), "r")
    ax.annotate("", (goal[0], goal[1]), est, arrowprops=dict(arrowstyle="->", color="g", lw=1.5))
    ax.set_xlim(lo_x, hi_x)
    ax.set_ylim(lo_y, hi_y)
    ax.set_aspect("equal")
    ax.set_title(f"light-dark: expected cost {plan.expected_cost:.3f} (most likely path, 2-sigma)")
    ax.legend(loc="lower right", fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
