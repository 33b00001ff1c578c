"""The ``two-box-calibrate`` subcommand of the ``beliefplan`` CLI.

``beliefplan two-box-calibrate [--scenario FILE.toml] [--param key=value ...]
[--worlds N] [--seed S] [--processes P] [--out FILE.json] [--plot FILE.png]``
runs the real second look (render, LDH matcher, eq.-5 gate) from every
allowed viewpoint (:func:`domains.two_box.calibrate.calibrate`), prints a
summary and writes the calibration where ``beliefplan plan two-box`` finds it
(the cache, or ``--out``).  Loaded through the entry-point group
``beliefplan.commands``.

``beliefplan two-box figures --out DIR [--scenario FILE.toml] [--param
key=value ...] [--only fig4,fig7] [--viewpoint X,Z] [--json]`` draws the paper's
figures of the experiment (:mod:`domains.two_box.figures`) as ``DIR/figN.png``
(entry point ``two-box``).
"""

from __future__ import annotations

import argparse
import os
import sys
from typing import Any

import numpy as np

from beliefplan.errors import InvalidProblem
from beliefplan.plugins import UsageError, check_plot_path, nonneg_int, parse_param, positive_int

__all__ = ["add_command", "handler", "add_two_box_command", "figures_handler"]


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


def _out_folder(path: str) -> str:
    """``--out``: an existing folder, or one to create in an existing folder."""
    full = os.path.abspath(path)
    if os.path.isdir(full):
        return path
    if os.path.exists(full):
        raise UsageError(f"--out {path!r}: not a folder")
    parent = os.path.dirname(full)
    if not os.path.isdir(parent):
        raise UsageError(f"--out {path!r}: folder {parent!r} does not exist")
    return path


def _viewpoint(text: str | None) -> tuple[float, float] | None:
    if text is None:
        return None
    parts = text.split(",")
    try:
        x, z = (float(p) for p in parts)
    except ValueError:
        raise UsageError(f"--viewpoint expects X,Z in metres, got {text!r}") from None
    if not (np.isfinite(x) and np.isfinite(z)):
        raise UsageError(f"--viewpoint expects finite X,Z, got {text!r}")
    return x, z


def figures_handler(args: argparse.Namespace) -> int:
    """Run ``two-box figures``; return the exit code (0)."""
    import json

    from beliefplan.plugins import quiet, report

    from .figures import figure_names, write_figures
    from .problem import TwoBoxProblem
    from .scenario import load_scenario

    try:
        names = figure_names(args.only)
    except InvalidProblem as exc:
        raise UsageError(f"--only: {exc}") from None
    viewpoint = _viewpoint(args.viewpoint)
    params: dict[str, Any] = dict(parse_param(t) for t in args.param or ())
    s = load_scenario(args.scenario, **params)
    if viewpoint is not None:  # in the scenario's world, before anything is rendered
        from .figures import check_viewpoint

        try:
            viewpoint = check_viewpoint(s, viewpoint)
        except InvalidProblem as exc:
            raise UsageError(f"--viewpoint {args.viewpoint}: {exc}") from None
    _out_folder(args.out)
    with quiet(args.json):  # a plug-in's own flags are not seen by the core's --json switch
        report("two-box figures: rendering and matching the first look")
        problem = TwoBoxProblem.from_scenario(s)
        os.makedirs(args.out, exist_ok=True)
        written = write_figures(problem, args.out, only=names, viewpoint=viewpoint)
    stdout = getattr(args, "stdout", None) or sys.stdout
    if args.json:
        stdout.write(json.dumps(written) + "\n")
    else:
        stdout.write("".join(f"{p}\n" for p in written))
    return 0


def add_two_box_command(subparsers: Any) -> argparse.ArgumentParser:
    """Add ``two-box`` (with its sub-command ``figures``) to an argparse ``subparsers`` object."""
    p = subparsers.add_parser("two-box", help="the two-box experiment: the paper's figures",
                              description="The paper's two-box experiment (section VI).")
    sub = p.add_subparsers(dest="two_box_command", metavar="SUBCOMMAND")
    sub.required = True
    f = sub.add_parser(
        "figures", help="draw Figs. 4, 6, 7, 8, 10, 11 and 12 as PNG files",
        description="Draw the paper's figures of the two-box experiment into a folder, "
        "one PNG each (DIR/fig4.png, ...).")
    f.add_argument("--out", required=True, metavar="DIR",
                   help="folder to write to (created if its parent exists)")
    f.add_argument("--scenario", metavar="FILE.toml", help="scenario file (default: the paper's)")
    f.add_argument("--param", action="append", metavar="KEY=VALUE", help="scenario value (repeatable)")
    f.add_argument("--only", metavar="FIGS", help="comma-separated figures, e.g. fig4,fig7 (default: all)")
    f.add_argument("--viewpoint", metavar="X,Z",
                   help="where Fig. 10 looks from (default: the plan's first look)")
    f.add_argument("--json", action="store_true", help="print the files written as a JSON list")
    f.set_defaults(func=figures_handler)
    return p
