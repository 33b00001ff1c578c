"""Standalone run of the ``dp`` suite: beliefplan against a plain numpy belief-tree DP, and pomdp-py.

``python benchmarks/bench_dp.py [tiny|quick|full]`` (default ``full``) prints the
tables and notes of :mod:`benchmarks.suite_dp` as Markdown on stdout and the
progress on stderr.  The same suite runs under the runner as
``python -m benchmarks --suite full --only dp --out DIR``.
"""

from __future__ import annotations

import sys
from pathlib import Path

if __name__ == "__main__":  # a script of the checkout: `benchmarks` is not installed, its parent is the root
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from benchmarks.machine import machine_info  # noqa: E402
from benchmarks.profiles import PROFILES  # noqa: E402
from benchmarks.report import markdown_table  # noqa: E402
from benchmarks.suite_dp import run  # noqa: E402
from benchmarks.suites import Context  # noqa: E402


def main(argv: list[str] | None = None) -> int:
    """Run the suite under the named profile and print its tables; returns the exit code."""
    args = sys.argv[1:] if argv is None else argv
    name = args[0] if args else "full"
    if name not in PROFILES:
        print(f"usage: python benchmarks/bench_dp.py [{'|'.join(PROFILES)}]", file=sys.stderr)
        return 2
    res = run(Context(profile=PROFILES[name], out=Path("."), log=lambda m: print(m, file=sys.stderr)))
    m = machine_info()
    print(f"Commit {m['git_commit']}, {m['cpu']}, {m['python']}, profile {name}\n")
    for t in res["tables"]:
        print(f"## {t['title']}\n\n{markdown_table(t)}\n")
        if t.get("note"):
            print(t["note"] + "\n")
    print("\n\n".join(res["notes"]))
    return 0


if __name__ == "__main__":
    sys.exit(main())
