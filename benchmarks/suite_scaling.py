"""Scaling: how time and nodes grow with the horizon and with the number of viewpoints.

* Horizon: tiger-reset with the default planner (memoized) over the profile's
  horizons, and the exhaustive DP while it fits; corridor with the default
  planner.  Fits: a power law ``t ~ h^k`` and a growth factor per step.
* Viewpoints: the grid spacing halved twice on corridor and light-dark (the
  default planner: memoization, hill-climbing, branch-and-bound), with a
  power-law fit of time and nodes against the number of viewpoints.
"""

from __future__ import annotations

import functools
from typing import Any

import beliefplan
from benchmarks.fitting import fit_exponential, fit_power
from benchmarks.suite_variants import EXHAUSTIVE, make_domain
from benchmarks.suites import Context
from benchmarks.timing import measure

NAME = "scaling"
TITLE = "Scaling with the horizon and the number of viewpoints"


def _series(ctx: Context, problem: beliefplan.Problem, horizons: Any, kw: dict[str, Any],
            label: str) -> dict[str, Any]:
    xs: list[float] = []
    ts: list[float] = []
    ns: list[float] = []
    for h in horizons:
        # the next call grows at least 4x: stop once the last one used up the budget
        if ts and ts[-1] > ctx.profile.exhaustive_budget * (1 if kw else 4):
            break
        tm = measure({"p": functools.partial(beliefplan.plan, problem, horizon=h, **kw)},
                     repeats=ctx.profile.repeats, slow_seconds=ctx.profile.slow_seconds,
                     memory=False)["p"]
        xs.append(h)
        ts.append(tm.median)
        ns.append(tm.result.stats.nodes_expanded)
        ctx.log(f"[scaling] {label} h={h}: {tm.median:.4g} s, {ns[-1]} nodes")
    return {"label": label, "x": xs, "seconds": ts, "nodes": ns,
            "fit_time_power": fit_power(xs, ts), "fit_nodes_power": fit_power(xs, ns),
            "fit_time_growth": fit_exponential(xs, ts), "fit_nodes_growth": fit_exponential(xs, ns)}


def run(ctx: Context) -> dict[str, Any]:
    prof = ctx.profile
    series = []
    tr = beliefplan.make("tiger-reset")
    series.append(_series(ctx, tr, prof.scaling_horizons, {}, "tiger-reset, default planner"))
    series.append(_series(ctx, tr, range(1, prof.max_horizon + 1), EXHAUSTIVE, "tiger-reset, exhaustive"))
    cor = make_domain("corridor")
    if cor is not None:
        series.append(_series(ctx, cor, [h for h in (1, 2, 3, 4, 5, 6) if h <= prof.max_horizon], {},
                              "corridor, default planner"))
    rows = []
    for s in series:
        rows.append([s["label"], f"{s['x'][0]}-{s['x'][-1]}", s["seconds"][-1], s["nodes"][-1],
                     s["fit_time_power"]["exponent"], s["fit_nodes_power"]["exponent"],
                     s["fit_time_growth"]["growth"], s["fit_nodes_growth"]["growth"],
                     s["fit_time_power"]["r2"], s["fit_time_growth"]["r2"]])
    h_table = {"title": "Growth with the horizon",
               "columns": ["series", "horizons", "s at largest", "nodes at largest",
                           "time exponent k (t~h^k)",
                           "nodes exponent", "time growth per step", "nodes growth per step",
                           "R² power", "R² exponential"],
               "rows": rows}

    # viewpoints: grid spacing halved twice
    vrows, vseries = [], []
    configs = [("corridor", 0.5, 2), ("light-dark", 1.0, 2 if prof.name != "tiny" else 1)]
    for dom, base, h in configs:
        if make_domain(dom) is None:
            continue
        xs, ts, ns = [], [], []
        for k in range(prof.scaling_halvings + 1):
            sp = base / 2**k
            p = beliefplan.make(dom, spacing=sp)
            nv = len(list(p.actions(p.initial_belief, p.initial_pose)))
            tm = measure({"p": functools.partial(beliefplan.plan, p, horizon=h)}, repeats=prof.repeats,
                         slow_seconds=prof.slow_seconds, memory=False)["p"]
            xs.append(nv)
            ts.append(tm.median)
            ns.append(tm.result.stats.actions_evaluated)
            vrows.append([dom, h, sp, nv, tm.median, tm.result.stats.nodes_expanded,
                          tm.result.stats.actions_evaluated, tm.result.expected_cost])
            ctx.log(f"[scaling] {dom} spacing {sp:g}: {nv} viewpoints, {tm.median:.4g} s")
        ft, fn = fit_power(xs, ts), fit_power(xs, ns)
        vrows.append([dom, h, "fit", "t ~ n^k", f"k = {ft['exponent']:.2f}", "",
                      f"k = {fn['exponent']:.2f}", ""])
        vseries.append({"label": dom, "x": xs, "y": ts})
    v_table = {"title": "Growth with the number of candidate viewpoints (default planner)",
               "columns": ["domain", "horizon", "spacing", "viewpoints", "seconds", "nodes",
                           "actions evaluated", "expected cost"],
               "rows": vrows}
    plots = [
        {"id": "horizon", "title": "Seconds per plan against the horizon", "xlabel": "horizon",
         "ylabel": "seconds", "logx": True, "logy": True,
         "series": [{"label": s["label"], "x": s["x"], "y": s["seconds"]} for s in series]},
        {"id": "viewpoints", "title": "Seconds per plan against the number of viewpoints",
         "xlabel": "viewpoints", "ylabel": "seconds", "logx": True, "logy": True, "series": vseries},
    ]
    return {"tables": [h_table, v_table], "plots": plots,
            "notes": ["With memoization tiger-reset grows polynomially in the horizon (the distinct "
                      "beliefs after k listens number O(k)); without it the tree grows by a constant "
                      "factor per step."],
            "data": {"horizon": series, "viewpoints": vrows}}
