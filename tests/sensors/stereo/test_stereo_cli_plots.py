"""The stereo-match subcommand, the figures and the motorcycle validation."""

from __future__ import annotations

import argparse
import json
import os

import cv2
import numpy as np
import pytest

from beliefplan import BeliefPlanError
from sensors.stereo import (
    Box,
    ImageError,
    StereoRig,
    feature_hypotheses,
    feature_mixture,
    render_pair,
    uncertainty_map,
    worst_case_resolves,
)
from sensors.stereo.cli import add_command

RIG = StereoRig()


def _parser():
    parser = argparse.ArgumentParser(prog="beliefplan")
    sub = parser.add_subparsers(dest="command")
    add_command(sub)
    return parser


@pytest.fixture(scope="module")
def pair_files(tmp_path_factory):
    d = tmp_path_factory.mktemp("pair")
    pair = render_pair(RIG, [Box(-0.6, 0.6, 2.0, 2.3, seed=5)], rng=0)
    left, right = str(d / "left.png"), str(d / "right.png")
    cv2.imwrite(left, pair.left)
    cv2.imwrite(right, pair.right)
    return pair, left, right


def test_json_output_lists_features_with_hypotheses(pair_files, capsys):
    pair, left, right = pair_files
    args = _parser().parse_args(
        ["stereo-match", left, right, "--json", "--disparity-range", "20", "90"]
    )
    assert args.func(args) == 0
    items = json.loads(capsys.readouterr().out)
    assert len(items) > 1000
    assert set(items[0]) == {"row", "col", "hypotheses"}
    tops = []
    for it in items:
        if it["hypotheses"]:
            w = [h[1] for h in it["hypotheses"]]
            assert abs(sum(w) - 1.0) < 1e-3 and w == sorted(w, reverse=True)
            truth = pair.disparity[it["row"], it["col"]]
            if np.isfinite(truth):
                tops.append(abs(it["hypotheses"][0][0] - truth) <= 1.0)
    assert np.mean(tops) > 0.95


def test_text_output_and_plot(pair_files, capsys, tmp_path):
    _, left, right = pair_files
    out = tmp_path / "features.png"
    args = _parser().parse_args(["stereo-match", left, right, "--plot", str(out)])
    assert args.func(args) == 0
    text = capsys.readouterr().out
    assert text.startswith("# ") and len(text.splitlines()) > 100
    assert out.stat().st_size > 1000
    assert os.listdir(tmp_path) == ["features.png"]  # no temporary file left behind


def test_plot_without_an_extension_is_a_whole_png(pair_files, capsys, tmp_path):
    _, left, right = pair_files
    out = tmp_path / "features"
    args = _parser().parse_args(["stereo-match", left, right, "--json", "--plot", str(out)])
    assert args.func(args) == 0
    capsys.readouterr()
    assert out.read_bytes().startswith(b"\x89PNG")
    assert os.listdir(tmp_path) == ["features"]  # no temporary file left behind


def test_unreadable_and_mismatched_images(pair_files, tmp_path):
    _, left, _ = pair_files
    missing = str(tmp_path / "nope.png")
    args = _parser().parse_args(["stereo-match", left, missing])
    with pytest.raises(ImageError, match="nope.png"):
        args.func(args)
    junk = tmp_path / "junk.png"
    junk.write_text("not an image")
    args = _parser().parse_args(["stereo-match", str(junk), left])
    with pytest.raises(ImageError, match="junk.png"):
        args.func(args)
    small = tmp_path / "small.png"
    cv2.imwrite(str(small), np.zeros((10, 10), np.uint8))
    args = _parser().parse_args(["stereo-match", left, str(small)])
    with pytest.raises(ImageError, match="differ in size"):
        args.func(args)


def test_failed_plot_leaves_no_file(pair_files, tmp_path):
    _, left, right = pair_files
    target = tmp_path / "missing-dir" / "plot.png"
    args = _parser().parse_args(["stereo-match", left, right, "--json", "--plot", str(target)])
    with pytest.raises(BeliefPlanError):
        args.func(args)
    assert not target.exists()


def test_figures_are_written(tmp_path):
    from sensors.stereo import plots

    boxes = [
        Box(-0.7, -0.15, 2.0, 2.02, texture="stripes", period=0.06),
        Box(0.15, 0.7, 2.0, 2.02, texture="stripes", period=0.06),
    ]
    pair = render_pair(RIG, boxes, background=40.0, rng=1)
    feats = []
    for name, b in (("right_front", boxes[0]), ("left_front", boxes[1])):
        row, col = pair.corner_pixel(b.corners[name])
        feats.append(
            feature_hypotheses(pair.left, pair.right, row, round(col), disparity_range=(36, 70))
        )
    plots.plot_ldh(
        feats, titles=["left box", "right box"], true_disparity=50.0, path=tmp_path / "ldh.png"
    )
    mixes = [
        feature_mixture(
            feats[0], RIG, labels=[f"L{i + 1}" for i in range(len(feats[0].hypotheses))]
        ),
        feature_mixture(
            feats[1], RIG, labels=[f"R{i + 1}" for i in range(len(feats[1].hypotheses))]
        ),
    ]
    plots.plot_mixture(
        mixes,
        xs=np.linspace(-0.4, 0.4, 80),
        zs=np.linspace(1.4, 2.2, 80),
        boxes=boxes,
        path=tmp_path / "mix.png",
    )
    f1, f2 = boxes[0].corners["right_front"], boxes[1].corners["left_front"]
    xs, zs = np.linspace(-2, 2, 21), np.linspace(-1.5, 1.0, 11)
    um = uncertainty_map(f1, f2, xs, zs, RIG)
    plots.plot_uncertainty_map(um, boxes=boxes, path=tmp_path / "map.png")
    comp = mixes[0].components
    res = worst_case_resolves(
        comp[0].mean, comp[-1].mean, comp[-1].cov, np.stack(np.meshgrid(xs, zs), -1), RIG
    )
    plots.plot_ambiguity_map(
        xs, zs, res.resolves, points=[comp[0].mean, comp[-1].mean], path=tmp_path / "amb.png"
    )
    for name in ("ldh.png", "mix.png", "map.png", "amb.png"):
        assert (tmp_path / name).stat().st_size > 1000
    assert sorted(os.listdir(tmp_path)) == ["amb.png", "ldh.png", "map.png", "mix.png"]


def test_motorcycle_report_is_sane():
    pytest.importorskip("skimage")
    from benchmarks.studies.stereo.validate import motorcycle_report

    rep = motorcycle_report(repeats=1)
    assert rep["features"] > 10_000
    for key in ("frac_one_hypothesis", "frac_top_within_1px", "sgbm_frac_within_1px"):
        assert 0.0 <= rep[key] <= 1.0
    assert rep["frac_top_within_1px"] > 0.7
    assert rep["frac_truth_among_hypotheses"] >= rep["frac_top_within_1px"]
    assert rep["disparity_lo"] < rep["disparity_hi"]
