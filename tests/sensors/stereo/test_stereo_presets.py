"""The matcher's named presets: their options, how they were chosen, and that they are not the defaults."""

from __future__ import annotations

import math
import os
import sys
from dataclasses import replace

import pytest

from beliefplan import InvalidProblem
from sensors.stereo import MATCH_PRESETS, MatchOptions

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__)))))


@pytest.mark.parametrize("name", sorted(MATCH_PRESETS))
def test_a_preset_is_the_defaults_with_its_changes_and_the_overrides(name):
    opt = MatchOptions.preset(name, disparity_range=(3, 40))
    assert opt.disparity_range == (3, 40)
    assert opt == replace(MatchOptions(disparity_range=(3, 40)), **MATCH_PRESETS[name])
    assert opt != MatchOptions(disparity_range=(3, 40))
    assert MatchOptions.preset(name, min_contrast=11.0).min_contrast == 11.0


def test_an_unknown_preset_is_refused_with_the_names():
    with pytest.raises(InvalidProblem, match="synthetic-rate"):
        MatchOptions.preset("fast")


@pytest.mark.parametrize("name", sorted(MATCH_PRESETS))
def test_each_preset_changes_the_two_box_first_view(name, monkeypatch):
    from domains.two_box.scenario import TwoBoxScenario
    from domains.two_box.vision import first_view
    from sensors.stereo import ldh

    base = first_view(TwoBoxScenario())
    plain = ldh._options
    monkeypatch.setattr(ldh, "_options", lambda o, kw: replace(plain(o, kw), **MATCH_PRESETS[name]))
    other = first_view(TwoBoxScenario())
    assert (other.left, other.right) != (base.left, base.right)


@pytest.mark.slow
def test_the_presets_are_the_choices_of_the_selection_rules():
    sys.path.insert(0, ROOT)
    from benchmarks.studies.stereo import select_match_options as sel

    pairs = sel.Scorer(sel.synthetic_pairs(range(32)))
    rate = sel.choose_rate(pairs)
    dominant = sel.choose_dominating(pairs)
    assert dict(rate) == MATCH_PRESETS["synthetic-rate"]
    assert dict(dominant) == MATCH_PRESETS["synthetic-dominant"]
    d, r, m = pairs(sel.setting()), pairs(rate), pairs(dominant)
    # rule 1 raises the rate by scoring fewer features, and fewer of them correct
    assert r[0] > d[0] and r[2] < d[2] and r[1] < d[1]
    # rule 2's choice is better on both counts
    assert sel.dominates(m, d)
    # rule 1's choice is the grid's corner: the strictest test of both thresholds
    assert dict(rate)["contrast_tol"] == min(sel.CONTRAST_TOLS)
    assert math.degrees(dict(rate)["angle_tol"]) == pytest.approx(min(sel.ANGLE_TOLS_DEG))
