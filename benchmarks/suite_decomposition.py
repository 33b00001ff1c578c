"""The decomposed planner against the exact one and the baselines, on gap fields (issue 22).

Every method runs on the same sampled worlds in one run: for each instance,
world ``e`` is the first draw of ``numpy.random.default_rng([instance seed,
e])`` (``beliefplan.simulate`` with that seed and one episode), so the
decomposed plan, OMT, the pessimistic and the monolithic plans and the
hindsight value all meet the same gaps, widths and measurement noise.

* **Exactness**: fields the monolithic planner solves (1 to 4 uncertain
  gaps): series, where the decomposition must equal the optimum to 1e-9, and
  parallel and Delaunay fields, where it must be within 1 % and inside its
  bound; the planned costs of both, side by side.
* **Quality**: series, parallel and Delaunay layouts of 20, 50 and 100 nodes
  (Delaunay: the recipe of Aksakalli et al. 2016): the expected cost of every
  method with its 95 % interval, its cost relative to the hindsight value
  (the mean of per-world ratios, with its interval), planning time per
  decision, and the decomposed plan's peak memory.
* **Scale**: Delaunay fields of 100 nodes and 25 uncertain gaps: the first
  decision, the later ones, the peak memory; and where the monolithic planner
  stops (a time budget per field of growing size).

Times are wall-clock ``time.perf_counter`` of each decision as the plan made
it (``plan.stats.decision_seconds``); peak memory is :mod:`tracemalloc`'s, in
a separate run of one instance (planning and its episodes).
"""

from __future__ import annotations

import math
import resource
import statistics
import time
import tracemalloc
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, cast

import numpy as np

import beliefplan
from beliefplan.decompose import DecomposeStats, Factors, baselines
from beliefplan.plans.nodes import LeafNode
from benchmarks.suites import Context

if TYPE_CHECKING:
    from domains.gap_field.problem import GapFieldProblem

NAME = "decomposition"
TITLE = "Planning by decomposition on gap fields (issue 22)"

LAYOUTS = ("series", "parallel", "delaunay")


@dataclass(frozen=True)
class Settings:
    """How hard the suite works under a profile."""

    sizes: tuple[int, ...]
    instances: int
    worlds: int
    exact_seeds: int  # fields per (layout, gaps) of the exactness set
    exact_gaps: tuple[int, ...]
    scale_instances: int
    scale_worlds: int
    mono_budget: float  # seconds the monolithic planner gets per field
    mono_gaps: tuple[int, ...]
    mono_nodes: tuple[int, ...] = ()  # Delaunay recipe fields of the stop table


SETTINGS = {
    "tiny": Settings(sizes=(20,), instances=1, worlds=4, exact_seeds=1, exact_gaps=(1, 2), scale_instances=0,
                     scale_worlds=0, mono_budget=2.0, mono_gaps=(1, 2), mono_nodes=(8,)),
    "quick": Settings(sizes=(20, 50), instances=2, worlds=20, exact_seeds=2, exact_gaps=(1, 2, 3),
                      scale_instances=1, scale_worlds=5, mono_budget=5.0, mono_gaps=(1, 2, 3),
                      mono_nodes=(10, 14)),
    "full": Settings(sizes=(20, 50, 100), instances=8, worlds=60, exact_seeds=6, exact_gaps=(1, 2, 3, 4),
                     scale_instances=5, scale_worlds=20, mono_budget=120.0, mono_gaps=(1, 2, 3, 4, 5, 6),
                     mono_nodes=(10, 14, 20, 30)),
}


def field_params(layout: str, nodes: int, seed: int) -> dict[str, Any]:
    """The quality set's field: series of rooms, parallel corridors, or the Delaunay recipe."""
    if layout == "series":
        return {"layout": "series", "nodes": nodes, "gaps": max(1, (nodes - 1) // 8), "seed": seed}
    if layout == "parallel":
        return {"layout": "parallel", "nodes": nodes, "gaps": {20: 3, 50: 6}.get(nodes, nodes // 10),
                "seed": seed}
    return {"layout": "delaunay", "nodes": nodes, "seed": seed}


def _field(**params: Any) -> GapFieldProblem:
    """``beliefplan.make("gap-field", **params)``, typed as the field the registry builds."""
    return cast("GapFieldProblem", beliefplan.make("gap-field", **params))


def _decomposed_stats(plan: beliefplan.Plan) -> DecomposeStats:
    """The statistics of a plan of ``beliefplan.plan(..., decompose=True)``."""
    assert isinstance(plan.stats, DecomposeStats)
    return plan.stats


def _joint_limit(problem: GapFieldProblem) -> int:
    """The most live gaps the joint (monolithic) search accepts on ``problem``, as its factors declare."""
    factors = problem.capability(Factors)
    assert factors is not None and factors.joint_limit is not None
    return factors.joint_limit


def exact_params(layout: str, gaps: int, seed: int) -> dict[str, Any]:
    """The exactness set's field: small enough for the monolithic planner."""
    nodes = {"series": 3 * gaps + 1 + 2, "parallel": 2 * gaps + 3 + 3, "delaunay": 20}[layout]
    return {"layout": layout, "nodes": nodes, "gaps": gaps, "seed": seed, "viewpoints": 2}


def exact_fields(layout: str, gaps: int, count: int,
                 budget: float) -> list[tuple[GapFieldProblem, beliefplan.Plan, float]]:
    """``count`` fields of the exactness set with the monolithic plan and its time.

    Seeds from 1000 on, every 17th; a Delaunay field whose optimal plan decides at once
    (the detour or a pass: its gaps do not matter) is passed over, up to 200 seeds, so that
    the comparison is on fields where looking pays.
    """
    out: list[tuple[GapFieldProblem, beliefplan.Plan, float]] = []
    for k in range(200 if layout == "delaunay" else count):
        if len(out) >= count:
            break
        params = exact_params(layout, gaps, 1000 + 17 * k)
        try:
            p = _field(**params)
        except beliefplan.InvalidProblem:
            continue
        t0 = time.perf_counter()
        mono = beliefplan.plan(p, horizon=p.default_horizon, time_budget=budget)
        tm = time.perf_counter() - t0
        if mono.stats.budget_exhausted:
            continue  # not solved: no optimum to compare with
        if layout == "delaunay" and isinstance(mono.root, LeafNode):
            continue
        out.append((p, mono, tm))
    return out


def _ci(values: list[float]) -> tuple[float, float, float]:
    a = np.asarray(values, dtype=float)
    mean = float(a.mean())
    se = float(a.std(ddof=1) / math.sqrt(a.size)) if a.size > 1 else math.inf
    return mean, mean - 1.96 * se, mean + 1.96 * se


def _episodes(problem: Any, plan: Any, seed: int, worlds: int) -> list[float]:
    return [float(beliefplan.simulate(problem, plan, episodes=1, seed=[seed, e]).costs[0])
            for e in range(worlds)]


def _hindsight(problem: Any, seed: int, worlds: int) -> list[float]:
    sim = problem.capability(beliefplan.Simulator)
    ws = [sim.sample_world(np.random.default_rng([seed, e])) for e in range(worlds)]
    return baselines.hindsight(problem, episodes=worlds, worlds=ws).costs.tolist()


def _exactness(ctx: Context, s: Settings) -> tuple[dict[str, Any], list[dict[str, Any]]]:
    rows, data = [], []
    for layout in LAYOUTS:
        for gaps in s.exact_gaps:
            for p, mono, tm in exact_fields(layout, gaps, s.exact_seeds, s.mono_budget):
                params = {"seed": p.params.seed}
                t0 = time.perf_counter()
                dec = beliefplan.plan(p, horizon=p.default_horizon, decompose=True)
                td = time.perf_counter() - t0
                opt, got = mono.expected_cost, dec.expected_cost
                rel = got / opt - 1.0
                inside = abs(got - opt) <= dec.bound + 1e-9 * max(1.0, opt)
                d: dict[str, Any] = {
                    "layout": layout, "gaps": gaps, "live": len(p.initial_belief.live),
                    "seed": params["seed"],
                    "monolithic": opt, "decomposed": got, "difference": got - opt, "relative": rel,
                    "bound": dec.bound, "inside": inside, "series": _decomposed_stats(dec).series,
                    "monolithic_s": tm, "decomposed_s": td}
                data.append(d)
                ctx.log(f"[{NAME}] exact {layout} {gaps} gaps seed {params['seed']}: {opt:.6f} vs {got:.6f} "
                        f"({tm:.2f} s / {td:.3f} s)")
    for layout in LAYOUTS:
        mine = [d for d in data if d["layout"] == layout]
        if not mine:
            continue
        rows.append([layout, len(mine), max(d["live"] for d in mine), max(abs(d["difference"]) for d in mine),
                     100 * max(d["relative"] for d in mine), all(d["inside"] for d in mine),
                     max(d["bound"] for d in mine), statistics.median(d["monolithic_s"] for d in mine),
                     statistics.median(d["decomposed_s"] for d in mine)])
    table = {"title": "Exactness: decomposed against the monolithic optimum, on the fields the latter solves",
             "columns": ["layout", "fields", "most live gaps", "largest |difference|", "largest excess %",
                         "inside the bound", "largest bound", "monolithic s (median)",
                         "decomposed s (median)"],
             "rows": rows,
             "note": "Series: the decomposition is exact (bound 0); elsewhere the bound is the decomposed "
                     "value less the hindsight lower bound. Delaunay fields whose optimal plan decides at "
                     "once (its gaps do not matter) are passed over."}
    return table, data


def _peak_kib(fn: Any) -> float:
    tracemalloc.start()
    try:
        fn()
        return tracemalloc.get_traced_memory()[1] / 1024.0
    finally:
        tracemalloc.stop()


def _quality(ctx: Context, s: Settings) -> tuple[dict[str, Any], list[dict[str, Any]], list[dict[str, Any]]]:
    rows, data, plots = [], [], []
    methods = ("decomposed", "optimistic", "pessimistic", "monolithic", "hindsight")
    by_layout: dict[str, dict[str, list[tuple[int, float]]]] = {}
    for layout in LAYOUTS:
        for nodes in s.sizes:
            costs: dict[str, list[float]] = {m: [] for m in methods}
            rel: dict[str, list[float]] = {m: [] for m in methods}
            first, later, omt_times, mono_times = [], [], [], []
            gaps_seen, mono_solved, peak = [], 0, math.nan
            for k in range(s.instances):
                seed = 500 + 31 * k + nodes
                p = _field(**field_params(layout, nodes, seed))
                gaps_seen.append(len(p.initial_belief.live))
                h = _hindsight(p, seed, s.worlds)
                dec = beliefplan.plan(p, horizon=p.default_horizon, decompose=True)
                res = {"decomposed": _episodes(p, dec, seed, s.worlds)}
                dst = _decomposed_stats(dec)
                first.append(dst.first_decision_seconds)
                later += dst.decision_seconds[1:]
                t0 = time.perf_counter()
                omt = baselines.optimistic(p)
                res["optimistic"] = _episodes(p, omt, seed, s.worlds)
                omt_made = omt.made()
                omt_times.append((time.perf_counter() - t0) / max(1, omt_made))
                res["pessimistic"] = _episodes(p, baselines.pessimistic(p), seed, s.worlds)
                if len(p.initial_belief.live) <= _joint_limit(p):
                    t0 = time.perf_counter()
                    mono = beliefplan.plan(p, horizon=p.default_horizon, time_budget=s.mono_budget)
                    mono_times.append(time.perf_counter() - t0)
                    if not mono.stats.budget_exhausted:
                        mono_solved += 1
                        res["monolithic"] = _episodes(p, mono, seed, s.worlds)
                res["hindsight"] = h
                for m, cs in res.items():
                    costs[m] += cs
                    rel[m] += [c / hc for c, hc in zip(cs, h)]
                if k == 0:  # peak memory: planning and the episodes of the first instance, traced apart
                    def again(p: Any = p, seed: int = seed) -> None:
                        d = beliefplan.plan(p, horizon=p.default_horizon, decompose=True)
                        _episodes(p, d, seed, s.worlds)

                    peak = _peak_kib(again)
                ctx.log(f"[{NAME}] {layout}-{nodes} #{k}: decomposed {np.mean(res['decomposed']):.2f}, "
                        f"OMT {np.mean(res['optimistic']):.2f}, "
                        f"pessimistic {np.mean(res['pessimistic']):.2f}, "
                        f"hindsight {np.mean(h):.2f}")
            if mono_solved < s.instances:  # the monolithic rows only where it solved every instance
                costs["monolithic"], rel["monolithic"] = [], []
            entry: dict[str, Any] = {"layout": layout, "nodes": nodes, "instances": s.instances,
                                     "worlds": s.worlds, "live_gaps": gaps_seen,
                                     "monolithic_solved": mono_solved}
            for m in methods:
                if not costs[m]:
                    continue
                mean, lo, hi = _ci(costs[m])
                rmean, rlo, rhi = _ci(rel[m])
                entry[m] = {"mean": mean, "ci95": [lo, hi], "relative": rmean, "relative_ci95": [rlo, rhi]}
                time_note = ""
                if m == "decomposed":
                    med = statistics.median(later) if later else 0.0
                    time_note = (f"first {max(first):.3f} s max; later {med:.3f} s median, "
                                 f"{max(later) if later else 0:.3f} s max")
                elif m == "optimistic":
                    time_note = f"{statistics.median(omt_times):.4f} s per decision"
                elif m == "monolithic":
                    time_note = (f"{statistics.median(mono_times):.2f} s per plan "
                                 f"({mono_solved} of {s.instances} solved)")
                paired = ""
                if m != "decomposed":
                    dm, dlo, dhi = _ci([a - b for a, b in zip(costs[m], costs["decomposed"])])
                    paired = f"{dm:+.3f} [{dlo:+.3f}, {dhi:+.3f}]"
                    entry[m]["minus_decomposed"] = [dm, dlo, dhi]
                rows.append([f"{layout}-{nodes}", m, mean, f"[{lo:.2f}, {hi:.2f}]", rmean,
                             f"[{rlo:.4f}, {rhi:.4f}]", paired, time_note,
                             peak / 1024.0 if m == "decomposed" else None])
                by_layout.setdefault(layout, {}).setdefault(m, []).append((nodes, rmean))
            d_ci, o_ci, p_ci = (entry.get(m, {}).get("relative_ci95") for m in
                                ("decomposed", "optimistic", "pessimistic"))
            entry["below_optimistic"] = bool(d_ci and o_ci and d_ci[1] < o_ci[0])
            entry["below_pessimistic"] = bool(d_ci and p_ci and d_ci[1] < p_ci[0])
            entry["decision_seconds"] = {"first_max": max(first), "later_median":
                                         statistics.median(later) if later else 0.0,
                                         "later_max": max(later) if later else 0.0}
            entry["peak_mib"] = peak / 1024.0
            data.append(entry)
    for layout, series in by_layout.items():
        plots.append({"id": f"relative-{layout}", "title": f"Cost relative to hindsight: {layout} fields",
                      "xlabel": "roadmap nodes", "ylabel": "expected cost / hindsight cost",
                      "series": [{"label": m, "x": [x for x, _ in pts], "y": [y for _, y in pts]}
                                 for m, pts in series.items() if m != "hindsight"],
                      "hlines": [{"y": 1.0, "label": "hindsight (lower bound)"}]})
    table = {"title": "Quality: expected cost on the same sampled worlds (95 % intervals)",
             "columns": ["field", "method", "expected cost", "95 % CI", "relative to hindsight",
                         "95 % CI (relative)", "minus decomposed (paired, 95 % CI)", "planning time",
                         "peak MiB"],
             "rows": rows,
             "note": "Relative to hindsight: the mean over worlds of the method's cost divided by the "
                     "perfect-information cost of the same world. Minus decomposed: the mean over the "
                     "same worlds of the method's cost less the decomposed plan's. Monolithic only where "
                     "the joint search accepts every field of the set (at most 4 live gaps) and finishes "
                     "within its budget."}
    return table, data, plots


def _scale(ctx: Context, s: Settings) -> tuple[dict[str, Any] | None, dict[str, Any]]:
    rows = []
    data: dict[str, Any] = {"fields": []}
    for k, gaps in [(k, g) for g in (25, None) for k in range(s.scale_instances)]:
        seed = 9000 + k
        p = _field(layout="delaunay", nodes=100, gaps=gaps, seed=seed)
        holder: dict[str, Any] = {}

        def run(p: Any = p, seed: int = seed, holder: dict[str, Any] = holder) -> None:
            d = beliefplan.plan(p, horizon=p.default_horizon, decompose=True)
            holder["costs"] = _episodes(p, d, seed, s.scale_worlds)
            holder["plan"] = d

        before = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
        run()
        rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
        peak = _peak_kib(run) / 1024.0
        st = holder["plan"].stats
        later = st.decision_seconds[1:]
        f = {"seed": seed, "gaps": len(p.gaps), "live": len(p.initial_belief.live),
             "first_s": st.first_decision_seconds,
             "later_max_s": max(later) if later else 0.0,
             "later_median_s": statistics.median(later) if later else 0.0,
             "decisions": st.decisions, "peak_mib": peak, "max_rss_mib": max(rss, before),
             "mean_cost": float(np.mean(holder["costs"]))}
        data["fields"].append(f)
        rows.append([seed, f["gaps"], f["live"], f["first_s"], f["later_median_s"], f["later_max_s"],
                     f["decisions"], f["peak_mib"], f["max_rss_mib"]])
        ctx.log(f"[{NAME}] scale seed {seed}: first {f['first_s']:.2f} s, "
                f"later max {f['later_max_s']:.3f} s, "
                f"peak {peak:.0f} MiB")
    table = None
    if rows:
        table = {"title": "Scale: Delaunay fields of 100 nodes, 25 uncertain gaps and the recipe's "
                          "(decomposed)",
                 "columns": ["seed", "gaps", "live gaps", "first decision s", "later decisions s (median)",
                             "later decisions s (max)", "decisions made", "peak MiB (tracemalloc)",
                             "process max RSS MiB"],
                 "rows": rows,
                 "note": f"{s.scale_worlds} episodes each; a decision is made when an episode first "
                         "reaches it."}
    # where the monolithic planner stops: fields of growing size, a time budget each
    stops = []
    fields = [exact_params(layout, gaps, 77) for layout in ("series", "parallel") for gaps in s.mono_gaps]
    fields += [{"layout": "delaunay", "nodes": nodes, "seed": 77} for nodes in s.mono_nodes]
    for params in fields:
        p = _field(**params)
        live = len(p.initial_belief.live)
        t0 = time.perf_counter()
        mono = beliefplan.plan(p, horizon=p.default_horizon, time_budget=s.mono_budget)
        tm = time.perf_counter() - t0
        t0 = time.perf_counter()
        dec = beliefplan.plan(p, horizon=p.default_horizon, decompose=True)
        td = time.perf_counter() - t0
        done = not mono.stats.budget_exhausted
        stops.append([params["layout"], params["nodes"], len(p.gaps), live, tm, done,
                      mono.stats.nodes_expanded, td, dec.expected_cost, mono.expected_cost])
        ctx.log(f"[{NAME}] monolithic {params['layout']} {params['nodes']} nodes, {live} live gaps: "
                f"{tm:.2f} s ({'solved' if done else 'budget'})")
    data["monolithic_stops"] = stops
    stop_table = {"title": f"Where the monolithic planner stops ({s.mono_budget:g} s budget per field)",
                  "columns": ["layout", "nodes", "gaps", "live", "monolithic s", "solved",
                              "monolithic nodes", "decomposed s", "decomposed cost",
                              "monolithic cost (what it has at the budget)"],
                  "rows": stops,
                  "note": "Series and parallel fields of 1-6 gaps; Delaunay fields of the recipe with more "
                          "and more nodes. The monolithic planner stops at 90 % of its budget and returns "
                          "what it has (its bound then covers the rest)."}
    data["stop_table"] = stop_table
    return table, data


def run(ctx: Context, settings: Settings | None = None) -> dict[str, Any]:
    """The suite under ``ctx.profile`` (or ``settings``, for the tests)."""
    s = settings if settings is not None else SETTINGS.get(ctx.profile.name, SETTINGS["quick"])
    exact_table, exact_data = _exactness(ctx, s)
    quality_table, quality_data, plots = _quality(ctx, s)
    scale_table, scale_data = _scale(ctx, s)
    tables = [exact_table, quality_table]
    if scale_table is not None:
        tables.append(scale_table)
    tables.append(scale_data.pop("stop_table"))
    return {"tables": tables, "plots": plots,
            "notes": ["Every method meets the same sampled worlds: world e of an instance is the first draw "
                      "of numpy.random.default_rng([instance seed, e])."],
            "data": {"exactness": exact_data, "quality": quality_data, "scale": scale_data}}
