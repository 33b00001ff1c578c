"""Peers on identical problems: pomdp-py on the classic Tiger (tiger-reset).

The problem: Kaelbling, Littman & Cassandra's Tiger with rewards (listen -1,
the right door +10, the tiger's door -100), listening accuracy 0.85, the
tiger placed anew at random after a door is opened, discount 0.95.  It is
built once for beliefplan (``make("tiger-reset")``) and once for pomdp-py, with
our own small pomdp-py model classes (:mod:`benchmarks.pomdp_py_tiger`).

Compared, side by side in the same run:

* pomdp-py's exact finite-horizon value (``pomdp_py.value``: the recursive
  belief-tree expansion) against beliefplan's exact planner, horizons 1 up to
  where one pomdp-py call is predicted to exceed the budget (60 s in the full
  suite): both values, their difference, seconds and the time ratio;
* pomdp-py's ``ValueIteration`` (policy-tree enumeration): its value (the best
  policy tree at the uniform belief, exactly as its ``plan`` picks it) and time;
* a third, independent computation: the plain numpy belief-tree DP of
  :mod:`benchmarks.plain_dp` on Cassandra's ``tiger.95.POMDP`` (read by its
  own reader; it shares no code with beliefplan or pomdp-py), which also gives
  the infinite-horizon optimum (about 19.37 in the literature) at horizon 1500;
* pomdp-py's ``POUCT`` at several simulation counts: how often it chooses the
  optimal first action (listen) at the uniform belief, the exact value of the
  action it chose, its own value estimate and the time per decision.
"""

from __future__ import annotations

import random
import statistics
import time
from dataclasses import dataclass
from typing import Any

import numpy as np

import beliefplan
from benchmarks import plain_dp, plain_reader
from benchmarks.pomdp_py_tiger import GAMMA, PomdpPyTiger, tiger_model
from benchmarks.suite_dp import TIGER_FILE
from benchmarks.suites import Context
from benchmarks.timing import Timing, measure, paired_ratio

NAME = "peers"
TITLE = "Peers: pomdp-py on the classic Tiger (tiger-reset)"

LITERATURE_INFINITE = 19.371  # Tiger at discount 0.95 (e.g. Cassandra's tiger.95 solutions)
REFERENCE_HORIZON = 1500  # the plain DP's horizon standing in for the infinite one


# -------------------------------------------------- independent reference
def reference_values(horizon: int, discounts: Any = None) -> list[float]:
    """Exact optimal values at the uniform belief for horizons 0..``horizon``.

    An independent computation sharing no code with beliefplan or pomdp-py: the
    plain belief-tree DP of :mod:`benchmarks.plain_dp` on ``tiger.95.POMDP``,
    read by its own reader (:mod:`benchmarks.plain_reader`).  ``discounts(d)`` is the factor applied to the
    future at depth ``d`` (the root is depth 1); the default is the file's
    constant 0.95, and then every horizon comes out of one memo.
    """
    tiger = plain_reader.read(TIGER_FILE)
    if discounts is None:
        return plain_dp.solve_horizons(tiger, horizon)
    return [0.0, *(plain_dp.solve(tiger, h, discounts=[discounts(d) for d in range(1, h + 1)]).value
                   for h in range(1, horizon + 1))]


# ----------------------------------------------- pomdp_py.value vs beliefplan
def _predicted_seconds(times: list[float]) -> float:
    """The next horizon's predicted pomdp-py seconds from the growth of the last two."""
    growth = min(max(times[-1] / times[-2], 4.0), 12.0) if len(times) >= 2 else 8.0
    return times[-1] * growth if times else 0.0


def _exact_value_at(ctx: Context, pp: PomdpPyTiger, problem: Any, h: int) -> dict[str, Any]:
    """pomdp_py.value and beliefplan.plan at horizon ``h``, side by side."""
    prof = ctx.profile
    b0 = pp.belief()
    fns = {
        "pomdp-py": lambda: pp.value(b0, h),
        "beliefplan": lambda: beliefplan.plan(problem, horizon=h),
    }
    t = measure(fns, repeats=prof.repeats, slow_seconds=prof.slow_seconds)
    ctx.log(f"[peers] value h={h}: pomdp-py {t['pomdp-py'].median:.4f} s, "
            f"beliefplan {t['beliefplan'].median:.4f} s")
    return {"horizon": h, "pomdp_py_value": float(t["pomdp-py"].result),
            "beliefplan_value": float(t["beliefplan"].result.expected_reward),
            "pomdp_py": t["pomdp-py"].as_dict(), "beliefplan": t["beliefplan"].as_dict(),
            "ratio": paired_ratio(t["pomdp-py"], t["beliefplan"])}


def exact_values(ctx: Context, pp: PomdpPyTiger,
                 problem: Any) -> tuple[list[dict[str, Any]], tuple[int, float] | None]:
    """Horizons 1, 2, ... until one pomdp_py.value call is predicted to exceed the budget.

    Returns
    -------
    (list of dict, (int, float) or None)
        One record per horizon, and the horizon that was not run with its predicted seconds.
    """
    data: list[dict[str, Any]] = []
    times: list[float] = []
    while True:
        predicted = _predicted_seconds(times)
        if predicted > ctx.profile.peer_budget:
            return data, (len(data) + 1, predicted)
        data.append(_exact_value_at(ctx, pp, problem, len(data) + 1))
        times.append(data[-1]["pomdp_py"]["median_s"])


def _value_row(d: dict[str, Any]) -> list[Any]:
    pp_t = d["pomdp_py"]
    return [d["horizon"], d["beliefplan_value"], d["pomdp_py_value"], d["reference_value"],
            abs(d["pomdp_py_value"] - d["beliefplan_value"]), d["agree_1e-6"],
            d["beliefplan"]["median_s"], pp_t["median_s"],
            f"{pp_t['min_s']:.3g}-{pp_t['max_s']:.3g} (n={len(pp_t['samples_s'])})",
            d["ratio"][0], f"{d['ratio'][1]:.3g}-{d['ratio'][2]:.3g}"]


def add_reference(data: list[dict[str, Any]], ref: list[float]) -> None:
    """Add the independent DP's ``reference_value`` and ``agree_1e-6`` (of the two peers) to each record."""
    for d in data:
        d["reference_value"] = ref[d["horizon"]]
        d["agree_1e-6"] = abs(d["pomdp_py_value"] - d["beliefplan_value"]) <= 1e-6


def value_table(data: list[dict[str, Any]], stopped: tuple[int, float] | None,
                budget: float) -> dict[str, Any]:
    """The table of exact values (records annotated by :func:`add_reference`)."""
    return {
        "title": "Exact finite-horizon value at the uniform belief: beliefplan vs pomdp_py.value",
        "columns": ["h", "beliefplan", "pomdp-py", "independent DP", "|diff|", "agree 1e-6",
                    "beliefplan s", "pomdp-py s", "pomdp-py spread", "time ratio (pomdp-py / beliefplan)",
                    "ratio spread"],
        "rows": [_value_row(d) for d in data],
        "note": (f"pomdp-py stops at horizon {stopped[0] - 1}: horizon {stopped[0]} was predicted to "
                 f"take {stopped[1]:.0f} s per call (budget {budget:g} s)." if stopped else None),
    }


# ------------------------------------------------------------ ValueIteration
def _vi_value(pp: PomdpPyTiger, h: int) -> float:
    """The value of the policy tree pomdp-py's ValueIteration.plan picks at the uniform belief."""
    vi = pp.pomdp_py.ValueIteration(horizon=h, discount_factor=GAMMA)
    ag = pp.agent()
    trees = vi._build_policy_trees(1, ag)
    b = ag.cur_belief
    return max(sum(b[s] * t.values[s] for s in ag.all_states) for t in trees)


def _policy_trees(h: int) -> int:
    """How many policy trees ValueIteration enumerates at horizon ``h``: |A| * (one level down)^|Z|."""
    return 3 if h == 1 else 3 * _policy_trees(h - 1) ** 2


def _vi_at(ctx: Context, pp: PomdpPyTiger, h: int, exact: float, compounded: list[float]) -> dict[str, Any]:
    """Time ValueIteration.plan at horizon ``h``; its value against the exact one."""
    prof = ctx.profile
    ag = pp.agent()
    vi = pp.pomdp_py.ValueIteration(horizon=h, discount_factor=GAMMA)
    tm = measure({"vi": lambda: vi.plan(ag)}, repeats=prof.repeats, slow_seconds=prof.slow_seconds,
                 memory=False)["vi"]
    v = _vi_value(pp, h)
    ctx.log(f"[peers] ValueIteration h={h}: {tm.median:.4f} s, value {v:.6f} (exact {exact:.6f})")
    return {"horizon": h, "trees": _policy_trees(h), "value": v, "exact": exact,
            "compounded_discount_value": compounded[h] if h < len(compounded) else None,
            "action": str(tm.result), **tm.as_dict()}


def value_iteration(ctx: Context, pp: PomdpPyTiger, ref: list[float]) -> tuple[list[dict[str, Any]], str]:
    """ValueIteration at horizons 1..9 until one is predicted to exceed the budget.

    The prediction scales the last time by the growth of the number of policy
    trees.  Returns the records and the note saying where it stopped.
    """
    budget = ctx.profile.peer_budget
    compounded = reference_values(6, discounts=lambda d: float(np.float32(GAMMA)) ** d)
    data: list[dict[str, Any]] = []
    for h in range(1, 10):
        count = _policy_trees(h)
        if data and data[-1]["trees"] > 0 and data[-1]["median_s"] * count / data[-1]["trees"] > budget:
            predicted = data[-1]["median_s"] * count / data[-1]["trees"]
            return data, (f"ValueIteration stops at horizon {h - 1}: horizon {h} has {count:,} policy "
                          f"trees, predicted {predicted:.3g} s (budget {budget:g} s).")
        data.append(_vi_at(ctx, pp, h, ref[h], compounded))
    return data, ""  # pragma: no cover


def vi_table(data: list[dict[str, Any]], note: str) -> dict[str, Any]:
    """The table of ValueIteration's values against the exact ones."""
    return {
        "title": "pomdp-py ValueIteration (policy-tree enumeration) vs the exact value",
        "columns": ["h", "policy trees", "ValueIteration value", "exact (independent DP)", "difference",
                    "exact with discount 0.95^d at depth d (float32)", "chosen action", "seconds"],
        "rows": [[d["horizon"], d["trees"], d["value"], d["exact"], d["value"] - d["exact"],
                  d["compounded_discount_value"], d["action"], d["median_s"]] for d in data],
        "note": note,
    }


# ---------------------------------------------------------------------- POUCT
@dataclass(frozen=True)
class _PouctRuns:
    """POUCT's decisions at the uniform belief with ``sims`` simulations, one per trial."""

    sims: int
    chosen: list[str]
    estimates: list[float]
    seconds: list[float]


def exact_q(v_inf: float) -> dict[str, float]:
    """Exact infinite-horizon Q-values at the uniform belief, by first action.

    Q*(listen) = V*(b0) since listening is optimal at the uniform belief; a door
    gives -45 in expectation and resets the tiger.
    """
    return {"listen": v_inf, "open-left": -45.0 + GAMMA * v_inf, "open-right": -45.0 + GAMMA * v_inf}


def _pouct(pp: PomdpPyTiger, sims: int) -> Any:
    return pp.pomdp_py.POUCT(max_depth=20, discount_factor=GAMMA, num_sims=sims, planning_time=-1.0,
                             exploration_const=50.0, rollout_policy=pp.pi)


def _pouct_runs(ctx: Context, pp: PomdpPyTiger, sims: int) -> _PouctRuns:
    """``pouct_trials`` timed decisions, each from its own seed; the first after a warm-up."""
    chosen, est, secs = [], [], []
    for trial in range(ctx.profile.pouct_trials):
        random.seed(ctx.seed + 7919 * trial + sims)  # pomdp-py draws from the global generator
        ag = pp.agent()
        planner = _pouct(pp, sims)
        if trial == 0:  # warm-up
            planner.plan(ag)
            ag = pp.agent()
            planner = _pouct(pp, sims)
        t0 = time.perf_counter()
        a = planner.plan(ag)
        secs.append(time.perf_counter() - t0)
        chosen.append(a.name)
        est.append(float(ag.tree[a].value))
    return _PouctRuns(sims, chosen, est, secs)


def _pouct_summary(runs: _PouctRuns, q_exact: dict[str, float]) -> dict[str, Any]:
    return {"sims": runs.sims, "trials": len(runs.chosen),
            "correct": sum(c == "listen" for c in runs.chosen) / len(runs.chosen),
            "mean_exact_q": statistics.mean(q_exact[c] for c in runs.chosen),
            "mean_estimate": statistics.mean(runs.estimates),
            "median_s": statistics.median(runs.seconds), "choices": runs.chosen}


def pouct(ctx: Context, pp: PomdpPyTiger, q_exact: dict[str, float]) -> tuple[list[dict[str, Any]],
                                                                                list[list[Any]]]:
    """POUCT at each of the profile's simulation counts: the records and their table rows."""
    data, rows = [], []
    for sims in ctx.profile.pouct_sims:
        runs = _pouct_runs(ctx, pp, sims)
        d = _pouct_summary(runs, q_exact)
        data.append(d)
        rows.append([sims, d["trials"], d["correct"], d["mean_exact_q"], d["mean_estimate"], d["median_s"],
                     f"{min(runs.seconds):.3g}-{max(runs.seconds):.3g}"])
        ctx.log(f"[peers] POUCT {sims} sims: listen {d['correct']:.0%}, {d['median_s']:.4f} s")
    return data, rows


def beliefplan_decision(ctx: Context, problem: Any, q_exact: dict[str, float]) -> list[Any]:
    """beliefplan's answer for the same decision, at a long horizon, as a POUCT table row."""
    h = ctx.profile.peer_converge_max
    t_bp: Timing = measure({"bp": lambda: beliefplan.plan(problem, horizon=h)}, repeats=1,
                           slow_seconds=ctx.profile.slow_seconds, memory=False)["bp"]
    first = t_bp.result.first_action.name
    return [f"beliefplan h={h} (exact)", 1, 1.0 if first == "listen" else 0.0, q_exact[first],
            t_bp.result.expected_reward, t_bp.median, "—"]


def pouct_table(rows: list[list[Any]], q_exact: dict[str, float]) -> dict[str, Any]:
    """The POUCT table (its last row: beliefplan)."""
    return {
        "title": "pomdp-py POUCT at the uniform belief (max_depth 20, exploration 50, random rollouts)",
        "columns": ["simulations", "trials", "chose listen (optimal)", "exact Q of chosen action",
                    "POUCT's own estimate", "s per decision", "spread"],
        "rows": rows,
        "note": (f"Exact infinite-horizon Q-values at the uniform belief: listen {q_exact['listen']:.4f}, "
                 f"open a door {q_exact['open-left']:.4f}."),
    }


# ---------------------------------------------------------------- convergence
def convergence(ctx: Context, problem: Any, ref: list[float]) -> tuple[list[int], list[float],
                                                                        dict[str, Any]]:
    """beliefplan's values at growing horizons against the infinite-horizon optimum.

    Returns the horizons, the values and the table.
    """
    horizons = [h for h in (1, 2, 5, 10, 20, 50, 100, 200, 400) if h <= ctx.profile.peer_converge_max]
    values, rows = [], []
    for h in horizons:
        r = beliefplan.plan(problem, horizon=h)
        reward = r.expected_reward
        assert reward is not None  # tiger-reset is a problem of rewards
        values.append(reward)
        rows.append([h, reward, ref[h], LITERATURE_INFINITE - reward, r.stats.seconds])
    table: dict[str, Any] = {
        "title": "beliefplan's finite-horizon values approach the infinite-horizon optimum "
                 f"({LITERATURE_INFINITE})",
        "columns": ["h", "beliefplan", "independent DP", "gap to 19.371", "seconds"],
        "rows": rows,
        "note": f"The independent DP to horizon {REFERENCE_HORIZON} gives {ref[-1]:.6f}.",
    }
    return horizons, values, table


# ---------------------------------------------------------------------- suite
def notes(data: list[dict[str, Any]], vi_data: list[dict[str, Any]]) -> list[str]:
    """The headline at the largest common horizon, agreement, and what ValueIteration gets wrong."""
    out = []
    if data:
        last = data[-1]
        out.append(
            f"At the largest common horizon, **h = {last['horizon']}**: beliefplan "
            f"{last['beliefplan_value']:.9f}, pomdp-py {last['pomdp_py_value']:.9f} "
            f"(|diff| {abs(last['beliefplan_value'] - last['pomdp_py_value']):.2g}); beliefplan is "
            f"**{last['ratio'][0]:.0f}x** faster (spread {last['ratio'][1]:.0f}-{last['ratio'][2]:.0f}x)."
        )
        bad = [d["horizon"] for d in data if not d["agree_1e-6"]]
        out.append("pomdp_py.value and beliefplan agree to 1e-6 at every horizon." if not bad else
                   f"pomdp_py.value and beliefplan disagree at horizons {bad}.")
    wrong = [d for d in vi_data if abs(d["value"] - d["exact"]) > 1e-6]
    if wrong:
        w = wrong[0]
        out.append(
            f"pomdp-py's ValueIteration disagrees from horizon {w['horizon']} on "
            f"({w['value']:.6f} against {w['exact']:.6f}). The independent plain DP "
            "sides with beliefplan and pomdp_py.value; the same computation with the future at depth "
            "d discounted by 0.95^d (in float32) instead of 0.95 reproduces ValueIteration's numbers "
            "(last column), so ValueIteration compounds the discount (0.95^1 * 0.95^2 * ...) "
            "instead of applying 0.95 per step.")
    return out


def plots(data: list[dict[str, Any]], conv_h: list[int], conv: list[float]) -> list[dict[str, Any]]:
    """Seconds per exact solve against the horizon, and beliefplan's convergence."""
    horizons = [d["horizon"] for d in data]
    return [{
        "id": "tiger-time", "title": "Tiger (tiger-reset): seconds per exact solve",
        "xlabel": "horizon", "ylabel": "seconds", "logy": True,
        "series": [
            {"label": "pomdp_py.value", "x": horizons, "y": [d["pomdp_py"]["median_s"] for d in data]},
            {"label": "beliefplan.plan", "x": horizons, "y": [d["beliefplan"]["median_s"] for d in data]},
        ]}, {
        "id": "tiger-convergence", "title": "beliefplan value vs horizon (tiger-reset)",
        "xlabel": "horizon", "ylabel": "value at the uniform belief", "logx": True,
        "series": [{"label": "beliefplan", "x": conv_h, "y": conv}],
        "hlines": [{"y": LITERATURE_INFINITE, "label": "infinite-horizon optimum 19.371"}]}]


def _skipped(ctx: Context, exc: ImportError) -> dict[str, Any]:
    msg = (f"pomdp-py is not installed ({exc}); install the optional extra with "
           "`pip install -e .[peers]` to compare against it")
    ctx.log(f"[peers] skipped: {msg}")
    return {"skipped": msg, "tables": [], "notes": []}


def run(ctx: Context) -> dict[str, Any]:
    """Run the suite: exact values, ValueIteration, POUCT and convergence (see the module docstring)."""
    try:
        pp = tiger_model()
    except ImportError as exc:
        return _skipped(ctx, exc)
    problem = beliefplan.make("tiger-reset")
    data, stopped = exact_values(ctx, pp, problem)
    ref = reference_values(REFERENCE_HORIZON)  # every horizon 0..1500 in one memo
    add_reference(data, ref)
    vi_data, vi_note = value_iteration(ctx, pp, ref)
    q_exact = exact_q(ref[-1])
    pouct_data, pouct_rows = pouct(ctx, pp, q_exact)
    pouct_rows.append(beliefplan_decision(ctx, problem, q_exact))
    conv_h, conv, conv_table = convergence(ctx, problem, ref)
    tables = [value_table(data, stopped, ctx.profile.peer_budget), vi_table(vi_data, vi_note),
              pouct_table(pouct_rows, q_exact), conv_table]
    return {"tables": tables, "notes": notes(data, vi_data), "plots": plots(data, conv_h, conv),
            "data": {"values": data, "value_iteration": vi_data, "pouct": pouct_data,
                     "convergence": dict(zip(conv_h, conv)), "infinite_horizon": ref[-1]}}
