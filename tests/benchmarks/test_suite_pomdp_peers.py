"""The optional second peer of the standard-POMDP suite: scikit-decide's SARSOP."""

from __future__ import annotations

import importlib.util

import pytest

from benchmarks import suite_pomdp_standard as suite


def test_a_missing_scikit_decide_is_named_not_fatal(monkeypatch):
    real = importlib.util.find_spec
    monkeypatch.setattr(importlib.util, "find_spec",
                        lambda name, *a: None if name == "skdecide" else real(name, *a))
    why = suite.skdecide_missing()
    assert why is not None and "scikit-decide is not installed" in why


@pytest.mark.slow
def test_scikit_decides_bounds_hold_tigers_optimum():
    why = suite.skdecide_missing()
    if why is not None:
        pytest.skip(why)
    hist = suite.skdecide_peer(str(suite.MODELS_DIR / "Tiger.pomdp"), 1.0, 1e-3)["history"]
    assert hist and all(lo <= 19.3714 + 1e-3 and up >= 19.3713 - 1e-3 for _t, lo, up in hist)
    assert hist[-1][1] > hist[0][1]  # it solves, not only starts
