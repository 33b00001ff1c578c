"""The POMDP field's standard models: beliefplan's infinite-horizon solver beside APPL SARSOP 0.96.

Side by side in one run, on every model of ``shared/pomdp-models`` that loads:

* SARSOP's ``pomdpsol --timeout T`` and beliefplan's point-based solver
  (:func:`beliefplan.pomdp.pointbased.solve`, ``time_budget=T``), each once at
  the largest budget; the bounds at the start belief at each budget are read
  from their bounds over time (SARSOP's progress table, our history);
* the time ratio: beliefplan's first time to reach SARSOP's lower bound at the
  reference budget (60 s in the full suite), divided by that budget;
* each beliefplan policy simulated by our simulator
  (:func:`beliefplan.pomdp.policy.simulate_policy`) and by SARSOP's own
  ``pomdpsim`` on the policy file beliefplan wrote.

SARSOP is built once from ``shared/peers/sarsop`` (GPL-2.0; never copied into
the repository) into ``~/.cache/beliefplan/sarsop`` (``BELIEFPLAN_SARSOP_CACHE``
overrides): ``make -C src``, about 3 minutes on 2 cores.  Models that need the
``.pomdpx`` reader are skipped with a note until it exists.
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import tempfile
import time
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

#: (model file, budgets in the full suite); the quick suite runs Tiger and RockSample(4,4) briefly.
FULL: list[tuple[str, tuple[float, ...]]] = [
    ("Tiger.pomdp", (10, 60, 300)),
    ("RockSample_4_4.pomdp", (10, 60, 300)),
    ("RockSample_5_5.pomdp", (10, 60, 300)),
    ("Hallway2.pomdp", (10, 60, 300)),
    ("TagAvoid.pomdp", (10, 60, 300)),
    ("RockSample_7_8.pomdpx", (10, 60, 300)),
    ("RockSample_11_11.pomdpx", (10, 60, 300)),
]
QUICK: list[tuple[str, tuple[float, ...]]] = [("Tiger.pomdp", (0.1, 1)), ("RockSample_4_4.pomdp", (1, 2))]
TINY: list[tuple[str, tuple[float, ...]]] = [("Tiger.pomdp", (0.1,))]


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


def run_sarsop(bin_dir: Path, model: Path, budget: float, policy: Path) -> dict[str, Any]:
    """``pomdpsol`` with a time-out; its bounds over time from the progress table."""
    t0 = time.perf_counter()
    proc = subprocess.run(
        [str(bin_dir / "pomdpsol"), str(model), "--timeout", f"{budget:g}", "-o", str(policy)],
        capture_output=True,
        text=True,
    )
    wall = time.perf_counter() - t0
    hist = []
    for line in proc.stdout.splitlines():
        m = _ROW.match(line)
        if m:
            hist.append(
                (float(m.group(1)), float(m.group(4)), float(m.group(5)), int(m.group(3)), int(m.group(7)))
            )
    return {"history": hist, "wall": wall, "ok": proc.returncode == 0 and bool(hist)}


def run_pomdpsim(
    bin_dir: Path, model: Path, policy: Path, episodes: int, steps: int
) -> tuple[float, float, float] | None:
    """SARSOP's ``pomdpsim`` on a policy file: (mean, CI low, CI high), or ``None``."""
    proc = subprocess.run(
        [
            str(bin_dir / "pomdpsim"),
            "--simLen",
            str(steps),
            "--simNum",
            str(episodes),
            "--policy-file",
            str(policy),
            str(model),
        ],
        capture_output=True,
        text=True,
    )
    m = re.search(r"^\s*\d+\s+(-?[\d.eE+-]+)\s+\((-?[\d.eE+-]+),\s*(-?[\d.eE+-]+)\)", proc.stdout, re.M)
    return (float(m.group(1)), float(m.group(2)), float(m.group(3))) if m else None


def _at(hist: list[tuple[float, ...]], t: float) -> tuple[float, float] | None:
    """The last (lower, upper) recorded at or before ``t`` seconds."""
    best = None
    for h in hist:
        if h[0] <= t + 1e-9:
            best = (h[1], h[2])
    return best


def _first_reaching(hist: list[tuple[float, ...]], lower: float) -> float | None:
    for h in hist:
        if h[1] >= lower - 5e-5:  # SARSOP prints its bounds to 4 decimals
            return h[0]
    return None


def _load(path: Path) -> Any:
    return beliefplan.make("pomdp-file", path=str(path))


def run(ctx: Context) -> dict[str, Any]:
    prof = ctx.profile
    models = {"tiny": TINY, "quick": QUICK}.get(prof.name, FULL)
    bin_dir = ensure_sarsop(ctx.log)
    notes: list[str] = []
    if bin_dir is None:
        notes.append("SARSOP could not be built (no shared/peers/sarsop, make or g++): beliefplan alone.")
    rows, sim_rows, plots, data = [], [], [], []
    episodes = max(200, prof.episodes)
    for fname, budgets in models:
        path = MODELS_DIR / fname
        try:
            t_load = time.perf_counter()
            problem = _load(path)
            load_s = time.perf_counter() - t_load
        except beliefplan.BeliefPlanError as exc:
            notes.append(f"{fname}: not run ({str(exc).splitlines()[0][:160]}).")
            continue
        arrays = problem.sparse_arrays()
        top = max(budgets)
        ctx.log(f"[{NAME}] {fname}: beliefplan {top:g} s")
        from beliefplan.pomdp.pointbased import solve
        from beliefplan.pomdp.policy import simulate_policy

        sol = solve(arrays, time_budget=top, target_gap=1e-6 if "Tiger" in fname else 1e-4)
        ours = [tuple(h) for h in sol.history]
        tmp = Path(tempfile.mkdtemp(prefix="bp-bench-"))
        pol_ours = tmp / "beliefplan.policy"
        from beliefplan.plans.policy_xml import write_policy

        write_policy(pol_ours, sol.policy.vectors, sol.policy.actions, model=fname)
        theirs: list[tuple[float, ...]] = []
        if bin_dir is not None:
            ctx.log(f"[{NAME}] {fname}: SARSOP {top:g} s")
            sar = run_sarsop(bin_dir, path, top, tmp / "sarsop.policy")
            theirs = sar["history"]
        ref = 60.0 if 60 in budgets else top
        for t in budgets:
            o, s = _at(ours, t), _at(theirs, t)
            rows.append(
                [
                    fname,
                    t,
                    o[0] if o else None,
                    o[1] if o else None,
                    s[0] if s else None,
                    s[1] if s else None,
                    None if not (o and s) else o[0] >= s[0] - 1e-4,
                    None if not (o and s) else o[1] <= s[1] + 1e-4,
                ]
            )
        s_ref = _at(theirs, ref)
        ratio = None
        if s_ref is not None:
            reach = _first_reaching(ours, s_ref[0])
            ratio = None if reach is None else reach / ref
        sim = simulate_policy(sol.policy, episodes=episodes, seed=ctx.seed)
        ps = run_pomdpsim(bin_dir, path, pol_ours, episodes, sim.steps) if bin_dir is not None else None
        sim_rows.append(
            [
                fname,
                sol.lower,
                sim.mean,
                f"[{sim.ci95[0]:.4f}, {sim.ci95[1]:.4f}]",
                sim.ci95[0] - sim.tail <= sol.lower <= sim.ci95[1] + sim.tail,
                None if ps is None else ps[0],
                None if ps is None else f"[{ps[1]:.4f}, {ps[2]:.4f}]",
                None if ps is None else ps[1] <= sol.lower <= ps[2],
                ratio,
            ]
        )
        data.append(
            {
                "model": fname,
                "load_s": load_s,
                "beliefplan": ours,
                "sarsop": theirs,
                "stats": sol.stats.as_dict(),
                "time_ratio": ratio,
                "reference_budget": ref,
            }
        )
        series = [
            {"label": "beliefplan lower", "x": [h[0] for h in ours], "y": [h[1] for h in ours], "style": "-"},
            {"label": "beliefplan upper", "x": [h[0] for h in ours], "y": [h[2] for h in ours], "style": "-"},
        ]
        if theirs:
            series += [
                {
                    "label": "SARSOP lower",
                    "x": [h[0] for h in theirs],
                    "y": [h[1] for h in theirs],
                    "style": "--",
                },
                {
                    "label": "SARSOP upper",
                    "x": [h[0] for h in theirs],
                    "y": [h[2] for h in theirs],
                    "style": "--",
                },
            ]
        plots.append(
            {
                "id": fname.split(".")[0],
                "title": f"{fname}: bounds at the start belief over time",
                "xlabel": "seconds",
                "ylabel": "discounted reward",
                "logx": True,
                "series": series,
            }
        )
        shutil.rmtree(tmp, ignore_errors=True)
    tables = [
        {
            "title": "Bounds at the start belief at the same time budgets (SARSOP's clock and ours)",
            "columns": [
                "model",
                "budget s",
                "beliefplan lower",
                "beliefplan upper",
                "SARSOP lower",
                "SARSOP upper",
                "lower >= SARSOP's",
                "upper <= SARSOP's",
            ],
            "rows": rows,
            "note": "Both solvers run once at the largest budget; the bounds at smaller budgets are read from "  # noqa: E501
            "their bounds over time. Tiger's beliefplan run stops at a gap of 1e-6.",
        },
        {
            "title": "beliefplan's policy simulated by our simulator and by SARSOP's pomdpsim; time ratio",
            "columns": [
                "model",
                "lower bound",
                "ours: mean",
                "ours: 95% CI",
                "lower in CI",
                "pomdpsim: mean",
                "pomdpsim: 95% CI",
                "lower in CI",
                "time ratio (to SARSOP's lower at ref. budget)",
            ],
            "rows": sim_rows,
            "note": f"{episodes} episodes each; the time ratio is beliefplan's time to reach SARSOP's lower bound "  # noqa: E501
            "at the reference budget (60 s in the full suite), divided by that budget.",
        },
    ]
    return {"tables": tables, "plots": plots, "notes": notes, "data": {"models": data}}
