"""Sparse models: loading the standard models, and the finite-horizon search on dense and sparse arrays.

Part 1, loading.  Each model of ``../shared/pomdp-models`` (issue 21: Tiger,
Hallway2, TagAvoid in both formats, RockSample(4,4) and (5,5) as ``.pomdp``,
RockSample(7,8) and (11,11) as ``.pomdpx``) and the two shipped Tiger files
are read by :func:`domains.pomdp_file.read_model` and handed over as
:meth:`~beliefplan.DiscretePOMDP.sparse_arrays`, each in a fresh Python process:
the table gives its wall seconds (imports included: about 0.6 s), its peak
resident memory (``os.wait4``), the flat sizes, the stored non-zeros and how
``T`` and ``O`` are held.

Part 2, the search.  For each model and horizon, :func:`beliefplan.plan` on
the same :class:`~beliefplan.DiscretePOMDP` with the search's dense arrays
(the products ``T O`` as one ``(S, A S Z)`` array, dense bounds) and with its
CSR arrays, side by side (interleaved after a warm-up): *first* is a plan on
a problem whose arrays and bounds are not built yet (what one ``beliefplan
plan`` costs), *again* a plan with them cached.  The values must agree to
1e-9; ``default`` says which path :func:`beliefplan.pomdp.storage.dense_search`
picks, and the ratio is dense / sparse (above 1: sparse is faster).

Runnable alone: ``python benchmarks/bench_sparse.py [tiny|quick|full]``, or as the
runner suite ``sparse`` (``python -m benchmarks --suite full --only sparse``).
"""

from __future__ import annotations

import functools
import json
import os
import sys
import time
from pathlib import Path
from typing import Any

if __name__ == "__main__":  # a script of the checkout: `benchmarks` is not installed, its parent is the root
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import beliefplan  # noqa: E402
from benchmarks.profiles import PROFILES  # noqa: E402
from benchmarks.suites import Context  # noqa: E402
from benchmarks.timing import measure, paired_ratio  # noqa: E402

NAME = "sparse"
TITLE = "Sparse models: loading the standard models; dense vs sparse finite-horizon search"

ROOT = Path(__file__).resolve().parents[1]
#: The standard models of issue 21, beside the repository.
MODELS = ROOT.parent / "shared" / "pomdp-models"
CASSANDRA = ROOT / "benchmarks" / "data" / "cassandra"
SHIPPED = ROOT / "domains" / "data"

LOADS = ("Tiger.pomdp", "Tiger.pomdpx", "Hallway2.pomdp", "Hallway2.pomdpx", "TagAvoid.pomdp",
         "TagAvoid.pomdpx", "RockSample_4_4.pomdp", "RockSample_5_5.pomdp", "RockSample_7_8.pomdpx",
         "RockSample_11_11.pomdpx")
#: (file, horizon in quick, in full); dense None: its dense arrays are not tried (they would not fit).
SEARCHES: tuple[tuple[str, int, int, bool], ...] = (
    ("cassandra/tiger.95.POMDP", 6, 10, True),
    ("cassandra/cheese.95.POMDP", 5, 8, True),
    ("cassandra/1d.pomdp", 5, 8, True),
    ("cassandra/bridge-repair.POMDP", 3, 4, True),
    ("random-s12-a3-z3", 3, 4, True),
    ("random-s40-a4-z4", 2, 3, True),
    ("models/Hallway2.pomdp", 2, 3, True),
    ("models/RockSample_4_4.pomdp", 3, 5, True),
    ("models/RockSample_5_5.pomdp", 2, 3, True),
    ("models/TagAvoid.pomdp", 1, 2, True),
    ("models/RockSample_7_8.pomdpx", 1, 2, False),
)
_LOAD_CODE = """
import json, sys, time
t0 = time.perf_counter()
from domains.pomdp_file import read_model
m = read_model(sys.argv[1])
a = m.sparse_arrays()
print(json.dumps({"seconds_in": time.perf_counter() - t0, "S": a.n_states, "A": a.n_actions,
                  "Z": a.n_observations, "nnz": a.nnz, "storage": m.storage,
                  "observed": None if a.observed is None else a.n_observed, "bytes": m.nbytes}))
"""


def load_one(path: Path) -> dict[str, Any]:
    """Read ``path`` in a fresh process: wall seconds, its own peak RSS (MiB, ``os.wait4``), the model."""
    t0 = time.perf_counter()
    r, w = os.pipe()
    pid = os.fork()
    if pid == 0:  # the child: run the loader with stdout on the pipe
        os.close(r)
        os.dup2(w, 1)
        os.execv(sys.executable, [sys.executable, "-c", _LOAD_CODE, str(path)])
    os.close(w)
    with os.fdopen(r) as f:
        out = f.read()
    _, status, usage = os.wait4(pid, 0)
    seconds = time.perf_counter() - t0
    if status != 0 or not out.strip():
        return {"file": path.name, "error": f"exit status {status}"}
    return {"file": path.name, "seconds": seconds, "peak_mib": usage.ru_maxrss / 1024.0, **json.loads(out)}


def _problem(spec: str) -> beliefplan.DiscretePOMDP | None:
    from domains.pomdp_file import read_model

    kind, _, rest = spec.partition("/")
    if kind == "cassandra":
        return read_model(CASSANDRA / rest)
    if kind == "models":
        return read_model(MODELS / rest) if (MODELS / rest).exists() else None
    from benchmarks.suite_dp import random_problem

    _, s, a, z = spec.split("-")
    return random_problem(int(s[1:]), int(a[1:]), int(z[1:]), seed=int(s[1:]))[0]


def _force(m: beliefplan.DiscretePOMDP, dense: bool | None) -> None:
    """Make the search use dense (True) or CSR (False) arrays on ``m``, with nothing cached."""
    m.__dict__.pop("_search_matrices", None)
    m._alpha_bounds = None
    m._ranges = []
    m.__dict__["_force_dense_search"] = dense


def search_row(spec: str, horizon: int, try_dense: bool, repeats: int) -> dict[str, Any] | None:
    import copy

    m = _problem(spec)
    if m is None:
        return None
    n_a, n_s, n_z = len(m.C), m.n_states, m.n_observations
    default = "dense" if m._dense_search() else "sparse"
    paths = {"sparse": False, "dense": True} if try_dense else {"sparse": False}
    models = {k: copy.copy(m) for k in paths}
    for k, dense in paths.items():
        models[k].__dict__ = dict(m.__dict__)
        _force(models[k], dense)

    def first(k: str) -> Any:
        _force(models[k], paths[k])
        return beliefplan.plan(models[k], horizon=horizon)

    def again(k: str) -> Any:
        return beliefplan.plan(models[k], horizon=horizon)

    t_first = measure({k: functools.partial(first, k) for k in paths}, repeats=repeats, memory=False)
    for k in paths:  # build the arrays once, then time plans with them cached
        first(k)
    t_again = measure({k: functools.partial(again, k) for k in paths}, repeats=repeats, memory=False)
    values = {k: t_first[k].result.expected_cost for k in paths}
    agree = max(values.values()) - min(values.values()) <= 1e-9 * max(1.0, *(abs(v) for v in values.values()))
    if not agree:
        raise AssertionError(f"{spec}: dense and sparse searches disagree: {values}")
    row: dict[str, Any] = {"problem": m.name, "S": n_s, "A": n_a, "Z": n_z, "horizon": horizon,
                           "nnz_TO_fraction": _density(m), "default": default,
                           "value": t_first["sparse"].result.expected_reward
                           if m.rewards else t_first["sparse"].result.expected_cost,
                           "nodes": t_first["sparse"].result.stats.nodes_expanded}
    for k in paths:
        row[f"{k}_first_s"] = t_first[k].median
        row[f"{k}_again_s"] = t_again[k].median
    if "dense" in paths:
        row["ratio_first"] = paired_ratio(t_first["dense"], t_first["sparse"])[0]
        row["ratio_again"] = paired_ratio(t_again["dense"], t_again["sparse"])[0]
    return row


def _density(m: beliefplan.DiscretePOMDP) -> float:
    """Non-zeros of the products T_a(s, s') O_a(s', o) over their A S^2 Z entries."""
    import numpy as np

    T, O = m._T.to_csr(), m._O.to_csr()  # noqa: E741
    nnz = sum(int(np.diff(O[a].indptr)[T[a].indices].sum()) for a in range(len(T)))
    return nnz / float(len(T) * m.n_states**2 * m.n_observations)


def run(ctx: Context) -> dict[str, Any]:
    prof = ctx.profile
    full = prof.name == "full"
    loads = []
    files = [SHIPPED / "tiger.95.pomdp", SHIPPED / "tiger.95.pomdpx"]
    files += [MODELS / f for f in LOADS if (MODELS / f).exists()] if prof.name != "tiny" else []
    for f in files:
        got = load_one(f)
        ctx.log(f"[sparse] load {f.name}: {got.get('seconds', 0):.2f} s, {got.get('peak_mib') or 0:.0f} MiB")
        loads.append(got)
    rows = []
    searches = SEARCHES[:2] if prof.name == "tiny" else SEARCHES
    for spec, h_quick, h_full, try_dense in searches:
        h = h_full if full else (2 if prof.name == "tiny" else h_quick)
        row = search_row(spec, h, try_dense, prof.repeats)
        if row is None:
            continue
        ctx.log(f"[sparse] {row['problem']} h={h}: dense {row.get('dense_first_s', float('nan')):.3f} s, "
                f"sparse {row['sparse_first_s']:.3f} s")
        rows.append(row)
    load_table = {
        "title": "Loading the standard models (read_model + sparse_arrays, one fresh process each)",
        "columns": ["file", "seconds", "peak RSS MiB", "states", "actions", "observations", "non-zeros",
                    "T held", "O held", "fully observed values"],
        "rows": [[d["file"], d.get("seconds"), d.get("peak_mib"), d.get("S"), d.get("A"), d.get("Z"),
                  d.get("nnz"), (d.get("storage") or {}).get("T"), (d.get("storage") or {}).get("O"),
                  d.get("observed")] for d in loads],
    }
    search_table = {
        "title": "Finite-horizon search: dense vs sparse arrays (median seconds; ratio dense / sparse)",
        "columns": ["problem", "S", "A", "Z", "h", "T.O density", "default", "value", "nodes",
                    "dense first", "sparse first", "ratio first", "dense again", "sparse again",
                    "ratio again"],
        "rows": [[r["problem"], r["S"], r["A"], r["Z"], r["horizon"], r["nnz_TO_fraction"], r["default"],
                  r["value"], r["nodes"], r.get("dense_first_s"), r["sparse_first_s"], r.get("ratio_first"),
                  r.get("dense_again_s"), r["sparse_again_s"], r.get("ratio_again")] for r in rows],
    }
    return {"tables": [load_table, search_table], "notes": [], "plots": [],
            "data": {"loads": loads, "searches": rows}}


if __name__ == "__main__":
    profile = PROFILES[sys.argv[1] if len(sys.argv) > 1 else "quick"]
    out = run(Context(profile=profile, out=Path("."), log=print))
    for table in out["tables"]:
        print("\n" + table["title"])
        print(" | ".join(table["columns"]))
        for r in table["rows"]:
            print(" | ".join(f"{x:.4g}" if isinstance(x, float) else str(x) for x in r))
