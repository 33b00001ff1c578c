"""The command line's contract, shared by the bad-input and fuzz tests.

Every run must exit 0 or 2, print at most one line on stderr when it fails,
never a traceback or the name of a Python exception, and with ``--json``
print JSON that a strict parser reads.  :func:`cli` runs the real command in
a subprocess with a time and a memory limit; :func:`run_main` runs the same
command line through :func:`beliefplan.cli.main` in this process and returns
the same record, without the half second to a second of a Python start-up:
the default tests use it where the process itself is not under test, and the
slow cases keep the subprocess.
"""

from __future__ import annotations

import io
import json
import os
import re
import resource
import subprocess
import sys
import tempfile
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


def run_main(*args: str, cwd: Path | None = None) -> subprocess.CompletedProcess:
    """``beliefplan ARGS`` through :func:`beliefplan.cli.main` in this process, as :func:`cli` records it.

    The exit status is ``main``'s return value; stdout and stderr are what was
    written to the file descriptors 1 and 2 while it ran, by Python or by a C
    library (libpng's warnings), in the order written, as a subprocess's pipes
    would hold them.  An exception that escapes ``main`` (the traceback a real
    run would print) fails the calling test.  ``BELIEFPLAN_DEBUG`` is unset for
    the call, as :func:`cli` unsets it.
    """
    from beliefplan.cli import main

    debug = os.environ.pop("BELIEFPLAN_DEBUG", None)
    here = os.getcwd()
    streams = sys.stdout, sys.stderr
    for stream in streams:
        stream.flush()
    saved = os.dup(1), os.dup(2)
    with tempfile.TemporaryFile() as out, tempfile.TemporaryFile() as err:
        try:
            os.dup2(out.fileno(), 1)
            os.dup2(err.fileno(), 2)
            sys.stdout, sys.stderr = (io.TextIOWrapper(os.fdopen(os.dup(fd), "wb", buffering=0),
                                                       encoding="utf-8", write_through=True) for fd in (1, 2))
            if cwd is not None:
                os.chdir(cwd)
            code = main(list(args))
        finally:
            for stream in (sys.stdout, sys.stderr):
                stream.close()
            sys.stdout, sys.stderr = streams
            for fd, dup in zip((1, 2), saved):
                os.dup2(dup, fd)
                os.close(dup)
            os.chdir(here)
            if debug is not None:
                os.environ["BELIEFPLAN_DEBUG"] = debug
        text = []
        for f in (out, err):
            f.seek(0)
            text.append(f.read().decode("utf-8"))
    return subprocess.CompletedProcess(["beliefplan", *args], code, *text)


def assert_contract(proc: subprocess.CompletedProcess, args: tuple[str, ...]) -> None:
    where = f"beliefplan {' '.join(args)}"
    assert proc.returncode in (0, 2), f"{where}: exit {proc.returncode}\n{proc.stderr[-2000:]}"
    assert not PYTHON_NAMES.search(proc.stderr), f"{where}: {proc.stderr[-2000:]}"
    if proc.returncode == 2:
        lines = proc.stderr.strip().splitlines()
        assert len(lines) == 1 and lines[0].startswith("beliefplan"), f"{where}: {proc.stderr!r}"
    if proc.returncode == 0 and "--json" in args:
        strict_json(proc.stdout)
