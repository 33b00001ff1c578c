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
"""

from __future__ import annotations

import math
import sys
from dataclasses import dataclass, fields, replace
from pathlib import Path
from typing import Any

from beliefplan import InvalidProblem, ParseError, check_number

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

__all__ = ["TwoBoxScenario", "load_scenario", "DEFAULT_SCENARIO_PATH"]

DEFAULT_SCENARIO_PATH = Path(__file__).with_name("data") / "default.toml"

#: Tables whose keys map to fields without a prefix.
_UNPREFIXED = ("planning",)

_POSITIVE = {"gt": 0.0}
#: The range of every field that has one, as keywords of :func:`beliefplan.check_number`
#: (every field must be a finite number; ``int`` fields a whole one).
_RANGES: dict[str, dict[str, float]] = {
    **dict.fromkeys(("robot_width", "rig_baseline", "rig_focal_px", "rig_pixel_sigma",
                     "search_spacing", "time_per_meter", "stripe_period_px", "stripe_count",
                     "texel", "disparity_min"), _POSITIVE),
    **dict.fromkeys(("observation_time", "image_noise", "horizon", "calibration_worlds"),
                    {"ge": 0.0}),
    **dict.fromkeys(("rig_image_width", "rig_image_height", "outcome_bins", "match_rows"),
                    {"ge": 1.0}),
    **dict.fromkeys(("stripe_low", "stripe_high"), {"ge": 0.0, "le": 255.0}),
    "delta": {"gt": 0.0, "lt": 0.5},
    "confidence": {"gt": 0.0, "lt": 1.0},
}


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
        that no bin sits exactly at the prior mean.
    horizon : int
        Most observations the planner considers.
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
    outcome_bins: int = 6
    horizon: int = 3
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
    calibration_worlds: int = 16
    calibration_seed: int = 0

    def __post_init__(self) -> None:
        for f in fields(self):
            value = check_number(f.name, getattr(self, f.name), integer=f.type == "int",
                                 owner="two-box", **_RANGES.get(f.name, {}))
            object.__setattr__(self, f.name, value)
        self._check_geometry()

    def _check_geometry(self) -> None:
        """The conditions between fields: boxes, search area, passageway, disparity range, grid."""
        def need(cond: bool, msg: str) -> None:
            if not cond:
                raise InvalidProblem(f"two-box: {msg}")

        for box in ("left_box", "right_box"):
            x0, x1 = getattr(self, f"{box}_x_min"), getattr(self, f"{box}_x_max")
            z0, z1 = getattr(self, f"{box}_z_min"), getattr(self, f"{box}_z_max")
            need(x0 < x1, f"{box}_x_min must be < {box}_x_max, got {x0!r} and {x1!r}")
            need(z0 < z1, f"{box}_z_min must be < {box}_z_max, got {z0!r} and {z1!r}")
        need(self.left_box_x_max < self.right_box_x_min,
             f"the left box must lie left of the right box: left_box_x_max={self.left_box_x_max!r}"
             f" >= right_box_x_min={self.right_box_x_min!r}")
        need(self.search_x_min < self.search_x_max,
             f"search_x_min must be < search_x_max, got {self.search_x_min!r}, {self.search_x_max!r}")
        need(self.search_z_min <= self.search_z_max,
             f"search_z_min must be <= search_z_max, got {self.search_z_min!r}, {self.search_z_max!r}")
        front = min(self.left_box_z_min, self.right_box_z_min)
        need(self.search_z_max < front,
             f"search_z_max must be in front of the boxes (< {front!r}), got {self.search_z_max!r}")
        need(self.start_z < front, f"start_z must be in front of the boxes (< {front!r}), "
             f"got {self.start_z!r}")
        need(self.passage_z_min < self.passage_z_max,
             f"passage_z_min must be < passage_z_max, got {self.passage_z_min!r}, "
             f"{self.passage_z_max!r}")
        need(not (self.left_box_x_min - 1e-9 <= self.passage_x <= self.right_box_x_max + 1e-9),
             f"passage_x must lie outside the boxes' x range [{self.left_box_x_min!r}, "
             f"{self.right_box_x_max!r}], got {self.passage_x!r}")
        need(self.disparity_min < self.disparity_max,
             f"disparity_min must be < disparity_max, got {self.disparity_min!r}, "
             f"{self.disparity_max!r}")
        n = self.grid_shape
        need(n[0] * n[1] <= 200_000, f"search grid has {n[0] * n[1]} points; raise search_spacing")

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
    def true_gap(self) -> float:
        """The gap of the nominal world (the distance between the two features)."""
        (a, b), (c, d) = self.left_feature, self.right_feature
        return math.hypot(c - a, d - b)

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


def load_scenario(path: str | Path | None = None, **overrides: Any) -> TwoBoxScenario:
    """Read a scenario TOML file (default: the packaged ``data/default.toml``), then apply overrides.

    Raises
    ------
    ParseError
        If the file cannot be read or is not valid TOML, or names unknown keys.
    InvalidProblem
        If a value is out of range (the message names it and what was expected).

    Examples
    --------
    >>> s = load_scenario(robot_width=0.5)
    >>> s.robot_width, s.rig_focal_px
    (0.5, 600.0)
    """
    p = DEFAULT_SCENARIO_PATH if path is None else Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except OSError as exc:
        raise ParseError(f"cannot read scenario file: {exc.strerror or exc}", path=str(p)) from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ParseError(f"invalid TOML: {exc}", path=str(p)) from None
    flat = _flatten(data, str(p))
    known = {f.name for f in fields(TwoBoxScenario)}
    unknown = sorted(set(flat) - known)
    if unknown:
        raise ParseError(
            f"unknown scenario key {unknown[0]!r}; known keys: {', '.join(sorted(known))}",
            path=str(p),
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
            raise
        raise InvalidProblem(f"{p}: {exc}") from None
