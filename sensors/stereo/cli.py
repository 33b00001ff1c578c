"""The ``stereo-match`` subcommand of the ``beliefplan`` CLI.

``beliefplan stereo-match LEFT RIGHT [--json] [--plot FILE] [--disparity-range LO HI] [--quiet]``
reads a rectified grayscale pair, runs the LDH matcher (section V.B) and
prints every feature with its hypotheses.  The core CLI loads
:func:`add_command` through the entry-point group ``beliefplan.commands``.

Everything that can be refused is refused before any work, in this order:
the ``--plot`` path (:func:`beliefplan.cli.check_plot_path`), the disparity
range (:class:`~.match_options.MatchOptions`), the two images' headers (their
format, size and :data:`~.limits.MAX_PIXELS`, read without decoding by
:mod:`.image_files`) and the size of the match (:func:`~.limits.check_match_size`).  A long match reports
the rows done on stderr every few seconds, except with ``--json`` or
``--quiet``.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from typing import IO, TYPE_CHECKING, Any

import numpy as np

from beliefplan.errors import InvalidProblem

from .errors import ImageError
from .image_files import image_shape, read_gray

if TYPE_CHECKING:
    from .ldh import MatchResult

# OpenCV, Pillow and the matcher are imported where they are used, so that
# building the command's parser (``beliefplan stereo-match --help``) does not import them.
# read_gray and image_shape (from .image_files) stay importable from here.

__all__ = ["add_command", "handler", "check_plot", "read_gray", "image_shape", "PROGRESS_SECONDS"]

#: Seconds between two progress lines on stderr (the first comes after as long).
PROGRESS_SECONDS = 3.0

def _plot(result: MatchResult, left: np.ndarray, path: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from beliefplan.plugins import save_figure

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


class _RowProgress:
    """``progress(rows_done, rows_total)`` that reports a line every :data:`PROGRESS_SECONDS`.

    The lines go through :func:`beliefplan.progress.report`, which the core CLI
    silences for ``--json``.
    """

    def __init__(self, every: float | None = None) -> None:
        self.every = PROGRESS_SECONDS if every is None else every
        self.start = self.last = time.monotonic()

    def __call__(self, done: int, total: int) -> None:
        from beliefplan.plugins import report

        now = time.monotonic()
        if done < total and now - self.last >= self.every:
            self.last = now
            report(f"beliefplan stereo-match: {done}/{total} rows matched, {now - self.start:.0f} s")


def _write_json(result: MatchResult, out: IO[str], chunk: int = 4096) -> None:
    """``dumps(result.to_json())``, written a chunk of features at a time."""
    from beliefplan.plugins import dumps

    out.write("[")
    items: list[dict[str, Any]] = []
    first = True

    def flush() -> None:
        nonlocal first
        if items:
            out.write(("" if first else ", ") + dumps(items)[1:-1])
            first = False
            items.clear()

    for item in result.iter_json():
        items.append(item)
        if len(items) == chunk:
            flush()
    flush()
    out.write("]\n")


def _write_text(result: MatchResult, out: IO[str]) -> None:
    out.write(
        f"# {len(result)} features, {1000 * result.seconds:.1f} ms; "
        "row col disparity:weight ...\n"
    )
    for item in result.iter_json():
        hyps = " ".join(f"{d:.2f}:{w:.3f}" for d, w in item["hypotheses"])
        out.write(f"{item['row']} {item['col']} {hyps}\n")


def check_plot(path: str | None) -> None:
    """Refuse a ``--plot`` path that cannot be written, before any work.

    A path with an extension goes through :func:`beliefplan.cli.check_plot_path`
    (a picture format matplotlib writes, an existing folder); one without is
    a PNG (:func:`~.plots.picture_format`), so only its folder is checked.

    Raises
    ------
    UsageError
        For an unknown picture format or a missing folder (from the core).
    InvalidProblem
        For a missing or read-only folder of a path without an extension.
    """
    if path is None:
        return
    if os.path.splitext(path)[1]:
        from beliefplan.plugins import check_plot_path

        check_plot_path(path)
    folder = os.path.dirname(os.path.abspath(path))
    if not os.path.isdir(folder):
        raise InvalidProblem(f"cannot write plot {path!r}: no folder {folder!r}")
    if not os.access(folder, os.W_OK):
        raise InvalidProblem(f"cannot write plot {path!r}: folder {folder!r} is not writable")


def handler(args: argparse.Namespace) -> int:
    """Run ``stereo-match``; return the exit code (0).

    Raises
    ------
    UsageError
        For a ``--plot`` path of an unknown picture format or in a missing folder.
    ImageError
        If an image cannot be read, is too large, or the two differ in size.
    InvalidProblem
        For a bad disparity range, a match above the limits, or an unwritable plot path.
    """
    from .limits import check_match_size
    from .match_options import MatchOptions

    check_plot(args.plot)
    kwargs: dict[str, Any] = {}
    if args.disparity_range is not None:
        kwargs["disparity_range"] = tuple(args.disparity_range)
    opt = MatchOptions(**kwargs)
    shape = image_shape(args.left)
    other = image_shape(args.right)
    if shape != other:
        raise ImageError(
            f"left and right images differ in size: {shape[0]}x{shape[1]} ({args.left!r}) vs "
            f"{other[0]}x{other[1]} ({args.right!r})"
        )
    check_match_size(shape, opt)
    left = read_gray(args.left)
    right = read_gray(args.right)
    from .ldh import match

    quiet = args.json or args.quiet
    result = match(left, right, options=opt, progress=None if quiet else _RowProgress())
    out = getattr(args, "stdout", None) or sys.stdout
    if args.json:
        _write_json(result, out)
    else:
        _write_text(result, out)
    if args.plot:
        _plot(result, left, args.plot)
    return 0


def add_command(subparsers: Any) -> argparse.ArgumentParser:
    """Add ``stereo-match`` to an argparse ``subparsers`` object; sets ``func=handler``."""
    p = subparsers.add_parser(
        "stereo-match",
        help="match a rectified stereo pair by local disparity histograms (LDH)",
        description="Print every left-image edge feature with its possible disparities "
        "(Miura & Shirai 1992, section V.B).  Sizes above the limits of docs/stereo.md "
        "are refused before any work.",
    )
    p.add_argument("left", metavar="LEFT", help="left image file (PNG, JPEG, BMP, TIFF, PGM, PPM)")
    p.add_argument("right", metavar="RIGHT", help="right image file, of the same size")
    p.add_argument("--json", action="store_true",
                   help='print one JSON list of {"row", "col", "hypotheses": [[d, w], ...]} '
                        "(no progress on stderr)")
    p.add_argument("--plot", metavar="FILE", help="save a figure of the features (png, pdf, svg, ...)")
    p.add_argument("--disparity-range", nargs=2, type=int, metavar=("LO", "HI"),
                   help="smallest and largest disparity in pixels (default 0 128)")
    p.add_argument("--quiet", action="store_true", help="no progress lines on stderr")
    p.set_defaults(func=handler)
    return p
