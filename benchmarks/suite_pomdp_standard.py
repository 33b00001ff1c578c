"""The POMDP field's standard models: beliefplan's infinite-horizon solver beside APPL SARSOP 0.96.

Side by side in one run, on every model of ``shared/pomdp-models``:

* SARSOP's ``pomdpsol --timeout T`` and beliefplan's point-based solver
  (:func:`beliefplan.pomdp.pointbased.solve`, ``time_budget=T``) run *at the
  same time*, SARSOP in a child process and ours in this one, so that the
  machine's load slows both alike (2 cores: one each); each runs once at the
  largest budget, and the bounds at the start belief at each budget are read
  from their bounds over time (SARSOP's progress table, our history).  Both
  clocks start after the model is loaded; both stop early at the same target
  gap (SARSOP's ``--precision``);
* the time ratio: beliefplan's first time to reach SARSOP's lower bound at the
  reference budget (60 s in the full suite), divided by that budget;
* each beliefplan policy simulated by our simulator
  (:func:`beliefplan.pomdp.policy.simulate_policy`) and by SARSOP's own
  ``pomdpsim`` on the policy file beliefplan wrote, with 95 % intervals;
* pomdp-py's POUCT on the RockSample models, ``planning_time`` seconds a
  step, on the same instance (:mod:`benchmarks.pomdp_py_tabular`), episodes
  seeded as ours;
* each model's loading time and peak memory, measured in a fresh process.

The full suite writes its tables and a bounds-over-time figure into
``docs/benchmarks.md`` (between the ``generated: pomdp-standard`` markers) and
``docs/img/pomdp-standard-bounds.png``.

SARSOP is built once from ``shared/peers/sarsop`` (GPL-2.0; never copied into
the repository) into ``~/.cache/beliefplan/sarsop`` (``BELIEFPLAN_SARSOP_CACHE``
overrides): ``make -C src``, about 3 minutes on 2 cores.
"""

from __future__ import annotations

import json
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import beliefplan
from benchmarks.suites import Context

NAME = "pomdp-standard"
TITLE = "Standard POMDPs: beliefplan's point-based solver beside APPL SARSOP 0.96"

ROOT = Path(__file__).resolve().parent.parent
SHARED = ROOT.parent / "shared"
MODELS_DIR = SHARED / "pomdp-models"
SARSOP_SRC = SHARED / "peers" / "sarsop"
DOCS = ROOT / "docs" / "benchmarks.md"
FIGURE = ROOT / "docs" / "img" / "pomdp-standard-bounds.png"
GOALS_FIGURE = ROOT / "docs" / "img" / "pomdp-standard-goals.png"
COMMAND = "python -m benchmarks --suite full --only pomdp-standard"

#: One model of a run: (file, budgets in seconds, target gap).
ModelRun = tuple[str, tuple[float, ...], float]

#: (model file, budgets, target gap) in the full suite.
FULL: list[ModelRun] = [
    ("Tiger.pomdp", (0.1, 10, 60, 300), 1e-5),
    ("RockSample_4_4.pomdp", (1, 10, 60, 300), 1e-3),
    ("RockSample_5_5.pomdp", (10, 60, 300), 1e-3),
    ("Hallway2.pomdp", (10, 60, 300), 1e-3),
    ("TagAvoid.pomdp", (10, 60, 300), 1e-3),
    ("RockSample_7_8.pomdpx", (10, 60, 300), 1e-3),
    ("RockSample_11_11.pomdpx", (10, 60, 300), 1e-3),
]
QUICK: list[ModelRun] = [("Tiger.pomdp", (0.1, 1), 1e-5), ("RockSample_4_4.pomdp", (1, 2), 1e-3)]
TINY: list[ModelRun] = [("Tiger.pomdp", (0.1,), 1e-5)]
#: The figures issue 21 names, in one side-by-side run of about 3 minutes (``--goals``): the times
#: to a gap on Tiger and RockSample(4,4), the bounds at 30 s on RockSample(7,8), TagAvoid and Hallway2.
GOALS: list[ModelRun] = [
    ("Tiger.pomdp", (0.1, 1), 1e-5),
    ("RockSample_4_4.pomdp", (1, 10), 1e-3),
    ("RockSample_7_8.pomdpx", (10, 30), 1e-3),
    ("TagAvoid.pomdp", (10, 30), 1e-3),
    ("Hallway2.pomdp", (10, 30), 1e-3),
]
GOALS_COMMAND = "nice python -m benchmarks.suite_pomdp_standard --goals --write-docs"
#: The goals of issue 21 that name a time: (model, gap, seconds).
GAP_GOALS = {"Tiger.pomdp": (1e-4, 0.1, 19.3714), "RockSample_4_4.pomdp": (1e-3, 1.0, 17.9245)}
#: POUCT: (episodes, seconds a step, steps) per profile; RockSample models only.
POUCT = {"full": (10, 1.0, 90), "quick": (1, 0.05, 8), "tiny": (0, 0.0, 0)}


def cache_dir() -> Path:
    return Path(os.environ.get("BELIEFPLAN_SARSOP_CACHE", Path.home() / ".cache" / "beliefplan" / "sarsop"))


def ensure_sarsop(log: Any = print) -> Path | None:
    """The folder holding ``pomdpsol`` and ``pomdpsim``, built into the cache once (``None``: cannot)."""
    out = cache_dir()
    src = out / "src"
    if (src / "pomdpsol").exists() and (src / "pomdpsim").exists():
        return src
    if not SARSOP_SRC.is_dir() or shutil.which("make") is None or shutil.which("g++") is None:
        return None
    log(f"[{NAME}] building SARSOP into {out} (about 3 minutes)")
    if out.exists():
        shutil.rmtree(out)
    shutil.copytree(SARSOP_SRC, out)
    for p in out.rglob("*"):
        p.chmod(p.stat().st_mode | 0o200)
    proc = subprocess.run(["make", "-C", str(src), "-j2"], capture_output=True, text=True)
    if proc.returncode != 0 or not (src / "pomdpsol").exists():
        log(f"[{NAME}] SARSOP build failed: {proc.stderr[-400:]}")
        return None
    return src


_ROW = re.compile(
    r"^\s*([\d.]+)\s+(\d+)\s+(\d+)\s+(-?[\d.eE+-]+)\s+(-?[\d.eE+-]+)\s+([\d.eE+-]+)\s+(\d+)\s+(\d+)\s*$"
)


def start_sarsop(bin_dir: Path, model: Path, budget: float, gap: float,
                 policy: Path) -> subprocess.Popen[str]:
    """``pomdpsol`` with a time-out and a target precision, started in the background."""
    return subprocess.Popen(
        [str(bin_dir / "pomdpsol"), str(model), "--timeout", f"{budget:g}", "--precision", f"{gap:g}",
         "-o", str(policy)],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )


def sarsop_history(stdout: str) -> list[tuple[float, float, float]]:
    """``(seconds, lower, upper)`` rows of ``pomdpsol``'s progress table."""
    hist = []
    for line in stdout.splitlines():
        m = _ROW.match(line)
        if m:
            hist.append((float(m.group(1)), float(m.group(4)), float(m.group(5))))
    return hist


def run_pomdpsim(
    bin_dir: Path, model: Path, policy: Path, episodes: int, steps: int
) -> tuple[float, float, float] | None:
    """SARSOP's ``pomdpsim`` on a policy file: (mean, CI low, CI high), or ``None``."""
    proc = subprocess.run(
        [str(bin_dir / "pomdpsim"), "--simLen", str(steps), "--simNum", str(episodes),
         "--policy-file", str(policy), str(model)],
        capture_output=True, text=True,
    )
    m = re.search(r"^\s*\d+\s+(-?[\d.eE+-]+)\s+\((-?[\d.eE+-]+),\s*(-?[\d.eE+-]+)\)", proc.stdout, re.M)
    return (float(m.group(1)), float(m.group(2)), float(m.group(3))) if m else None


_LOAD = """
import json, resource, sys, time
t = time.perf_counter()
from domains.pomdp_file import read_model
arrays = read_model(sys.argv[1]).sparse_arrays()
print(json.dumps({"seconds": time.perf_counter() - t,
                  "peak_mib": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024,
                  "states": arrays.n_states, "nnz": arrays.nnz}))
"""


def skdecide_missing() -> str | None:
    """Why scikit-decide's SARSOP cannot run here (``None``: it can)."""
    import importlib.util

    if importlib.util.find_spec("skdecide") is None:
        return "scikit-decide is not installed (pip install -e .[skdecide])"
    try:
        from skdecide.hub.solver.sarsop import SARSOP  # noqa: F401
    except Exception as exc:  # its compiled hub may fail to load on a platform
        return f"scikit-decide's SARSOP does not import ({type(exc).__name__}: {exc})"
    return None


def start_skdecide(model: Path, budget: float, gap: float) -> subprocess.Popen[str]:
    """scikit-decide's SARSOP on ``model`` in a child process (:func:`skdecide_peer`), in the background."""
    return subprocess.Popen(
        [sys.executable, "-m", "benchmarks.suite_pomdp_standard", "--skdecide-peer", str(model),
         f"{budget:g}", f"{gap:g}"],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=str(ROOT),
    )


def skdecide_peer(model: str, budget: float, gap: float) -> dict[str, Any]:
    """Run scikit-decide 1.1's SARSOP (C++, calling the domain back in Python) on a model file.

    The domain answers from the model's sparse arrays; the bounds at the start
    belief are read after every iteration (its ``callback``), the clock started
    after the model is loaded.  Returns ``{"history": [(s, lower, upper)], ...}``.
    """
    import random

    import numpy as np
    from skdecide import DiscreteDistribution, Value
    from skdecide.core import EnumerableSpace, SamplableSpace
    from skdecide.hub.solver.sarsop import SARSOP

    arr = beliefplan.make("pomdp-file", path=model).sparse_arrays()  # type: ignore[attr-defined]
    T = [t.tocsr() for t in arr.T]  # noqa: N806
    O = [o.tocsr() for o in arr.O]  # noqa: N806, E741
    R = -np.asarray(arr.C, dtype=float)  # noqa: N806
    n_a, n_z = arr.n_actions, arr.n_observations

    class Items(EnumerableSpace, SamplableSpace):
        def __init__(self, n: int) -> None:
            self.items = list(range(n))

        def get_elements(self) -> list[int]:
            return self.items

        def contains(self, x: Any) -> bool:
            return x in range(len(self.items))

        def __getitem__(self, i: Any) -> Any:
            return self.items[i]

        def sample(self) -> int:
            return random.choice(self.items)

    def dist(row: Any) -> Any:
        return DiscreteDistribution(list(zip(row.indices.tolist(), row.data.tolist())))

    # skdecide's base is typed only where it is installed (unused-ignore: where it is not)
    class Model(SARSOP.T_domain):  # type: ignore[misc, valid-type, unused-ignore]
        def _get_action_space_(self) -> Any:
            return Items(n_a)

        def _get_applicable_actions_from(self, memory: Any) -> Any:
            return Items(n_a)

        def _get_observation_space_(self) -> Any:
            return Items(n_z)

        def _get_next_state_distribution(self, memory: Any, action: Any) -> Any:
            return dist(T[action][memory])

        def _get_transition_value(self, memory: Any, action: Any, next_state: Any = None) -> Any:
            return Value(reward=float(R[action, memory]))

        def _is_terminal(self, state: Any) -> bool:
            return False

        def _get_observation_distribution(self, state: Any, action: Any = None) -> Any:
            return dist(O[action][state])

        def _get_initial_state_distribution_(self) -> Any:
            nz = np.flatnonzero(arr.start > 0)
            return DiscreteDistribution(list(zip(nz.tolist(), arr.start[nz].tolist())))

    hist: list[tuple[float, float, float]] = []
    t0 = time.perf_counter()

    def seen(slv: Any) -> bool:
        hist.append((time.perf_counter() - t0, float(slv.get_lower_bound()), float(slv.get_upper_bound())))
        return False

    with SARSOP(domain_factory=Model, epsilon=gap, discount=float(arr.discount),
                time_budget=int(1000 * budget), callback=seen) as solver:
        solver.solve()
        seen(solver)
    return {"history": hist}


def measure_load(path: Path) -> dict[str, Any] | None:
    """Seconds and peak resident memory (MiB) of reading ``path`` in a fresh interpreter."""
    proc = subprocess.run([sys.executable, "-c", _LOAD, str(path)], capture_output=True, text=True, cwd=ROOT)
    try:
        return dict(json.loads(proc.stdout.strip().splitlines()[-1]))
    except (ValueError, IndexError):
        return None


def _at(hist: Sequence[tuple[float, ...]], t: float) -> tuple[float, float] | None:
    """The last (lower, upper) recorded at or before ``t`` seconds."""
    best = None
    for h in hist:
        if h[0] <= t + 1e-9:
            best = (h[1], h[2])
    return best


def _first(hist: Sequence[tuple[float, ...]], ok: Any) -> float | None:
    for h in hist:
        if ok(h):
            return float(h[0])
    return None


def _fmt(v: Any, digits: int = 4) -> Any:
    """``v`` with ``digits`` decimals, as text (the tables' own formatting keeps 4 significant digits)."""
    return None if v is None else f"{float(v):.{digits}f}"


def _one_model(ctx: Context, fname: str, budgets: tuple[float, ...], gap: float, bin_dir: Path | None,
               full: bool, episodes: int, pouct_cfg: tuple[int, float, int], notes: list[str],
               rows: list[Any], sim_rows: list[Any], goal_rows: list[Any], load_rows: list[Any],
               pouct_rows: list[Any], plots: list[Any], data: list[Any]) -> None:
    """Run one model side by side and append its rows (see :func:`run`)."""
    from beliefplan.plans.policy_xml import write_policy
    from beliefplan.pomdp.pointbased import solve
    from beliefplan.pomdp.policy import simulate_policy

    n_ep, step_s, pouct_steps = pouct_cfg
    path = MODELS_DIR / fname
    if full:
        ctx.log(f"[{NAME}] {fname}: loading in a fresh process")
        ld = measure_load(path)
        if ld is not None:
            load_rows.append([fname, ld["states"], ld["nnz"], _fmt(ld["seconds"], 2),
                              _fmt(ld["peak_mib"], 0)])
    try:
        problem = beliefplan.make("pomdp-file", path=str(path))
    except beliefplan.BeliefPlanError as exc:
        notes.append(f"{fname}: not run ({str(exc).splitlines()[0][:160]}).")
        return
    arrays = problem.sparse_arrays()  # type: ignore[attr-defined]
    top = max(budgets)
    tmp = Path(tempfile.mkdtemp(prefix="bp-bench-"))
    sar = None
    if bin_dir is not None:
        sar = start_sarsop(bin_dir, path, top, gap, tmp / "sarsop.policy")
    skd = start_skdecide(path, top, gap) if SKDECIDE["on"] else None
    ctx.log(f"[{NAME}] {fname}: beliefplan and SARSOP side by side, {top:g} s")
    try:
        sol = solve(arrays, time_budget=top, target_gap=gap)
    except BaseException:
        for child in (sar, skd):
            if child is not None:
                child.kill()
        raise
    ours = [tuple(h) for h in sol.history]
    theirs: list[tuple[float, float, float]] = []
    if sar is not None:
        out, _err = sar.communicate()
        theirs = sarsop_history(out)
    if skd is not None:
        out, err = skd.communicate()
        try:
            skd_hist = [tuple(h) for h in json.loads(out.strip().splitlines()[-1])["history"]]
        except (ValueError, IndexError, KeyError):
            notes.append(f"{fname}: scikit-decide's SARSOP gave no bounds ({err.strip()[-160:]!r}).")
            skd_hist = []
        for t in budgets:
            o, k, s_ = _at(ours, t), _at(skd_hist, t), _at(theirs, t)
            SKDECIDE["rows"].append([fname, t, _fmt(o[0]) if o else None, _fmt(o[1]) if o else None,
                                     _fmt(k[0]) if k else None, _fmt(k[1]) if k else None,
                                     _fmt(s_[0]) if s_ else None, _fmt(s_[1]) if s_ else None])
    pol_ours = tmp / "beliefplan.policy"
    write_policy(pol_ours, sol.policy.vectors, sol.policy.actions, model=fname)
    for t in budgets:
        o, s = _at(ours, t), _at(theirs, t)
        rows.append([
            fname, t, _fmt(o[0]) if o else None, _fmt(o[1]) if o else None,
            _fmt(s[0]) if s else None, _fmt(s[1]) if s else None,
            None if not (o and s) else o[0] >= s[0] - 1e-4,
            None if not (o and s) else o[1] <= s[1] + 1e-4,
        ])
    ref = 60.0 if 60 in budgets else top
    s_ref = _at(theirs, ref)
    ratio = None
    if s_ref is not None:
        reach = _first(ours, lambda h, lo=s_ref[0]: h[1] >= lo - 5e-5)  # SARSOP prints 4 decimals
        ratio = None if reach is None else reach / ref
    if fname in GAP_GOALS:
        g_gap, g_t, g_val = GAP_GOALS[fname]
        t_ours = _first(ours, lambda h, gg=g_gap: h[2] - h[1] < gg)
        t_sar = _first(theirs, lambda h, gg=g_gap: h[2] - h[1] < gg)
        lo_at = _at(ours, t_ours) if t_ours is not None else None
        goal_rows.append([
            fname, g_val, g_gap, g_t, _fmt(t_ours, 3), _fmt(lo_at[0]) if lo_at else None,
            None if t_ours is None else t_ours <= g_t, _fmt(t_sar, 3),
        ])
    sim = ps = None
    if not NO_SIM["on"]:
        ctx.log(f"[{NAME}] {fname}: simulating the policy ({episodes} episodes)")
        sim = simulate_policy(sol.policy, episodes=episodes, seed=ctx.seed)
        ps = run_pomdpsim(bin_dir, path, pol_ours, episodes, sim.steps) if bin_dir is not None else None
    if sim is not None:
        sim_rows.append([
            fname, _fmt(sol.lower), _fmt(sol.upper), _fmt(sim.mean),
            f"[{sim.ci95[0]:.4f}, {sim.ci95[1]:.4f}]",
            sim.ci95[0] - sim.tail <= sol.lower <= sim.ci95[1] + sim.tail,
            None if ps is None else _fmt(ps[0]), None if ps is None else f"[{ps[1]:.4f}, {ps[2]:.4f}]",
            None if ps is None else ps[1] <= sol.lower <= ps[2],
            None if ps is None else sol.lower <= ps[2],
            None if ratio is None else round(ratio, 3),
        ])
    pouct = None
    if fname.startswith("RockSample") and n_ep and sim is not None:
        from benchmarks.pomdp_py_tabular import run_pouct

        ctx.log(f"[{NAME}] {fname}: POUCT, {n_ep} episodes at {step_s:g} s a step")
        try:
            pouct = run_pouct(arrays, episodes=n_ep, seed=ctx.seed, planning_time=step_s,
                              steps=pouct_steps, log=ctx.log)
        except ImportError:
            notes.append("pomdp-py is not installed (pip install -e .[peers]): no POUCT rows.")
        if pouct is not None:
            lo_ci, hi_ci = pouct.ci95
            pouct_rows.append([fname, n_ep, step_s, _fmt(pouct.mean), f"[{lo_ci:.3f}, {hi_ci:.3f}]",
                               round(sum(pouct.steps) / len(pouct.steps), 1), _fmt(sol.lower),
                               _fmt(sim.mean)])
    data.append({
        "model": fname, "budgets": budgets, "target_gap": gap, "beliefplan": ours, "sarsop": theirs,
        "stats": sol.stats.as_dict(), "time_ratio": ratio, "reference_budget": ref,
        "simulation": None if sim is None else sim.to_dict(), "pomdpsim": ps,
        "pouct": None if pouct is None else {"rewards": pouct.rewards, "steps": pouct.steps,
                                             "planning_time": pouct.planning_time},
    })
    series = [
        {"label": "beliefplan lower", "x": [h[0] for h in ours], "y": [h[1] for h in ours], "style": "-"},
        {"label": "beliefplan upper", "x": [h[0] for h in ours], "y": [h[2] for h in ours], "style": "-"},
    ]
    if theirs:
        series += [
            {"label": "SARSOP lower", "x": [h[0] for h in theirs], "y": [h[1] for h in theirs],
             "style": "--"},
            {"label": "SARSOP upper", "x": [h[0] for h in theirs], "y": [h[2] for h in theirs],
             "style": "--"},
        ]
    plots.append({
        "id": fname.split(".")[0], "title": f"{fname}: bounds at the start belief over time",
        "xlabel": "seconds", "ylabel": "discounted reward", "logx": True, "series": series,
    })
    shutil.rmtree(tmp, ignore_errors=True)


def run(ctx: Context, *, models: Sequence[ModelRun] | None = None,
        docs: bool | None = None) -> dict[str, Any]:
    """Run the suite on ``models`` (default: the profile's list); ``docs``: write the docs block
    (default: in the full profile)."""
    prof = ctx.profile
    full = prof.name == "full"
    if models is None:
        models = TINY if prof.name == "tiny" else QUICK if prof.name == "quick" else FULL
    if docs is None:
        docs = full
    bin_dir = ensure_sarsop(ctx.log)
    notes: list[str] = []
    if bin_dir is None:
        notes.append("SARSOP could not be built (no shared/peers/sarsop, make or g++): beliefplan alone.")
    rows: list[Any] = []
    sim_rows: list[Any] = []
    goal_rows: list[Any] = []
    load_rows: list[Any] = []
    pouct_rows: list[Any] = []
    plots: list[Any] = []
    data: list[Any] = []
    episodes = 1000 if full else max(200, prof.episodes)
    n_ep, step_s, pouct_steps = POUCT.get(prof.name, POUCT["quick"])
    for fname, budgets, gap in models:
        try:
            _one_model(ctx, fname, budgets, gap, bin_dir, full, episodes, (n_ep, step_s, pouct_steps), notes,
                       rows, sim_rows, goal_rows, load_rows, pouct_rows, plots, data)
        except Exception as exc:  # one model's failure must not lose the others' figures
            notes.append(f"{fname}: failed ({type(exc).__name__}: {str(exc).splitlines()[0][:200]}).")
            ctx.log(f"[{NAME}] {fname}: failed: {exc!r}")
    tables = [
        {
            "title": "Bounds at the start belief at the same time budgets "
                     "(both solvers at once, each its own clock)",
            "columns": ["model", "budget s", "beliefplan lower", "beliefplan upper", "SARSOP lower",
                        "SARSOP upper", "lower >= SARSOP's", "upper <= SARSOP's"],
            "rows": rows,
            "note": "Each solver runs once at the largest budget, both at the same time; the bounds at "
                    "smaller budgets are read from their bounds over time. Both stop at the target gap "
                    "(Tiger 1e-5, the others 1e-3: SARSOP's --precision). Comparisons allow SARSOP's 4 "
                    "printed decimals.",
        },
        {
            "title": "The goals with a time: when the gap first fell below the goal's",
            "columns": ["model", "optimum", "gap goal", "within s", "beliefplan s", "beliefplan lower then",
                        "met", "SARSOP s"],
            "rows": goal_rows,
            "note": "beliefplan's time is solve()'s own (the model loaded, this process warm); SARSOP's is "
                    "its progress table's.",
        },
        {
            "title": "beliefplan's policy simulated by our simulator and by SARSOP's pomdpsim; time ratio",
            "columns": ["model", "lower bound", "upper bound", "ours: mean", "ours: 95% CI", "lower in CI",
                        "pomdpsim: mean", "pomdpsim: 95% CI", "lower in CI", "lower <= CI top",
                        "time ratio"],
            "rows": sim_rows,
            "note": f"{episodes} episodes each, of the same length in both simulators. The lower bound is "
                    "a guarantee: the policy's value may exceed it, so 'lower <= CI top' is the test that "
                    "could refute it, 'lower in CI' asks for agreement. Time ratio: beliefplan's first time "
                    "to reach SARSOP's lower bound at 60 s (the largest budget where 60 s is not one), over "
                    "that budget.",
        },
    ]
    if SKDECIDE["rows"]:
        tables.append({
            "title": "scikit-decide 1.1's SARSOP as a second peer (the three at once)",
            "columns": ["model", "budget s", "beliefplan lower", "beliefplan upper", "scikit-decide lower",
                        "scikit-decide upper", "SARSOP lower", "SARSOP upper"],
            "rows": SKDECIDE["rows"],
            "note": "scikit-decide's SARSOP (C++ calling the domain back in Python) in a child process, "
                    "started with APPL SARSOP's, at the same budget and target gap.",
        })
    if pouct_rows:
        tables.append({
            "title": "pomdp-py POUCT on the same RockSample instances "
                     "(exact belief tracking, random rollouts)",
            "columns": ["model", "episodes", "s a step", "POUCT mean", "POUCT 95% CI", "mean steps",
                        "beliefplan lower", "beliefplan simulated"],
            "rows": pouct_rows,
            "note": "POUCT plans every step for the stated time (max depth 90, exploration constant the "
                    "reward span); the agent's belief is exact (Bayes' rule on the model's arrays).",
        })
    if load_rows:
        tables.append({
            "title": "Loading each model in a fresh process",
            "columns": ["model", "states", "non-zeros", "seconds", "peak MiB"], "rows": load_rows,
            "note": "read_model + sparse_arrays, timed with perf_counter; peak resident memory from "
                    "getrusage.",
        })
    notes = list(dict.fromkeys(notes))
    result = {"tables": tables, "plots": plots, "notes": notes, "data": {"models": data}}
    if docs:
        try:
            if full:
                write_docs(result, ctx)
            else:
                write_docs(result, ctx, command=GOALS_COMMAND, figure=GOALS_FIGURE)
        except OSError as exc:  # the figures must never be lost to a docs problem
            notes.append(f"docs/benchmarks.md not updated: {exc}")
    return result


# ---------------------------------------------------------------------- the docs block
def _figure(plots: list[dict[str, Any]], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from beliefplan.plotting import save_figure

    n = len(plots)
    cols = 2
    rows = (n + cols - 1) // cols
    fig, axes = plt.subplots(rows, cols, figsize=(11, 3.2 * rows), squeeze=False)
    for ax, spec in zip(axes.ravel(), plots):
        for s in spec["series"]:
            if s["x"]:
                color = "C0" if s["label"].startswith("beliefplan") else "C3"
                ax.step(s["x"], s["y"], s["style"], where="post", color=color, label=s["label"], lw=1.2)
        ax.set_xscale("log")
        ax.set_title(spec["id"], fontsize=10)
        ax.set_xlabel("seconds")
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=7)
    for ax in axes.ravel()[n:]:
        ax.set_axis_off()
    fig.suptitle("Bounds at the start belief over time: beliefplan (solid) and SARSOP (dashed), side by side")
    fig.tight_layout()
    save_figure(fig, str(path), dpi=90)
    plt.close(fig)


def write_docs(result: dict[str, Any], ctx: Context, *, command: str = COMMAND,
               figure: Path = FIGURE) -> None:
    """Replace the ``generated: pomdp-standard`` block of docs/benchmarks.md (the one of ``command``);
    draw the figure."""
    from benchmarks.machine import machine_info
    from benchmarks.report import markdown_table

    figure.parent.mkdir(parents=True, exist_ok=True)
    _figure(result["plots"], figure)
    info = machine_info()
    when = time.strftime("%Y-%m-%d", time.gmtime())
    lines = [
        f"Measured with `{command}` on {when} ({info.get('cpu', 'CPU')}, {info.get('cores_usable', '?')} "
        f"cores shared with other work; load averages at the end {ctx_load()}), commit "
        f"{info.get('git_commit', '?')}, {info.get('python', '')}.",
        "",
    ]
    for t in result["tables"]:
        lines += [f"**{t['title']}**", "", markdown_table(t).rstrip(), "", t.get("note", ""), ""]
    for n in result["notes"]:
        lines += [f"* {n}"]
    lines += ["", f"![bounds over time]({figure.relative_to(DOCS.parent).as_posix()})", ""]
    block = "\n".join(lines)
    text = DOCS.read_text(encoding="utf-8")
    start = f"<!-- generated: pomdp-standard ({command}) -->\n"
    end = "<!-- end generated: pomdp-standard -->"
    pat = re.compile(re.escape(start) + r".*?" + re.escape(end), re.S)
    new = start + block + end
    text = pat.sub(lambda _m: new, text) if pat.search(text) else text.rstrip() + "\n\n" + new + "\n"
    tmp = DOCS.with_suffix(".md.tmp")
    tmp.write_text(text, encoding="utf-8")
    os.replace(tmp, DOCS)
    ctx.log(f"[{NAME}] wrote {DOCS} and {figure}")


def ctx_load() -> str:
    """The 1-, 5- and 15-minute load averages now."""
    try:
        return ", ".join(f"{v:.1f}" for v in os.getloadavg())
    except OSError:
        return "unknown"


#: ``--skdecide``: scikit-decide's SARSOP runs beside the others (``on``), its rows.
SKDECIDE: dict[str, Any] = {"on": False, "rows": []}
#: ``--no-sim``: the solves side by side only, without simulating the policies (``pomdpsim`` on
#: Hallway2's policy of thousands of vectors takes many minutes).
NO_SIM: dict[str, bool] = {"on": False}


def main(argv: list[str] | None = None) -> int:
    """``python -m benchmarks.suite_pomdp_standard --goals [--skdecide] [--write-docs] [--out DIR]``:
    issue 21's figures, side by side with SARSOP (:data:`GOALS`, quick settings otherwise)."""
    import argparse

    argv = sys.argv[1:] if argv is None else argv
    if argv[:1] == ["--skdecide-peer"]:  # the child process of start_skdecide
        print(json.dumps(skdecide_peer(argv[1], float(argv[2]), float(argv[3]))))
        return 0

    from benchmarks.profiles import PROFILES
    from benchmarks.report import markdown_table

    ap = argparse.ArgumentParser(prog="python -m benchmarks.suite_pomdp_standard", description=__doc__)
    ap.add_argument("--goals", action="store_true", required=True,
                    help="the models and budgets issue 21 names (GOALS), quick settings otherwise")
    ap.add_argument("--write-docs", action="store_true",
                    help="write the figures into docs/benchmarks.md (the goals' generated block)")
    ap.add_argument("--out", default="benchmark-results", help="directory for pomdp-standard-goals.json")
    ap.add_argument("--no-sim", action="store_true",
                    help="the solves only: no simulation of the policies (no pomdpsim, no POUCT)")
    ap.add_argument("--skdecide", action="store_true",
                    help="run scikit-decide's SARSOP too, as a second peer (the skdecide extra)")
    args = ap.parse_args(argv)
    NO_SIM["on"] = args.no_sim
    if args.skdecide:
        why = skdecide_missing()
        if why is None:
            SKDECIDE["on"] = True
        else:
            print(f"scikit-decide skipped: {why}", file=sys.stderr)
    ctx = Context(profile=PROFILES["quick"], out=Path(args.out), log=lambda m: print(m, file=sys.stderr,
                                                                                      flush=True))
    res = run(ctx, models=GOALS, docs=args.write_docs)
    for t in res["tables"]:
        print(f"**{t['title']}**\n\n{markdown_table(t).rstrip()}\n")
    for n in res["notes"]:
        print(f"* {n}")
    ctx.out.mkdir(parents=True, exist_ok=True)
    tmp = ctx.out / "pomdp-standard-goals.json.tmp"
    tmp.write_text(json.dumps(res, default=str), encoding="utf-8")
    os.replace(tmp, ctx.out / "pomdp-standard-goals.json")
    return 0


if __name__ == "__main__":
    sys.exit(main())
