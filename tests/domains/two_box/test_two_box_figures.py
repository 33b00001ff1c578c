"""``beliefplan two-box figures``: every figure of the two-box experiment is a real PNG.

The figures are drawn in-process (:func:`domains.two_box.figures.write_figures`:
two by default, every one in the slow cases); the command runs through ``main``
in this process (``--only``, ``--json`` and one-line errors with exit 2: the
contract of ``tests/cli_contract.py``) and once in a subprocess.
"""

from __future__ import annotations

import os

import pytest
from cli_contract import assert_contract, cli, run_main, strict_json

from domains.two_box.figures import FIGURES, figure_names, plan_look, write_figures

PNG = b"\x89PNG\r\n\x1a\n"


def _is_png(path: str) -> bool:
    with open(path, "rb") as f:
        return f.read(8) == PNG and os.path.getsize(path) > 10_000


@pytest.fixture(scope="module")
def problem(two_box):
    return two_box


@pytest.mark.parametrize("only", [
    pytest.param(("fig11", "fig12"), id="fig11-fig12"),  # fig12 makes write_figures plan
    pytest.param(None, marks=pytest.mark.slow, id="every-figure"),  # about 4 s of drawing
])
def test_every_figure_is_a_png_over_10_kb(problem, tmp_path, only):
    written = write_figures(problem, str(tmp_path), only=only)
    names = list(FIGURES) if only is None else list(only)
    assert [os.path.basename(p) for p in written] == [f"{n}.png" for n in names]
    for path in written:
        assert _is_png(path), path
    assert sorted(os.listdir(tmp_path)) == sorted(f"{n}.png" for n in names)  # no temporary left


def test_fig10_at_a_chosen_viewpoint_needs_no_plan(problem, tmp_path):
    written = write_figures(problem, str(tmp_path), only=["fig10"], viewpoint=(0.5, 1.0))
    assert len(written) == 1 and _is_png(written[0])


def test_the_plan_looks_where_fig10_looks_by_default(problem, two_box_plan):
    assert problem.default_horizon == problem.scenario.horizon  # the plan write_figures makes
    plan = two_box_plan.compress()
    look = plan_look(plan)
    assert look is not None and plan.first_action.target == pytest.approx(look)


def test_figure_names_keep_paper_order_and_refuse_unknown_ones():
    assert figure_names("fig12, FIG4") == ["fig4", "fig12"]
    assert figure_names(None) == list(FIGURES)
    with pytest.raises(ValueError, match="fig5"):
        figure_names("fig4,fig5")
    with pytest.raises(ValueError, match="no figure"):
        figure_names(" , ")


def test_only_and_json_write_just_those_files(tmp_path):
    out = tmp_path / "new"  # created: its parent exists
    args = ("two-box", "figures", "--out", str(out), "--only", "fig11,fig7", "--json")
    proc = run_main(*args)
    assert_contract(proc, args)
    assert proc.returncode == 0, proc.stderr
    files = strict_json(proc.stdout)
    assert [os.path.basename(p) for p in files] == ["fig7.png", "fig11.png"]
    assert all(_is_png(p) for p in files)
    assert sorted(os.listdir(out)) == ["fig11.png", "fig7.png"]
    assert proc.stderr == ""  # --json: no progress lines


@pytest.mark.parametrize("extra, needle", [
    (("--only", "fig5"), "unknown figure 'fig5'"),
    (("--only", ","), "no figure"),
    (("--viewpoint", "1"), "--viewpoint"),
    (("--viewpoint", "nan,1"), "--viewpoint"),
    (("--param", "robot_width=-1"), "robot_width"),
    (("--param", "no_such_field=1"), "no_such_field"),
    (("--scenario", "/no/such.toml"), "such.toml"),
])
def test_bad_input_is_one_line_and_exit_2(tmp_path, extra, needle):
    args = ("two-box", "figures", "--out", str(tmp_path / "o"), *extra)
    proc = run_main(*args)
    assert_contract(proc, args)
    assert proc.returncode == 2 and needle in proc.stderr
    assert not (tmp_path / "o").exists()


def test_bad_out_folders_are_one_line_and_exit_2(tmp_path):
    a_file = tmp_path / "file"
    a_file.write_text("x")
    for out, needle in ((tmp_path / "no" / "deeper", "does not exist"), (a_file, "not a folder")):
        args = ("two-box", "figures", "--out", str(out), "--only", "fig11")
        proc = run_main(*args)
        assert_contract(proc, args)
        assert proc.returncode == 2 and needle in proc.stderr
    args = ("two-box", "figures")
    proc = cli(*args)  # the real command, once
    assert_contract(proc, args)
    assert proc.returncode == 2 and "--out" in proc.stderr
