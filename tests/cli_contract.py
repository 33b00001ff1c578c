"""The command line's contract, shared by the bad-input and fuzz tests.

Every run must exit 0 or 2, print at most one line on stderr when it fails,
never a traceback or the name of a Python exception, and with ``--json``
print JSON that a strict parser reads.  :func:`cli` runs the real command in
a subprocess with a time and a memory limit.
"""

from __future__ import annotations

import json
import os
import re
import resource
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
TIGER_FILE = ROOT / "domains" / "data" / "tiger.95.pomdp"
PYTHON_NAMES = re.compile(
    r"Traceback|\b(?:[A-Z][a-z]+)+(?:Error|Exception|Warning)\b|KeyboardInterrupt|SystemExit|StopIteration"
)
MEMORY_LIMIT = 2 * 1024**3
TIME_LIMIT = 60


def strict_json(text: str):
    """``json.loads`` that refuses Infinity and NaN, as every strict parser does."""
    def refuse(name: str):
        raise ValueError(f"not JSON: {name}")

    return json.loads(text, parse_constant=refuse)


def _limits() -> None:  # in the child, before exec
    resource.setrlimit(resource.RLIMIT_AS, (MEMORY_LIMIT, MEMORY_LIMIT))


def cli(*args: str, timeout: float = TIME_LIMIT, cwd: Path | None = None) -> subprocess.CompletedProcess:
    env = {**os.environ, "MPLBACKEND": "Agg", "PYTHONPATH": str(ROOT)}
    env.pop("BELIEFPLAN_DEBUG", None)
    return subprocess.run([sys.executable, "-m", "beliefplan.cli", *args], capture_output=True, text=True,
                          timeout=timeout, preexec_fn=_limits, env=env, cwd=cwd)


def assert_contract(proc: subprocess.CompletedProcess, args: tuple[str, ...]) -> None:
    where = f"beliefplan {' '.join(args)}"
    assert proc.returncode in (0, 2), f"{where}: exit {proc.returncode}\n{proc.stderr[-2000:]}"
    assert not PYTHON_NAMES.search(proc.stderr), f"{where}: {proc.stderr[-2000:]}"
    if proc.returncode == 2:
        lines = proc.stderr.strip().splitlines()
        assert len(lines) == 1 and lines[0].startswith("beliefplan"), f"{where}: {proc.stderr!r}"
    if proc.returncode == 0 and "--json" in args:
        strict_json(proc.stdout)
