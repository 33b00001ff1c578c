"""The benchmark runner: run the suites, time each, and write the report.

``python -m benchmarks [--suite quick|full] [--only NAME[,NAME]] [--out DIR]``
runs the suites and writes into ``DIR``:

* ``results.json`` -- every figure, with the machine it ran on;
* ``results.md`` -- the same as Markdown tables;
* ``plots/*.png`` -- the plots (matplotlib).

The pieces, one concept a module: :mod:`benchmarks.cli` (the options),
:mod:`benchmarks.suites` (the registry and the context a suite receives),
:mod:`benchmarks.profiles` (how hard the suites work), :mod:`benchmarks.timing`
(side-by-side timing and ratios), :mod:`benchmarks.fitting` (growth laws),
:mod:`benchmarks.machine` (what it ran on) and :mod:`benchmarks.report` (the
writers).  A suite that fails is reported in place and the others still run.
"""

from __future__ import annotations

import sys
import time
import traceback
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from benchmarks.cli import parse_arguments
from benchmarks.machine import machine_info
from benchmarks.profiles import Profile
from benchmarks.report import draw_plots, write_report
from benchmarks.suites import Context, load_suite

__all__ = ["run_suite", "run_suites", "main"]


def run_suite(name: str, ctx: Context) -> dict[str, Any]:
    """Run one registered suite and draw its plots; a failure becomes ``skipped`` with its traceback.

    Parameters
    ----------
    name : str
        A key of :data:`benchmarks.suites.SUITES`.
    ctx : Context

    Returns
    -------
    dict
        The suite's result with ``name``, ``title`` and ``seconds`` set.
    """
    mod = load_suite(name)
    ctx.log(f"[{name}] {mod.TITLE}")
    ts = time.perf_counter()
    try:
        res = mod.run(ctx)
    except Exception as exc:  # a failing suite is reported, the others still run
        ctx.log(f"[{name}] FAILED: {type(exc).__name__}: {exc}")
        res = {"skipped": f"failed with {type(exc).__name__}: {exc}",
               "traceback": traceback.format_exc()}
    res.setdefault("name", name)
    res.setdefault("title", mod.TITLE)
    res["seconds"] = time.perf_counter() - ts
    draw_plots(name, res, ctx.out, log=ctx.log)
    ctx.log(f"[{name}] done in {res['seconds']:.1f} s")
    return res


def run_suites(
    names: Sequence[str], profile: Profile, out: Path, *, log: Callable[[str], None] | None = None
) -> dict[str, Any]:
    """Run the named suites and write ``results.json``, ``results.md`` and the plots into ``out``.

    Parameters
    ----------
    names : sequence of str
        Keys of :data:`benchmarks.suites.SUITES`, run in this order.
    profile : Profile
    out : pathlib.Path
        Created if missing.
    log : callable, optional
        Receives the progress lines.

    Returns
    -------
    dict
        The report: ``profile``, ``machine``, ``suites`` and ``seconds``.
    """
    out.mkdir(parents=True, exist_ok=True)
    ctx = Context(profile=profile, out=out, log=log or (lambda msg: None))
    t0 = time.perf_counter()
    suites = [run_suite(name, ctx) for name in names]
    report = {"profile": profile.name, "machine": machine_info(), "suites": suites,
              "seconds": time.perf_counter() - t0}
    write_report(report, out)
    return report


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``python -m benchmarks``; returns the exit code."""
    args = parse_arguments(argv)
    t0 = time.perf_counter()

    def log(msg: str) -> None:
        if not args.quiet:
            print(f"{time.perf_counter() - t0:7.1f}s {msg}", file=sys.stderr, flush=True)

    report = run_suites(args.names, args.profile, args.out, log=log)
    log(f"wrote {args.out / 'results.json'}, {args.out / 'results.md'} and {args.out / 'plots'}/ "
        f"in {report['seconds']:.1f} s")
    return 0
