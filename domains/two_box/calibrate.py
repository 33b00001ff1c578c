"""Measuring the calibration: the real look from every viewpoint, counted; shipped, cached or computed.

:func:`calibrate` runs the real second look (:func:`domains.two_box.simulation.look`:
render, LDH matcher, eq.-5 gate) from every allowed viewpoint on
``worlds_per_combination`` worlds per correspondence combination drawn from
the initial belief, the same worlds at every viewpoint (common random
numbers), and counts per feature which hypothesis the look reported against
which was true (with ``motion_noise`` > 0 each look is made from a pose off by
the error of the straight move from the start to the viewpoint:
:func:`domains.two_box.simulation.look_from`): a :class:`~domains.two_box.calibration.Calibration`.
:func:`load_calibration` finds the one a scenario needs (the shipped file, the
cache, or computed now and cached); the ``two-box-calibrate`` command
(:mod:`domains.two_box.cli`) writes one.

The cache heals: a cached file that cannot be read or is not the calibration
its name promises is a miss, reported in one line on stderr, computed again
and atomically replaced.  A calibration longer than
:data:`MAX_CALIBRATION_SECONDS` (estimated by :func:`estimated_seconds` before
any look) is refused: ``two-box-calibrate`` runs it with progress and caches it.
"""

from __future__ import annotations

import hashlib
import math
import os
import sys
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from beliefplan import InvalidProblem, ParseError
from beliefplan.plugins import report
from beliefplan.validation import check_number

from .belief import TwoBoxBelief
from .calibration import DEFAULT_CALIBRATION_PATH, Calibration, scenario_fingerprint
from .scenario import TwoBoxScenario
from .simulation import look, look_from
from .viewpoints import Viewpoints

#: The shipped calibrations, read before the cache: the default scenario's, that of the
#: default with two hypotheses per corner (``max_hypotheses=2``, the paper's Fig. 7-8), and
#: the default's looks at the pans -10, 0 and +10 degrees (``pan_count=3``; ``pan_step=10``,
#: or ``pan_count=2, pan_step=20`` for the two turned ones alone).
SHIPPED_CALIBRATION_PATHS = (DEFAULT_CALIBRATION_PATH,
                             DEFAULT_CALIBRATION_PATH.with_name("two-hypotheses-calibration.json"),
                             DEFAULT_CALIBRATION_PATH.with_name("pans-calibration.json"))

__all__ = ["calibrate", "load_calibration", "cache_path", "print_progress", "estimated_seconds",
           "MAX_CALIBRATION_SECONDS", "LOOK_SECONDS_PER_CELL"]

#: CPU seconds of one look per row of the band and disparity searched: a look of the
#: default band (24 rows, 71 disparities) takes 53-75 ms on a 2-core machine, one of
#: 480 rows x 256 disparities 4.3 s (this estimate: 5.4 s).
LOOK_SECONDS_PER_CELL = 44e-6
#: Longest calibration (estimated) that :func:`load_calibration` runs on its own;
#: ``beliefplan two-box-calibrate`` runs longer ones.
MAX_CALIBRATION_SECONDS = 600.0


def _worlds(belief: TwoBoxBelief, n: int, seed: int) -> list[dict[str, Any]]:
    """``n`` worlds per combination of ``belief`` (stratified)."""
    rng = np.random.default_rng([seed, 0])
    out: list[dict[str, Any]] = []
    for h in belief.hypotheses:
        out.extend(h.sample(rng) for _ in range(n))
    return out


_WORKER: dict[str, Any] = {}


def _calibrate_point(i: int) -> tuple[int, np.ndarray, np.ndarray, dict[str, int]]:
    s, belief, viewpoints, worlds, seed, labels = (
        _WORKER[k] for k in ("scenario", "belief", "viewpoints", "worlds", "seed", "labels"))
    rig = viewpoints.rig_at(i)
    kl, kr = len(labels[0]), len(labels[1])
    cl, cr = np.zeros((kl, kl)), np.zeros((kr, kr))
    status: dict[str, int] = {}
    for j, w in enumerate(worlds):
        rng = np.random.default_rng([seed, 1, i, j])
        if s.motion_noise > 0:  # from a pose off by the error of the move from the start
            pv = s.pose_var_after(0.0, (s.start_x, s.start_z), tuple(viewpoints.points[i]))
            err = np.random.default_rng([seed, 2, i, j]).normal(0.0, math.sqrt(pv), 2)
            res = look_from(s, rig, w, belief, rng, err, pv)  # the image noise of k = 0
        else:
            res = look(s, rig, w, belief, rng)
        tl, tr = w["combo"].split("-")
        cl[labels[0].index(tl), labels[0].index(res.reported[0])] += 1
        cr[labels[1].index(tr), labels[1].index(res.reported[1])] += 1
        for st in res.status:
            status[st] = status.get(st, 0) + 1
    return i, cl, cr, status


def calibrate(
    s: TwoBoxScenario,
    belief: TwoBoxBelief,
    viewpoints: Viewpoints,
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
    s : TwoBoxScenario
        The scene, renderer and matcher of the look.
    belief : TwoBoxBelief
        The initial belief: it gives the worlds, and the matcher searches at its hypotheses.
    viewpoints : Viewpoints
        The allowed viewpoints are calibrated.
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
        Calibrate only these of ``viewpoints.points`` (default: all).

    Returns
    -------
    Calibration

    Raises
    ------
    InvalidProblem
        For ``worlds_per_combination`` or ``processes`` below 1 or not whole,
        or an index outside the viewpoints.
    """
    worlds_per_combination = check_number("worlds_per_combination", worlds_per_combination,
                                          ge=1, integer=True)
    labels = (tuple(dict.fromkeys(h.left for h in belief.hypotheses)),
              tuple(dict.fromkeys(h.right for h in belief.hypotheses)))
    total = len(viewpoints.points)
    todo = list(range(total)) if indices is None else [int(i) for i in indices]
    if any(not 0 <= i < total for i in todo):
        raise InvalidProblem(f"indices must lie in [0, {total}), got {indices!r}")
    n = len(todo)
    slot = {i: k for k, i in enumerate(todo)}
    worlds = _worlds(belief, worlds_per_combination, seed)
    counts_l = np.zeros((n, len(labels[0]), len(labels[0])))
    counts_r = np.zeros((n, len(labels[1]), len(labels[1])))
    status: dict[str, int] = {}
    nproc = _processes() if processes is None else \
        check_number("processes", processes, ge=1, integer=True)
    _WORKER.update(scenario=s, belief=belief, viewpoints=viewpoints, worlds=worlds, seed=seed,
                   labels=labels)

    def collect(res: tuple[int, np.ndarray, np.ndarray, dict[str, int]], done: int) -> None:
        i, cl, cr, st = res
        counts_l[slot[i]], counts_r[slot[i]] = cl, cr
        for k, v in st.items():
            status[k] = status.get(k, 0) + v
        if progress is not None:
            progress(done, n)

    try:
        _run_points(todo, nproc, collect)
    finally:
        _WORKER.clear()
    return Calibration(viewpoints.points[todo].copy(), labels, (counts_l, counts_r),
                       worlds_per_combination, seed, scenario_fingerprint(s),
                       status, float(s.search_spacing), viewpoints.pan_of[todo].copy())


def _run_points(todo: list[int], nproc: int, collect: Callable[[Any, int], None]) -> None:
    """:func:`_calibrate_point` at each of ``todo``, in this process or in ``nproc`` forked workers,
    each result handed to ``collect(result, done)``."""
    if nproc == 1 or len(todo) < 2 or sys.platform == "win32":
        for done, i in enumerate(todo, 1):
            collect(_calibrate_point(i), done)
        return
    import multiprocessing as mp

    with mp.get_context("fork").Pool(nproc) as pool:
        for done, res in enumerate(pool.imap_unordered(_calibrate_point, todo), 1):
            collect(res, done)


def _cache_dir() -> Path:
    base = os.environ.get("BELIEFPLAN_CACHE") or os.environ.get("XDG_CACHE_HOME")
    if base:
        return Path(base) / "beliefplan"
    try:
        return Path.home() / ".cache" / "beliefplan"
    except RuntimeError:  # no home directory
        import tempfile

        return Path(tempfile.gettempdir()) / "beliefplan"


def cache_path(s: TwoBoxScenario, viewpoints: Viewpoints, worlds_per_combination: int,
               seed: int) -> Path:
    """Where :func:`load_calibration` caches the calibration of a scenario's viewpoints."""
    fp = scenario_fingerprint(s)
    digest = hashlib.sha256(np.round(viewpoints.points, 6).tobytes())
    if np.any(viewpoints.pan_of != 0):  # (the paper's heading keeps its cache names)
        digest.update(np.round(viewpoints.pan_of, 6).tobytes())
    area = digest.hexdigest()[:8]
    return _cache_dir() / f"two-box-{fp}-{worlds_per_combination}-{seed}-{area}.json"


def _processes() -> int:
    return min(os.cpu_count() or 1, 8)


def estimated_seconds(s: TwoBoxScenario, viewpoints: int, combinations: int,
                      worlds_per_combination: int, processes: int | None = None) -> float:
    """Wall seconds a calibration of ``viewpoints`` viewpoints takes, estimated before any look.

    Every viewpoint looks ``combinations * worlds_per_combination`` times, each
    look :data:`LOOK_SECONDS_PER_CELL` per row of the band (``match_rows``) and
    disparity searched, shared among ``processes`` (default: the cores, at most 8).

    Examples
    --------
    >>> from domains.two_box.scenario import load_scenario
    >>> round(estimated_seconds(load_scenario(), 53, 4, 16, processes=2))  # measured: about 90 s
    127
    """
    cells = s.match_rows * (s.disparity_max - s.disparity_min + 1)
    looks = viewpoints * combinations * worlds_per_combination
    return looks * cells * LOOK_SECONDS_PER_CELL / (processes or _processes())


def _warn(message: str) -> None:
    """One line on stderr (the CLI silences :mod:`warnings`; this must be seen)."""
    print(f"beliefplan: warning: {' '.join(message.split())}", file=sys.stderr, flush=True)


def _usable(path: Path, fp: str, want: tuple[int, int], belief: TwoBoxBelief, *,
            cached: bool) -> Calibration | None:
    """The calibration at ``path`` if it is one of this scenario; ``None`` otherwise.

    A cached file is named after its scenario, worlds and seed, so one that cannot
    be read or says otherwise is broken: it is reported and treated as missing.
    """
    if not path.is_file():
        return None
    try:
        cal = Calibration.load(path)
    except (ParseError, OSError) as exc:
        problem = str(exc).replace(str(path), "").strip(": ") or type(exc).__name__
        if isinstance(exc, OSError):
            problem = exc.strerror or problem
        _warn(f"ignoring the {'calibration cache' if cached else 'shipped calibration'} {path} "
              f"({problem}); calibrating again")
        return None
    labels = (tuple(dict.fromkeys(h.left for h in belief.hypotheses)),
              tuple(dict.fromkeys(h.right for h in belief.hypotheses)))
    if cal.fingerprint != fp or (cal.worlds_per_combination, cal.seed) != want \
            or tuple(map(set, cal.labels)) != tuple(map(set, labels)):
        if cached:
            _warn(f"ignoring the calibration cache {path} (it holds another scenario's "
                  "calibration); calibrating again")
        return None
    looks = len(belief.hypotheses) * cal.worlds_per_combination
    if any(np.any(c.sum(axis=(1, 2)) != looks) for c in cal.counts):
        _warn(f"ignoring the {'calibration cache' if cached else 'shipped calibration'} {path} "
              f"(a viewpoint does not hold {looks} looks); calibrating again")
        return None
    return cal


def load_calibration(
    s: TwoBoxScenario,
    belief: TwoBoxBelief,
    viewpoints: Viewpoints,
    *,
    progress: Callable[[int, int], None] | None = None,
    max_seconds: float = MAX_CALIBRATION_SECONDS,
) -> Calibration:
    """The calibration of the scenario's viewpoints: shipped, cached, or computed now and cached.

    The shipped files (:data:`SHIPPED_CALIBRATION_PATHS`: ``data/default-calibration.json``,
    and ``data/two-hypotheses-calibration.json`` for ``max_hypotheses=2``) serve every scenario
    whose looks are those of the default (or of that variant) (costs, robot width, delta, a finer
    grid: viewpoints off the calibrated grid take the nearest calibrated point,
    as long as :meth:`Calibration.covers` them); it is read first, so that no
    cache file stands in the default scenario's way.
    Viewpoints it does not cover are calibrated now and merged in; other
    scenarios are calibrated whole (a few minutes, with ``progress``).  The
    result is cached under ``$BELIEFPLAN_CACHE`` (default ``~/.cache/beliefplan``).
    A cached file that cannot be read or is not this scenario's calibration is
    a miss: one line on stderr says so, and it is computed again and replaced
    (atomically).

    Parameters
    ----------
    s, belief, viewpoints
        As for :func:`calibrate`; ``s.calibration_worlds`` and
        ``s.calibration_seed`` say which calibration is wanted.
    progress : callable, optional
        ``progress(done, total)`` while viewpoints are calibrated (default:
        :func:`print_progress`).
    max_seconds : float
        Refuse a calibration whose :func:`estimated_seconds` exceed this.

    Raises
    ------
    InvalidProblem
        If the calibration needed would take longer than ``max_seconds``
        (checked before any look; the message says what to lower).
    """
    fp = scenario_fingerprint(s)
    want = (s.calibration_worlds, s.calibration_seed)
    points, pans = viewpoints.points, viewpoints.pan_of
    cached = cache_path(s, viewpoints, *want)
    base: Calibration | None = None
    for path in (*SHIPPED_CALIBRATION_PATHS, cached):
        cal = _usable(path, fp, want, belief, cached=path == cached)
        if cal is None:
            continue
        missing = cal.uncovered(points, pans)
        if len(missing) == 0:
            return cal
        if base is None or len(missing) < len(base.uncovered(points, pans)):
            base = cal
    todo = np.arange(len(points)) if base is None else base.uncovered(points, pans)
    combos = len(belief.hypotheses)
    seconds = estimated_seconds(s, len(todo), combos, want[0])
    if seconds > max_seconds:
        raise InvalidProblem(
            f"two-box: calibrating the second look at {len(todo)} viewpoints ({combos} "
            f"combinations x {want[0]} worlds x {s.match_rows} rows x "
            f"{s.disparity_max - s.disparity_min + 1} disparities) would take about "
            f"{seconds / 60:.0f} min on {_processes()} cores, more than the {max_seconds / 60:.0f} "
            "min a plan waits for: run `beliefplan two-box-calibrate` with the same scenario "
            "first (it caches the result), or lower calibration_worlds (0: the ideal sensor), "
            "match_rows, the disparity range or the viewpoints (search_spacing, search area)")
    if progress is None:
        progress = print_progress
    new = calibrate(s, belief, viewpoints, worlds_per_combination=want[0], seed=want[1],
                    progress=progress, indices=todo.tolist())
    cal = new if base is None else base.merge(new)
    try:
        cached.parent.mkdir(parents=True, exist_ok=True)
        cal.save(cached)
    except OSError as exc:  # e.g. a read-only home: use it uncached
        _warn(f"could not cache the calibration at {cached}: {exc.strerror or exc}")
    return cal


def print_progress(done: int, total: int) -> None:
    """One line per tenth of the viewpoints (a calibration takes minutes)."""
    if done == 1 or done == total or done * 10 // total != (done - 1) * 10 // total:
        report(f"calibrating the second look on the real matcher: {done}/{total} viewpoints")
