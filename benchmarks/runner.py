"""The benchmark runner: suites, side-by-side timing, and the JSON / Markdown / plot writers.

``python -m benchmarks [--suite quick|full] [--only NAME[,NAME]] [--out DIR]``
runs the suites and writes into ``DIR``:

* ``results.json`` -- every figure, with the machine it ran on;
* ``results.md`` -- the same as Markdown tables;
* ``plots/*.png`` -- the plots (matplotlib).

Timing follows one rule so that ratios hold on a noisy machine: everything
compared is measured side by side in the same run, interleaved (A B A B ...),
after one untimed warm-up call each, with ``time.perf_counter`` in-process;
the tables give the median and the spread (min-max) of the repeats, and a
ratio is the median of the per-repeat ratios.  Peak memory comes from a
separate :mod:`tracemalloc` run (tracing slows the code, so it is never timed).

A suite is a module ``benchmarks.suite_<name>`` (or ``benchmarks.bench_core``
for ``core``) with ``NAME``, ``TITLE`` and ``run(ctx) -> dict``; the dict holds
``tables`` (title, columns, rows, note), ``plots`` (line-plot specs),
``notes`` and free-form ``data``.  Suites never assert anything about speed.
"""

from __future__ import annotations

import argparse
import gc
import importlib
import json
import math
import os
import platform
import statistics
import subprocess
import sys
import time
import tracemalloc
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

__all__ = [
    "Profile",
    "PROFILES",
    "SUITES",
    "Context",
    "Timing",
    "measure",
    "paired_ratio",
    "fit_power",
    "fit_exponential",
    "machine_info",
    "run_suites",
    "main",
]

#: Suite name -> module.
SUITES: dict[str, str] = {
    "core": "benchmarks.bench_core",
    "peers": "benchmarks.suite_peers",
    "variants": "benchmarks.suite_variants",
    "baselines": "benchmarks.suite_baselines",
    "scaling": "benchmarks.suite_scaling",
    "dp": "benchmarks.suite_dp",
}


@dataclass(frozen=True)
class Profile:
    """How hard the suites work.  ``quick`` is the CI smoke run, ``full`` the recorded one.

    ``tiny`` exists for the test-suite: it exercises every code path in seconds.
    """

    name: str
    repeats: int  # timed repeats of each side-by-side measurement
    slow_seconds: float  # calls slower than this are timed once more at most, memory not traced
    episodes: int  # simulation episodes per policy
    peer_budget: float  # seconds one pomdp-py call may be predicted to take
    pouct_sims: tuple[int, ...]
    pouct_trials: int
    peer_converge_max: int  # longest horizon of the convergence table
    core_horizons: int  # tiger-reset horizons 1..n with and without memoization
    core_nomemo_budget: float  # predicted seconds one no-memo call may take
    core_largest_budget: float  # "largest horizon solved in this many seconds"
    exhaustive_budget: float  # seconds the exhaustive DP may take when choosing a horizon
    max_horizon: int  # horizon cap when choosing one adaptively
    scaling_horizons: tuple[int, ...]
    scaling_halvings: int  # grid spacing halved this many times
    domains: tuple[str, ...] = ("tiger", "tiger-reset", "corridor", "light-dark", "two-box")
    # episodes per policy where each step renders and matches a stereo pair (two-box: ~0.05 s)
    rendering_episodes: int | None = None


PROFILES: dict[str, Profile] = {
    "tiny": Profile("tiny", repeats=1, slow_seconds=0.2, episodes=30, peer_budget=0.05,
                    pouct_sims=(10,), pouct_trials=2, peer_converge_max=10, core_horizons=3,
                    core_nomemo_budget=0.05,
                    core_largest_budget=0.05, exhaustive_budget=0.02, max_horizon=2,
                    scaling_horizons=(1, 2), scaling_halvings=1, domains=("tiger", "tiger-reset")),
    "quick": Profile("quick", repeats=3, slow_seconds=1.0, episodes=300, peer_budget=0.5,
                     pouct_sims=(10, 100, 1000), pouct_trials=10, peer_converge_max=100, core_horizons=10,
                     core_nomemo_budget=0.5, core_largest_budget=1.0, exhaustive_budget=0.3,
                     max_horizon=6, scaling_horizons=(1, 2, 4, 8, 16), scaling_halvings=2,
                     rendering_episodes=100),
    "full": Profile("full", repeats=5, slow_seconds=5.0, episodes=3000, peer_budget=60.0,
                    pouct_sims=(10, 100, 1000, 10000), pouct_trials=100,
                    peer_converge_max=400, core_horizons=10,
                    core_nomemo_budget=60.0, core_largest_budget=10.0, exhaustive_budget=5.0,
                    max_horizon=12, scaling_horizons=(1, 2, 4, 8, 16, 32, 64, 128, 256),
                    scaling_halvings=2),
}


@dataclass
class Context:
    """What a suite receives: the profile, the output directory and a progress logger."""

    profile: Profile
    out: Path
    log: Callable[[str], None] = field(default=lambda msg: None)
    seed: int = 20240601

    @property
    def plots(self) -> Path:
        p = self.out / "plots"
        p.mkdir(parents=True, exist_ok=True)
        return p


# ------------------------------------------------------------------ timing
@dataclass
class Timing:
    """Repeated wall-clock timings of one callable, its peak memory and its last result."""

    samples: list[float]
    peak_kib: float | None
    result: Any = field(repr=False, default=None)

    @property
    def median(self) -> float:
        return statistics.median(self.samples)

    @property
    def spread(self) -> tuple[float, float]:
        return (min(self.samples), max(self.samples))

    def as_dict(self) -> dict[str, Any]:
        return {"median_s": self.median, "min_s": self.spread[0], "max_s": self.spread[1],
                "samples_s": list(self.samples), "peak_kib": self.peak_kib}


def _time_once(fn: Callable[[], Any]) -> tuple[float, Any]:
    gc.collect()
    t0 = time.perf_counter()
    r = fn()
    return time.perf_counter() - t0, r


def _peak_memory(fn: Callable[[], Any]) -> float:
    gc.collect()
    tracemalloc.start()
    try:
        fn()
        return tracemalloc.get_traced_memory()[1] / 1024.0
    finally:
        tracemalloc.stop()


def measure(
    fns: dict[str, Callable[[], Any]],
    *,
    repeats: int,
    slow_seconds: float = math.inf,
    warmup: bool = True,
    memory: bool = True,
) -> dict[str, Timing]:
    """Time the callables side by side: warm-up, then ``repeats`` interleaved rounds.

    A callable whose warm-up takes longer than ``slow_seconds`` is not timed
    again: its warm-up is its only sample (and its memory is not traced), so
    that a slow reference cannot eat the budget; the table says ``n=1``.
    """
    samples: dict[str, list[float]] = {k: [] for k in fns}
    results: dict[str, Any] = {}
    slow: set[str] = set()
    if warmup:
        for k, fn in fns.items():
            dt, results[k] = _time_once(fn)
            if dt > slow_seconds:
                slow.add(k)
                samples[k].append(dt)
    for _ in range(max(1, repeats)):
        for k, fn in fns.items():
            if k in slow:
                continue
            dt, results[k] = _time_once(fn)
            samples[k].append(dt)
    out = {}
    for k, fn in fns.items():
        peak = _peak_memory(fn) if memory and k not in slow else None
        out[k] = Timing(samples[k], peak, results.get(k))
    return out


def paired_ratio(a: Timing, b: Timing) -> tuple[float, float, float]:
    """``a / b`` as (median, min, max) over paired repeats (falls back to medians)."""
    n = min(len(a.samples), len(b.samples))
    if n == 0:
        return (math.nan, math.nan, math.nan)
    pairs = [x / y for x, y in zip(a.samples[-n:], b.samples[-n:]) if y > 0]
    if not pairs or len(a.samples) != len(b.samples):
        r = a.median / b.median if b.median > 0 else math.inf
        return (r, r, r)
    return (statistics.median(pairs), min(pairs), max(pairs))


def _linfit(xs: Sequence[float], ys: Sequence[float]) -> tuple[float, float, float]:
    n = len(xs)
    mx, my = sum(xs) / n, sum(ys) / n
    sxx = sum((x - mx) ** 2 for x in xs)
    if n < 2 or sxx == 0:
        return (math.nan, math.nan, math.nan)
    sxy = sum((x - mx) * (y - my) for x, y in zip(xs, ys))
    slope = sxy / sxx
    icpt = my - slope * mx
    ss_tot = sum((y - my) ** 2 for y in ys)
    ss_res = sum((y - icpt - slope * x) ** 2 for x, y in zip(xs, ys))
    r2 = 1.0 - ss_res / ss_tot if ss_tot > 0 else 1.0
    return slope, icpt, r2


def fit_power(xs: Sequence[float], ys: Sequence[float]) -> dict[str, float]:
    """Least-squares fit of ``y = c * x**k`` in log-log: ``{"exponent": k, "r2": ...}``."""
    pts = [(math.log(x), math.log(y)) for x, y in zip(xs, ys) if x > 0 and y > 0]
    if len(pts) < 2:
        return {"exponent": math.nan, "r2": math.nan}
    k, c, r2 = _linfit([p[0] for p in pts], [p[1] for p in pts])
    return {"exponent": k, "coefficient": math.exp(c), "r2": r2}


def fit_exponential(xs: Sequence[float], ys: Sequence[float]) -> dict[str, float]:
    """Fit ``y = c * g**x`` (log-linear): ``{"growth": g, "r2": ...}``."""
    pts = [(float(x), math.log(y)) for x, y in zip(xs, ys) if y > 0]
    if len(pts) < 2:
        return {"growth": math.nan, "r2": math.nan}
    k, c, r2 = _linfit([p[0] for p in pts], [p[1] for p in pts])
    return {"growth": math.exp(k), "coefficient": math.exp(c), "r2": r2}


# ----------------------------------------------------------------- machine
def _cpu_model() -> str:
    try:
        with open("/proc/cpuinfo", encoding="utf-8") as f:
            for line in f:
                if line.lower().startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def _version(dist: str) -> str | None:
    from importlib import metadata

    try:
        return metadata.version(dist)
    except metadata.PackageNotFoundError:
        return None


def machine_info() -> dict[str, Any]:
    """CPU, cores, OS, Python and the versions of the packages that matter."""
    commit = None
    try:
        commit = subprocess.run(
            ["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True, timeout=5,
            cwd=Path(__file__).resolve().parent,
        ).stdout.strip() or None
    except (OSError, subprocess.SubprocessError):
        pass
    try:
        affinity = len(os.sched_getaffinity(0))
    except (AttributeError, OSError):
        affinity = None
    return {
        "cpu": _cpu_model(),
        "cores_logical": os.cpu_count(),
        "cores_usable": affinity,
        "os": platform.platform(),
        "python": f"{platform.python_implementation()} {platform.python_version()}",
        "packages": {d: _version(d) for d in ("beliefplan", "numpy", "scipy", "filterpy",
                                              "networkx", "matplotlib", "pomdp-py")},
        "git_commit": commit,
        "date": time.strftime("%Y-%m-%d %H:%M:%S %z"),
    }


# ----------------------------------------------------------------- writers
def _cell(v: Any) -> str:
    if v is None:
        return "—"
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, float):
        if math.isnan(v):
            return "—"
        if math.isinf(v):
            return "∞" if v > 0 else "-∞"
        a = abs(v)
        if a != 0 and (a < 1e-3 or a >= 1e6):
            return f"{v:.3e}"
        return f"{v:.4g}" if a < 100 else f"{v:.1f}"
    return str(v).replace("|", "\\|")


def markdown_table(table: dict[str, Any]) -> str:
    """A suite table (``columns``, ``rows``) as a Markdown table."""
    cols = table["columns"]
    lines = ["| " + " | ".join(cols) + " |", "|" + "---|" * len(cols)]
    for row in table["rows"]:
        lines.append("| " + " | ".join(_cell(v) for v in row) + " |")
    return "\n".join(lines)


def render_markdown(report: dict[str, Any]) -> str:
    """The whole report as Markdown: machine, then each suite's notes and tables."""
    m = report["machine"]
    pk = ", ".join(f"{k} {v}" for k, v in m["packages"].items() if v)
    out = [
        f"# beliefplan benchmarks ({report['profile']} suite)",
        "",
        f"- Machine: {m['cpu']}, {m['cores_logical']} logical cores"
        + (f" ({m['cores_usable']} usable)" if m.get("cores_usable") else ""),
        f"- OS: {m['os']}; Python: {m['python']}",
        f"- Packages: {pk}",
        f"- Commit: {m.get('git_commit') or 'unknown'}; date: {m['date']}",
        f"- Total time: {report['seconds']:.1f} s",
        "",
        "Timings: median of interleaved repeats (A B A B ...) after a warm-up, "
        "`time.perf_counter`, in one process; spread is min-max; ratios are medians "
        "of per-repeat ratios.  Peak memory: tracemalloc, in a separate run.",
        "",
    ]
    for s in report["suites"]:
        out += [f"## {s['title']}", ""]
        if s.get("skipped"):
            out += [f"*Skipped: {s['skipped']}*", ""]
        for note in s.get("notes", []):
            out += [note, ""]
        for t in s.get("tables", []):
            out += [f"### {t['title']}", "", markdown_table(t), ""]
            if t.get("note"):
                out += [t["note"], ""]
        for p in s.get("plots", []):
            if p.get("file"):
                out += [f"![{p['title']}](plots/{Path(p['file']).name})", ""]
        out += [f"*Suite time: {s.get('seconds', 0.0):.1f} s*", ""]
    return "\n".join(out).rstrip() + "\n"


def draw_plot(spec: dict[str, Any], path: Path) -> None:
    """Render a line-plot spec: ``title``, ``xlabel``, ``ylabel``, ``series``, ``logx``, ``logy``."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6.4, 4.2))
    for s in spec["series"]:
        pts = [(x, y) for x, y in zip(s["x"], s["y"]) if y is not None and not
               (isinstance(y, float) and math.isnan(y))]
        if pts:
            ax.plot([p[0] for p in pts], [p[1] for p in pts], s.get("style", "o-"), label=s["label"])
    if spec.get("logx"):
        ax.set_xscale("log")
    if spec.get("logy"):
        ax.set_yscale("log")
    for h in spec.get("hlines", []):
        ax.axhline(h["y"], ls="--", color="0.4", lw=1)
        ax.annotate(h["label"], (0.01, h["y"]), xycoords=("axes fraction", "data"), fontsize=8,
                    va="bottom")
    ax.set_xlabel(spec.get("xlabel", ""))
    ax.set_ylabel(spec.get("ylabel", ""))
    ax.set_title(spec["title"], fontsize=10)
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def _jsonable(v: Any) -> Any:
    if isinstance(v, float):
        return v if math.isfinite(v) else (None if math.isnan(v) else ("inf" if v > 0 else "-inf"))
    if isinstance(v, dict):
        return {str(k): _jsonable(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [_jsonable(x) for x in v]
    if v is None or isinstance(v, (bool, int, str)):
        return v
    try:
        import numpy as np

        if isinstance(v, np.generic):
            return _jsonable(v.item())
        if isinstance(v, np.ndarray):
            return _jsonable(v.tolist())
    except ImportError:  # pragma: no cover
        pass
    return str(v)


# ------------------------------------------------------------------ running
def run_suites(
    names: Sequence[str], profile: Profile, out: Path, *, log: Callable[[str], None] | None = None
) -> dict[str, Any]:
    """Run the named suites and write ``results.json``, ``results.md`` and the plots into ``out``."""
    out.mkdir(parents=True, exist_ok=True)
    log = log or (lambda msg: None)
    ctx = Context(profile=profile, out=out, log=log)
    t0 = time.perf_counter()
    suites = []
    for name in names:
        mod = importlib.import_module(SUITES[name])
        log(f"[{name}] {mod.TITLE}")
        ts = time.perf_counter()
        try:
            res = mod.run(ctx)
        except Exception as exc:  # a failing suite is reported, the others still run
            import traceback

            log(f"[{name}] FAILED: {type(exc).__name__}: {exc}")
            res = {"skipped": f"failed with {type(exc).__name__}: {exc}",
                   "traceback": traceback.format_exc()}
        res.setdefault("name", name)
        res.setdefault("title", mod.TITLE)
        res["seconds"] = time.perf_counter() - ts
        for i, spec in enumerate(res.get("plots", [])):
            path = ctx.plots / f"{name}-{spec.get('id', i)}.png"
            try:
                draw_plot(spec, path)
                spec["file"] = str(path.relative_to(out))
            except Exception as exc:  # plotting must never lose the figures
                log(f"[{name}] plot {spec.get('title')!r} failed: {exc}")
        log(f"[{name}] done in {res['seconds']:.1f} s")
        suites.append(res)
    report = {"profile": profile.name, "machine": machine_info(), "suites": suites,
              "seconds": time.perf_counter() - t0}
    (out / "results.json").write_text(json.dumps(_jsonable(report), indent=1) + "\n", encoding="utf-8")
    (out / "results.md").write_text(render_markdown(report), encoding="utf-8")
    return report


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> None:  # one line on stderr, exit code 2
        self.exit(2, f"{self.prog}: error: {message}\n")


def _parser() -> argparse.ArgumentParser:
    p = _Parser(prog="python -m benchmarks", description="Run the beliefplan benchmark suites.")
    p.add_argument("--suite", default="quick", choices=sorted(PROFILES),
                   help="quick (CI smoke, < 2 min), full (the recorded run, < 30 min); tiny is for tests")
    p.add_argument("--only", default=None, metavar="NAME",
                   help=f"comma-separated suites to run (of {', '.join(SUITES)})")
    p.add_argument("--out", default="benchmark-results", metavar="DIR",
                   help="directory for results.json, results.md and plots/ (default: %(default)s)")
    p.add_argument("--quiet", action="store_true", help="no progress lines")
    return p


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``python -m benchmarks``; returns the exit code."""
    parser = _parser()
    args = parser.parse_args(argv)
    names = list(SUITES)
    if args.only:
        names = [n.strip() for n in args.only.split(",") if n.strip()]
        bad = [n for n in names if n not in SUITES]
        if bad or not names:
            parser.error(f"unknown suite {bad[0] if bad else args.only!r}; choose from {', '.join(SUITES)}")
    out = Path(args.out)
    if out.exists() and not out.is_dir():
        parser.error(f"--out {args.out!r} exists and is not a directory")
    t0 = time.perf_counter()

    def log(msg: str) -> None:
        if not args.quiet:
            print(f"{time.perf_counter() - t0:7.1f}s {msg}", file=sys.stderr, flush=True)

    report = run_suites(names, PROFILES[args.suite], out, log=log)
    log(f"wrote {out / 'results.json'}, {out / 'results.md'} and {out / 'plots'}/ "
        f"in {report['seconds']:.1f} s")
    return 0
