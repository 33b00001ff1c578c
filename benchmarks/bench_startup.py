"""Start-up benchmark: the CPU time of ``import beliefplan`` and of the first commands.

Each command runs as a fresh process; the commands take turns (A B C ... A B C
...) after one untimed warm-up round, and a run's CPU time (user + system) is
the change of :func:`resource.getrusage` ``(RUSAGE_CHILDREN)`` across it.  The
table gives the median CPU and wall seconds and the median of the per-round
ratios to ``python -c "import numpy"``, which hold on a loaded machine even
when the absolute times do not.

Run ``python benchmarks/bench_startup.py [--repeats R] [--pomdp FILE]``.  The
commands are the console script's, run as ``python -m beliefplan.cli`` (the
same code without the launcher).
"""

from __future__ import annotations

import argparse
import resource
import statistics
import subprocess
import sys
import time
from pathlib import Path

TIGER = Path(__file__).resolve().parents[1] / "domains" / "data" / "tiger.95.pomdp"


def commands(pomdp: str) -> dict[str, list[str]]:
    """The commands compared, by label; the first is the reference."""
    py, cli = sys.executable, [sys.executable, "-m", "beliefplan.cli"]
    return {
        "import numpy": [py, "-c", "import numpy"],
        "import beliefplan": [py, "-c", "import beliefplan"],
        "beliefplan domains": [*cli, "domains"],
        "beliefplan plan tiger": [*cli, "plan", "tiger"],
        "beliefplan plan FILE.pomdp": [*cli, "plan", pomdp],
    }


def run_once(argv: list[str]) -> tuple[float, float]:
    """CPU seconds (user + system) and wall seconds of one run of ``argv``.

    Raises
    ------
    RuntimeError
        If the command exits with a non-zero status (its stderr is quoted).
    """
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    proc = subprocess.run(argv, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, check=False)
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    if proc.returncode != 0:
        raise RuntimeError(f"{' '.join(argv)!r} exited with {proc.returncode}: "
                           f"{proc.stderr.decode(errors='replace').strip()[-300:]}")
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return cpu, wall


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=7, help="timed rounds (default 7)")
    ap.add_argument("--pomdp", default=str(TIGER), help="the .pomdp file to plan (default: tiger.95)")
    args = ap.parse_args()
    if args.repeats < 1:
        ap.error(f"--repeats must be >= 1, got {args.repeats}")
    cmds = commands(args.pomdp)
    ref = next(iter(cmds))
    for argv in cmds.values():  # warm-up: file caches, .pyc files
        run_once(argv)
    cpu: dict[str, list[float]] = {k: [] for k in cmds}
    wall: dict[str, list[float]] = {k: [] for k in cmds}
    for _ in range(args.repeats):
        for label, argv in cmds.items():
            c, w = run_once(argv)
            cpu[label].append(c)
            wall[label].append(w)
    print(f"python {sys.version.split()[0]}, {args.repeats} interleaved rounds after one warm-up; "
          "medians; ratio = median over rounds of CPU / CPU of the reference")
    print(f"{'command':<28} {'cpu s':>7} {'wall s':>7} {'cpu / ' + ref:>20}")
    for label in cmds:
        ratios = [c / r for c, r in zip(cpu[label], cpu[ref])]
        print(f"{label:<28} {statistics.median(cpu[label]):7.3f} {statistics.median(wall[label]):7.3f} "
              f"{statistics.median(ratios):20.2f}")


if __name__ == "__main__":
    main()
