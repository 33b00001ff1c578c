"""Calibrating the second look on the real matcher: :math:`P(\\text{reported} \\mid \\text{true})`.

The worst-case test of Figs. 9-10 decides where a second look *can* tell the
true correspondence from the false one under the quantization model.  The real
pipeline (render, LDH matcher, eq.-5 gate) fails in ways that model does not
know: seen from the left of the right box, its striped side face lies next to
the corner, moves the detected edge by about half a pixel and makes edges near
the projection of the wrong hypothesis, so the look sometimes reports the wrong
hypothesis or loses the feature.  Planning must predict that (eq. 1-3 weigh
*every* observation by its probability), so we measure it.

:func:`calibrate` runs the real look (:meth:`TwoBoxProblem.look`) from every
allowed viewpoint on ``worlds_per_combination`` worlds per correspondence
combination drawn from the initial belief (the same worlds at every viewpoint:
common random numbers, so that neighbouring viewpoints differ by the view and
not by the draw), and counts, per feature, which hypothesis the look reported
against which was true.  :meth:`Calibration.confusion` turns the counts into
probabilities with a Jeffreys prior (0.5 per cell), so that no error rate is
estimated as exactly zero from a finite sample.

Assumptions (stated, not measured): the two features' reports are independent
given the true combination, and a wrong report tells nothing about the true
gap (the reported distance falls in each bin with the bin's probability).
"""

from __future__ import annotations

import hashlib
import json
import math
import os
import sys
from collections.abc import Callable, Sequence
from dataclasses import dataclass, fields
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from beliefplan.errors import InvalidProblem, ParseError
from beliefplan.interfaces import Action
from beliefplan.plotting import write_atomically

from .scenario import TwoBoxScenario

if TYPE_CHECKING:  # pragma: no cover
    from .model import TwoBoxProblem

__all__ = [
    "Calibration",
    "calibrate",
    "scenario_fingerprint",
    "load_calibration",
    "cache_path",
    "DEFAULT_CALIBRATION_PATH",
    "CALIBRATION_VERSION",
    "describe",
]

#: Bumped whenever the look (render, matcher, fusion, report rule) changes.
CALIBRATION_VERSION = 1
DEFAULT_CALIBRATION_PATH = Path(__file__).with_name("data") / "default-calibration.json"

#: Scenario fields that do not change what a look reports (planning and costs only).
_PLANNING_ONLY = frozenset({
    "robot_width", "destination_x", "destination_z", "passage_x", "passage_z_min",
    "passage_z_max", "search_x_min", "search_x_max", "search_z_min", "search_z_max",
    "search_spacing", "time_per_meter", "observation_time", "delta", "outcome_bins",
    "horizon", "calibration_worlds", "calibration_seed",
})


def scenario_fingerprint(s: TwoBoxScenario) -> str:
    """Hash of every scenario value a look depends on (not the grid, the costs or W)."""
    items = sorted((f.name, repr(getattr(s, f.name))) for f in fields(s)
                   if f.name not in _PLANNING_ONLY)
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
    """

    points: np.ndarray
    labels: tuple[tuple[str, ...], tuple[str, ...]]
    counts: tuple[np.ndarray, np.ndarray]
    worlds_per_combination: int
    seed: int
    fingerprint: str
    status: dict[str, int]
    spacing: float

    #: Jeffreys prior added to every cell of a confusion row.
    prior_count = 0.5

    def nearest(self, point: Sequence[float]) -> int:
        """Index of the calibrated viewpoint nearest ``point``."""
        return int(np.argmin(np.linalg.norm(self.points - np.asarray(point, float), axis=1)))

    def uncovered(self, points: Any) -> np.ndarray:
        """Indices of the points farther than ``spacing`` from every calibrated viewpoint."""
        pts = np.asarray(points, dtype=float).reshape(-1, 2)
        if len(pts) == 0:
            return np.zeros(0, dtype=int)
        if len(self.points) == 0:
            return np.arange(len(pts))
        near = np.min(np.linalg.norm(pts[:, None] - self.points[None], axis=-1), axis=1)
        return np.nonzero(near > self.spacing + 1e-9)[0]

    def covers(self, points: Any) -> bool:
        """Whether every point lies within ``spacing`` of a calibrated viewpoint.

        A finer grid over the calibrated area is covered; a larger area is not.
        """
        return len(self.uncovered(points)) == 0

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
            max(self.spacing, other.spacing))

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
        for i, p in enumerate(self.points):
            cl, cr = self.confusion(0, p), self.confusion(1, p)
            out[i] = 1.0 - float(np.mean(np.diag(cl)[:, None] * np.diag(cr)[None, :]))
        return out

    # -------------------------------------------------------------- files
    def to_dict(self) -> dict[str, Any]:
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
        }

    @classmethod
    def from_dict(cls, d: dict[str, Any], *, source: str = "calibration") -> Calibration:
        try:
            if d["version"] != CALIBRATION_VERSION:
                raise ParseError(f"{source}: version {d['version']!r}, expected "
                                 f"{CALIBRATION_VERSION}")
            labels = (tuple(d["labels"][0]), tuple(d["labels"][1]))
            points = np.asarray(d["points"], dtype=float).reshape(-1, 2)
            counts = tuple(np.asarray(c, dtype=float) for c in d["counts"])
            for side, c in enumerate(counts):
                k = len(labels[side])
                if c.shape != (len(points), k, k) or np.any(c < 0) or not np.all(np.isfinite(c)):
                    raise ParseError(f"{source}: counts[{side}] has shape {c.shape}, expected "
                                     f"{(len(points), k, k)} of non-negative counts")
            spacing = float(d["spacing"])
            if not spacing > 0:
                raise ParseError(f"{source}: spacing must be > 0, got {spacing!r}")
            return cls(points, labels, (counts[0], counts[1]), int(d["worlds_per_combination"]),
                       int(d["seed"]), str(d["fingerprint"]), dict(d.get("status", {})), spacing)
        except (KeyError, TypeError, ValueError, IndexError) as exc:
            raise ParseError(f"{source}: not a two-box calibration ({exc!r})") from None

    def save(self, path: str | Path) -> None:
        """Write as JSON, atomically (nothing half-written on failure)."""
        text = json.dumps(self.to_dict(), separators=(",", ":")) + "\n"
        write_atomically(path, lambda tmp: Path(tmp).write_text(text))

    @classmethod
    def load(cls, path: str | Path) -> Calibration:
        try:
            d = json.loads(Path(path).read_text())
        except json.JSONDecodeError as exc:
            raise ParseError(f"{path}: line {exc.lineno}: {exc.msg}") from None
        return cls.from_dict(d, source=str(path))


# ------------------------------------------------------------------ computing
def _worlds(problem: TwoBoxProblem, n: int, seed: int) -> list[dict[str, Any]]:
    """``n`` worlds per combination of the initial belief (stratified), each with its noise seed."""
    rng = np.random.default_rng([seed, 0])
    out = []
    for h in problem.initial_belief.hypotheses:  # type: ignore[attr-defined]
        out.extend(h.sample(rng) for _ in range(n))
    return out


_WORKER: dict[str, Any] = {}


def _calibrate_point(i: int) -> tuple[int, np.ndarray, np.ndarray, dict[str, int]]:
    problem, worlds, seed, labels = (_WORKER[k] for k in ("problem", "worlds", "seed", "labels"))
    action = Action(name="calibrate", target=problem.targets[i])
    belief = problem.initial_belief
    kl, kr = len(labels[0]), len(labels[1])
    cl, cr = np.zeros((kl, kl)), np.zeros((kr, kr))
    status: dict[str, int] = {}
    for j, w in enumerate(worlds):
        rng = np.random.default_rng([seed, 1, i, j])
        res = problem.look(w, belief, action, rng)
        tl, tr = w["combo"].split("-")
        cl[labels[0].index(tl), labels[0].index(res.reported[0])] += 1
        cr[labels[1].index(tr), labels[1].index(res.reported[1])] += 1
        for st in res.status:
            status[st] = status.get(st, 0) + 1
    return i, cl, cr, status


def calibrate(
    problem: TwoBoxProblem,
    *,
    worlds_per_combination: int = 16,
    seed: int = 0,
    processes: int | None = None,
    progress: Callable[[int, int], None] | None = None,
    indices: Sequence[int] | None = None,
) -> Calibration:
    """Run the real look from every allowed viewpoint and count what it reports.

    Parameters
    ----------
    problem : TwoBoxProblem
        Its allowed viewpoints are calibrated; its initial belief gives the worlds.
    worlds_per_combination : int
        Worlds drawn per correspondence combination (the same at every viewpoint).
    seed : int
        Seed of the worlds and of the image noise (results do not depend on
        ``processes``).
    processes : int, optional
        Worker processes (default: the machine's cores, at most 8).
    progress : callable, optional
        Called as ``progress(done, total)`` after each viewpoint.
    indices : sequence of int, optional
        Calibrate only these of ``problem.points`` (default: all).

    Returns
    -------
    Calibration
    """
    if isinstance(worlds_per_combination, bool) or not isinstance(worlds_per_combination, int) \
            or worlds_per_combination < 1:
        raise InvalidProblem(f"worlds_per_combination must be an int >= 1, "
                             f"got {worlds_per_combination!r}")
    b = problem.initial_belief
    labels = (tuple(dict.fromkeys(h.left for h in b.hypotheses)),  # type: ignore[attr-defined]
              tuple(dict.fromkeys(h.right for h in b.hypotheses)))  # type: ignore[attr-defined]
    todo = list(range(len(problem.targets))) if indices is None else [int(i) for i in indices]
    if any(not 0 <= i < len(problem.targets) for i in todo):
        raise InvalidProblem(f"indices must lie in [0, {len(problem.targets)}), got {indices!r}")
    n = len(todo)
    slot = {i: k for k, i in enumerate(todo)}
    worlds = _worlds(problem, worlds_per_combination, seed)
    _WORKER.update(problem=problem, worlds=worlds, seed=seed, labels=labels)
    counts_l = np.zeros((n, len(labels[0]), len(labels[0])))
    counts_r = np.zeros((n, len(labels[1]), len(labels[1])))
    status: dict[str, int] = {}
    nproc = min(os.cpu_count() or 1, 8) if processes is None else int(processes)
    if nproc < 1:
        raise InvalidProblem(f"processes must be >= 1, got {processes!r}")

    def collect(res: tuple[int, np.ndarray, np.ndarray, dict[str, int]], done: int) -> None:
        i, cl, cr, st = res
        counts_l[slot[i]], counts_r[slot[i]] = cl, cr
        for k, v in st.items():
            status[k] = status.get(k, 0) + v
        if progress is not None:
            progress(done, n)

    try:
        if nproc == 1 or n < 2 or sys.platform == "win32":
            for done, i in enumerate(todo, 1):
                collect(_calibrate_point(i), done)
        else:
            import multiprocessing as mp

            with mp.get_context("fork").Pool(nproc) as pool:
                for done, res in enumerate(pool.imap_unordered(_calibrate_point, todo), 1):
                    collect(res, done)
    finally:
        _WORKER.clear()
    return Calibration(problem.points[todo].copy(), labels, (counts_l, counts_r),
                       worlds_per_combination, seed, scenario_fingerprint(problem.scenario),
                       status, float(problem.scenario.search_spacing))


def _cache_dir() -> Path:
    base = os.environ.get("BELIEFPLAN_CACHE") or os.environ.get("XDG_CACHE_HOME")
    return Path(base) / "beliefplan" if base else Path.home() / ".cache" / "beliefplan"


def cache_path(problem: TwoBoxProblem, worlds_per_combination: int, seed: int) -> Path:
    """Where :func:`load_calibration` caches the calibration of ``problem`` (scenario, viewpoints)."""
    fp = scenario_fingerprint(problem.scenario)
    area = hashlib.sha256(np.round(problem.points, 6).tobytes()).hexdigest()[:8]
    return _cache_dir() / f"two-box-{fp}-{worlds_per_combination}-{seed}-{area}.json"


def load_calibration(
    problem: TwoBoxProblem, *, progress: Callable[[int, int], None] | None = None
) -> Calibration:
    """The calibration of ``problem``'s scenario: shipped, cached, or computed now and cached.

    The shipped file (``data/default-calibration.json``) serves every scenario
    whose looks are those of the default (costs, robot width, delta, a finer
    grid: viewpoints off the calibrated grid take the nearest calibrated point,
    as long as :meth:`Calibration.covers` them).
    Viewpoints it does not cover are calibrated now and merged in; other
    scenarios are calibrated whole (a few minutes).  The result is cached under
    ``$BELIEFPLAN_CACHE`` (default ``~/.cache/beliefplan``).
    """
    s = problem.scenario
    fp = scenario_fingerprint(s)
    want = (s.calibration_worlds, s.calibration_seed)
    cached = cache_path(problem, *want)
    base: Calibration | None = None
    for path in (cached, DEFAULT_CALIBRATION_PATH):
        if path.is_file():
            cal = Calibration.load(path)
            if cal.fingerprint == fp and (cal.worlds_per_combination, cal.seed) == want:
                missing = cal.uncovered(problem.points)
                if len(missing) == 0:
                    return cal
                if base is None or len(missing) < len(base.uncovered(problem.points)):
                    base = cal
    todo = np.arange(len(problem.points)) if base is None else base.uncovered(problem.points)
    if progress is None:
        progress = _stderr_progress
    new = calibrate(problem, worlds_per_combination=want[0], seed=want[1], progress=progress,
                    indices=todo.tolist())
    cal = new if base is None else base.merge(new)
    try:
        cached.parent.mkdir(parents=True, exist_ok=True)
        cal.save(cached)
    except OSError as exc:  # e.g. a read-only home: use it uncached
        print(f"could not cache the calibration at {cached}: {exc}", file=sys.stderr)
    return cal


def _stderr_progress(done: int, total: int) -> None:
    """One line per tenth of the viewpoints (a calibration takes minutes)."""
    if done == 1 or done == total or done * 10 // total != (done - 1) * 10 // total:
        print(f"calibrating the second look on the real matcher: {done}/{total} viewpoints",
              file=sys.stderr, flush=True)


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

