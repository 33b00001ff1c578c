"""Image files for the stereo matcher: the header first, then the pixels, in our words.

:func:`image_shape` reads a file's format from its first bytes and its size
from its header (Pillow opens the header lazily; nothing is decoded), so that
a file too large for the matcher (:data:`~.limits.MAX_PIXELS`) is refused
before it is decoded.  :func:`read_gray` then decodes it with OpenCV, as a
grayscale uint8 array.  libpng, libjpeg and OpenCV print their own lines on
the process's stderr when a file is damaged, and OpenCV returns a truncated
JPEG half decoded, with a warning only: their lines are captured while
decoding, and a file they report as damaged is refused with an
:class:`~sensors.stereo.errors.ImageError` that quotes them.  OpenCV and Pillow are
imported when a file is read.
"""

from __future__ import annotations

import os
import re
import stat
import sys
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager

import numpy as np

from .errors import ImageError
from .limits import check_pixels

__all__ = ["image_shape", "read_gray", "FORMATS"]

#: Image formats recognized by their first bytes (what :func:`read_gray` accepts).
_SIGNATURES = (
    (b"\x89PNG\r\n\x1a\n", "PNG"),
    (b"\xff\xd8\xff", "JPEG"),
    (b"BM", "BMP"),
    (b"II*\x00", "TIFF"),
    (b"MM\x00*", "TIFF"),
    (b"P2", "PGM"), (b"P5", "PGM"), (b"P3", "PPM"), (b"P6", "PPM"),
)
#: The formats, as an error message names them.
FORMATS = "PNG, JPEG, BMP, TIFF, PGM or PPM"
#: Words with which libpng, libjpeg and OpenCV report a file they could not read whole.
_DAMAGED = re.compile(r"error|premature|corrupt|incomplete|truncat|invalid|crc|bad", re.IGNORECASE)


def _open_file(path: str) -> str:
    """The image format of ``path`` by its signature; refuses missing, empty and non-image files."""
    if not os.path.isfile(path) or not stat.S_ISREG(os.stat(path).st_mode):
        what = "a directory" if os.path.isdir(path) else "no such file"
        raise ImageError(f"cannot read image {path!r}: {what}")
    try:
        with open(path, "rb") as f:
            head = f.read(16)
    except OSError as exc:
        raise ImageError(f"cannot read image {path!r}: {exc.strerror or exc}") from None
    if not head:
        raise ImageError(f"cannot read image {path!r}: the file is empty (0 bytes)")
    for signature, name in _SIGNATURES:
        if head.startswith(signature):
            return name
    raise ImageError(f"cannot read image {path!r}: not a {FORMATS} file")


def image_shape(path: str) -> tuple[int, int]:
    """``(rows, cols)`` of the image file ``path``, from its header (nothing is decoded).

    Raises
    ------
    ImageError
        If the file is missing, empty, not a PNG, JPEG, BMP, TIFF, PGM or PPM
        file, its header is unreadable, or it has more than
        :data:`~.limits.MAX_PIXELS` pixels.
    """
    fmt = _open_file(path)
    from PIL import Image

    saved = Image.MAX_IMAGE_PIXELS
    Image.MAX_IMAGE_PIXELS = None  # Pillow's own bomb check: MAX_PIXELS, far lower, is checked below
    try:
        with Image.open(path) as im:
            cols, rows = im.size
    except Exception as exc:  # Pillow raises many types for a bad header; each is "unreadable"
        raise ImageError(f"cannot read image {path!r}: damaged {fmt} header ({exc})") from None
    finally:
        Image.MAX_IMAGE_PIXELS = saved
    if rows < 1 or cols < 1:
        raise ImageError(f"image {path!r} is empty ({rows}x{cols} pixels)")
    check_pixels(rows, cols, what=f"image {path!r}")
    return rows, cols


@contextmanager
def _captured_stderr() -> Iterator[list[str]]:
    """Collect what C libraries write to file descriptor 2 meanwhile, instead of showing it.

    libpng, libjpeg and OpenCV print their own lines on the process's stderr;
    the lines are returned in the list (filled on exit).
    """
    lines: list[str] = []
    try:
        sys.stderr.flush()
    except (AttributeError, OSError, ValueError):
        pass
    saved = os.dup(2)
    try:
        with tempfile.TemporaryFile() as sink:
            os.dup2(sink.fileno(), 2)
            try:
                yield lines
            finally:
                os.dup2(saved, 2)
                sink.seek(0)
                text = sink.read().decode("utf-8", "replace")
                lines.extend(line.strip() for line in text.splitlines() if line.strip())
    finally:
        os.close(saved)


def read_gray(path: str) -> np.ndarray:
    """Read ``path`` as a grayscale uint8 image (colour is converted by OpenCV).

    The header is checked first (:func:`image_shape`); the messages libpng,
    libjpeg or OpenCV print while decoding are kept off stderr, and a file
    that they report as damaged (truncated, bad checksum, ...) is refused
    rather than returned half decoded.

    Raises
    ------
    ImageError
        If the file does not exist, is not an image, is damaged or too large.
    """
    shape = image_shape(path)
    import cv2

    with _captured_stderr() as said:
        img = cv2.imread(path, cv2.IMREAD_GRAYSCALE)
    damage = [line for line in said if _DAMAGED.search(line)]
    if img is None or img.size == 0 or damage:
        why = f" ({damage[0] if damage else said[0]})" if (damage or said) else ""
        raise ImageError(f"cannot read image {path!r}: damaged or truncated file{why}")
    if img.shape != shape:
        raise ImageError(f"cannot read image {path!r}: header says {shape}, decoded {img.shape}")
    return img
