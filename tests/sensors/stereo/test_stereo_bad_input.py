"""Bad input to the stereo matcher never hangs and never lies (issue 14).

Sizes are refused before any work, against the limits of
:mod:`sensors.stereo.limits`, in the API as in ``beliefplan stereo-match``;
damaged image files give our one line on stderr, not libpng's; ``--plot`` is
checked first; ``--json`` is strict JSON; long matches report progress.  The
fuzz test runs random command lines through ``main`` in this process (what
reaches the file descriptors is recorded, as a subprocess's pipes would), and
its slow twin runs more of them in subprocesses with the time and memory limits
of ``tests/cli_contract.py``, the contract every command keeps.
"""

from __future__ import annotations

import json
import struct
import time
import zlib
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np
import pytest
from cli_contract import PYTHON_NAMES, assert_contract, cli, run_main, strict_json  # the CLI's contract
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from beliefplan import InvalidProblem
from beliefplan.cli import UsageError, main
from sensors.stereo import ImageError, MatchOptions, feature_hypotheses, limits, match
from sensors.stereo.cli import add_command, image_shape, read_gray


def _texture(rows: int, cols: int, seed: int = 0, colour: bool = False) -> np.ndarray:
    shape = (rows, cols, 3) if colour else (rows, cols)
    return np.random.default_rng(seed).integers(0, 256, shape, dtype=np.uint8)


def _stripes(rows: int, cols: int) -> np.ndarray:
    """Stripes of period 4 px: an edge at every second pixel, a cluster every fourth bin."""
    return np.tile(np.array([0, 80, 255, 120], np.uint8), (rows, cols // 4 + 1))[:, :cols].copy()


def _png_header(rows: int, cols: int) -> bytes:
    """A PNG file with a valid header of ``rows x cols`` pixels and no pixel data."""

    def chunk(kind: bytes, data: bytes) -> bytes:
        return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data))

    ihdr = struct.pack(">IIBBBBB", cols, rows, 8, 0, 0, 0, 0)
    return b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", ihdr) + chunk(b"IEND", b"")


@pytest.fixture(scope="module")
def pair_120x200(tmp_path_factory):
    d = tmp_path_factory.mktemp("pair")
    left = _texture(120, 200)
    paths = str(d / "left.png"), str(d / "right.png")
    cv2.imwrite(paths[0], left)
    cv2.imwrite(paths[1], np.roll(left, -20, axis=1))
    return paths


def _run(args):
    """``beliefplan stereo-match ARGS`` through ``main`` in this process, as a subprocess would record it.

    What reaches the file descriptors is recorded (libpng's own lines too); the
    real subprocess with a time and a memory limit runs in the slow fuzz cases.
    """
    args = ("stereo-match", *args)
    proc = run_main(*args)
    assert_contract(proc, args)
    return proc


def _main(args, capfd):
    """``beliefplan stereo-match ARGS`` in this process: (exit code, stdout, stderr of the descriptors)."""
    code = main(["stereo-match", *args])
    out, err = capfd.readouterr()
    assert not PYTHON_NAMES.search(err), err
    if code == 2:
        assert err.count("\n") == 1 and err.startswith("beliefplan: error: "), err
    return code, out, err


# ------------------------------------------------------------ 1. limits before work
def test_a_huge_disparity_range_is_refused_at_once_in_the_cli(pair_120x200):
    start = time.monotonic()
    proc = _run((*pair_120x200, "--disparity-range", "0", "100000"))
    assert proc.returncode == 2 and time.monotonic() - start < 20
    assert "100,001 disparities" in proc.stderr and "MAX_DISPARITIES" in proc.stderr


def test_a_huge_disparity_range_is_refused_by_the_api():
    img = _texture(120, 200)
    with pytest.raises(InvalidProblem, match=r"spans 100,001 disparities, more than the limit 1,024"):
        match(img, img, disparity_range=(0, 100000))
    with pytest.raises(InvalidProblem, match="MAX_DISPARITIES"):
        MatchOptions(disparity_range=(5, 5 + limits.MAX_DISPARITIES))
    assert MatchOptions(disparity_range=(5, 4 + limits.MAX_DISPARITIES)).disparity_range[1] == 1028


def test_a_range_that_no_pixel_can_reach_is_refused(pair_120x200, capfd):
    img = _texture(120, 200)
    with pytest.raises(InvalidProblem, match="200 px wide: its smallest disparity must be less than 200"):
        match(img, img, disparity_range=(200, 300))
    code, _, err = _main((*pair_120x200, "--disparity-range", "250", "260"), capfd)
    assert code == 2 and "200 px wide" in err
    # a range that only reaches past the right edge is allowed: those bins stay empty
    res = match(img, np.roll(img, -20, axis=1), disparity_range=(150, 1000))
    assert not res.histograms[:, 200 - 150:].any()


def test_an_image_above_max_pixels_is_refused_from_its_header(tmp_path):
    big = tmp_path / "big.png"
    big.write_bytes(_png_header(30000, 40000))  # 1.2e9 pixels: never decoded
    with pytest.raises(ImageError, match=r"30000x40000 = 1,200,000,000 pixels, more than the limit"):
        image_shape(str(big))
    start = time.monotonic()
    proc = _run((str(big), str(big)))
    assert proc.returncode == 2 and "MAX_PIXELS" in proc.stderr and time.monotonic() - start < 20


def test_the_api_refuses_images_above_max_pixels(monkeypatch):
    monkeypatch.setattr(limits, "MAX_PIXELS", 999)
    img = _texture(20, 50)
    with pytest.raises(ImageError, match=r"left image has 20x50 = 1,000 pixels, more than the limit 999"):
        match(img, img, disparity_range=(0, 10))


def test_the_api_refuses_a_candidate_volume_above_max_volume(monkeypatch):
    img = _texture(20, 50)
    monkeypatch.setattr(limits, "MAX_VOLUME", 20 * 50 * 11 - 1)
    with pytest.raises(InvalidProblem, match=r"20x50 pixels x 11 disparities is 11,000 candidate cells"):
        match(img, img, disparity_range=(0, 10))
    assert len(match(img, img, disparity_range=(0, 9))) > 0  # one disparity fewer fits
    feature_hypotheses(img, img, 10, 25, search_radius=25, disparity_range=(0, 10))  # one row fits


def test_the_api_refuses_a_match_whose_memory_estimate_is_above_the_limit(monkeypatch):
    img = _texture(20, 50)
    need = limits.match_bytes((20, 50), 11)
    monkeypatch.setattr(limits, "MAX_MATCH_BYTES", need - 1)
    with pytest.raises(InvalidProblem, match=r"needs about .* GiB, more than the limit .*MAX_MATCH_BYTES"):
        match(img, img, disparity_range=(0, 10))


def test_the_limits_take_what_was_measured_to_fit_and_refuse_the_rest():
    """The figures of limits.py: these sizes ran within about a minute and 2 GB, the others did not."""
    for shape, n_disp in (((1000, 1000), 129), ((1000, 1000), 250), ((2000, 2000), 62),
                          ((500, 500), 1000), ((480, 640), 129)):
        limits.check_match_size(shape, MatchOptions(disparity_range=(0, n_disp - 1)))
    for shape, n_disp in (((2000, 2000), 129), ((1000, 1000), 1000), ((4000, 4000), 16)):
        with pytest.raises((InvalidProblem, ImageError)):
            limits.check_match_size(shape, MatchOptions(disparity_range=(0, n_disp - 1)))


@pytest.mark.parametrize("image", [_texture(200, 300), _stripes(200, 300)], ids=["random", "stripes"])
def test_the_memory_estimate_bounds_what_the_matcher_allocates(image, monkeypatch):
    import tracemalloc

    # small working sets, so that the estimate's terms for the image and its features dominate
    monkeypatch.setattr(limits, "BAND_CELLS", 300 * 129 * 16)
    monkeypatch.setattr(limits, "HYPOTHESIS_CELLS", 129 * 64)
    right = np.roll(image, -20, axis=1)
    tracemalloc.start()
    try:
        res = match(image, right, disparity_range=(0, 128))
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert len(res) > 1000
    assert peak <= limits.match_bytes(image.shape, 129)


def test_a_repetitive_texture_stops_at_max_hypotheses(monkeypatch):
    img = _stripes(60, 80)
    full = match(img, np.roll(img, -20, axis=1), disparity_range=(0, 128))
    assert full.offsets[-1] > 10 * len(full)  # about one hypothesis per four bins
    monkeypatch.setattr(limits, "BAND_CELLS", 80 * 129 * 4)  # bands of 4 rows
    monkeypatch.setattr(limits, "MAX_HYPOTHESES", int(full.offsets[-1]) // 2)
    with pytest.raises(InvalidProblem, match=r"more than .* hypotheses \(MAX_HYPOTHESES.*by row \d+ of 60"):
        match(img, np.roll(img, -20, axis=1), disparity_range=(0, 128))


@pytest.mark.parametrize("kwargs, says", [
    ({"disparity_range": (0, float("nan"))}, "disparity_range must be a whole number"),
    ({"disparity_range": (0.5, 10)}, "disparity_range must be a whole number, got 0.5"),
    ({"disparity_range": 7}, "disparity_range must be a pair"),
    ({"disparity_range": (-1, 10)}, "0 <= lo <= hi"),
    ({"disparity_range": (10, 5)}, "0 <= lo <= hi"),
    ({"window": (13, 10**9)}, "window must be"),
    ({"window": (0, 3)}, "window must be"),
    ({"blur_sigma": 1e9}, r"blur_sigma must be in \[0, 50.0\]"),
    ({"min_contrast": float("nan")}, "min_contrast must be a finite number >= 0"),
    ({"min_contrast": float("inf")}, "min_contrast must be a finite number >= 0"),
    ({"angle_tol": "wide"}, "angle_tol must be a number, got 'wide'"),
    ({"bin_fraction": 2.0}, r"bin_fraction must be in \[0, 1.0\]"),
    ({"candidate_tolerance": 10**9}, "candidate_tolerance must be in 0..32"),
    ({"max_gap": True}, "max_gap must be a whole number, got True"),
    ({"max_hypotheses": 0}, "max_hypotheses must be >= 1"),
])
def test_match_options_name_the_field_the_value_and_the_range(kwargs, says):
    with pytest.raises(InvalidProblem, match=says):
        MatchOptions(**kwargs)


def test_a_pixel_that_is_not_a_whole_number_is_refused():
    img = _texture(20, 30)
    with pytest.raises(InvalidProblem, match="must be two whole numbers"):
        feature_hypotheses(img, img, 10.5, 3)


# ------------------------------------------------------------ 2. progress
def test_the_api_is_silent_unless_given_a_progress_callable(monkeypatch, capsys):
    img = _texture(100, 120)
    monkeypatch.setattr(limits, "BAND_CELLS", 120 * 41 * 20)  # bands of 20 rows
    calls = []
    res = match(img, np.roll(img, -5, axis=1), disparity_range=(0, 40),
                progress=lambda done, total: calls.append((done, total)))
    assert calls == [(r, 100) for r in range(20, 101, 20)]
    quiet = match(img, np.roll(img, -5, axis=1), disparity_range=(0, 40))
    assert capsys.readouterr() == ("", "")
    assert np.array_equal(res.hyp_disparity, quiet.hyp_disparity)


def _parser():
    import argparse

    parser = argparse.ArgumentParser(prog="beliefplan")
    add_command(parser.add_subparsers(dest="command"))
    return parser


@pytest.mark.parametrize("flag, shows", [((), True), (("--json",), False), (("--quiet",), False)])
def test_the_cli_shows_rows_done_on_stderr_unless_json_or_quiet(monkeypatch, capsys, pair_120x200, flag,
                                                                 shows):
    import sensors.stereo.cli as stereo_cli

    monkeypatch.setattr(stereo_cli, "PROGRESS_SECONDS", 0.0)
    monkeypatch.setattr(limits, "BAND_CELLS", 200 * 129 * 30)  # bands of 30 rows
    args = _parser().parse_args(["stereo-match", *pair_120x200, *flag])
    assert args.func(args) == 0
    err = capsys.readouterr().err
    lines = err.splitlines()
    if shows:
        assert [line.rsplit(",", 1)[0] for line in lines] == [
            f"beliefplan stereo-match: {r}/120 rows matched" for r in (30, 60, 90)
        ], err
    else:
        assert err == ""


# ------------------------------------------------------------ 3. damaged files
@pytest.fixture(scope="module")
def damaged(tmp_path_factory):
    d = tmp_path_factory.mktemp("damaged")
    img = _texture(200, 300)
    ok, png = cv2.imencode(".png", img)
    ok, jpg = cv2.imencode(".jpg", img)
    files = {
        "truncated.png": png.tobytes()[: len(png) // 2],
        "header-only.png": png.tobytes()[:60],
        "truncated.jpg": jpg.tobytes()[: len(jpg) // 2],
        "empty.png": b"",
        "text.png": b"not an image\n",
    }
    for name, data in files.items():
        (d / name).write_bytes(data)
    cv2.imwrite(str(d / "good.png"), img)
    return d


def test_a_truncated_png_gives_exactly_our_one_line_not_libpngs(damaged):
    proc = _run((str(damaged / "truncated.png"), str(damaged / "good.png")))
    assert proc.returncode == 2
    assert proc.stderr.count("\n") == 1, proc.stderr
    assert proc.stderr.startswith(f"beliefplan: error: cannot read image '{damaged / 'truncated.png'}': "
                                  "damaged or truncated file (libpng error: ")


@pytest.mark.parametrize("name, says", [
    ("truncated.png", "damaged or truncated file (libpng error"),
    ("header-only.png", "damaged or truncated file"),
    ("truncated.jpg", "damaged or truncated file (Premature end of JPEG file)"),
    ("empty.png", "the file is empty (0 bytes)"),
    ("text.png", "not a PNG, JPEG, BMP, TIFF, PGM or PPM file"),
    ("missing.png", "no such file"),
    (".", "a directory"),
])
def test_a_damaged_file_gives_one_line_in_our_words(damaged, capfd, name, says):
    code, out, err = _main((str(damaged / name), str(damaged / "good.png")), capfd)
    assert code == 2 and out == ""
    assert err.startswith(f"beliefplan: error: cannot read image '{damaged / name}'") and says in err, err


def test_a_truncated_jpeg_is_not_returned_half_decoded(damaged, capfd):
    with pytest.raises(ImageError, match="Premature end of JPEG file"):
        read_gray(str(damaged / "truncated.jpg"))
    assert capfd.readouterr() == ("", "")  # libjpeg's own line did not reach the process's stderr
    assert read_gray(str(damaged / "good.png")).shape == (200, 300)


# ------------------------------------------------------------ 4. --plot first
@pytest.mark.parametrize("plot, says", [
    ("x.docx", "unknown picture format 'docx'"),
    ("no-folder/x.png", "does not exist"),
    ("no-folder/x", "no folder"),
])
def test_a_bad_plot_path_is_refused_before_the_images_are_read(tmp_path, plot, says):
    missing = str(tmp_path / "missing.png")  # the images would fail: the plot is checked first
    args = _parser().parse_args(["stereo-match", missing, missing, "--plot", str(tmp_path / plot)])
    with pytest.raises((UsageError, InvalidProblem), match=says):
        args.func(args)


def test_plot_docx_fails_at_once_in_the_cli(pair_120x200, tmp_path, capfd):
    code, out, err = _main((*pair_120x200, "--plot", str(tmp_path / "x.docx")), capfd)
    assert code == 2 and "unknown picture format 'docx'" in err
    assert out == ""  # nothing was matched
    assert list(tmp_path.iterdir()) == []


# ------------------------------------------------------------ 5. strict JSON
def test_json_output_is_strict_json_and_the_same_as_to_json(pair_120x200, capfd):
    code, out, err = _main((*pair_120x200, "--json", "--disparity-range", "0", "40"), capfd)
    assert code == 0 and err == ""
    items = strict_json(out)
    left, right = (cv2.imread(p, cv2.IMREAD_GRAYSCALE) for p in pair_120x200)
    assert items == json.loads(json.dumps(match(left, right, disparity_range=(0, 40)).to_json()))
    assert len(items) > 1000


def test_json_is_written_in_chunks_as_one_list(pair_120x200, capsys, monkeypatch):
    import sensors.stereo.cli as stereo_cli

    left, right = (cv2.imread(p, cv2.IMREAD_GRAYSCALE) for p in pair_120x200)
    res = match(left, right, disparity_range=(0, 40))
    for chunk in (1, 7, 10**6):
        stereo_cli._write_json(res, stereo_cli.sys.stdout, chunk=chunk)
        assert capsys.readouterr().out == json.dumps(res.to_json(), allow_nan=False) + "\n"
    empty = match(np.zeros((5, 5), np.uint8), np.zeros((5, 5), np.uint8))
    stereo_cli._write_json(empty, stereo_cli.sys.stdout)
    assert capsys.readouterr().out == "[]\n"


# ------------------------------------------------------------ 6. fuzz
KINDS = ("gray", "colour", "jpeg", "empty", "truncated", "text", "missing", "huge-header")


@dataclass(frozen=True)
class ImageSpec:
    """One image file of a fuzzed command line; ``repr`` is valid Python, so failures replay."""

    kind: str
    rows: int
    cols: int
    seed: int = 0

    def write(self, folder: Path, name: str) -> str:
        path = folder / (f"{name}.jpg" if self.kind == "jpeg" else f"{name}.png")
        img = _texture(self.rows, self.cols, self.seed, colour=self.kind == "colour")
        if self.kind in ("gray", "colour", "jpeg"):
            cv2.imwrite(str(path), img)
        elif self.kind == "truncated":
            data = cv2.imencode(".png", img)[1].tobytes()
            path.write_bytes(data[: max(1, len(data) * (1 + self.seed % 9) // 10)])
        elif self.kind == "empty":
            path.write_bytes(b"")
        elif self.kind == "text":
            path.write_text("P5 but not really an image\n")
        elif self.kind == "huge-header":
            path.write_bytes(_png_header(self.rows * 10**4, self.cols * 10**4))
        return str(path)


@st.composite
def image_pairs(draw, max_side: int = 24) -> tuple[ImageSpec, ImageSpec]:
    sides = st.integers(1, max_side)
    left = ImageSpec(draw(st.sampled_from(KINDS)), draw(sides), draw(sides), draw(st.integers(0, 99)))
    if draw(st.booleans()):  # same size (and a matching pair when both are good images)
        right = ImageSpec(draw(st.sampled_from(KINDS)), left.rows, left.cols, left.seed)
    else:
        right = ImageSpec(draw(st.sampled_from(KINDS)), draw(sides), draw(sides), draw(st.integers(0, 99)))
    return left, right


DISPARITIES = st.one_of(
    st.integers(-3, 40),
    st.sampled_from([-1, 0, 1, 127, 128, 1023, 1024, 100000, 10**30, -(10**30)]),
    st.integers(-(10**7), 10**7),
).map(str)
WORDS = st.one_of(DISPARITIES, st.sampled_from(["abc", "1.5", "", "nan", "1e9"]))


@st.composite
def command_lines(draw, max_side: int = 24) -> tuple[tuple[ImageSpec, ImageSpec], list[str]]:
    pair = draw(image_pairs(max_side))
    words: list[str] = []
    if draw(st.booleans()):
        words += ["--disparity-range", draw(DISPARITIES), draw(DISPARITIES)]
    if draw(st.integers(0, 9)) == 0:
        words += ["--disparity-range", draw(WORDS)]  # one number short, or not a number
    words += draw(st.lists(st.sampled_from(["--json", "--quiet", "--bogus", "--json"]), max_size=2))
    plot = draw(st.sampled_from([None, None, None, "out.png", "out.svg", "out.docx", "out", "no/out.png"]))
    if plot:
        words += ["--plot", plot]
    return pair, words


def _fuzz_once(folder: Path, pair: tuple[ImageSpec, ImageSpec], words: list[str], run=cli) -> None:
    """One fuzzed command line, through ``run``: a subprocess (:func:`cli`) or :func:`run_main`."""
    paths = [spec.write(folder, name) for spec, name in zip(pair, ("left", "right"), strict=True)]
    args = ("stereo-match", *paths, *words)
    proc = run(*args, cwd=folder)
    assert_contract(proc, args)  # exit 0 or 2; on error one line in our words; --json parses strictly
    assert not PYTHON_NAMES.search(proc.stdout)
    if proc.returncode == 0 and ("--json" in words or "--quiet" in words):
        assert proc.stderr == ""


@settings(max_examples=8, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(command_lines())
def test_fuzz_random_stereo_match_command_lines(tmp_path_factory, case):
    """8 command lines through ``main`` in this process (the slow twin: 150 in subprocesses)."""
    _fuzz_once(tmp_path_factory.mktemp("fuzz"), *case, run=run_main)


@pytest.mark.slow
@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(command_lines(max_side=300))
def test_fuzz_random_stereo_match_command_lines_many(tmp_path_factory, case):
    _fuzz_once(tmp_path_factory.mktemp("fuzz"), *case)
