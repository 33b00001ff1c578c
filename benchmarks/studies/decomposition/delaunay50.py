"""The quality set Delaunay-50 with more instances than the ``decomposition`` suite's full run.

The suite's full run (8 instances of 60 worlds) left the absolute 95 % intervals of the
decomposed plan and the pessimistic detour overlapping on Delaunay-50 while their paired
difference was clear; the spread there is between instances, so this run doubles them (the
suite's 8 seeds and the next 8, the same recipe) and prints the table row by method::

    python -m benchmarks.studies.decomposition.delaunay50 [--instances 16] [--worlds 60]
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys

from benchmarks import suite_decomposition as suite


class _Log:
    def log(self, msg: str) -> None:
        print(msg, file=sys.stderr, flush=True)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--instances", type=int, default=16)
    ap.add_argument("--worlds", type=int, default=60)
    args = ap.parse_args(argv)
    if not (1 <= args.instances <= 200 and 2 <= args.worlds <= 10_000):
        ap.error("--instances must be in 1..200 and --worlds in 2..10000")
    settings = dataclasses.replace(suite.SETTINGS["full"], sizes=(50,), instances=args.instances,
                                   worlds=args.worlds, mono_budget=2.0)
    layouts = suite.LAYOUTS
    suite.LAYOUTS = ("delaunay",)  # type: ignore[assignment]  # the one layout of this study
    try:
        _, data, _ = suite._quality(_Log(), settings)  # type: ignore[arg-type]
    finally:
        suite.LAYOUTS = layouts
    entry = data[0]
    rows = {m: {k: entry[m][k] for k in ("mean", "ci95", "relative", "relative_ci95")}
            for m in ("decomposed", "optimistic", "pessimistic", "hindsight") if m in entry}
    print(json.dumps({"instances": args.instances, "worlds": args.worlds, "methods": rows,
                      "below_optimistic": entry["below_optimistic"],
                      "below_pessimistic": entry["below_pessimistic"]}, indent=1))
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
