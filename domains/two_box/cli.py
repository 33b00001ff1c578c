"""The ``two-box-calibrate`` subcommand of the ``beliefplan`` CLI.

``beliefplan two-box-calibrate [--scenario FILE.toml] [--param key=value ...]
[--worlds N] [--seed S] [--processes P] [--out FILE.json] [--plot FILE.png]``
runs the real second look (render, LDH matcher, eq.-5 gate) from every
allowed viewpoint (:func:`domains.two_box.calibrate.calibrate`), prints a
summary and writes the calibration where ``beliefplan plan two-box`` finds it
(the cache, or ``--out``).  Loaded through the entry-point group
``beliefplan.commands``.
"""

from __future__ import annotations

import argparse
import os
import sys
from typing import Any

from beliefplan.cli import UsageError, check_plot_path, nonneg_int, parse_param, positive_int
from beliefplan.errors import InvalidProblem

__all__ = ["add_command", "handler"]


def _writable(path: str | None, what: str) -> None:
    if path is None:
        return
    directory = os.path.dirname(os.path.abspath(path))
    if not os.path.isdir(directory):
        raise InvalidProblem(f"cannot write {what} {path!r}: no directory {directory!r}")


def handler(args: argparse.Namespace) -> int:
    """Run ``two-box-calibrate``; return the exit code (0)."""
    from .calibrate import cache_path, calibrate, print_progress
    from .calibration import describe
    from .problem import TwoBoxProblem
    from .scenario import load_scenario

    _writable(args.out, "calibration")
    check_plot_path(args.plot)  # the picture's format before minutes of calibration
    params: dict[str, Any] = dict(parse_param(t) for t in args.param or ())
    if args.worlds is not None:
        params["calibration_worlds"] = args.worlds
    if args.seed is not None:
        params["calibration_seed"] = args.seed
    s = load_scenario(args.scenario, **params)
    if s.calibration_worlds < 1:
        raise UsageError("calibration_worlds must be >= 1 to calibrate")
    ideal = TwoBoxProblem.from_scenario(s, calibration=False)
    cal = calibrate(s, ideal.initial_belief, ideal.viewpoints,
                    worlds_per_combination=s.calibration_worlds, seed=s.calibration_seed,
                    processes=args.processes, progress=None if args.quiet else print_progress)
    out = args.out or str(cache_path(s, ideal.viewpoints, cal.worlds_per_combination, cal.seed))
    os.makedirs(os.path.dirname(os.path.abspath(out)), exist_ok=True)
    cal.save(out)
    stdout = getattr(args, "stdout", None) or sys.stdout
    stdout.write(describe(cal) + f"\nwritten to {out}\n")
    if args.plot:
        from .plots import plot_calibration

        plot_calibration(TwoBoxProblem(s, ideal.view, ideal.viewpoints, calibration=cal), args.plot)
    return 0


def add_command(subparsers: Any) -> argparse.ArgumentParser:
    """Add ``two-box-calibrate`` to an argparse ``subparsers`` object; sets ``func=handler``."""
    p = subparsers.add_parser(
        "two-box-calibrate",
        help="calibrate the two-box second look on the real matcher",
        description="Count, from every allowed viewpoint, which correspondence the rendered and "
        "matched second look reports against the true one; the planner uses these counts.",
    )
    p.add_argument("--scenario", metavar="FILE.toml", help="scenario file (default: the paper's)")
    p.add_argument("--param", action="append", metavar="KEY=VALUE", help="scenario value (repeatable)")
    p.add_argument("--worlds", type=positive_int, help="worlds per combination (default: the scenario's)")
    p.add_argument("--seed", type=nonneg_int, help="seed (default: the scenario's calibration_seed)")
    p.add_argument("--processes", type=positive_int, help="worker processes (default: the cores)")
    p.add_argument("--out", metavar="FILE.json", help="where to write (default: the cache)")
    p.add_argument("--plot", metavar="FILE", help="draw the wrong-report map to FILE")
    p.add_argument("--quiet", action="store_true", help="no progress on stderr")
    p.set_defaults(func=handler)
    return p
