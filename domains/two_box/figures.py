"""The paper's figures of the two-box experiment (Figs. 4, 6, 7, 8, 10, 11, 12), one PNG each.

:func:`write_figures` draws the ones asked for into a folder; each figure is
one function ``figN(problem, path, *, plan=None, viewpoint=None)`` in
:data:`FIGURES`, built from what the problem already holds (the first view,
the viewpoints, the roadmap) and the stereo package's own pictures.  Every
picture is drawn with matplotlib's Agg backend and written atomically
(:func:`beliefplan.plotting.save_figure`).  ``beliefplan two-box figures``
(:mod:`.cli`) is the command line of :func:`write_figures`.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Sequence
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.patches import Ellipse, Patch, Rectangle  # noqa: E402

from beliefplan import GaussianBelief, InvalidProblem  # noqa: E402
from beliefplan.beliefs import chi2_gate  # noqa: E402
from beliefplan.plugins import report, save_figure  # noqa: E402

from .belief import cov_matrix  # noqa: E402
from .plots import draw_world, plan_paths, plot_plan, xy  # noqa: E402

__all__ = ["FIGURES", "figure_names", "write_figures", "plan_look", "check_viewpoint", "fig4", "fig6", "fig7",
           "fig8", "fig10", "fig11", "fig12"]

_DPI = 120


def _save(fig: Any, path: str) -> None:
    try:
        save_figure(fig, path, dpi=_DPI, bbox_inches="tight", format="png")
    finally:
        plt.close(fig)


def _ellipse(ax: Any, mean: Any, cov: Any, k: float, **kw: Any) -> None:
    """The ``k``-sigma ellipse of a 2-D normal."""
    vals, vecs = np.linalg.eigh(np.asarray(cov, float))
    angle = float(np.degrees(np.arctan2(vecs[1, 1], vecs[0, 1])))
    w, h = 2 * k * np.sqrt(np.maximum(vals[::-1], 0.0))
    ax.add_patch(Ellipse(tuple(mean), w, h, angle=angle, fill=False, **kw))


def _hypothesis(problem: Any, label: str) -> Any:
    return next(h for h in problem.initial_belief.hypotheses if h.label == label)


# ------------------------------------------------------------------ Fig. 4
def fig4(problem: Any, path: str, **_: Any) -> None:
    """Fig. 4: the distance's uncertainty per viewpoint, one look alone and fused with the first.

    Left: the paper's measure, the largest minus the smallest distance over
    the 3-sigma ellipses of the two features measured from that viewpoint
    alone (:attr:`UncertaintyMap.width`).  Right: the 95 % width of the
    distance after that look is fused with the first one (as
    :func:`domains.two_box.plots.plot_uncertainty_map`).  Brighter is less
    uncertain in both; the features are those of hypothesis L1-R1.
    """
    from sensors.stereo import uncertainty_map

    s = problem.scenario
    h = _hypothesis(problem, "L1-R1")
    xs = np.linspace(s.search_x_min - 0.5, s.search_x_max + 0.5, 81)
    zs = np.linspace(max(0.05, s.search_z_min - 0.5), s.search_z_max + 0.5, 61)
    rig = problem.viewpoints.rig
    single = uncertainty_map(h.left_mean, h.right_mean, xs, zs, rig)
    prior = (GaussianBelief(h.left_mean, cov_matrix(h.left_cov)),
             GaussianBelief(h.right_mean, cov_matrix(h.right_cov)))
    fused = uncertainty_map(h.left_mean, h.right_mean, xs, zs, rig, prior=prior)
    fig, axes = plt.subplots(1, 2, figsize=(13, 5.8))
    panels = ((single.width, f"one look alone: max - min distance ({single.k_sigma:g} sigma)"),
              (fused.width95, "fused with the first look: 95 % width"))
    for ax, (data, what) in zip(axes, panels):
        im = ax.imshow(data * 1000, origin="lower", cmap="gray_r", aspect="equal",
                       extent=(xs[0], xs[-1], zs[0], zs[-1]))
        fig.colorbar(im, ax=ax, shrink=0.8, label=f"{what} (mm)")
        draw_world(ax, problem)
        ax.plot(*np.array([h.left_mean, h.right_mean]).T, "r.", ms=8, zorder=6)
        ax.set_xlim(xs[0], xs[-1])
        ax.set_ylim(min(zs[0], s.start_z - 0.2), max(zs[-1], s.destination_z + 0.3))
        ax.set_xlabel("x (m)")
        ax.set_ylabel("z (m)")
        ax.set_title(what, fontsize=10)
    axes[0].legend(loc="upper left", fontsize=7, framealpha=0.9)
    fig.suptitle("Fig. 4: uncertainty of the distance between the boxes "
                 "(brighter = less uncertain; blank: a feature out of view)", fontsize=11)
    _save(fig, path)


# ------------------------------------------------------------------ Fig. 6
def _marks(ax: Any, view: Any, row0: int, half: tuple[int, int], right: bool) -> None:
    for feat, name, color in ((view.left, "L", "tab:red"), (view.right, "R", "tab:cyan")):
        r = row0 + feat.row
        if not right:
            ax.add_patch(Rectangle((feat.col - half[1] - 0.5, r - half[0] - 0.5), 2 * half[1] + 1,
                                   2 * half[0] + 1, fill=False, ec=color, lw=1.3))
            ax.annotate(name, (feat.col, r - half[0]), textcoords="offset points", xytext=(0, 4),
                        ha="center", color=color, fontsize=9)
            continue
        for k, (d, _w) in enumerate(sorted(feat.hypotheses, key=lambda x: -x[1])):
            x = feat.col - d
            ax.annotate(f"{name}{k + 1}", (x, r), xytext=(x + (12 if k else -12), r - 3 * half[0] - 4),
                        ha="center", color=color, fontsize=8,
                        arrowprops=dict(arrowstyle="->", color=color, lw=1.2))


def fig6(problem: Any, path: str, **_: Any) -> None:
    """Fig. 6: the first stereo pair with the LDH windows and the matched partners.

    Top: the pair rendered at full height from the start (same scene, rig and
    seed); the dashed lines bound the rows the matcher ran on.  Bottom: that
    band as matched (:attr:`FirstView.pair`), stretched vertically.  Squares in
    the left images are the LDH windows of the two corner features; arrows in
    the right images point at the partner of each accepted disparity.
    """
    from sensors.stereo.match_options import MatchOptions

    from .vision import render_view, scene_boxes, start_rig

    s, view = problem.scenario, problem.view
    rig = start_rig(s, band=False)[0]
    full = render_view(s, rig, scene_boxes(s), s.render_seed, band=False)
    band_h = view.pair.left.shape[0]
    row0 = full.left.shape[0] // 2 - band_h // 2
    window = MatchOptions().window
    half = (int(window[0]) // 2, int(window[1]) // 2)
    fig, axes = plt.subplots(2, 2, figsize=(13, 7.5), gridspec_kw=dict(height_ratios=[3, 1.2]))
    for j, (side, img_full, img_band) in enumerate((("left", full.left, view.pair.left),
                                                    ("right", full.right, view.pair.right))):
        ax = axes[0, j]
        ax.imshow(img_full, cmap="gray", vmin=0, vmax=255)
        ax.axhline(row0 - 0.5, color="yellow", ls="--", lw=0.8)
        ax.axhline(row0 + band_h - 0.5, color="yellow", ls="--", lw=0.8)
        _marks(ax, view, row0, half, right=j == 1)
        ax.set_title(f"{side} image (rendered from the start)", fontsize=10)
        ax = axes[1, j]
        ax.imshow(img_band, cmap="gray", vmin=0, vmax=255, aspect="auto")
        _marks(ax, view, 0, half, right=j == 1)
        ax.set_title(f"{side}: the {band_h} rows matched", fontsize=9)
        ax.set_xlabel("column (px)")
    fig.suptitle("Fig. 6: the first stereo pair; LDH windows (left) and the partners of the "
                 "accepted disparities (right)", fontsize=11)
    _save(fig, path)


# ------------------------------------------------------------------ Fig. 7
def _true_disparity(problem: Any, point: Any) -> float:
    xl, xr = problem.view.rig.project(point)
    return float(xl - xr)


def fig7(problem: Any, path: str, **_: Any) -> None:
    """Fig. 7: the LDHs of the two corner windows, accepted clusters black, dropped ones gray.

    Drawn by :func:`sensors.stereo.plots.plot_ldh`; each dropped cluster is
    labelled with the reason (too few votes, or no candidate of the feature in
    it, the paper's A and B/D of Fig. 5), each accepted peak with its
    disparity and weight, and the true disparity is the red dashed line.
    """
    from sensors.stereo.plots import plot_ldh

    s, view = problem.scenario, problem.view
    feats = (view.left, view.right)
    fig = plot_ldh(feats, titles=("left feature (right end of the left box)",
                                  "right feature (left end of the right box)"))
    for ax, feat, point in zip(fig.axes, feats, (s.left_feature, s.right_feature)):
        h = np.asarray(feat.histogram)
        d = np.asarray(feat.disparities)
        top = float(h.max()) if h.size else 1.0
        kept = [hd for hd, _ in feat.hypotheses]
        for n, c in enumerate(feat.clusters):
            if c.accepted and any(c.lo - 0.5 <= hd <= c.hi + 0.5 for hd in kept):
                continue
            why = ("accepted, not\nkept (max 2)" if c.accepted
                   else "no candidate" if not c.has_candidate else "too small")
            votes = float(h[(d >= c.lo) & (d <= c.hi)].max()) if h.size else 0.0
            ax.annotate(why if c.accepted else f"dropped:\n{why}", (c.peak, votes),
                        textcoords="offset points",
                        xytext=(0, 14 + 22 * (n % 2)), ha="center", fontsize=7, color="0.35",
                        arrowprops=dict(arrowstyle="-", color="0.6"))
        line = ax.axvline(_true_disparity(problem, point), color="r", ls="--", lw=1)
        handles = [line, Patch(color="black"), Patch(color="0.55")]
        ax.set_ylim(0, top * 1.45)
        lo = min([c.lo for c in feat.clusters] or [s.disparity_min]) - 8
        hi = max([c.hi for c in feat.clusters] or [s.disparity_max]) + 8
        ax.set_xlim(lo, hi)
        ax.legend(handles, ["true disparity", "accepted cluster", "dropped cluster"],
                  loc="upper right", fontsize=7)
    fig.suptitle("Fig. 7: LDHs for the left and the right feature points "
                 "(peak disparity and weight above each accepted cluster)", fontsize=11)
    fig.tight_layout()
    _save(fig, path)


# ------------------------------------------------------------------ Fig. 8
def fig8(problem: Any, path: str, **_: Any) -> None:
    """Fig. 8: each feature's mixture: density (darker = more probable), 1-3 sigma ellipses, weights."""
    s, view = problem.scenario, problem.view
    fig, axes = plt.subplots(1, 2, figsize=(12, 6))
    for ax, mix, name, true in zip(axes, (view.left_mixture, view.right_mixture),
                                   ("left feature", "right feature"),
                                   (s.left_feature, s.right_feature)):
        means = np.array([c.mean for c in mix.components])
        sd = max(float(np.sqrt(np.linalg.eigvalsh(c.cov).max())) for c in mix.components)
        lo, hi = means.min(0) - 4 * sd, means.max(0) + 4 * sd
        lo[0], hi[0] = min(lo[0], means[:, 0].mean() - 0.15), max(hi[0], means[:, 0].mean() + 0.15)
        gx, gz = np.meshgrid(np.linspace(lo[0], hi[0], 240), np.linspace(lo[1], hi[1], 320))
        dens = np.asarray(mix.pdf(np.stack([gx, gz], -1))).reshape(gx.shape)
        ax.imshow(dens, origin="lower", cmap="Greys", extent=(lo[0], hi[0], lo[1], hi[1]),
                  aspect="auto")
        for lab, w, c in zip(mix.labels, mix.weights, mix.components):
            for k in (1, 2, 3):
                _ellipse(ax, c.mean, c.cov, k, ec="tab:red", lw=1.0, alpha=1.1 - 0.3 * k)
            ax.plot(*c.mean, "+", color="tab:red", ms=9)
            sx, sz = np.sqrt(np.diag(c.cov))
            ax.annotate(f"{lab}: w = {w:.2f}\n({c.mean[0]:.3f}, {c.mean[1]:.3f}) m\n"
                        f"sd x {1000 * sx:.0f} mm, z {1000 * sz:.0f} mm", c.mean,
                        textcoords="offset points", xytext=(12, 0), fontsize=8, color="tab:red",
                        va="center", bbox=dict(fc="white", ec="none", alpha=0.75, pad=1))
        ax.plot(*true, "o", mfc="none", mec="tab:green", ms=10, mew=2, label="true corner")
        ax.set_title(f"{name}: {len(mix.components)} hypotheses", fontsize=10)
        ax.set_xlabel("x (m)")
        ax.set_ylabel("z (m)")
        ax.legend(loc="lower left", fontsize=8)
    fig.suptitle("Fig. 8: distributions of the two feature points after the first look "
                 "(darker = more probable; ellipses at 1, 2, 3 sigma)", fontsize=11)
    _save(fig, path)


# ------------------------------------------------------------------ Fig. 10
def plan_look(plan: Any) -> tuple[float, float] | None:
    """Where the plan looks first, or ``None`` when it decides at once."""
    for pth in plan_paths(plan):
        if pth["points"]:
            return tuple(float(v) for v in pth["points"][0])  # type: ignore[return-value]
    return None


def _worst_case(true: Any, other: Any, cov_other: Any, pose: np.ndarray, rig: Any,
                dp: np.ndarray, lens: str) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The false positions F' on one lens line, their covariances, validity and eq.-5 values."""
    from sensors.stereo import false_positions
    from sensors.stereo.covariance import inverse_2x2

    pts, covs, valid = false_positions(true, pose[None], rig, dp, lens)
    diff = np.asarray(other, float) - pts
    inv, _ = inverse_2x2(covs + np.asarray(cov_other, float))
    d2 = np.einsum("nsi,nsij,nsj->ns", diff, inv, diff)
    return pts[0], covs[0], valid[0], np.where(valid, d2, np.inf)[0]


def fig10(problem: Any, path: str, *, plan: Any = None, viewpoint: Any = None, **_: Any) -> None:
    """Fig. 10: the four worst cases of the Mahalanobis test (eq. 5) from one viewpoint.

    For each feature (a row) and each of its two hypotheses taken as true (a
    column: the front one, the rear one), the rig at ``viewpoint`` (default:
    where ``plan`` looks first) heads for the heavier hypothesis, as the
    exclusion test :func:`sensors.stereo.worst_case_resolves` does.  A second
    wrong match puts F' on the line through the true point and the left lens
    centre (case A or C) or the right one (B or D); the figure draws both
    lines, the possible F' within the matcher's disparity range, and the F'
    closest (in eq. 5) to the other hypothesis with its ellipse.  The look
    resolves the feature when every case's minimum exceeds the chi-square
    threshold.
    """
    if viewpoint is None:
        viewpoint = plan_look(plan) if plan is not None else None
        if viewpoint is None:
            raise InvalidProblem("the plan makes no observation: give a viewpoint for Fig. 10")
    viewpoint = check_viewpoint(problem.scenario, viewpoint)
    from sensors.stereo import heading_towards

    s, view = problem.scenario, problem.view
    rig0 = problem.viewpoints.rig
    vp = np.asarray(viewpoint, float)
    gate = chi2_gate(s.confidence, 2)
    dp = np.linspace(float(s.disparity_min), float(s.disparity_max), 256)
    fig, axes = plt.subplots(2, 2, figsize=(12, 11))
    verdicts = []
    for row, (mix, name) in enumerate(((view.left_mixture, "left"), (view.right_mixture, "right"))):
        letters = iter("ABCD")
        comps, labels = mix.components[:2], mix.labels[:2]
        if len(comps) < 2:
            for ax in axes[row]:
                ax.text(0.5, 0.5, f"the {name} feature has one hypothesis: nothing to resolve",
                        ha="center", transform=ax.transAxes)
            continue
        heading = float(heading_towards(vp, comps[0].mean))
        pose = np.array([vp[0], vp[1], heading])
        rig = rig0.with_pose(tuple(pose))
        lenses = rig.lens_centers()
        depth = [float(np.hypot(*(c.mean - vp))) for c in comps]
        order = np.argsort(depth)  # front first
        resolved = True
        for col, ti in enumerate(order):
            resolved &= _fig10_panel(axes[row, col], comps, labels, int(ti), col, name, letters,
                                     pose, rig, lenses, dp, gate)
        verdicts.append(f"{name}: {'resolved' if resolved else 'may not resolve'}")
    fig.suptitle(f"Fig. 10: the four cases of the Mahalanobis test seen from ({vp[0]:.2f}, {vp[1]:.2f}); "
                 f"ellipses at the {100 * s.confidence:g} % gate\n" + "; ".join(verdicts), fontsize=11)
    fig.tight_layout()
    _save(fig, path)


def _fig10_panel(ax: Any, comps: Any, labels: Any, ti: int, col: int, name: str, letters: Any,
                 pose: np.ndarray, rig: Any, lenses: Any, dp: np.ndarray, gate: float) -> bool:
    """One panel of Fig. 10: hypothesis ``ti`` of a feature taken as true, the other false; both
    lenses' worst cases.  True when every case's minimum exceeds the gate."""
    resolved = True
    fi = 1 - ti
    t, f = comps[ti], comps[fi]
    for c, lab in ((t, labels[ti]), (f, labels[fi])):
        _ellipse(ax, c.mean, c.cov, np.sqrt(gate), ec="k", lw=1.0)
        ax.plot(*c.mean, "k+", ms=9)
        ax.annotate(lab + (" (true)" if c is t else " (false, F)"), c.mean,
                    textcoords="offset points", xytext=(8, 6), fontsize=9)
    texts = []
    for lens, center, color in (("left", lenses[0], "tab:blue"), ("right", lenses[1], "tab:orange")):
        letter = next(letters)
        pts, covs, valid, d2 = _worst_case(t.mean, f.mean, f.cov, pose, rig, dp, lens)
        far = t.mean + 1.6 * (t.mean - center) / np.linalg.norm(t.mean - center)
        ax.plot([center[0], far[0]], [center[1], far[1]], color=color, lw=0.8, alpha=0.8)
        ax.plot(*pts[valid].T, ".", color=color, ms=2.5,
                label=f"case {letter}: F' via the {lens} lens")
        if np.isfinite(d2).any():
            k = int(np.argmin(d2))
            _ellipse(ax, pts[k], covs[k], np.sqrt(gate), ec=color, lw=1.5)
            ax.plot(*pts[k], "o", color=color, ms=5)
            ok = d2[k] > gate
            resolved &= bool(ok)
            texts.append(f"{letter}: min d_m = {d2[k]:.1f} {'>' if ok else '<='} {gate:.2f}")
        else:
            texts.append(f"{letter}: no F' inside the image")
    ax.text(0.02, 0.02, "\n".join(texts), transform=ax.transAxes, fontsize=8.5, va="bottom",
            bbox=dict(fc="white", ec="0.6", alpha=0.9))
    pts_all = np.array([t.mean, f.mean])
    lo, hi = pts_all.min(0), pts_all.max(0)
    ax.set_xlim(lo[0] - 0.3, hi[0] + 0.3)
    ax.set_ylim(lo[1] - 0.3, hi[1] + 0.45)
    ax.set_aspect("equal")
    ax.set_title(f"{name} feature: the {'front' if col == 0 else 'rear'} position "
                 f"({labels[ti]}) is true", fontsize=10)
    ax.set_xlabel("x (m)")
    ax.set_ylabel("z (m)")
    ax.legend(loc="upper right", fontsize=7.5)
    return resolved


# ------------------------------------------------------------------ Fig. 11
def fig11(problem: Any, path: str, **_: Any) -> None:
    """Fig. 11: the environment: boxes, start, destination, passageway, search area, both routes."""
    s = problem.scenario
    vp = problem.viewpoints
    fig, ax = plt.subplots(figsize=(7.5, 8.5))
    draw_world(ax, problem)
    ax.scatter(*xy(vp.grid_points), marker=".", c="tab:blue", s=8, alpha=0.5, label="search grid")
    amb = vp.at_every_pan(vp.ambiguous)
    if amb.any():
        ax.scatter(*xy(vp.grid_points[amb]), marker="s", c="tab:red", s=30, alpha=0.25,
                   label="observations here may not disambiguate")
    start = (s.start_x, s.start_z)
    r = problem.roadmap
    for dec, color in (("pass", "tab:orange"), ("detour", "tab:green")):
        poly = r.polyline(start, dec)
        ax.plot(*poly.T, color=color, lw=1.4, ls=":", label=f"{dec} route from the start")
    for point, lab, ha in ((s.left_feature, "left feature", "right"),
                           (s.right_feature, "right feature", "left")):
        ax.plot(*point, "o", mfc="none", mec="k", ms=7, zorder=6)
        ax.annotate(lab, point, textcoords="offset points", xytext=(0, -14), ha=ha, fontsize=8)
    ax.annotate(f"gap {s.right_feature[0] - s.left_feature[0]:.3f} m, robot {s.robot_width:.2f} m",
                ((s.left_feature[0] + s.right_feature[0]) / 2, max(s.left_box_z_max, s.right_box_z_max)),
                textcoords="offset points", xytext=(0, 8), ha="center", fontsize=8)
    ax.set_title("Fig. 11: experimental environment", fontsize=11)
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("z (m)")
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.07), ncol=2, fontsize=7.5)
    ax.grid(alpha=0.2)
    _save(fig, path)


# ------------------------------------------------------------------ Fig. 12
def fig12(problem: Any, path: str, *, plan: Any = None, **_: Any) -> None:
    """Fig. 12: the compressed plan (:func:`domains.two_box.plots.plot_plan`)."""
    if plan is None:
        raise InvalidProblem("Fig. 12 needs a plan")
    plot_plan(problem, plan, path)


FIGURES: dict[str, Callable[..., None]] = {
    "fig4": fig4, "fig6": fig6, "fig7": fig7, "fig8": fig8,
    "fig10": fig10, "fig11": fig11, "fig12": fig12,
}
#: Figures that need the plan.
_NEED_PLAN = {"fig10", "fig12"}


def figure_names(text: str | None) -> list[str]:
    """The figures named in a comma-separated list (all of them for ``None``), in paper order.

    Raises
    ------
    InvalidProblem
        For an empty list or a name that is not a figure (the message lists them).
    """
    if text is None:
        return list(FIGURES)
    names = [t.strip().lower() for t in text.split(",") if t.strip()]
    if not names:
        raise InvalidProblem(f"no figure named in {text!r}; expected some of {', '.join(FIGURES)}")
    bad = [n for n in names if n not in FIGURES]
    if bad:
        raise InvalidProblem(f"unknown figure {bad[0]!r}; expected some of {', '.join(FIGURES)}")
    return [n for n in FIGURES if n in names]


def check_viewpoint(scenario: Any, viewpoint: Any) -> tuple[float, float]:
    """``viewpoint`` as ``(x, z)`` if the rig can stand there in ``scenario``'s world.

    The scenario's coordinates lie within :data:`~domains.two_box.scenario.WORLD_EXTENT`
    of the origin (its ``LIMITS``), and a viewpoint must too, outside both boxes
    (on a box's edge is allowed, as for the observation grid).

    Raises
    ------
    InvalidProblem
        For a viewpoint that is not two finite numbers, lies outside the world
        or inside a box; the message names it and the range.
    """
    from .scenario import WORLD_EXTENT

    try:
        x, z = (float(v) for v in viewpoint)
    except (TypeError, ValueError):
        raise InvalidProblem(f"a viewpoint must be two numbers (x, z) in metres, got {viewpoint!r}") from None
    if not (np.isfinite(x) and np.isfinite(z)):
        raise InvalidProblem(f"a viewpoint must be two finite numbers (x, z), got ({x!r}, {z!r})")
    if max(abs(x), abs(z)) > WORLD_EXTENT:
        raise InvalidProblem(f"the viewpoint ({x:g}, {z:g}) must lie within [-{WORLD_EXTENT:g}, "
                             f"{WORLD_EXTENT:g}] m on both axes (the two-box world's extent)")
    for box in ("left_box", "right_box"):
        x0, x1, z0, z1 = (getattr(scenario, f"{box}_{a}") for a in ("x_min", "x_max", "z_min", "z_max"))
        if min(x0, x1) < x < max(x0, x1) and min(z0, z1) < z < max(z0, z1):
            raise InvalidProblem(f"the viewpoint ({x:g}, {z:g}) is inside the {box.replace('_', ' ')} "
                                 f"[{x0:g}, {x1:g}] x [{z0:g}, {z1:g}]; the rig must stand outside "
                                 "both boxes")
    return x, z


def write_figures(problem: Any, out: str, *, only: Sequence[str] | None = None,
                  plan: Any = None, viewpoint: Any = None) -> list[str]:
    """Draw the figures ``only`` (default: all of :data:`FIGURES`) as ``out/figN.png``.

    ``plan`` (default: planned now with the problem's horizon and compressed)
    is used by Figs. 10 and 12; ``viewpoint`` ``(x, z)`` is where Fig. 10
    looks from (default: the plan's first look; :func:`check_viewpoint` says
    where it may be).  Returns the paths written, in paper order.
    """
    names = list(FIGURES) if only is None else [n for n in FIGURES if n in set(only)]
    if viewpoint is not None:
        viewpoint = check_viewpoint(problem.scenario, viewpoint)
    if plan is None and _NEED_PLAN & set(names) and not (names == ["fig10"] and viewpoint is not None):
        from beliefplan import plan as run_plan

        report("two-box figures: planning")
        plan = run_plan(problem, horizon=problem.default_horizon).compress()
    written = []
    for name in names:
        path = os.path.join(out, f"{name}.png")
        FIGURES[name](problem, path, plan=plan, viewpoint=viewpoint)
        report(f"two-box figures: {name} written to {path}")
        written.append(path)
    return written
