"""The world of the paper's Fig. 11 as a validated, TOML-loadable dataclass.

The paper gives no numbers, so every default below is our choice (metres,
seconds, pixels); ``docs/two-box.md`` says why each was chosen.  In short: the
rig (25 cm baseline, 600 px focal length) sees the front corners of both boxes
at 2.83 m with a disparity of about 53 px, the true disparity of the paper's
Fig. 7; the gap between the boxes is 0.605 m for a 0.60 m robot, within about
one standard deviation of what the first stereo pair can measure, so the first
look cannot decide but a good second look can.

A scenario file is TOML with optional tables whose keys are joined to the
table name by ``_`` (``[left_box] x_max = -0.3`` sets ``left_box_x_max``);
the ``[planning]`` table and top-level keys map to fields of the same name.

Validation refuses, before anything is rendered, matched or calibrated, every
value the program cannot handle in reasonable time and memory: each field has
a range (:data:`LIMITS`), the search grid at most :data:`MAX_GRID_POINTS`
points, the random texture at most :data:`MAX_TEXELS` texels per box, the
matcher at most :data:`MAX_DISPARITIES` disparities; and the geometry must make
sense (no start, destination, passageway, search area or path inside or
across a box; the robot fits the passageway).  ``docs/two-box.md`` ("Limits")
gives the measurements behind each number.
"""

from __future__ import annotations

import math
import re
import sys
from collections.abc import Sequence
from dataclasses import dataclass, fields, replace
from pathlib import Path
from typing import Any

import numpy as np

from beliefplan import InvalidProblem, ParseError
from beliefplan.plugins import check_input_file
from beliefplan.validation import check_number

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

__all__ = ["TwoBoxScenario", "load_scenario", "DEFAULT_SCENARIO_PATH", "LIMITS",
           "MAX_GRID_POINTS", "MAX_TEXELS", "MAX_DISPARITIES", "MAX_SCENARIO_BYTES"]

DEFAULT_SCENARIO_PATH = Path(__file__).with_name("data") / "default.toml"

#: Tables whose keys map to fields without a prefix.
_UNPREFIXED = ("planning",)

#: Coordinates (m) lie within this distance of the origin on both axes.
WORLD_EXTENT = 1000.0
#: Points of the search grid (``nz * nx``): building the problem takes 2-4 ms per
#: point (the exclusion tests), the calibration and the search grow with it.
MAX_GRID_POINTS = 3_000
#: Random texels along the perimeter of one box (the renderer draws a table of
#: ``1024`` gray levels per texel for every image it renders).
MAX_TEXELS = 4_096
#: Disparities the LDH matcher searches, ``disparity_max - disparity_min + 1``.
MAX_DISPARITIES = 256
#: Largest scenario file read (a scenario is a few hundred bytes).
MAX_SCENARIO_BYTES = 1 << 20
#: Largest ``max_hypotheses`` cap: the belief holds the product of both features' counts.
MAX_HYPOTHESES = 16
#: Most headings per observation point (``pan_count``).
MAX_PANS = 9
#: Largest seed: every seed up to it is exact as a float (check_number converts).
_MAX_SEED = 10**9

_COORDINATES = ("start_x", "start_z", "destination_x", "destination_z", "passage_x",
                "passage_z_min", "passage_z_max", "search_x_min", "search_x_max",
                "search_z_min", "search_z_max",
                *(f"{b}_{a}" for b in ("left_box", "right_box")
                  for a in ("x_min", "x_max", "z_min", "z_max")))

#: The range of every field, as keywords of :func:`beliefplan.validation.check_number` (every
#: field must be a finite number; ``int`` fields a whole one).  The upper limits
#: keep the work and the arithmetic bounded (docs/two-box.md, "Limits").
LIMITS: dict[str, dict[str, float]] = {
    **dict.fromkeys(_COORDINATES, {"ge": -WORLD_EXTENT, "le": WORLD_EXTENT}),
    "robot_width": {"gt": 0.0, "le": 100.0},
    "rig_baseline": {"gt": 0.0, "le": 100.0},
    "rig_focal_px": {"gt": 0.0, "le": 1e6},
    "rig_pixel_sigma": {"ge": 1e-3, "le": 100.0},  # 1e-300: covariances underflow to 0
    "rig_image_width": {"ge": 1, "le": 4096},
    "rig_image_height": {"ge": 1, "le": 4096},
    "search_spacing": {"gt": 0.0, "le": 2 * WORLD_EXTENT},
    "time_per_meter": {"gt": 0.0, "le": 1e6},
    "observation_time": {"ge": 0.0, "le": 1e6},
    "delta": {"gt": 0.0, "lt": 0.5},
    "outcome_bins": {"ge": 1, "le": 64},
    "exact_gap": {"ge": 0, "le": 1},
    "decision_cuts": {"ge": 0, "le": 1},
    "horizon": {"ge": 0, "le": 6},
    "motion_noise": {"ge": 0.0, "le": 1.0},
    "pan_count": {"ge": 1, "le": MAX_PANS},
    "pan_step": {"gt": 0.0, "le": 90.0},
    "confidence": {"gt": 0.0, "lt": 1.0},
    "stripe_period_px": {"gt": 0.0, "le": 1e4},
    "stripe_count": {"gt": 0.0, "le": 1e3},
    "stripe_low": {"ge": 0.0, "le": 255.0},
    "stripe_high": {"ge": 0.0, "le": 255.0},
    "texel": {"gt": 0.0, "le": 2 * WORLD_EXTENT},
    "texture_seed": {"ge": 0, "le": _MAX_SEED},
    "image_noise": {"ge": 0.0, "le": 1e3},
    "render_seed": {"ge": 0, "le": _MAX_SEED},
    "disparity_min": {"ge": 1, "le": 4095},
    "disparity_max": {"ge": 1, "le": 4095},
    "match_rows": {"ge": 1, "le": 480},
    "max_hypotheses": {"ge": 0, "le": MAX_HYPOTHESES},
    "calibration_worlds": {"ge": 0, "le": 256},
    "calibration_seed": {"ge": 0, "le": _MAX_SEED},
}


def _invalid(message: str, *names: str) -> InvalidProblem:
    """An :class:`InvalidProblem` whose ``fields`` name the fields it is about (for the file's line)."""
    exc = InvalidProblem(message)
    exc.fields = names  # type: ignore[attr-defined]
    return exc


def _need(cond: bool, message: str, *names: str) -> None:
    if not cond:
        raise _invalid(f"two-box: {message}", *names)


def _meets_box(points: Sequence[Sequence[float]], box: tuple[float, float, float, float]) -> bool:
    """Whether the convex hull of ``points`` meets the inside of ``box = (x0, x1, z0, z1)``.

    Separating axes: the hull and the (open) box are disjoint exactly when their
    projections on one of the box's axes or on a normal of a pair of the
    points do not overlap (touching the box's boundary is not meeting it).
    """
    x0, x1, z0, z1 = box
    corners = [(x0, z0), (x1, z0), (x1, z1), (x0, z1)]
    axes = [(1.0, 0.0), (0.0, 1.0)]
    axes += [(a[1] - b[1], b[0] - a[0]) for i, a in enumerate(points) for b in points[i + 1:]
             if a != b]
    for ax in axes:
        pa = [ax[0] * p[0] + ax[1] * p[1] for p in points]
        pb = [ax[0] * c[0] + ax[1] * c[1] for c in corners]
        eps = 1e-9 * (abs(ax[0]) + abs(ax[1]))
        if max(pa) <= min(pb) + eps or max(pb) <= min(pa) + eps:
            return False
    return True


@dataclass(frozen=True)
class TwoBoxScenario:
    """Every number of the two-box world (Fig. 11), with the paper's assumptions built in.

    Attributes
    ----------
    start_x, start_z : float
        Start position of the robot (m); the first stereo pair is taken there,
        looking at the centre of the gap.
    robot_width : float
        :math:`W_{robot}` (m): the pass is passable when the gap is at least this wide.
    left_box_x_min, left_box_x_max, left_box_z_min, left_box_z_max : float
        The left box (m).  Its front-right corner is the left feature.
    right_box_x_min, right_box_x_max, right_box_z_min, right_box_z_max : float
        The right box (m).  Its front-left corner is the right feature.
    destination_x, destination_z : float
        Where the robot is going (m).
    passage_x, passage_z_min, passage_z_max : float
        The passageway of the detour: the robot enters it at
        ``(passage_x, passage_z_min)`` and leaves at ``(passage_x, passage_z_max)``.
    rig_baseline, rig_focal_px : float
        Stereo baseline (m) and focal length (px).
    rig_image_width, rig_image_height : int
        Image size (px).
    rig_pixel_sigma : float
        Standard deviation of an edge position :math:`X_L, X_R` (px); the
        default :math:`\\sqrt{1/12}` is the quantization error of section V.A.
    search_x_min, search_x_max, search_z_min, search_z_max : float
        The search area of observation points (m).
    search_spacing : float
        Grid spacing of the observation points (m).
    time_per_meter : float
        Time of motion per metre (s/m): motion time is proportional to distance.
    observation_time : float
        Constant time of one distance estimate (s).
    delta : float
        Fig. 2: pass when :math:`P(gap \\ge W) \\ge 1 - \\delta`, detour when it is
        :math:`\\le \\delta`.
    outcome_bins : int
        Equal-probability bins of the predicted fused distance per reported
        hypothesis (:func:`beliefplan.beliefs.discretize_fused_mean`); even, so
        that no bin sits exactly at the prior mean.  With the decision cuts
        (the default) every cost from 12 bins on is within 0.001 s of 64
        bins' for both sensors; the default 24 is +0.00002 s (calibrated)
        and +0.00036 s (ideal) from it, and its plan passes where 64 bins
        forbid it (Fig. 2) with probability 0.0001, planned in about a
        second.  Without the cuts 6 bins are 0.016 s optimistic by passing
        where the risk rule forbids it with probability 0.012 (docs/two-box.md,
        "How many measurement bins").
    exact_gap : int
        ``1`` (the default): each combination's gap after the first look is
        a normal centred on the exact median of the distance between the two
        corner normals, without linearization (:mod:`domains.two_box.gap`;
        for the default's L1-R1, whose gap is about the robot's width, the
        sampled worlds then pass as often as the planner predicts, 0.498).
        ``0``: eq. 4 linearized, as the first release (0.486).
    decision_cuts : int
        ``1`` (the default): each reported combination's bins are also cut
        where the posterior :math:`P(gap \\ge W)` crosses :math:`\\delta`
        and :math:`1 - \\delta` (Fig. 2's thresholds), so that no bin mixes
        readings on which the risk rule decides differently; the cells keep
        their exact probabilities and pass probabilities, and the cost is
        within 0.001 s of 64 bins' from 12 bins on.  ``0``: equal-probability
        bins only, as before (their cost moves by up to 0.01 s as the bins
        change).  docs/two-box.md, "How many measurement bins".
    horizon : int
        Most observations the planner considers.
    motion_noise : float
        Dead-reckoning noise :math:`k` (m per square-root metre): every metre
        the robot drives adds an isotropic position error of variance
        :math:`k^2` m^2 per axis, so after a path of length ``L`` from
        the start the error is :math:`N(0, k^2 L I_2)` (a random walk in
        distance; no heading error).  It enters P2 of a look (section III) and
        the pass test (the robot fits when :math:`gap - W \\ge 2 |e_{lat}|`);
        ``docs/motion.md``.  ``0`` (the default) is the paper's section VI:
        uncertainty of motion negligible.
    pan_count, pan_step : int, float
        The headings a look may take (the observation direction of eq. 3's
        observation ``o`` at a point ``x``): ``pan_count`` pans ``pan_step``
        degrees apart, centred on the heading towards the centre of the gap
        (positive turns the rig right, towards +x); every pose is tested for
        exclusion on its own (Figs. 9-10).  ``1`` (the default): only the
        heading towards the gap, the paper's experiment.  ``docs/two-box.md``,
        "The observation direction".
    confidence : float
        Confidence of the Mahalanobis tests (eq. 5): the worst-case exclusion
        test of Figs. 9-10 and the gating of fused measurements.
    stripe_period_px, stripe_count : float
        Each box carries a striped strip next to its feature corner,
        ``stripe_count`` periods wide, with a period of ``stripe_period_px``
        pixels in the first image: that repetition makes the feature's LDH
        two-peaked (Fig. 7).  The rest of the box has a random texture.
    stripe_low, stripe_high : float
        Gray levels of the stripes (the background is 128).
    texel : float
        Side of the random texels (m).
    texture_seed : int
        Seed of the random textures.
    image_noise : float
        Gaussian image noise (gray levels) of the renderer.
    render_seed : int
        Seed of the image noise of the first stereo pair.
    disparity_min, disparity_max : int
        Disparity range of the LDH matcher (px).
    match_rows : int
        Rows of the band around the middle row that is rendered and matched
        (the world is planar, so every row sees the same scene).
    max_hypotheses : int
        Most correspondence hypotheses kept per feature, heaviest first (the
        rest are dropped and the kept weights renormalized; the plan output
        names what was dropped).  ``0`` (the default) keeps every cluster the
        LDH accepts (Fig. 7): the right corner's window has three.
    calibration_worlds : int
        Worlds per correspondence combination with which the second look is
        calibrated on the real matcher (:mod:`domains.two_box.calibration`): the
        planner then predicts that a look may report a wrong hypothesis.  ``0``
        is the ideal sensor of the paper: outside the excluded areas a look
        always reports the true combination.
    calibration_seed : int
        Seed of the calibration's worlds and image noise.
    """

    start_x: float = -0.5
    start_z: float = 0.0
    robot_width: float = 0.61
    left_box_x_min: float = -1.3
    left_box_x_max: float = -0.3025
    left_box_z_min: float = 2.83
    left_box_z_max: float = 3.23
    right_box_x_min: float = 0.3025
    right_box_x_max: float = 1.3
    right_box_z_min: float = 2.83
    right_box_z_max: float = 3.23
    destination_x: float = 0.0
    destination_z: float = 6.0
    passage_x: float = -2.5
    passage_z_min: float = 2.0
    passage_z_max: float = 4.5
    rig_baseline: float = 0.25
    rig_focal_px: float = 600.0
    rig_image_width: int = 640
    rig_image_height: int = 480
    rig_pixel_sigma: float = math.sqrt(1.0 / 12.0)
    search_x_min: float = -1.5
    search_x_max: float = 1.5
    search_z_min: float = 0.0
    search_z_max: float = 2.0
    search_spacing: float = 0.25
    time_per_meter: float = 1.0
    observation_time: float = 1.0
    delta: float = 0.05
    outcome_bins: int = 24
    exact_gap: int = 1
    decision_cuts: int = 1
    horizon: int = 3
    motion_noise: float = 0.0
    pan_count: int = 1
    pan_step: float = 10.0
    confidence: float = 0.99
    stripe_period_px: float = 10.0
    stripe_count: float = 1.5
    stripe_low: float = 105.0
    stripe_high: float = 215.0
    texel: float = 0.03
    texture_seed: int = 1
    image_noise: float = 1.0
    render_seed: int = 0
    disparity_min: int = 20
    disparity_max: int = 90
    match_rows: int = 24
    max_hypotheses: int = 0
    calibration_worlds: int = 16
    calibration_seed: int = 0

    def __post_init__(self) -> None:
        for f in fields(self):
            try:
                value = check_number(f.name, getattr(self, f.name), integer=f.type == "int",
                                     owner="two-box", **LIMITS[f.name])
            except InvalidProblem as exc:
                raise _invalid(str(exc), f.name) from None
            object.__setattr__(self, f.name, value)
        self._check_geometry()
        self._check_sizes()

    def _check_sizes(self) -> None:
        """The sizes of the work between fields: grid points, texels, disparities, the band."""
        half = (self.pan_count - 1) / 2 * self.pan_step
        _need(half <= 90.0, f"pan_count={self.pan_count!r} pans pan_step={self.pan_step!r} degrees "
              f"apart turn the rig {half:g} degrees from the gap; at most 90 (it would look "
              "away from the boxes)", "pan_count", "pan_step")
        n = self._grid_size()
        poses = n * self.pan_count
        if n <= MAX_GRID_POINTS < poses:
            raise _invalid(
                f"two-box: pan_count={self.pan_count!r} headings at {n:,.0f} grid points are "
                f"{poses:,.0f} poses to test; the limit is {MAX_GRID_POINTS:,} (fewer pans, a "
                "larger search_spacing or a smaller search area)", "pan_count", "search_spacing")
        if n > MAX_GRID_POINTS:  # (the message is worked out only when it is needed)
            raise _invalid(
                f"two-box: search_spacing={self.search_spacing!r} gives a search grid of {n:,.0f} "
                f"points over [{self.search_x_min!r}, {self.search_x_max!r}] x "
                f"[{self.search_z_min!r}, {self.search_z_max!r}]; the limit is "
                f"{MAX_GRID_POINTS:,} points (a spacing of at least {self._least_spacing():.3g} m, "
                "or a smaller search area)", "search_spacing")
        for box in ("left_box", "right_box"):
            x0, x1, z0, z1 = self._box(box)
            perimeter = 2 * (abs(x1 - x0) + abs(z1 - z0))
            texels = perimeter / self.texel
            _need(texels <= MAX_TEXELS,
                  f"texel={self.texel!r} gives {texels:,.0f} random texels around the "
                  f"{box.replace('_', ' ')}; the limit is {MAX_TEXELS:,} (a texel of at least "
                  f"{perimeter / MAX_TEXELS:.3g} m)", "texel")
        _need(self.disparity_min < self.disparity_max,
              f"disparity_min must be < disparity_max, got {self.disparity_min!r}, "
              f"{self.disparity_max!r}", "disparity_min", "disparity_max")
        count = self.disparity_max - self.disparity_min + 1
        _need(count <= MAX_DISPARITIES,
              f"the matcher's disparity range [{self.disparity_min}, {self.disparity_max}] has "
              f"{count} disparities; the limit is {MAX_DISPARITIES}", "disparity_max")
        _need(self.disparity_max < self.rig_image_width,
              f"disparity_max must be < rig_image_width ({self.rig_image_width}), got "
              f"{self.disparity_max}", "disparity_max")
        _need(self.match_rows <= self.rig_image_height,
              f"match_rows must be <= rig_image_height ({self.rig_image_height}), got "
              f"{self.match_rows}", "match_rows")

    def _grid_size(self) -> float:
        """Points of the search grid, as a float (it may be too large for an ``int``)."""
        counts = [(hi - lo) / self.search_spacing for lo, hi in (
            (self.search_x_min, self.search_x_max), (self.search_z_min, self.search_z_max))]
        return math.prod(math.floor(c + 1e-9) + 1.0 if c < 1e15 else c for c in counts)

    def _least_spacing(self) -> float:
        """The smallest spacing whose grid has at most :data:`MAX_GRID_POINTS` points."""
        wx, wz = self.search_x_max - self.search_x_min, self.search_z_max - self.search_z_min
        # (wx u + 1)(wz u + 1) = n with u = 1 / s; the root in the form without cancellation
        n, b = MAX_GRID_POINTS, wx + wz
        return (b + math.sqrt(b * b + 4 * wx * wz * (n - 1))) / (2 * (n - 1))

    def _box(self, box: str) -> tuple[float, float, float, float]:
        return tuple(getattr(self, f"{box}_{a}") for a in ("x_min", "x_max", "z_min", "z_max"))

    def _box_text(self, box: str) -> str:
        x0, x1, z0, z1 = self._box(box)
        return f"{box.replace('_', ' ')} [{x0!r}, {x1!r}] x [{z0!r}, {z1!r}]"

    def _check_geometry(self) -> None:
        """Boxes, search area, start, destination, passageway and the paths between them.

        No position and no straight path of the plan (to a viewpoint, the
        final motions of :class:`~domains.two_box.roadmap.Roadmap`) may enter
        a box, and the robot must fit the passageway.
        """
        for box in ("left_box", "right_box"):
            x0, x1, z0, z1 = self._box(box)
            _need(x0 < x1, f"{box}_x_min must be < {box}_x_max, got {x0!r} and {x1!r}",
                  f"{box}_x_min", f"{box}_x_max")
            _need(z0 < z1, f"{box}_z_min must be < {box}_z_max, got {z0!r} and {z1!r}",
                  f"{box}_z_min", f"{box}_z_max")
        _need(self.left_box_x_max < self.right_box_x_min,
              f"the left box must lie left of the right box: left_box_x_max={self.left_box_x_max!r}"
              f" >= right_box_x_min={self.right_box_x_min!r}", "left_box_x_max", "right_box_x_min")
        _need(self.search_x_min < self.search_x_max,
              f"search_x_min must be < search_x_max, got {self.search_x_min!r}, "
              f"{self.search_x_max!r}", "search_x_min", "search_x_max")
        _need(self.search_z_min <= self.search_z_max,
              f"search_z_min must be <= search_z_max, got {self.search_z_min!r}, "
              f"{self.search_z_max!r}", "search_z_min", "search_z_max")
        _need(self.passage_z_min < self.passage_z_max,
              f"passage_z_min must be < passage_z_max, got {self.passage_z_min!r}, "
              f"{self.passage_z_max!r}", "passage_z_min", "passage_z_max")
        start = (self.start_x, self.start_z)
        search = [(x, z) for x in (self.search_x_min, self.search_x_max)
                  for z in (self.search_z_min, self.search_z_max)]
        places = (
            ("the start", [start], "start_x", "start_z"),
            ("the destination", [(self.destination_x, self.destination_z)],
             "destination_x", "destination_z"),
            ("the search area", search, "search_x_min", "search_x_max", "search_z_min",
             "search_z_max"),
            ("the passageway", [(self.passage_x, self.passage_z_min),
                                (self.passage_x, self.passage_z_max)],
             "passage_x", "passage_z_min", "passage_z_max"),
        )
        for what, pts, *names in places:
            self._keep_out(what, pts, names, path=False)
        front = min(self.left_box_z_min, self.right_box_z_min)
        _need(self.search_z_max < front,
              f"search_z_max must be in front of the boxes (< {front!r}), got {self.search_z_max!r}",
              "search_z_max")
        _need(self.start_z < front, f"start_z must be in front of the boxes (< {front!r}), "
              f"got {self.start_z!r}", "start_z")
        _need(not (self.left_box_x_min - 1e-9 <= self.passage_x <= self.right_box_x_max + 1e-9),
              f"passage_x must lie outside the boxes' x range [{self.left_box_x_min!r}, "
              f"{self.right_box_x_max!r}], got {self.passage_x!r}", "passage_x")
        half = self.robot_width / 2.0
        _need(self.passage_x <= self.left_box_x_min - half
              or self.passage_x >= self.right_box_x_max + half,
              f"the robot (robot_width={self.robot_width!r}) does not fit the passageway at "
              f"passage_x={self.passage_x!r}: it must lie at least robot_width/2 beside the boxes "
              f"(<= {self.left_box_x_min - half:.6g} or >= {self.right_box_x_max + half:.6g})",
              "passage_x", "robot_width")
        self._check_paths(start, search)

    def _check_paths(self, start: tuple[float, float], search: list[tuple[float, float]]) -> None:
        """No straight path of a plan enters a box (the roadmap's nodes as in :class:`Roadmap`)."""
        gap = self.gap_centre
        exit_ = (gap[0], max(self.left_box_z_max, self.right_box_z_max))
        p_in, p_out = (self.passage_x, self.passage_z_min), (self.passage_x, self.passage_z_max)
        dest = (self.destination_x, self.destination_z)
        paths = (
            ("from the start to the search area", [start, *search], "start_x", "start_z"),
            ("from the search area to the gap", [*search, gap], "search_x_min", "search_x_max",
             "search_z_min", "search_z_max"),
            ("from the search area to the passageway", [*search, p_in], "search_x_min",
             "search_x_max", "search_z_min", "search_z_max", "passage_z_min"),
            ("from the start to the gap", [start, gap], "start_x", "start_z"),
            ("from the start to the passageway", [start, p_in], "start_x", "start_z",
             "passage_z_min"),
            ("from the gap to the passageway", [gap, p_in], "passage_x", "passage_z_min"),
            ("from behind the gap to the destination", [exit_, dest], "destination_x",
             "destination_z"),
            ("from the end of the passageway to the destination", [p_out, dest],
             "destination_x", "destination_z", "passage_z_max"),
        )
        for what, pts, *names in paths:
            self._keep_out(what, pts, names, path=True)

    def _keep_out(self, what: str, pts: list[tuple[float, float]], names: Sequence[str], *,
                  path: bool) -> None:
        """Refuse a place (or the straight paths between ``pts``: their hull) that enters a box."""
        for box in ("left_box", "right_box"):
            if _meets_box(pts, self._box(box)):
                values = ", ".join(f"{k}={getattr(self, k)!r}" for k in names)
                where = self._box_text(box)
                raise _invalid(f"two-box: the path {what} crosses the {where} (check {values})"
                               if path else f"two-box: {what} ({values}) lies inside or across "
                               f"the {where}", *names)

    # ------------------------------------------------------------ derived
    @property
    def grid_shape(self) -> tuple[int, int]:
        """``(nz, nx)`` of the observation grid."""
        nx = int(math.floor((self.search_x_max - self.search_x_min) / self.search_spacing + 1e-9)) + 1
        nz = int(math.floor((self.search_z_max - self.search_z_min) / self.search_spacing + 1e-9)) + 1
        return nz, nx

    @property
    def left_feature(self) -> tuple[float, float]:
        """Front-right corner of the left box (the rightmost point of the left box)."""
        return (self.left_box_x_max, self.left_box_z_min)

    @property
    def right_feature(self) -> tuple[float, float]:
        """Front-left corner of the right box (the leftmost point of the right box)."""
        return (self.right_box_x_min, self.right_box_z_min)

    @property
    def gap_centre(self) -> tuple[float, float]:
        """The centre of the nominal gap: where the robot passes and the first look points."""
        (a, b), (c, d) = self.left_feature, self.right_feature
        return ((a + c) / 2.0, (b + d) / 2.0)

    @property
    def pan_offsets(self) -> tuple[float, ...]:
        """The pans (degrees from the heading towards the gap), ``pan_step`` apart, centred on 0.

        >>> TwoBoxScenario(pan_count=3, pan_step=7.5).pan_offsets
        (-7.5, 0.0, 7.5)
        """
        mid = (self.pan_count - 1) / 2
        return tuple(round((i - mid) * self.pan_step, 9) + 0.0 for i in range(self.pan_count))

    @property
    def true_gap(self) -> float:
        """The gap of the nominal world (the distance between the two features)."""
        (a, b), (c, d) = self.left_feature, self.right_feature
        return math.hypot(c - a, d - b)

    def pose_var_after(self, var: Any, start: Any, end: Any) -> Any:
        """Dead reckoning (``motion_noise`` k): the per-axis position-error variance after driving.

        :math:`v + k^2 |e - s|` for a robot with variance ``var`` at ``start``
        that drives straight to ``end``; ``end`` may be an array of points
        (one variance per row).
        """
        k2 = self.motion_noise ** 2
        if np.ndim(end) > 1:
            return var + k2 * np.linalg.norm(np.asarray(end, dtype=float) - np.asarray(start, dtype=float),
                                             axis=-1)
        return var + k2 * math.dist(start, end)

    def with_overrides(self, **overrides: Any) -> TwoBoxScenario:
        """A copy with fields replaced; unknown names raise :class:`InvalidProblem`."""
        known = {f.name for f in fields(self)}
        for k in overrides:
            if k not in known:
                raise InvalidProblem(
                    f"two-box has no parameter {k!r}; parameters: {', '.join(sorted(known))}"
                )
        return replace(self, **overrides)


def _flatten(data: dict[str, Any], path: str) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for key, value in data.items():
        if isinstance(value, dict):
            prefix = "" if key in _UNPREFIXED else f"{key}_"
            for k, v in value.items():
                if isinstance(v, dict):
                    raise ParseError(f"table [{key}.{k}] is nested too deeply", path=path)
                out[f"{prefix}{k}"] = v
        else:
            out[key] = value
    return out


def _key_lines(text: str) -> dict[str, int]:
    """The line of every scenario field set in the TOML ``text`` (for messages; best effort).

    Follows ``[table]`` headers, dotted keys and one-line inline tables, and
    joins table and key as :func:`_flatten` does.
    """
    lines: dict[str, int] = {}
    table = ""
    key = r"[A-Za-z0-9_-]+|\"[^\"]*\"|'[^']*'"
    for n, raw in enumerate(text.splitlines(), 1):
        head = re.match(rf"\s*\[\s*({key})\s*\]", raw)
        if head:
            table = head.group(1).strip("\"'")
            continue
        m = re.match(rf"\s*((?:{key})(?:\s*\.\s*(?:{key}))*)\s*=\s*(.*)", raw)
        if not m:
            continue
        parts = [k.strip().strip("\"'") for k in m.group(1).split(".")]
        inner = re.findall(rf"({key})\s*=", m.group(2)[1:]) if m.group(2).startswith("{") else []
        for sub in [[*parts, k.strip("\"'")] for k in inner] or [parts]:
            path = [table, *sub] if table else sub
            name = path[-1] if len(path) == 1 or path[0] in _UNPREFIXED else "_".join(path[-2:])
            lines.setdefault(name, n)
    return lines


def _read_text(p: Path) -> str:
    """The scenario file as text: at most :data:`MAX_SCENARIO_BYTES`, UTF-8 (TOML's encoding)."""
    if p.exists() and not p.is_dir():
        check_input_file(p, what="scenario", max_bytes=None)  # a regular file: not a device, not a pipe
    try:
        with p.open("rb") as f:
            data = f.read(MAX_SCENARIO_BYTES + 1)
    except OSError as exc:
        raise ParseError(f"cannot read scenario file: {exc.strerror or exc}", path=str(p)) from None
    if len(data) > MAX_SCENARIO_BYTES:
        raise ParseError(f"scenario file is larger than {MAX_SCENARIO_BYTES:,} bytes; "
                         "is it a scenario?", path=str(p))
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as exc:
        line = data[:exc.start].count(b"\n") + 1
        raise ParseError(f"not UTF-8 text (byte 0x{data[exc.start]:02x}); a scenario is a UTF-8 "
                         "TOML file", path=str(p), line=line) from None


def load_scenario(path: str | Path | None = None, **overrides: Any) -> TwoBoxScenario:
    """Read a scenario TOML file (default: the packaged ``data/default.toml``), then apply overrides.

    Raises
    ------
    ParseError
        If the file cannot be read, is not UTF-8 or not valid TOML, or names
        unknown keys (``FILE:LINE:`` where the line is known).
    InvalidProblem
        If a value is out of range or the geometry is impossible (the message
        names the field, the value and what was expected, after ``FILE:LINE:``
        when the value comes from the file).

    Examples
    --------
    >>> s = load_scenario(robot_width=0.5)
    >>> s.robot_width, s.rig_focal_px
    (0.5, 600.0)
    >>> load_scenario(outcome_bins=5000)
    Traceback (most recent call last):
    ...
    beliefplan.errors.InvalidProblem: two-box: outcome_bins must be a whole number in [1, 64], got 5000
    """
    p = DEFAULT_SCENARIO_PATH if path is None else Path(path)
    text = _read_text(p)
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        at = re.search(r"at line (\d+)", str(exc))
        raise ParseError(f"invalid TOML: {exc}", path=str(p),
                         line=int(at.group(1)) if at else None) from None
    flat = _flatten(data, str(p))
    lines = _key_lines(text)
    known = {f.name for f in fields(TwoBoxScenario)}
    unknown = sorted(set(flat) - known)
    if unknown:
        raise ParseError(
            f"unknown scenario key {unknown[0]!r}; known keys: {', '.join(sorted(known))}",
            path=str(p), line=lines.get(unknown[0]),
        )
    flat.update(overrides)
    unknown = sorted(set(flat) - known)
    if unknown:
        raise InvalidProblem(
            f"two-box has no parameter {unknown[0]!r}; parameters: {', '.join(sorted(known))}"
        )
    try:
        return TwoBoxScenario(**flat)
    except InvalidProblem as exc:
        if path is None:
            raise InvalidProblem(str(exc)) from None
        named = [lines[k] for k in getattr(exc, "fields", ()) if k in lines and k not in overrides]
        where = f"{p}:{named[0]}" if named else f"{p}"
        raise InvalidProblem(f"{where}: {exc}") from None
