"""Measuring the calibration: the real look from every viewpoint, counted; shipped, cached or computed.

:func:`calibrate` runs the real second look (:func:`domains.two_box.simulation.look`:
render, LDH matcher, eq.-5 gate) from every allowed viewpoint on
``worlds_per_combination`` worlds per correspondence combination drawn from
the initial belief, the same worlds at every viewpoint (common random
numbers), and counts per feature which hypothesis the look reported against
which was true: a :class:`~domains.two_box.calibration.Calibration`.
:func:`load_calibration` finds the one a scenario needs (the shipped file, the
cache, or computed now and cached); the ``two-box-calibrate`` command
(:mod:`domains.two_box.cli`) writes one.
"""

from __future__ import annotations

import hashlib
import os
import sys
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from beliefplan import InvalidProblem, check_number

from .belief import TwoBoxBelief
from .calibration import DEFAULT_CALIBRATION_PATH, Calibration, scenario_fingerprint
from .scenario import TwoBoxScenario
from .simulation import look
from .viewpoints import Viewpoints

__all__ = ["calibrate", "load_calibration", "cache_path", "print_progress"]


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
    nproc = min(os.cpu_count() or 1, 8) if processes is None else \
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
    return Calibration(viewpoints.points[todo].copy(), labels, (counts_l, counts_r),
                       worlds_per_combination, seed, scenario_fingerprint(s),
                       status, float(s.search_spacing))


def _cache_dir() -> Path:
    base = os.environ.get("BELIEFPLAN_CACHE") or os.environ.get("XDG_CACHE_HOME")
    return Path(base) / "beliefplan" if base else Path.home() / ".cache" / "beliefplan"


def cache_path(s: TwoBoxScenario, viewpoints: Viewpoints, worlds_per_combination: int,
               seed: int) -> Path:
    """Where :func:`load_calibration` caches the calibration of a scenario's viewpoints."""
    fp = scenario_fingerprint(s)
    area = hashlib.sha256(np.round(viewpoints.points, 6).tobytes()).hexdigest()[:8]
    return _cache_dir() / f"two-box-{fp}-{worlds_per_combination}-{seed}-{area}.json"


def load_calibration(
    s: TwoBoxScenario,
    belief: TwoBoxBelief,
    viewpoints: Viewpoints,
    *,
    progress: Callable[[int, int], None] | None = None,
) -> Calibration:
    """The calibration of the scenario's viewpoints: shipped, cached, or computed now and cached.

    The shipped file (``data/default-calibration.json``) serves every scenario
    whose looks are those of the default (costs, robot width, delta, a finer
    grid: viewpoints off the calibrated grid take the nearest calibrated point,
    as long as :meth:`Calibration.covers` them).
    Viewpoints it does not cover are calibrated now and merged in; other
    scenarios are calibrated whole (a few minutes).  The result is cached under
    ``$BELIEFPLAN_CACHE`` (default ``~/.cache/beliefplan``).

    Parameters
    ----------
    s, belief, viewpoints
        As for :func:`calibrate`; ``s.calibration_worlds`` and
        ``s.calibration_seed`` say which calibration is wanted.
    progress : callable, optional
        ``progress(done, total)`` while viewpoints are calibrated (default:
        :func:`print_progress`).
    """
    fp = scenario_fingerprint(s)
    want = (s.calibration_worlds, s.calibration_seed)
    points = viewpoints.points
    cached = cache_path(s, viewpoints, *want)
    base: Calibration | None = None
    for path in (cached, DEFAULT_CALIBRATION_PATH):
        if path.is_file():
            cal = Calibration.load(path)
            if cal.fingerprint == fp and (cal.worlds_per_combination, cal.seed) == want:
                missing = cal.uncovered(points)
                if len(missing) == 0:
                    return cal
                if base is None or len(missing) < len(base.uncovered(points)):
                    base = cal
    todo = np.arange(len(points)) if base is None else base.uncovered(points)
    if progress is None:
        progress = print_progress
    new = calibrate(s, belief, viewpoints, worlds_per_combination=want[0], seed=want[1], progress=progress,
                    indices=todo.tolist())
    cal = new if base is None else base.merge(new)
    try:
        cached.parent.mkdir(parents=True, exist_ok=True)
        cal.save(cached)
    except OSError as exc:  # e.g. a read-only home: use it uncached
        print(f"could not cache the calibration at {cached}: {exc}", file=sys.stderr)
    return cal


def print_progress(done: int, total: int) -> None:
    """One line per tenth of the viewpoints (a calibration takes minutes)."""
    if done == 1 or done == total or done * 10 // total != (done - 1) * 10 // total:
        print(f"calibrating the second look on the real matcher: {done}/{total} viewpoints",
              file=sys.stderr, flush=True)
