"""The calibration of the second look on the real matcher: :math:`P(\\text{reported} \\mid \\text{true})`.

The worst-case test of Figs. 9-10 decides where a second look *can* tell the
true correspondence from the false one under the quantization model.  The real
pipeline (render, LDH matcher, eq.-5 gate) fails in ways that model does not
know: seen from the left of the right box, its striped side face lies next to
the corner, moves the detected edge by about half a pixel and makes edges near
the projection of the wrong hypothesis, so the look sometimes reports the wrong
hypothesis or loses the feature.  Planning must predict that (eq. 1-3 weigh
*every* observation by its probability), so we measure it.

:func:`domains.two_box.calibrate.calibrate` runs the real look
(:func:`domains.two_box.simulation.look`) from every allowed viewpoint on
``worlds_per_combination`` worlds per correspondence combination drawn from
the initial belief (the same worlds at every viewpoint: common random numbers,
so that neighbouring viewpoints differ by the view and not by the draw), and
counts, per feature, which hypothesis the look reported against which was
true.  :meth:`Calibration.confusion` turns the counts into probabilities with a
Jeffreys prior (0.5 per cell), so that no error rate is
estimated as exactly zero from a finite sample.  This module holds that record
and its file format; :mod:`domains.two_box.calibrate` measures and caches it.

Assumptions (stated, not measured): the two features' reports are independent
given the true combination, and a wrong report tells nothing about the true
gap (the reported distance falls in each bin with the bin's probability).
"""

from __future__ import annotations

import hashlib
import json
import math
from collections.abc import Sequence
from dataclasses import dataclass, fields
from pathlib import Path
from typing import Any

import numpy as np

from beliefplan import InvalidProblem, ParseError
from beliefplan.plugins import check_input_file, write_atomically

from .scenario import TwoBoxScenario

__all__ = [
    "Calibration",
    "scenario_fingerprint",
    "describe",
    "DEFAULT_CALIBRATION_PATH",
    "CALIBRATION_VERSION",
    "MAX_CALIBRATION_BYTES",
]

#: Bumped whenever the look (render, matcher, fusion, report rule) changes.
CALIBRATION_VERSION = 1
DEFAULT_CALIBRATION_PATH = Path(__file__).with_name("data") / "default-calibration.json"
#: Largest calibration file read (the shipped one, 53 viewpoints, is 2.5 kB).
MAX_CALIBRATION_BYTES = 64 << 20

#: Scenario fields that do not change what a look reports (planning and costs only).
_PLANNING_ONLY = frozenset({
    "robot_width", "destination_x", "destination_z", "passage_x", "passage_z_min",
    "passage_z_max", "search_x_min", "search_x_max", "search_z_min", "search_z_max",
    "search_spacing", "time_per_meter", "observation_time", "delta", "outcome_bins",
    "horizon", "calibration_worlds", "calibration_seed", "exact_gap", "decision_cuts",
    # which headings are tried: every calibrated row records its own pan
    "pan_count", "pan_step",
})


def scenario_fingerprint(s: TwoBoxScenario) -> str:
    """Hash of every scenario value a look depends on (not the grid, the costs or W)."""
    items = sorted((f.name, repr(getattr(s, f.name))) for f in fields(s)
                   if f.name not in _PLANNING_ONLY
                   # looks from perturbed poses (docs/motion.md); 0 keeps the paper's fingerprints
                   and not (f.name == "motion_noise" and s.motion_noise == 0))
    blob = json.dumps([CALIBRATION_VERSION, items]).encode()
    return hashlib.sha256(blob).hexdigest()[:16]


@dataclass(frozen=True)
class Calibration:
    """Counts of reported against true hypotheses, per viewpoint and feature.

    Attributes
    ----------
    points : ndarray (n, 2)
        The calibrated viewpoints.
    labels : (tuple of str, tuple of str)
        The hypotheses of the left and the right feature (``L1, L2`` / ``R1, R2``).
    counts : (ndarray (n, k, k), ndarray (n, m, m))
        ``counts[side][i, a, b]``: looks from ``points[i]`` that reported
        hypothesis ``b`` when ``a`` was true.
    worlds_per_combination, seed : int
        How the worlds were drawn.
    fingerprint : str
        :func:`scenario_fingerprint` of the scenario calibrated.
    status : dict
        Totals of the looks' feature statuses (``clean``, ``split``, ``lost``).
    spacing : float
        Grid spacing of the calibrated scenario: a viewpoint within this
        distance of a calibrated one is served by it (:meth:`covers`).
    pans : ndarray (n,)
        The pan of each calibrated look (degrees from the heading towards the
        gap; ``pan_count`` > 1); zeros by default.  A viewpoint is served
        only by calibrated looks of its own pan.
    """

    points: np.ndarray
    labels: tuple[tuple[str, ...], tuple[str, ...]]
    counts: tuple[np.ndarray, np.ndarray]
    worlds_per_combination: int
    seed: int
    fingerprint: str
    status: dict[str, int]
    spacing: float
    pans: np.ndarray = None  # type: ignore[assignment]

    def __post_init__(self) -> None:
        pans = np.zeros(len(self.points)) if self.pans is None else \
            np.round(np.asarray(self.pans, dtype=float).reshape(-1), 6)
        if pans.shape != (len(self.points),):
            raise InvalidProblem(f"a calibration needs one pan per viewpoint: {len(self.points)} "
                                 f"viewpoints, {pans.size} pans")
        object.__setattr__(self, "pans", pans)

    #: Jeffreys prior added to every cell of a confusion row.
    prior_count = 0.5

    def _distances(self, points: Any, pans: Any) -> np.ndarray:
        """(m, n) distances from ``points`` to the calibrated viewpoints; inf across pans."""
        pts = np.asarray(points, dtype=float).reshape(-1, 2)
        pan = np.zeros(len(pts)) if pans is None else np.round(np.asarray(pans, float).reshape(-1), 6)
        d = np.linalg.norm(pts[:, None] - self.points[None], axis=-1)
        return np.where(pan[:, None] == self.pans[None], d, np.inf)

    def nearest(self, point: Sequence[float]) -> int:
        """Index of the calibrated viewpoint nearest ``point`` (``(x, z)`` or ``(x, z, pan)``) of its pan.

        Raises
        ------
        InvalidProblem
            If no look of that pan was calibrated.
        """
        d = self._distances(point[:2], point[2] if len(point) > 2 else 0.0)[0]
        if not np.isfinite(d).any():
            pan = point[2] if len(point) > 2 else 0.0
            raise InvalidProblem(f"the calibration holds no look with pan {pan!r} degrees "
                                 f"(it holds pans {sorted(set(self.pans.tolist()))})")
        return int(np.argmin(d))

    def uncovered(self, points: Any, pans: Any = None) -> np.ndarray:
        """Indices of the points farther than ``spacing`` from every calibrated viewpoint of their pan.

        ``pans`` (degrees, one per point; default all 0) are the headings of the looks.
        """
        pts = np.asarray(points, dtype=float).reshape(-1, 2)
        if len(pts) == 0:
            return np.zeros(0, dtype=int)
        if len(self.points) == 0:
            return np.arange(len(pts))
        near = np.min(self._distances(pts, pans), axis=1)
        return np.nonzero(near > self.spacing + 1e-9)[0]

    def covers(self, points: Any, pans: Any = None) -> bool:
        """Whether every point lies within ``spacing`` of a calibrated viewpoint of its pan.

        A finer grid over the calibrated area is covered; a larger area is not.
        """
        return len(self.uncovered(points, pans)) == 0

    def merge(self, other: Calibration) -> Calibration:
        """This calibration and ``other``'s viewpoints together (same scenario, worlds and seed)."""
        same = (self.fingerprint, self.worlds_per_combination, self.seed, self.labels)
        if same != (other.fingerprint, other.worlds_per_combination, other.seed, other.labels):
            raise InvalidProblem("cannot merge calibrations of different scenarios, worlds or seeds")
        status = dict(self.status)
        for k, v in other.status.items():
            status[k] = status.get(k, 0) + v
        return Calibration(
            np.concatenate([self.points, other.points]), self.labels,
            (np.concatenate([self.counts[0], other.counts[0]]),
             np.concatenate([self.counts[1], other.counts[1]])),
            self.worlds_per_combination, self.seed, self.fingerprint, status,
            max(self.spacing, other.spacing), np.concatenate([self.pans, other.pans]))

    def confusion(self, side: int, point: Sequence[float]) -> np.ndarray:
        """:math:`P(\\text{report } b \\mid \\text{true } a)` for feature ``side`` (0 left, 1 right).

        From the nearest calibrated viewpoint, with ``prior_count`` added to
        every cell; rows sum to one.
        """
        c = self.counts[side][self.nearest(point)] + self.prior_count
        return c / c.sum(axis=1, keepdims=True)

    def error_rates(self) -> np.ndarray:
        """Per viewpoint, the probability that a look reports a wrong combination.

        Averaged over the combinations with equal weight, from the smoothed
        confusions (independent features).
        """
        out = np.empty(len(self.points))
        for i, (p, pan) in enumerate(zip(self.points, self.pans)):
            cl, cr = self.confusion(0, (*p, pan)), self.confusion(1, (*p, pan))
            out[i] = 1.0 - float(np.mean(np.diag(cl)[:, None] * np.diag(cr)[None, :]))
        return out

    # -------------------------------------------------------------- files
    def to_dict(self) -> dict[str, Any]:
        """The JSON object :meth:`save` writes (``pans`` only when one is not 0)."""
        extra = {"pans": self.pans.tolist()} if np.any(self.pans != 0) else {}
        return {
            "version": CALIBRATION_VERSION,
            "fingerprint": self.fingerprint,
            "worlds_per_combination": self.worlds_per_combination,
            "seed": self.seed,
            "labels": [list(self.labels[0]), list(self.labels[1])],
            "points": self.points.round(6).tolist(),
            "counts": [self.counts[0].astype(int).tolist(), self.counts[1].astype(int).tolist()],
            "status": dict(self.status),
            "spacing": self.spacing,
            **extra,
        }

    @classmethod
    def from_dict(cls, d: dict[str, Any], *, source: str = "calibration") -> Calibration:
        """The calibration written by :meth:`to_dict`, checked.

        Raises
        ------
        ParseError
            Naming ``source``, if ``d`` is not a calibration of this version
            (missing or ill-typed entries, counts of the wrong shape, negative
            or not finite numbers).
        """
        if not isinstance(d, dict):
            raise ParseError(f"{source}: not a two-box calibration (a JSON object expected, "
                             f"got {type(d).__name__})")
        try:
            if d["version"] != CALIBRATION_VERSION:
                raise ParseError(f"{source}: version {d['version']!r}, expected "
                                 f"{CALIBRATION_VERSION}")
            labels = (tuple(map(str, d["labels"][0])), tuple(map(str, d["labels"][1])))
            points = np.asarray(d["points"], dtype=float).reshape(-1, 2)
            if not np.all(np.isfinite(points)):
                raise ParseError(f"{source}: points must be finite")
            counts = tuple(np.asarray(c, dtype=float) for c in d["counts"])
            if len(counts) != 2:
                raise ParseError(f"{source}: counts must hold two sides, got {len(counts)}")
            for side, c in enumerate(counts):
                k = len(labels[side])
                if c.shape != (len(points), k, k) or np.any(c < 0) or not np.all(np.isfinite(c)):
                    raise ParseError(f"{source}: counts[{side}] has shape {c.shape}, expected "
                                     f"{(len(points), k, k)} of non-negative counts")
            spacing = float(d["spacing"])
            if not 0 < spacing < math.inf:
                raise ParseError(f"{source}: spacing must be a finite number > 0, got {spacing!r}")
            status = {str(k): int(v) for k, v in dict(d.get("status", {})).items()}
            pans = np.asarray(d.get("pans", np.zeros(len(points))), dtype=float)
            if pans.shape != (len(points),) or not np.all(np.isfinite(pans)) \
                    or np.any(np.abs(pans) > 90):
                raise ParseError(f"{source}: pans must be {len(points)} finite angles in "
                                 f"[-90, 90] degrees, one per point, got shape {pans.shape}")
            return cls(points, labels, (counts[0], counts[1]), int(d["worlds_per_combination"]),
                       int(d["seed"]), str(d["fingerprint"]), status, spacing, pans)
        except (KeyError, TypeError, ValueError, IndexError, OverflowError) as exc:
            if isinstance(exc, ParseError):
                raise
            reason = f"no entry {exc.args[0]!r}" if isinstance(exc, KeyError) else str(exc)
            raise ParseError(f"{source}: not a two-box calibration ({reason})") from None

    def save(self, path: str | Path) -> None:
        """Write as JSON, atomically (nothing half-written on failure)."""
        text = json.dumps(self.to_dict(), separators=(",", ":")) + "\n"
        write_atomically(path, lambda tmp: Path(tmp).write_text(text, encoding="utf-8"))

    @classmethod
    def load(cls, path: str | Path) -> Calibration:
        """Read a file written by :meth:`save`.

        Raises
        ------
        ParseError
            Naming the file, if it is larger than :data:`MAX_CALIBRATION_BYTES`,
            not UTF-8, not JSON or not a calibration (:meth:`from_dict`).
        OSError
            If it cannot be read.
        """
        check_input_file(path, what="calibration", max_bytes=None)  # not a device, not a pipe
        with open(path, "rb") as f:
            data = f.read(MAX_CALIBRATION_BYTES + 1)
        if len(data) > MAX_CALIBRATION_BYTES:
            raise ParseError(f"{path}: larger than {MAX_CALIBRATION_BYTES:,} bytes: not a "
                             "two-box calibration")
        try:
            d = json.loads(data.decode("utf-8"))
        except UnicodeDecodeError as exc:
            raise ParseError(f"{path}: not UTF-8 text (byte {exc.start}): not a two-box "
                             "calibration") from None
        except json.JSONDecodeError as exc:
            raise ParseError(f"{path}: line {exc.lineno}: {exc.msg}") from None
        except RecursionError:
            raise ParseError(f"{path}: JSON nested too deeply: not a two-box calibration") from None
        return cls.from_dict(d, source=str(path))


def _fmt_rate(x: float) -> str:
    return f"{100 * x:.1f}%" if math.isfinite(x) else "n/a"


def describe(cal: Calibration) -> str:
    """A few lines: totals per feature and the spread of the error rate over the viewpoints."""
    lines = []
    for side, name in ((0, "left"), (1, "right")):
        tot = cal.counts[side].sum(axis=0)
        wrong = tot.sum() - np.trace(tot)
        lines.append(f"{name}: {int(wrong)} wrong of {int(tot.sum())} looks "
                     f"({_fmt_rate(wrong / max(tot.sum(), 1))})")
    e = cal.error_rates()
    lines.append(f"P(wrong combination) over {len(e)} viewpoints: min {_fmt_rate(e.min())}, "
                 f"median {_fmt_rate(float(np.median(e)))}, max {_fmt_rate(e.max())}")
    lines.append("statuses: " + ", ".join(f"{k} {v}" for k, v in sorted(cal.status.items())))
    return "\n".join(lines)

