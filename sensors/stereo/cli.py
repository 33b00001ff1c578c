"""The ``stereo-match`` subcommand of the ``beliefplan`` CLI.

``beliefplan stereo-match LEFT RIGHT [--json] [--plot FILE] [--disparity-range LO HI]``
reads a rectified grayscale pair, runs the LDH matcher (section V.B) and
prints every feature with its hypotheses.  The core CLI loads
:func:`add_command` through the entry-point group ``beliefplan.commands``.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from typing import TYPE_CHECKING, Any

import numpy as np

from beliefplan.errors import ImageError, InvalidProblem

if TYPE_CHECKING:
    from .ldh import MatchResult

# OpenCV and the matcher are imported where they are used, so that building the
# command's parser (``beliefplan stereo-match --help``) does not import them.

__all__ = ["add_command", "handler", "read_gray"]


def read_gray(path: str) -> np.ndarray:
    """Read ``path`` as a grayscale uint8 image.

    Raises
    ------
    ImageError
        If the file does not exist or is not an image OpenCV can read.
    """
    if not os.path.isfile(path):
        raise ImageError(f"cannot read image {path!r}: no such file")
    import cv2

    img = cv2.imread(path, cv2.IMREAD_GRAYSCALE)
    if img is None or img.size == 0:
        raise ImageError(f"cannot read image {path!r}: not an image OpenCV can decode")
    return img


def _plot(result: MatchResult, left: np.ndarray, path: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from beliefplan.plotting import save_figure

    from .plots import picture_format

    fig, ax = plt.subplots(figsize=(8, 6))
    ax.imshow(left, cmap="gray")
    nh = result.n_hypotheses
    for k, color, name in ((1, "lime", "1 hypothesis"), (2, "orange", "2"), (3, "red", ">= 3")):
        sel = nh == k if k < 3 else nh >= 3
        ax.scatter(result.cols[sel], result.rows[sel], s=1, c=color, label=name, rasterized=True)
    ax.legend(loc="lower right", markerscale=8, fontsize=8)
    ax.set_title(f"LDH features: {len(result)} ({1000 * result.seconds:.0f} ms)")
    ax.set_axis_off()
    fig.tight_layout()
    try:
        save_figure(fig, path, format=picture_format(path))
    except OSError as exc:
        raise InvalidProblem(f"cannot write plot {path!r}: {exc}") from exc
    finally:
        plt.close(fig)


def handler(args: argparse.Namespace) -> int:
    """Run ``stereo-match``; return the exit code (0).

    Raises
    ------
    ImageError
        If an image cannot be read or the two differ in size.
    InvalidProblem
        For a bad disparity range or an unwritable plot path.
    """
    if args.plot:
        directory = os.path.dirname(os.path.abspath(args.plot))
        if not os.path.isdir(directory):
            raise InvalidProblem(f"cannot write plot {args.plot!r}: no directory {directory!r}")
    from .ldh import match

    left = read_gray(args.left)
    right = read_gray(args.right)
    kwargs: dict[str, Any] = {}
    if args.disparity_range is not None:
        lo, hi = args.disparity_range
        kwargs["disparity_range"] = (lo, hi)
    result = match(left, right, **kwargs)
    out = getattr(args, "stdout", None) or sys.stdout
    if args.json:
        json.dump(result.to_json(), out)
        out.write("\n")
    else:
        out.write(
            f"# {len(result)} features, {1000 * result.seconds:.1f} ms; "
            "row col disparity:weight ...\n"
        )
        for item in result.to_json():
            hyps = " ".join(f"{d:.2f}:{w:.3f}" for d, w in item["hypotheses"])
            out.write(f"{item['row']} {item['col']} {hyps}\n")
    if args.plot:
        _plot(result, left, args.plot)
    return 0


def add_command(subparsers: Any) -> argparse.ArgumentParser:
    """Add ``stereo-match`` to an argparse ``subparsers`` object; sets ``func=handler``."""
    p = subparsers.add_parser(
        "stereo-match",
        help="match a rectified stereo pair by local disparity histograms (LDH)",
        description="Print every left-image edge feature with its possible disparities "
        "(Miura & Shirai 1992, section V.B).",
    )
    p.add_argument("left", metavar="LEFT", help="left image file")
    p.add_argument("right", metavar="RIGHT", help="right image file")
    p.add_argument("--json", action="store_true",
                   help='print one JSON list of {"row", "col", "hypotheses": [[d, w], ...]}')
    p.add_argument("--plot", metavar="FILE", help="save a figure of the features")
    p.add_argument("--disparity-range", nargs=2, type=int, metavar=("LO", "HI"),
                   help="smallest and largest disparity in pixels (default 0 128)")
    p.set_defaults(func=handler)
    return p
