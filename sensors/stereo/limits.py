"""The sizes the LDH matcher accepts, checked before any work.

The matcher's time grows with its candidate volume, rows x cols x
disparities: :func:`.candidate_volume` and :func:`.disparity_histograms`
visit each cell once, the cluster analysis each cell of a feature.  Its
memory grows with the pixels (the two images and their edge maps) and with
the features' histograms (features x disparities; at most every second pixel
of a row is a feature), not with the whole volume, because the image is
matched in bands of rows (:func:`band_rows`).  So, before an image is decoded
or a cell computed, :func:`check_match_size` refuses

* an image of more than :data:`MAX_PIXELS` pixels,
* a disparity range that no pixel can reach (its smallest disparity is not
  less than the image width) or of more than :data:`MAX_DISPARITIES`
  disparities (:class:`~.match_options.MatchOptions` refuses those too),
* a candidate volume of more than :data:`MAX_VOLUME` cells, and
* a match whose memory estimate :func:`match_bytes` exceeds :data:`MAX_MATCH_BYTES`;

and the matcher stops with an error once it has found more than
:data:`MAX_HYPOTHESES` hypotheses: a repetitive texture can give one every
few bins of every feature's histogram, and their number is known only while
matching.  Every error names the value and the limit.  Each limit is read
when it is checked, so a caller with more time or memory may raise it
(``sensors.stereo.limits.MAX_VOLUME = ...``).

The limits are what this project's 2-core, 24 GiB machine handles within
about a minute and 2 GB (peak resident memory of the whole ``beliefplan
stereo-match`` process, ``--json`` output included), measured by ``python -m
benchmarks.studies.stereo.measure_limits`` on random-texture pairs and on the worst
texture found (stripes of period 4 px: an edge at every second pixel, a
cluster every fourth bin).  The machine is shared: the wall times below vary
by a factor of two with its load average (given in brackets), see
docs/stereo.md.

>>> from sensors.stereo import MatchOptions
>>> check_match_size((480, 640), MatchOptions(disparity_range=(0, 128)))
>>> check_match_size((120, 200), MatchOptions(disparity_range=(300, 400)))  # doctest: +ELLIPSIS
Traceback (most recent call last):
    ...
beliefplan.errors.InvalidProblem: disparity_range (300, 400) cannot match any pixel of an image 200 px ...
"""

from __future__ import annotations

import math
from typing import Protocol

from beliefplan.errors import InvalidProblem

from .errors import ImageError


class _MatchSettings(Protocol):
    """What the limits read of :class:`~.match_options.MatchOptions` (which imports this module)."""

    # read-only members, as the frozen dataclass has them
    @property
    def disparity_range(self) -> tuple[int, int]: ...
    @property
    def window(self) -> tuple[int, int]: ...
    @property
    def max_gap(self) -> int: ...

__all__ = [
    "MAX_PIXELS",
    "MAX_DISPARITIES",
    "MAX_VOLUME",
    "MAX_MATCH_BYTES",
    "MAX_HYPOTHESES",
    "MAX_WINDOW",
    "MAX_BLUR_SIGMA",
    "MAX_CANDIDATE_TOLERANCE",
    "BAND_CELLS",
    "HYPOTHESIS_CELLS",
    "band_rows",
    "match_bytes",
    "check_match_size",
    "check_pixels",
]

# ------------------------------------------------------------ the limits
#: Pixels of one image (2000 x 2000).  Random texture, 2000 x 2000, 64
#: disparities, --json: 32 s and 0.86 GB [load 3.2], 60 s [3.3], 119 s [5.4];
#: text output 19 s [3.5]; with 62, 21.6 s and 0.83 GB [1.0].  4000 x 4000
#: with 16 disparities took 67-71 s and 1.24 GB [3.3-3.9], 202 s [5.5]: refused.
MAX_PIXELS = 4_000_000
#: Disparities searched, ``hi - lo + 1``.  500 x 500 with 1024: 21 s, 0.79 GB
#: [3.3]; 120 x 200 with 1024: 2.1 s, 0.2 GB.  The issue's 0..100000 on a
#: 120 x 200 pair (more than 60 s, 1.7 GB before the limits) is refused.
MAX_DISPARITIES = 1024
#: Candidate cells, rows x cols x disparities (the matcher's time).  At 256
#: million cells with --json: 1000 x 1000 x 256 took 27 s and 0.81 GB, 1414 x
#: 1414 x 129 47 s and 0.86 GB, 500 x 500 x 1024 21 s [all 3.3]; at 250
#: million, 12.4 s and 7.8 s [1.1].  2000 x 2000 x 129 (516 million) took 82 s
#: and 1.66 GB [4.1]: refused.
MAX_VOLUME = 250_000_000
#: The memory estimate :func:`match_bytes` of a match (1.75 GiB; with the
#: interpreter and the output the process stays under 2 GB).  Within the
#: limits above the estimate is at most 1.55 GiB (2000 x 2000 x 62), where
#: 0.86-0.92 GB were measured: the estimate assumes the worst texture.
MAX_MATCH_BYTES = 7 * 2**28
#: Hypotheses of all features.  Random texture has about one per feature
#: (1.16 million at 2000 x 2000); stripes of period 4 px have about one per 4.4
#: bins: 500 x 500 x 129 gave 3.6 million in 48 s and 0.58 GB, 1000 x 1000 x
#: 129 14 million in 195 s and 2.1 GB [3.3]; 300 x 300 x 129 1.16 million in
#: 7.6 s and 0.30 GB [1.1].  --json writes 100,000-150,000 a second.
MAX_HYPOTHESES = 2_000_000
#: Height and width of the LDH window, pixels (the paper's is 13 x 21).  The
#: bands of rows are matched with the rows their windows reach, which adds
#: 10-40 % to the volume with the default window, and at most doubles it
#: (:func:`band_rows`); the measurements above include it.
MAX_WINDOW = 255
#: Gaussian pre-smoothing, pixels (OpenCV's kernel is about six times as wide).
MAX_BLUR_SIGMA = 50.0
#: :attr:`~.match_options.MatchOptions.candidate_tolerance`, bins (one pass
#: over the histograms each).
MAX_CANDIDATE_TOLERANCE = 32

# ------------------------------------------------------------ the working sets
#: Cells of the candidate volume of one band of rows (one byte each).
BAND_CELLS = 2**24
#: Histogram cells of one chunk of features in the cluster analysis (about
#: 110 bytes each).  Small chunks are also the fastest: they stay in the
#: processor's cache (a 700 x 700 pair took 4.8 s with 2**21, 2.5 s with 2**18).
HYPOTHESIS_CELLS = 2**18

# ------------------------------------------------------------ the memory model
#: Bytes per pixel: the two images as float32, their edge maps and the
#: temporaries of :func:`.edge_map`, and the features' rows, columns and contrast.
PIXEL_BYTES = 160
#: Bytes per cell of the matched rows' volume: a float32 histogram bin and a
#: candidate flag for each feature (at most every second pixel), and the
#: allocator's slack when the bands' arrays are joined.
CELL_BYTES = 3.0
#: Bytes per hypothesis: its feature, bin, disparity and weight, and the temporaries.
HYPOTHESIS_BYTES = 100
#: Bytes per cell of a band's candidate volume (a flag, and the per-disparity planes).
BAND_CELL_BYTES = 2
#: Bytes per histogram cell of the cluster analysis of a chunk of features.
CLUSTER_CELL_BYTES = 128


def band_rows(shape: tuple[int, int], opt: _MatchSettings) -> int:
    """Rows of one band: about :data:`BAND_CELLS` candidate cells, and at least the window's height.

    A band is matched together with the rows its windows reach (the window's
    height less one), so bands at least that high compute each cell at most
    twice.
    """
    lo, hi = opt.disparity_range
    return max(1, opt.window[0], BAND_CELLS // (shape[1] * (hi - lo + 1)))


def match_bytes(
    shape: tuple[int, int], n_disparities: int, rows: int | None = None, max_gap: int = 1
) -> int:
    """An upper estimate of the memory (bytes) that matching an image of ``shape`` needs.

    Parameters
    ----------
    shape : (int, int)
        Rows and columns of each image.
    n_disparities : int
        Disparities searched.
    rows : int, optional
        Rows matched (all by default).
    max_gap : int
        :attr:`~.match_options.MatchOptions.max_gap`: the clusters of a
        histogram lie at least ``max_gap + 2`` bins apart, which bounds the
        hypotheses of a feature.

    Notes
    -----
    ``PIXEL_BYTES * H * W + CELL_BYTES * rows * W * D + HYPOTHESIS_BYTES * n_h``
    plus the working sets, ``BAND_CELL_BYTES * BAND_CELLS + CLUSTER_CELL_BYTES *
    HYPOTHESIS_CELLS``, where ``n_h``, the number of hypotheses, is at most
    one per ``max_gap + 2`` bins of every second pixel and at most
    :data:`MAX_HYPOTHESES` (the matcher stops beyond).  Without the
    interpreter (about 120 MB with numpy and OpenCV).

    Examples
    --------
    >>> round(match_bytes((480, 640), 129) / 2**20)  # MiB
    415
    """
    h, w = shape
    matched = (h if rows is None else rows) * w
    features = math.ceil(matched / 2)
    n_hyp = min(MAX_HYPOTHESES, features * math.ceil(n_disparities / (max_gap + 2)))
    return int(
        PIXEL_BYTES * h * w
        + CELL_BYTES * matched * n_disparities
        + HYPOTHESIS_BYTES * n_hyp
        + BAND_CELL_BYTES * BAND_CELLS
        + CLUSTER_CELL_BYTES * HYPOTHESIS_CELLS
    )


def check_match_size(shape: tuple[int, int], opt: _MatchSettings, rows: int | None = None) -> None:
    """Refuse a match of images of ``shape`` with ``opt`` above the limits, before any work.

    Parameters
    ----------
    shape : (int, int)
        Rows and columns of each image.
    opt : MatchOptions
    rows : int, optional
        Rows matched (all by default).

    Raises
    ------
    ImageError
        For more than :data:`MAX_PIXELS` pixels.
    InvalidProblem
        For a disparity range whose smallest disparity is not less than the
        width, more than :data:`MAX_VOLUME` candidate cells, or a memory
        estimate (:func:`match_bytes`) above :data:`MAX_MATCH_BYTES`; the
        message names the value and the limit.
    """
    h, w = shape
    check_pixels(h, w)
    lo, hi = opt.disparity_range
    if lo >= w:
        raise InvalidProblem(
            f"disparity_range {(lo, hi)!r} cannot match any pixel of an image {w} px wide: "
            f"its smallest disparity must be less than {w}"
        )
    n_disp = hi - lo + 1
    matched = h if rows is None else rows
    cells = matched * w * n_disp
    if cells > MAX_VOLUME:
        raise InvalidProblem(
            f"a match of {matched}x{w} pixels x {n_disp} disparities is {cells:,} candidate cells, "
            f"more than the limit {MAX_VOLUME:,} (MAX_VOLUME, docs/stereo.md#limits): "
            "use a smaller image or a narrower disparity range"
        )
    need = match_bytes(shape, n_disp, rows, opt.max_gap)
    if need > MAX_MATCH_BYTES:
        raise InvalidProblem(
            f"a match of {h}x{w} pixels x {n_disp} disparities needs about {need / 2**30:.2f} GiB, "
            f"more than the limit {MAX_MATCH_BYTES / 2**30:.2f} GiB (MAX_MATCH_BYTES, "
            "docs/stereo.md#limits): use a smaller image or a narrower disparity range"
        )


def check_pixels(rows: int, cols: int, what: str = "image") -> None:
    """Refuse an image of more than :data:`MAX_PIXELS` pixels.

    Raises
    ------
    ImageError
        Naming ``what``, its size and the limit.
    """
    if rows * cols > MAX_PIXELS:
        raise ImageError(
            f"{what} has {rows}x{cols} = {rows * cols:,} pixels, more than the limit "
            f"{MAX_PIXELS:,} (MAX_PIXELS, docs/stereo.md#limits)"
        )
