"""The two-box studies' ``python -m`` scripts refuse a bad argument in one line, exit status 2."""

from __future__ import annotations

import importlib

import pytest

STUDIES = ["bins_study", "cap_study", "motion_study", "pan_study", "doc_numbers"]


@pytest.mark.parametrize("name", STUDIES)
def test_an_unknown_option_is_one_line_and_exit_2(name, capsys):
    main = importlib.import_module(f"benchmarks.studies.two_box.{name}").main
    with pytest.raises(SystemExit) as info:
        main(["--no-such-option"])
    assert info.value.code == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1, err
    assert err.startswith(f"python -m benchmarks.studies.two_box.{name}: error: ")
    assert "--no-such-option" in err


def test_a_bad_value_names_it_in_one_line(capsys):
    from benchmarks.studies.two_box.cap_study import main

    with pytest.raises(SystemExit) as info:
        main(["--caps", "0,two"])
    assert info.value.code == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "'0,two'" in err, err
