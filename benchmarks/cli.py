"""The command line of ``python -m benchmarks``: its options and their checks.

``python -m benchmarks [--suite quick|full] [--only NAME[,NAME]] [--out DIR] [--quiet]``;
a bad option is one line on stderr and exit code 2, never a traceback.
"""

from __future__ import annotations

import argparse
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import NoReturn

from benchmarks.profiles import PROFILES, Profile
from benchmarks.suites import SUITES

__all__ = ["Arguments", "parse_arguments"]


@dataclass(frozen=True)
class Arguments:
    """What the command line asks for."""

    names: list[str]  # the suites to run, in order
    profile: Profile
    out: Path
    quiet: bool


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> NoReturn:  # one line on stderr, exit code 2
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


def parse_arguments(argv: Sequence[str] | None = None) -> Arguments:
    """Parse and check ``argv`` (default: ``sys.argv[1:]``); exits with code 2 on a bad option.

    Parameters
    ----------
    argv : sequence of str, optional

    Returns
    -------
    Arguments
    """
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
    return Arguments(names=names, profile=PROFILES[args.suite], out=out, quiet=args.quiet)
