"""beliefplan against a plain numpy belief-tree DP, on Cassandra files and random POMDPs; pomdp-py at h = 8.

The reference is :mod:`benchmarks.plain_dp` with its own ``.pomdp`` reader
(:mod:`benchmarks.plain_reader`): a plain memoized belief-tree DP (per node a
Python loop over actions and observations, posteriors by numpy, memo keys from
beliefs rounded to 12 decimals, one-step nodes valued without building
posteriors).  It shares no code with beliefplan, so the values cross-check the
core as well as time it.

Problems:

* the classic Cassandra files in ``benchmarks/data/cassandra/`` (sources in its
  ``README.md``), read by beliefplan with ``make("pomdp-file", path=...)`` and by
  the plain DP with its own reader;
* random POMDPs with 5-20 states built in this module from fixed seeds
  (Dirichlet rows for ``T`` and ``O``, uniform costs in [0, 1], discount 0.95).

For each problem the horizon is chosen by timing the plain DP alone: the first
horizon at which one call takes at least the profile's lower target (0.1 s in
the full suite), or the last one before a call is predicted to exceed the upper
target (2 s).  At that horizon both run in the same process, interleaved
(A B A B ...) after one warm-up call each; the table gives medians, the
values and whether they agree (``|a - b| <= 1e-9 * max(1, |a|, |b|)``), the
distinct decision nodes of each (beliefplan's ``stats.nodes_expanded``, the
plain DP's memo size) and the ratio plain / beliefplan (above 1: beliefplan is
faster).  A beliefplan call longer than the cap (60 s in the full suite) is
stopped and recorded as a timeout.

Then Tiger with resets (``make("tiger-reset")``) at h = 8 (the full suite; 4 in
quick): pomdp-py's exact ``pomdp_py.value`` against beliefplan, with the plain
DP on ``tiger.95.POMDP`` alongside, all three interleaved.

Run alone: ``python -m benchmarks --suite full --only dp --out DIR`` or
``python benchmarks/bench_dp.py [tiny|quick|full]``.
"""

from __future__ import annotations

import functools
import gc
import math
import signal
import statistics
import threading
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np

import beliefplan
from benchmarks import plain_dp, plain_reader
from benchmarks.pomdp_py_tiger import tiger_model
from benchmarks.suites import Context
from benchmarks.timing import Timing, paired_ratio

NAME = "dp"
TITLE = "beliefplan vs a plain numpy belief-tree DP (Cassandra files, random POMDPs) and pomdp-py"

DATA = Path(__file__).resolve().parent / "data" / "cassandra"
#: Tiger with resets as a Cassandra file (the problem of ``make("tiger-reset")``).
TIGER_FILE = DATA / "tiger.95.POMDP"
#: Cassandra files of the suite, in the order of the table (see data/cassandra/README.md).
FILES = ("tiger.95.POMDP", "1d.pomdp", "ejs2.POMDP", "cheese.95.POMDP", "bridge-repair.POMDP")
#: Random problems: (states, actions, observations, seed).
RANDOM = ((5, 2, 2, 1), (8, 3, 2, 2), (12, 2, 3, 3), (20, 3, 3, 4))
REL_TOL = 1e-9


@dataclass(frozen=True)
class Settings:
    """How hard the suite works under one runner profile."""

    files: tuple[str, ...]
    random: tuple[tuple[int, int, int, int], ...]
    lo: float  # seconds of one plain-DP call to aim for (at least)
    hi: float  # ... and not to exceed (predicted)
    max_horizon: int
    repeats: int
    cap: float  # seconds one beliefplan call may take before it counts as a timeout
    pomdp_py_horizon: int
    pomdp_py_repeats: int


SETTINGS: dict[str, Settings] = {
    "tiny": Settings(("tiger.95.POMDP",), RANDOM[:1], lo=0.002, hi=0.02, max_horizon=4, repeats=1,
                     cap=5.0, pomdp_py_horizon=2, pomdp_py_repeats=1),
    "quick": Settings(("tiger.95.POMDP",), RANDOM[:1], lo=0.01, hi=0.04, max_horizon=12, repeats=3,
                      cap=5.0, pomdp_py_horizon=4, pomdp_py_repeats=3),
    "full": Settings(FILES, RANDOM, lo=0.1, hi=2.0, max_horizon=100, repeats=3, cap=60.0,
                     pomdp_py_horizon=8, pomdp_py_repeats=3),
}


# ------------------------------------------------------------------ problems
def random_problem(n_s: int, n_a: int, n_z: int, seed: int,
                   discount: float = 0.95) -> tuple[beliefplan.DiscretePOMDP, plain_dp.PlainPOMDP]:
    """A random POMDP, built for beliefplan and for the plain DP from the same arrays.

    Parameters
    ----------
    n_s, n_a, n_z : int
        Numbers of states, actions and observations.
    seed : int
        Seed of :func:`numpy.random.default_rng`.
    discount : float, optional

    Returns
    -------
    (beliefplan.DiscretePOMDP, plain_dp.PlainPOMDP)
        Every ``T`` and ``O`` row Dirichlet(1), costs uniform in [0, 1], a Dirichlet(1) start.
    """
    rng = np.random.default_rng(seed)
    T = rng.dirichlet(np.ones(n_s), size=(n_a, n_s))
    O = rng.dirichlet(np.ones(n_z), size=(n_a, n_s))  # noqa: E741
    C = rng.uniform(0.0, 1.0, size=(n_a, n_s))
    start = rng.dirichlet(np.ones(n_s))
    name = f"random-s{n_s}-a{n_a}-z{n_z}-seed{seed}"
    bp = beliefplan.DiscretePOMDP(T=T, O=O, C=C, start=start, discount=discount, name=name)
    return bp, plain_dp.PlainPOMDP(T=T, O=O, C=C, start=start, discount=discount, name=name)


def file_problem(name: str) -> tuple[Any, plain_dp.PlainPOMDP]:
    """A Cassandra file read by beliefplan and by the plain DP's own reader.

    Parameters
    ----------
    name : str
        File name in ``benchmarks/data/cassandra``.

    Returns
    -------
    (beliefplan problem, plain_dp.PlainPOMDP)
    """
    path = DATA / name
    return beliefplan.make("pomdp-file", path=str(path)), plain_reader.read(path)


# ------------------------------------------------------------------ timing
class _Timeout(Exception):
    pass


def _capped(fn: Callable[[], Any], cap: float) -> Callable[[], Any]:
    """``fn`` stopped by SIGALRM after ``cap`` seconds (raises ``_Timeout``); uncapped off the main thread."""
    if not hasattr(signal, "setitimer") or threading.current_thread() is not threading.main_thread():
        return fn

    def run() -> Any:
        def on_alarm(signum: int, frame: Any) -> None:
            raise _Timeout

        old = signal.signal(signal.SIGALRM, on_alarm)
        signal.setitimer(signal.ITIMER_REAL, cap)
        try:
            return fn()
        finally:
            signal.setitimer(signal.ITIMER_REAL, 0)
            signal.signal(signal.SIGALRM, old)

    return run


def interleaved(fns: dict[str, Callable[[], Any]], repeats: int,
                caps: dict[str, float] | None = None) -> dict[str, Timing | None]:
    """Warm-up, then ``repeats`` interleaved rounds; a capped callable that times out gets ``None``.

    Parameters
    ----------
    fns : dict of str to callable
    repeats : int
    caps : dict of str to float, optional
        Seconds after which a call of that callable is stopped.

    Returns
    -------
    dict of str to Timing or None
        The samples (the warm-up is not one of them) and the last result.
    """
    caps = caps or {}
    run = {k: _capped(fn, caps[k]) if k in caps else fn for k, fn in fns.items()}
    samples: dict[str, list[float]] = {k: [] for k in fns}
    results: dict[str, Any] = {}
    dead: set[str] = set()
    for rnd in range(repeats + 1):
        for k, fn in run.items():
            if k in dead:
                continue
            gc.collect()
            t0 = time.perf_counter()
            try:
                results[k] = fn()
            except _Timeout:
                dead.add(k)
                continue
            if rnd > 0:
                samples[k].append(time.perf_counter() - t0)
    return {k: None if k in dead else Timing(samples[k], None, results[k]) for k in fns}


def choose_horizon(pp: plain_dp.PlainPOMDP, st: Settings) -> tuple[int, dict[int, float]]:
    """The horizon at which one plain-DP call takes about ``st.lo`` to ``st.hi`` seconds.

    Parameters
    ----------
    pp : plain_dp.PlainPOMDP
    st : Settings

    Returns
    -------
    (int, dict of int to float)
        The horizon and the seconds of every horizon tried.
    """
    tried: dict[int, float] = {}
    h, prev = 1, None
    while True:
        t = plain_dp.solve(pp, h).seconds
        tried[h] = t
        if t >= st.lo or h >= st.max_horizon:
            return h, tried
        step = 1 if h < 12 else max(1, h // 4)
        step = min(step, st.max_horizon - h)
        # per-step growth from the last two horizons tried (at least 1.2, so polynomial growth is caught)
        growth = 1.2 if prev is None else max(1.2, (t / max(tried[prev], 1e-9)) ** (1.0 / (h - prev)))
        if t * growth**step > st.hi:
            if step == 1:
                return h, tried
            step = 1
            if t * growth > st.hi:
                return h, tried
        prev, h = h, h + step


def _agree(a: float, b: float) -> bool:
    return abs(a - b) <= REL_TOL * max(1.0, abs(a), abs(b))


# ------------------------------------------------------------------ suite parts
def compare(label: str, source: str, bp: Any, pp: plain_dp.PlainPOMDP, st: Settings,
            log: Callable[[str], None] = print) -> dict[str, Any]:
    """Choose the horizon, then time beliefplan and the plain DP side by side at it.

    Parameters
    ----------
    label, source : str
        Problem name and where it comes from (for the table).
    bp : beliefplan problem
    pp : plain_dp.PlainPOMDP
        The same problem for the plain DP.
    st : Settings
    log : callable, optional

    Returns
    -------
    dict
        Every figure of the table row, and the horizons tried.
    """
    h, tried = choose_horizon(pp, st)
    log(f"[dp] {label}: horizon {h} (plain DP {tried[h]:.3f} s)")
    t = interleaved({"plain": lambda: plain_dp.solve(pp, h),
                     "beliefplan": lambda: beliefplan.plan(bp, horizon=h)},
                    repeats=st.repeats, caps={"beliefplan": st.cap})
    tp, tb = t["plain"], t["beliefplan"]
    assert tp is not None
    d: dict[str, Any] = {"problem": label, "source": source, "S": pp.shape[0], "A": pp.shape[1],
                         "Z": pp.shape[2], "horizon": h, "rewards": pp.rewards,
                         "plain_value": tp.result.value, "plain_cost": tp.result.cost,
                         "plain_nodes": tp.result.nodes, "plain": tp.as_dict(),
                         "horizons_tried_s": tried, "cap_s": st.cap}
    if tb is None:
        d.update({"beliefplan_value": None, "agree": None, "beliefplan_nodes": None,
                  "beliefplan": None, "timeout": True, "ratio": None})
        log(f"[dp] {label}: beliefplan timed out (> {st.cap:g} s)")
        return d
    plan = tb.result
    d.update({
        "beliefplan_value": -plan.expected_cost if pp.rewards else plan.expected_cost,
        "beliefplan_cost": plan.expected_cost,
        "agree": _agree(plan.expected_cost, tp.result.cost),
        "beliefplan_nodes": plan.stats.nodes_expanded, "beliefplan_stats": plan.stats.as_dict(),
        "beliefplan": tb.as_dict(), "timeout": False, "ratio": paired_ratio(tp, tb),
    })
    log(f"[dp] {label}: plain {tp.median:.4f} s, beliefplan {tb.median:.4f} s, "
        f"agree {d['agree']}")
    return d


def pomdp_py_part(st: Settings, log: Callable[[str], None] = print) -> dict[str, Any]:
    """Tiger with resets at ``st.pomdp_py_horizon``: pomdp_py.value, beliefplan and the plain DP.

    Parameters
    ----------
    st : Settings
    log : callable, optional

    Returns
    -------
    dict
        ``{"skipped": reason}`` when pomdp-py is not installed.
    """
    try:
        pp_tiger = tiger_model()
    except ImportError as exc:
        return {"skipped": f"pomdp-py is not installed ({exc}); `pip install -e .[peers]`"}
    h = st.pomdp_py_horizon
    problem = beliefplan.make("tiger-reset")
    plain = plain_reader.read(TIGER_FILE)

    def pp_value() -> float:
        return float(pp_tiger.value(pp_tiger.belief(), h))

    t = interleaved({"pomdp-py": pp_value, "beliefplan": lambda: beliefplan.plan(problem, horizon=h),
                     "plain": lambda: plain_dp.solve(plain, h)}, repeats=st.pomdp_py_repeats)
    tpp, tbp, tpl = t["pomdp-py"], t["beliefplan"], t["plain"]
    assert tpp is not None and tbp is not None and tpl is not None
    v_bp = float(tbp.result.expected_reward)
    out = {"horizon": h, "pomdp_py_value": tpp.result, "beliefplan_value": v_bp,
           "plain_value": tpl.result.value,
           "agree": _agree(tpp.result, v_bp) and _agree(tpl.result.value, v_bp),
           "pomdp_py": tpp.as_dict(), "beliefplan": tbp.as_dict(), "plain": tpl.as_dict(),
           "ratio_pomdp_py": paired_ratio(tpp, tbp), "ratio_plain": paired_ratio(tpl, tbp)}
    log(f"[dp] tiger-reset h={h}: pomdp-py {tpp.median:.3f} s, beliefplan {tbp.median:.4f} s, "
        f"plain DP {tpl.median:.4f} s")
    return out


def _spread(t: dict[str, Any]) -> str:
    return f"{t['min_s']:.3g}-{t['max_s']:.3g} (n={len(t['samples_s'])})"


def run(ctx: Context) -> dict[str, Any]:
    """Run the suite under ``ctx.profile`` (see :data:`SETTINGS`); returns tables, notes and data."""
    st = SETTINGS.get(ctx.profile.name, SETTINGS["quick"])
    problems: list[tuple[str, str, Callable[[], tuple[Any, plain_dp.PlainPOMDP]]]] = []
    for f in st.files:
        problems.append((f, f"benchmarks/data/cassandra/{f}", functools.partial(file_problem, f)))
    for n_s, n_a, n_z, seed in st.random:
        problems.append((f"random S={n_s} A={n_a} Z={n_z}", f"seed {seed}",
                         functools.partial(random_problem, n_s, n_a, n_z, seed)))
    data, failed = [], []
    for label, source, build in problems:
        try:
            bp, pp = build()
        except Exception as exc:  # a file one reader cannot read is reported, not fatal
            failed.append(f"{label}: {type(exc).__name__}: {exc}")
            ctx.log(f"[dp] {label}: cannot build: {exc}")
            continue
        data.append(compare(label, source, bp, pp, st, log=ctx.log))

    rows = []
    for d in data:
        bp_t = d["beliefplan"]
        rows.append([d["problem"], d["S"], d["A"], d["Z"], d["horizon"],
                     d["beliefplan_value"] if not d["timeout"] else "timeout", d["plain_value"],
                     d["agree"], d["beliefplan_nodes"], d["plain_nodes"],
                     bp_t["median_s"] if bp_t else f"> {d['cap_s']:g}", d["plain"]["median_s"],
                     d["ratio"][0] if d["ratio"] else f"< {d['plain']['median_s'] / d['cap_s']:.3g}",
                     f"{d['ratio'][1]:.3g}-{d['ratio'][2]:.3g}" if d["ratio"] else "—"])
    table = {
        "title": "beliefplan.plan vs a plain numpy belief-tree DP at the same horizon",
        "columns": ["problem", "S", "A", "Z", "h", "beliefplan value", "plain DP value", "agree",
                    "beliefplan nodes", "plain DP nodes", "beliefplan s", "plain DP s",
                    "ratio plain / beliefplan", "ratio spread"],
        "rows": rows,
        "note": ("Values are rewards for `values: reward` files and costs otherwise (random problems: "
                 f"costs). Medians of {st.repeats} interleaved repeats after a warm-up; a ratio above 1 "
                 "means beliefplan is faster. Nodes: beliefplan's `stats.nodes_expanded`, the plain DP's "
                 "memo size (distinct belief and steps-left pairs)."),
    }
    tables = [table]
    notes = []
    timeouts = [d["problem"] for d in data if d["timeout"]]
    bad = [d["problem"] for d in data if d["agree"] is False]
    notes.append("beliefplan and the plain DP agree (to 1e-9 relative) on every problem."
                 if not bad else f"**Values disagree** on: {', '.join(bad)}.")
    if timeouts:
        notes.append(f"beliefplan timed out (> {st.cap:g} s per call) on: {', '.join(timeouts)}.")
    done = [d for d in data if d["ratio"]]
    if done:
        slower = [d["problem"] for d in done if d["ratio"][0] < 1.0]
        notes.append(
            f"Ratio plain / beliefplan: {min(d['ratio'][0] for d in done):.3g} to "
            f"{max(d['ratio'][0] for d in done):.3g}; beliefplan is slower than the plain DP on "
            f"{len(slower) + len(timeouts)} of {len(data)} problems"
            + (f" ({', '.join(slower + timeouts)})." if slower or timeouts else "."))
    if failed:
        notes.append("Could not build: " + "; ".join(failed))

    peer = pomdp_py_part(st, log=ctx.log)
    if "skipped" in peer:
        notes.append(f"pomdp-py comparison skipped: {peer['skipped']}")
    else:
        tables.append({
            "title": f"Tiger with resets at h = {peer['horizon']}: pomdp_py.value vs beliefplan.plan "
                     "(and the plain DP on tiger.95.POMDP)",
            "columns": ["h", "beliefplan value", "pomdp-py value", "plain DP value", "agree",
                        "beliefplan s", "pomdp-py s", "pomdp-py spread", "plain DP s",
                        "ratio pomdp-py / beliefplan", "ratio spread", "ratio plain / beliefplan"],
            "rows": [[peer["horizon"], peer["beliefplan_value"], peer["pomdp_py_value"],
                      peer["plain_value"], peer["agree"], peer["beliefplan"]["median_s"],
                      peer["pomdp_py"]["median_s"], _spread(peer["pomdp_py"]), peer["plain"]["median_s"],
                      peer["ratio_pomdp_py"][0],
                      f"{peer['ratio_pomdp_py'][1]:.3g}-{peer['ratio_pomdp_py'][2]:.3g}",
                      peer["ratio_plain"][0]]],
            "note": f"Medians of {st.pomdp_py_repeats} interleaved repeats after a warm-up.",
        })
        notes.append(f"Tiger with resets, h = {peer['horizon']}: beliefplan is "
                     f"**{peer['ratio_pomdp_py'][0]:.3g}x** faster than `pomdp_py.value` "
                     f"(spread {peer['ratio_pomdp_py'][1]:.3g}-{peer['ratio_pomdp_py'][2]:.3g}x); "
                     f"values {'agree' if peer['agree'] else '**disagree**'}.")
    return {"tables": tables, "notes": notes,
            "data": {"problems": data, "pomdp_py": peer, "failed": failed,
                     "settings": asdict(st), "rel_tol": REL_TOL,
                     "median_ratio": statistics.median(d["ratio"][0] for d in done) if done else math.nan}}
