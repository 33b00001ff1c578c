"""The measurement behind the limits of :mod:`sensors.stereo.limits`.

``python -m benchmarks.studies.stereo.measure_limits``.

Runs ``beliefplan stereo-match`` on generated pairs, each in its own process
with the limits lifted, and prints one JSON line per case with its wall time
and peak resident memory.  The figures in :mod:`.limits` and docs/stereo.md
come from it::

    python -m benchmarks.studies.stereo.measure_limits                  # MEASURED_CASES
    python -m benchmarks.studies.stereo.measure_limits --case random:2000:2000:0:63:json
    python -m benchmarks.studies.stereo.measure_limits --with-limits    # what the limits refuse
"""

from __future__ import annotations

from typing import Any

from beliefplan.errors import InvalidProblem

__all__ = ["MEASURED_CASES", "measure"]

#: The pairs of :func:`measure`: (texture, rows, cols, lo, hi, output).
MEASURED_CASES = (
    ("random", 500, 500, 0, 128, "json"),
    ("random", 1000, 1000, 0, 128, "json"),
    ("random", 1000, 1000, 0, 128, "text"),
    ("random", 1000, 1000, 0, 255, "json"),
    ("random", 1414, 1414, 0, 128, "json"),
    ("random", 2000, 2000, 0, 63, "json"),
    ("random", 500, 500, 0, 1023, "json"),
    ("random", 4000, 4000, 0, 15, "json"),
    ("stripes4", 500, 500, 0, 128, "json"),
    ("stripes4", 1000, 1000, 0, 128, "json"),
)

_CHILD = """
import json, sys
import sensors.stereo.limits as L
if sys.argv[2] == "1":
    L.MAX_PIXELS = L.MAX_VOLUME = L.MAX_MATCH_BYTES = L.MAX_HYPOTHESES = 10**18
    L.MAX_DISPARITIES = 10**9
from beliefplan.cli import main
sys.exit(main(json.loads(sys.argv[1])))
"""


def _texture(name: str, rows: int, cols: int) -> tuple[Any, Any]:
    import numpy as np

    if name == "random":
        left = np.random.default_rng(0).integers(0, 256, (rows, cols), dtype=np.uint8)
    elif name == "stripes4":  # an edge at every second pixel, a cluster every fourth bin
        left = np.tile(np.array([0, 80, 255, 120], np.uint8), (rows, cols // 4 + 1))[:, :cols].copy()
    else:
        raise InvalidProblem(f"unknown texture {name!r}: expected 'random' or 'stripes4'")
    return left, np.roll(left, -20, axis=1)  # the true disparity is 20 px


def measure(
    cases: tuple[tuple[str, int, int, int, int, str], ...] = MEASURED_CASES,
    *,
    lift_limits: bool = True,
    timeout: float = 600.0,
) -> list[dict[str, object]]:
    """Time and peak resident memory of ``beliefplan stereo-match`` on generated pairs.

    Each case runs in its own process (``python -m beliefplan.cli stereo-match
    LEFT RIGHT --disparity-range LO HI [--json] --quiet``, output discarded),
    with the limits of :mod:`.limits` lifted unless ``lift_limits`` is false;
    the peak resident memory is the child's own (``os.wait4``).

    Returns
    -------
    list of dict
        One per case: texture, rows, cols, disparities, cells, output,
        seconds, peak_mb, exit code, the first stderr line and the load
        average (other work on the machine slows a case down).
    """
    import json
    import os
    import subprocess
    import sys
    import tempfile
    import time

    import cv2

    out = []
    with tempfile.TemporaryDirectory() as tmp:
        for texture, rows, cols, lo, hi, mode in cases:
            left, right = _texture(texture, rows, cols)
            lpath, rpath = os.path.join(tmp, "left.png"), os.path.join(tmp, "right.png")
            cv2.imwrite(lpath, left)
            cv2.imwrite(rpath, right)
            argv = ["stereo-match", lpath, rpath, "--disparity-range", str(lo), str(hi), "--quiet"]
            argv += ["--json"] if mode == "json" else []
            with tempfile.TemporaryFile() as err:
                proc = subprocess.Popen(
                    [sys.executable, "-c", _CHILD, json.dumps(argv), "1" if lift_limits else "0"],
                    stdout=subprocess.DEVNULL, stderr=err,
                )
                start = time.monotonic()
                while True:
                    pid, status, usage = os.wait4(proc.pid, os.WNOHANG)
                    if pid:
                        break
                    if time.monotonic() - start > timeout:
                        proc.kill()
                    time.sleep(0.05)
                seconds = time.monotonic() - start
                proc.returncode = os.waitstatus_to_exitcode(status)
                err.seek(0)
                message = err.read().decode("utf-8", "replace").strip().splitlines()[:1]
            out.append({
                "texture": texture, "rows": rows, "cols": cols, "disparities": hi - lo + 1,
                "cells": rows * cols * (hi - lo + 1), "output": mode, "seconds": round(seconds, 1),
                "peak_mb": round(usage.ru_maxrss / 1024), "exit": proc.returncode,
                "stderr": message[0] if message else "",
                "load": round(os.getloadavg()[0], 1),
            })
            print(json.dumps(out[-1]), flush=True)
    return out


if __name__ == "__main__":  # pragma: no cover - the measurement behind the limits above
    import argparse

    parser = argparse.ArgumentParser(description=(measure.__doc__ or '').splitlines()[0])
    parser.add_argument("--case", action="append", metavar="TEXTURE:ROWS:COLS:LO:HI:OUTPUT",
                        help="a case to run instead of MEASURED_CASES (OUTPUT json or text)")
    parser.add_argument("--with-limits", action="store_true", help="keep the limits in force")
    ns = parser.parse_args()
    chosen = MEASURED_CASES if not ns.case else tuple(
        (t, int(r), int(c), int(lo), int(hi), m)
        for t, r, c, lo, hi, m in (case.split(":") for case in ns.case)
    )
    measure(chosen, lift_limits=not ns.with_limits)
