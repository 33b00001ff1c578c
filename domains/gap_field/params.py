"""The parameters of a gap field, checked before anything is built.

Every number is refused with a one-line :class:`~beliefplan.InvalidProblem`
naming the parameter, its value and its range (:data:`LIMITS`, through
:func:`beliefplan.validation.check_number`), and so are unknown layouts or belief kinds
and sizes the builder or the planners could not handle in reasonable time
and memory (:data:`MAX_NODES`, the edges a Delaunay graph has for
``gaps``).  Lengths are metres, times seconds.
"""

from __future__ import annotations

import math
import reprlib
from dataclasses import dataclass, fields
from typing import Any

from beliefplan import InvalidProblem
from beliefplan.validation import check_number

__all__ = ["GapFieldParams", "LIMITS", "LAYOUTS", "BELIEFS", "MAX_NODES", "MAX_GAPS", "OWNER"]

#: The prefix of every message about a bad parameter.
OWNER = "gap-field"

#: The roadmaps a field can have: gaps one after the other, side by side, or on the
#: Delaunay graph of random points (Aksakalli et al. 2016); ``two-box`` is the paper's
#: Fig. 11 as a field of one gap.
LAYOUTS = ("series", "parallel", "delaunay", "two-box")
#: A gap's prior over its width: one normal, or a mixture over correspondence hypotheses.
BELIEFS = ("gaussian", "mixture")

#: Most roadmap nodes (before the gaps' mouths are added): the all-pairs distances are
#: held as an (n + 2 gaps)^2 array and the Delaunay graph of 400 points builds in 20 ms.
MAX_NODES = 400
#: Most uncertain gaps: a field of 400 Delaunay points has about 1,150 edges, of which
#: the bridges of the certain graph cannot be made uncertain.
MAX_GAPS = 600
#: Largest seed (every seed up to it is exact as a float).
_MAX_SEED = 10**9

#: The range of every numeric parameter, as keywords of :func:`beliefplan.validation.check_number`.
LIMITS: dict[str, dict[str, Any]] = {
    "nodes": {"ge": 2, "le": MAX_NODES, "integer": True},
    "gaps": {"ge": 0, "le": MAX_GAPS, "integer": True},
    "seed": {"ge": 0, "le": _MAX_SEED, "integer": True},
    "robot_width": {"gt": 0.0, "le": 10.0},
    "delta": {"ge": 1e-9, "lt": 0.5},
    "observation_time": {"ge": 0.0, "le": 1e6},
    "time_per_meter": {"gt": 0.0, "le": 1e6},
    "prior_std": {"ge": 1e-3, "le": 10.0},
    "bins": {"ge": 1, "le": 16, "integer": True},
    "looks": {"ge": 0, "le": 4, "integer": True},
    "viewpoints": {"ge": 0, "le": 10_000, "integer": True},
    "look_range": {"gt": 0.0, "le": 1e4},
    "mouth_distance": {"ge": 0.05, "le": 10.0},
    "uncertain_fraction": {"ge": 0.0, "le": 1.0},
    "blocking_min": {"ge": 0.0, "le": 1.0},
    "blocking_max": {"ge": 0.0, "le": 1.0},
    "mixture_weight": {"gt": 0.5, "lt": 1.0},
    "false_disparity": {"gt": 0.0, "le": 100.0},
    "extent": {"ge": 2.0, "le": 1e5},
    "wall_length": {"gt": 0.0, "le": 100.0},
    "rig_baseline": {"gt": 0.0, "le": 10.0},
    "rig_focal_px": {"ge": 1.0, "le": 1e5},
    "rig_pixel_sigma": {"ge": 1e-3, "le": 100.0},
    "min_disparity": {"gt": 0.0, "le": 1000.0},
}


@dataclass(frozen=True)
class GapFieldParams:
    """Every parameter of a gap field (``beliefplan.make("gap-field", **params)``).

    Attributes
    ----------
    layout : {"series", "parallel", "delaunay", "two-box"}
        ``series``: rooms one after the other; the wall between two rooms has an
        uncertain gap and a certain, longer passage, so every route meets the
        gaps in order (their costs add).  ``parallel``: side-by-side corridors
        from the start to the goal, each through one gap, and a long certain
        way round.  ``delaunay``: the recipe of Aksakalli et al. (2016): random
        points on ``[1, extent]^2``, their Delaunay graph, Euclidean lengths,
        start and goal the farthest pair, each edge uncertain with probability
        ``uncertain_fraction`` (or exactly ``gaps`` of them).  ``two-box``: the
        paper's Fig. 11 as a field with one gap (``gaps`` must be 1).
    nodes : int
        Roadmap nodes before the gaps' mouths are added: the Delaunay points;
        for ``series`` and ``parallel`` the rooms' nodes, spent on viewpoints
        once the layout's own nodes are placed.
    gaps : int or None
        Uncertain gaps.  ``None``: 3 for ``series`` and ``parallel``, 1 for
        ``two-box``, and for ``delaunay`` every edge with probability
        ``uncertain_fraction``.
    seed : int
        Seed of the field: points, blocking probabilities, viewpoints.
    robot_width : float
        :math:`W`: a gap is passable when its width is at least this (m).
    delta : float
        Fig. 2's risk: a gap may be passed when :math:`P(w \\ge W) \\ge 1 -
        \\delta` and is given up when it is at most :math:`\\delta`.
    observation_time : float
        Time of one look (s).
    time_per_meter : float
        Time of motion per metre (s/m).
    belief : {"gaussian", "mixture"}
        A gap's prior: a normal of its width, or a mixture over the
        correspondence hypotheses of its two corners (two per corner, the
        true one with weight ``mixture_weight``), the paper's section V.B.
    prior_std : float
        Standard deviation of a gap's width before any look (m); the
        ``two-box`` layout takes it from its first stereo view instead.
    blocking_min, blocking_max : float
        Each gap's blocking probability :math:`P(w < W)` is drawn uniformly
        between them (Aksakalli et al.: uniform on [0, 1]); the prior's mean
        is chosen so that it holds exactly.
    bins : int
        Equal-probability bins of a look's fused width, further cut where
        Fig. 2 decides differently (``docs/gap-field.md``).
    looks : int
        Most looks at one gap.
    viewpoints : int or None
        Most viewpoints per gap besides its two mouths: the nearest allowed
        roadmap nodes within ``look_range``.  ``None``: 3, and every allowed
        one for ``two-box`` (the paper's search grid).
    look_range : float
        Farthest viewpoint from a gap (m).
    mouth_distance : float
        Where the mouths stand, before and after the gap along its edge (m);
        an edge shorter than four times this gets mouths at a quarter of it.
    uncertain_fraction : float
        ``delaunay`` with ``gaps=None``: each edge is uncertain with this probability.
    mixture_weight : float
        ``belief="mixture"``: weight of each corner's true correspondence.
    false_disparity : float
        ``belief="mixture"``: the false correspondence's disparity differs
        from the true one by this many pixels (the period of the texture).
    extent : float
        ``delaunay``: the side of the square the points are drawn in (m).
    wall_length : float
        Length of each of the two walls that make a gap (m): their inner
        ends are its corners.
    rig_baseline, rig_focal_px, rig_pixel_sigma : float
        The stereo rig (m, px, px): the quantization covariance of section
        V.A (``sensors.stereo``).
    min_disparity : float
        A corner seen with less disparity than this (px) is too far to look at.
    """

    layout: str = "series"
    nodes: int = 14
    gaps: int | None = None
    seed: int = 0
    robot_width: float = 0.6
    delta: float = 0.05
    observation_time: float = 1.0
    time_per_meter: float = 1.0
    belief: str = "gaussian"
    prior_std: float = 0.1
    blocking_min: float = 0.0
    blocking_max: float = 1.0
    bins: int = 3
    looks: int = 2
    viewpoints: int | None = None
    look_range: float = 30.0
    mouth_distance: float = 1.0
    uncertain_fraction: float = 0.25
    mixture_weight: float = 0.7
    false_disparity: float = 10.0
    extent: float = 100.0
    wall_length: float = 2.0
    rig_baseline: float = 0.25
    rig_focal_px: float = 600.0
    rig_pixel_sigma: float = math.sqrt(1.0 / 12.0)
    min_disparity: float = 2.0

    def __post_init__(self) -> None:
        for name, choices in (("layout", LAYOUTS), ("belief", BELIEFS)):
            value = getattr(self, name)
            if not isinstance(value, str) or value not in choices:
                raise InvalidProblem(f"{OWNER}: {name} must be one of {', '.join(map(repr, choices))}, "
                                     f"got {reprlib.repr(value)}")
        for f in fields(self):
            optional = f.name in ("gaps", "viewpoints") and getattr(self, f.name) is None
            if f.name in ("layout", "belief") or optional:
                continue
            value = check_number(f.name, getattr(self, f.name), owner=OWNER, **LIMITS[f.name])
            object.__setattr__(self, f.name, value)
        if self.blocking_min > self.blocking_max:
            raise InvalidProblem(f"{OWNER}: blocking_min must be <= blocking_max, got {self.blocking_min!r} "
                                 f"and {self.blocking_max!r}")
        if self.layout == "two-box" and self.gaps not in (None, 1):
            raise InvalidProblem(f"{OWNER}: the two-box layout has one gap, got gaps={self.gaps!r}")
        if self.layout in ("series", "parallel"):
            k = self.gap_count
            if k < 1:
                raise InvalidProblem(f"{OWNER}: the {self.layout} layout needs gaps >= 1, got {k}")
            need = self.least_nodes
            if self.nodes < need:
                raise InvalidProblem(f"{OWNER}: the {self.layout} layout with gaps={k} needs nodes >= "
                                     f"{need}, got {self.nodes}")
        if self.layout == "delaunay" and self.nodes < 4:
            raise InvalidProblem(f"{OWNER}: the delaunay layout needs nodes >= 4, got {self.nodes}")

    @property
    def viewpoint_count(self) -> int:
        """Most viewpoints per gap besides its mouths (``viewpoints``, or the layout's default)."""
        if self.viewpoints is not None:
            return int(self.viewpoints)
        return 10_000 if self.layout == "two-box" else 3

    @property
    def gap_count(self) -> int:
        """The gaps of a series or parallel layout (``gaps``, default 3)."""
        if self.layout == "two-box":
            return 1
        return 3 if self.gaps is None else int(self.gaps)

    @property
    def least_nodes(self) -> int:
        """The fewest nodes the series or parallel layout has with :attr:`gap_count` gaps (no viewpoint)."""
        k = self.gap_count
        # series: per room its entry and the passage's two ends, and the goal;
        # parallel: start, goal, the way round, each corridor's entry and exit
        return 3 * k + 1 if self.layout == "series" else 2 * k + 3
