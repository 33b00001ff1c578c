"""The stereo side of the two-box world: the scene, the rendered pairs and the LDH matcher.

The first stereo pair (the paper's Fig. 6) is rendered from the start pose by
:func:`sensors.stereo.render.render_pair`; the LDH matcher
(:func:`sensors.stereo.ldh.feature_hypotheses`) is run at the image position
of each feature corner, and each of its hypotheses becomes a normal component
(as :func:`sensors.stereo.hypotheses.feature_mixture` does, Fig. 8, but from the
sub-pixel edge column).  Each box is drawn as two
boxes: a randomly textured body and, next to its feature corner, a striped strip
``stripe_count`` periods wide; the stripes repeat once inside the LDH window,
so the histogram has two accepted clusters whose sizes the matcher turns into
the hypotheses' weights (Fig. 7).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from typing import Any

import cv2
import numpy as np

from beliefplan import GaussianBelief, GaussianMixtureBelief, InvalidProblem
from beliefplan.errors import FusionError
from sensors.stereo import Box, Feature, StereoPair, StereoRig, feature_hypotheses, match, render_pair

from .scenario import TwoBoxScenario

__all__ = [
    "make_rig",
    "scene_boxes",
    "outline_boxes",
    "render_view",
    "match_feature",
    "cap_hypotheses",
    "first_view",
    "FirstView",
    "measure_view",
]

BACKGROUND = 128.0


def make_rig(s: TwoBoxScenario, *, band: bool = False) -> StereoRig:
    """The scenario's rig at the origin (``band=True``: only ``match_rows`` rows)."""
    return StereoRig(
        baseline=s.rig_baseline,
        focal_px=s.rig_focal_px,
        image_width=s.rig_image_width,
        image_height=s.match_rows if band else s.rig_image_height,
        pixel_sigma=s.rig_pixel_sigma,
    )


def outline_boxes(s: TwoBoxScenario, shift_left: Any = (0, 0), shift_right: Any = (0, 0)) -> list[Box]:
    """The two boxes as plain rectangles (for occlusion tests and drawings)."""
    dl, dr = np.asarray(shift_left, float), np.asarray(shift_right, float)
    return [
        Box(s.left_box_x_min + dl[0], s.left_box_x_max + dl[0],
            s.left_box_z_min + dl[1], s.left_box_z_max + dl[1], texture="flat"),
        Box(s.right_box_x_min + dr[0], s.right_box_x_max + dr[0],
            s.right_box_z_min + dr[1], s.right_box_z_max + dr[1], texture="flat"),
    ]


def scene_boxes(s: TwoBoxScenario, shift_left: Any = (0, 0), shift_right: Any = (0, 0)) -> list[Box]:
    """The textured boxes to render, optionally moved so that the corners sit elsewhere.

    The stripe period in world units is ``stripe_period_px`` pixels at the depth
    of the corner seen from the start.
    """
    dl, dr = np.asarray(shift_left, float), np.asarray(shift_right, float)
    out = []
    for side, d in (("left", dl), ("right", dr)):
        x0, x1 = getattr(s, f"{side}_box_x_min") + d[0], getattr(s, f"{side}_box_x_max") + d[0]
        z0, z1 = getattr(s, f"{side}_box_z_min") + d[1], getattr(s, f"{side}_box_z_max") + d[1]
        depth = getattr(s, f"{side}_box_z_min") - s.start_z
        period = s.stripe_period_px * depth / s.rig_focal_px
        w = min(s.stripe_count * period, 0.9 * (x1 - x0))
        seed = s.texture_seed + (0 if side == "left" else 1)
        stripes = dict(texture="stripes", period=period, levels=(s.stripe_low, s.stripe_high))
        if side == "left":
            out.append(Box(x0, x1 - w, z0, z1, texture="random", period=s.texel, seed=seed))
            out.append(Box(x1 - w, x1, z0, z1, **stripes))
        else:
            out.append(Box(x0 + w, x1, z0, z1, texture="random", period=s.texel, seed=seed))
            out.append(Box(x0, x0 + w, z0, z1, **stripes))
    return out


def render_view(
    s: TwoBoxScenario, rig: StereoRig, boxes: list[Box], rng: Any, *, band: bool = True
) -> StereoPair:
    """Render the pair seen by ``rig`` (posed); ``band`` keeps only ``match_rows`` rows."""
    r = rig if not band else StereoRig(
        baseline=rig.baseline, focal_px=rig.focal_px, image_width=rig.image_width,
        image_height=s.match_rows, pixel_sigma=rig.pixel_sigma, pose=rig.pose,
    )
    return render_pair(r, boxes, background=BACKGROUND, noise_sigma=s.image_noise, rng=rng)


def _subpixel_column(img: np.ndarray, row: int, col: int, blur: float = 0.8) -> float:
    """Sub-pixel column of the edge at ``(row, col)``: a parabola through ``|dI/dx|`` (as the matcher)."""
    c0, c1 = max(0, col - 6), min(img.shape[1], col + 7)
    r0, r1 = max(0, row - 6), min(img.shape[0], row + 7)
    patch = cv2.GaussianBlur(img[r0:r1, c0:c1].astype(np.float32), (0, 0), blur)
    gx = np.abs(cv2.Sobel(patch, cv2.CV_32F, 1, 0, ksize=3))[row - r0]
    j = col - c0
    if not 0 < j < gx.size - 1:
        return float(col)
    a, b, c = float(gx[j - 1]), float(gx[j]), float(gx[j + 1])
    den = a - 2 * b + c
    off = 0.5 * (a - c) / den if den < 0 else 0.0
    return col + float(np.clip(off, -0.5, 0.5))


def _cap(s: TwoBoxScenario) -> int | None:
    """The matcher's ``max_hypotheses`` for the scenario (``0``: every accepted cluster)."""
    return s.max_hypotheses or None


def match_feature(
    s: TwoBoxScenario, pair: StereoPair, point: Any, **kwargs: Any
) -> tuple[Feature, float]:
    """Every LDH hypothesis of the feature nearest the projection of ``point``.

    The matcher runs on a crop of the columns that can hold the feature and its
    partners (disparity is unchanged by a common crop), which makes it several
    times faster.  Returns the feature (in full-image columns, with every
    accepted cluster: :func:`cap_hypotheses` applies the scenario's
    ``max_hypotheses``) and the sub-pixel column of its left edge.
    """
    row, colf = pair.corner_pixel(point)
    col = int(round(colf))
    w = pair.left.shape[1]
    c0, c1 = max(0, col - s.disparity_max - 30), min(w, col + 30)
    f = feature_hypotheses(
        pair.left[:, c0:c1], pair.right[:, c0:c1], row, col - c0,
        disparity_range=(s.disparity_min, s.disparity_max), max_hypotheses=None, **kwargs,
    )
    f = replace(f, col=f.col + c0)
    return f, _subpixel_column(pair.left, row, f.col)


def cap_hypotheses(feature: Feature, cap: int | None) -> tuple[Feature, tuple[tuple[float, float], ...]]:
    """The feature with its ``cap`` heaviest hypotheses renormalized, and the dropped ones.

    The dropped ``(disparity, weight)`` pairs carry their weights before the
    cap (the share of the votes the kept ones no longer account for).
    ``cap=None`` keeps every hypothesis.
    """
    hyps = feature.hypotheses
    if cap is None or len(hyps) <= cap:
        return feature, ()
    kept, dropped = hyps[:cap], hyps[cap:]
    total = sum(w for _, w in kept)
    return replace(feature, hypotheses=tuple((d, w / total) for d, w in kept)), tuple(dropped)


def match_near(
    s: TwoBoxScenario, pair: StereoPair, point: Any, radius: int = 4
) -> list[tuple[Feature, float]]:
    """Every matched feature on the middle row within ``radius`` px of the projection of ``point``.

    One LDH run (:func:`sensors.stereo.ldh.match`) on a crop of the columns
    that can hold these features and their partners.
    """
    row, colf = pair.corner_pixel(point)
    col = int(round(colf))
    w = pair.left.shape[1]
    c0, c1 = max(0, col - s.disparity_max - 30), min(w, col + 30)
    if c1 - c0 < 8:
        return []
    res = match(pair.left[:, c0:c1], pair.right[:, c0:c1],
                disparity_range=(s.disparity_min, s.disparity_max), max_hypotheses=_cap(s))
    sel = np.nonzero((res.rows == row) & (np.abs(res.cols + c0 - col) <= radius))[0]
    out = []
    for i in sel:
        f = res.feature(int(i))
        if f.hypotheses:
            f = replace(f, col=f.col + c0)
            out.append((f, _subpixel_column(pair.left, row, f.col)))
    return out


def feature_components(
    feature: Feature, x_left: float, rig: StereoRig, labels: Any = None
) -> GaussianMixtureBelief:
    """The feature as a mixture of normals, one per hypothesis (Fig. 8).

    As :func:`sensors.stereo.hypotheses.feature_mixture`, but triangulated from the
    sub-pixel left edge ``x_left`` (``X_R = x_left - D``) instead of the
    integer column.
    """
    hyps = sorted(feature.hypotheses, key=lambda h: -h[1])
    comps = []
    for d, _ in hyps:
        p = rig.triangulate(x_left, x_left - d)
        comps.append(GaussianBelief(p, rig.point_covariance(p)))
    w = np.array([h[1] for h in hyps], dtype=float)
    return GaussianMixtureBelief(w / w.sum(), comps, labels)


@dataclass(frozen=True)
class FirstView:
    """The first stereo pair and what the matcher made of it (Figs. 6-8)."""

    rig: StereoRig
    pair: StereoPair
    left: Feature
    right: Feature
    left_mixture: GaussianMixtureBelief
    right_mixture: GaussianMixtureBelief
    look_at: tuple[float, float]
    #: Per feature (``"L"``, ``"R"``), the ``(disparity, weight)`` hypotheses the
    #: scenario's ``max_hypotheses`` dropped (weights before the cap); empty: none.
    dropped: Mapping[str, tuple[tuple[float, float], ...]] = field(default_factory=dict)

    def dropped_text(self) -> str | None:
        """One line naming the dropped hypotheses and their share of the votes; ``None`` if none."""
        parts = [f"{name}: disparity {d:.2f} px (weight {w:.3f})"
                 for name, hyps in self.dropped.items() for d, w in hyps]
        if not parts:
            return None
        return ("max_hypotheses dropped " + "; ".join(parts)
                + " (the kept hypotheses are renormalized: the plan ignores them)")


def start_rig(s: TwoBoxScenario, *, band: bool = True) -> tuple[StereoRig, tuple[float, float]]:
    """The rig at the start, looking at the centre of the nominal gap."""
    look = s.gap_centre
    return make_rig(s, band=band).looking_at((s.start_x, s.start_z), look), look


def first_view(s: TwoBoxScenario) -> FirstView:
    """Render the pair seen from the start and run the LDH matcher on both features.

    Raises
    ------
    InvalidProblem
        If the matcher finds no hypothesis for a feature (e.g. it is outside the image).
    """
    rig, look = start_rig(s)
    pair = render_view(s, rig, scene_boxes(s), s.render_seed)
    mixtures, feats, dropped = [], [], {}
    for name, point in (("L", s.left_feature), ("R", s.right_feature)):
        if not rig.visible(point):
            raise InvalidProblem(f"the {name} feature {point} is not in both images from the start")
        f, xl = match_feature(s, pair, point)
        f, lost = cap_hypotheses(f, _cap(s))
        if lost:
            dropped[name] = lost
        if not f.hypotheses:
            raise InvalidProblem(f"the LDH matcher found no hypothesis for the {name} feature")
        feats.append(f)
        labels = tuple(f"{name}{i + 1}" for i in range(len(f.hypotheses)))
        mixtures.append(feature_components(f, xl, rig, labels))
    return FirstView(rig, pair, feats[0], feats[1], mixtures[0], mixtures[1], look, dropped)


def measure_view(
    s: TwoBoxScenario,
    rig: StereoRig,
    boxes: list[Box],
    prior: GaussianMixtureBelief,
    point_guesses: list[Any],
    rng: Any,
    *,
    pair: StereoPair | None = None,
) -> tuple[GaussianMixtureBelief | None, StereoPair]:
    """One feature seen again from ``rig``: matched, turned into a mixture, fused with ``prior``.

    The matcher is run around the projection of every prior hypothesis (the
    robot does not know which is true), and every edge within a few pixels
    contributes its hypotheses; the observed mixtures are fused with
    the prior by :meth:`GaussianMixtureBelief.fuse`, which drops the pairs that
    fail the Mahalanobis gate of eq. 5.  Returns ``None`` when nothing survives.
    """
    if pair is None:
        pair = render_view(s, rig, boxes, rng)
    comps: list[GaussianBelief] = []
    weights: list[float] = []
    seen: set[tuple[int, float]] = set()
    for guess in point_guesses:
        if not rig.visible(guess):
            continue
        for f, xl in match_near(s, pair, guess):
            for d, w in f.hypotheses:
                key = (f.col, round(d, 3))
                if key in seen or d <= 0:
                    continue
                seen.add(key)
                p = rig.triangulate(xl, xl - d)
                try:
                    comps.append(GaussianBelief(p, rig.point_covariance(p)))
                except InvalidProblem:
                    continue
                weights.append(w)
    if not comps:
        return None, pair
    obs = GaussianMixtureBelief(np.array(weights) / np.sum(weights), comps)
    try:
        return prior.update(obs, confidence=s.confidence)[0], pair
    except FusionError:
        return None, pair
