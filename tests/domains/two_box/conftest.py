"""Fixtures of the two-box tests."""

from __future__ import annotations

import numpy as np
import pytest

from domains.two_box import calibrate as calibrate_module
from domains.two_box.calibration import Calibration, scenario_fingerprint


@pytest.fixture
def quick_calibrate(monkeypatch):
    """A stand-in for the real calibration (about 4 s a viewpoint): every look reports the truth.

    For the tests of what is calibrated, cached and reported; the real look runs in
    ``test_calibrate_is_deterministic_and_round_trips`` and in the slow twins.  Records the
    indices of the viewpoints of every call.
    """
    calls = []

    def fake(s, belief, viewpoints, *, worlds_per_combination, seed, progress, indices):
        calls.append(list(indices))
        labels = (tuple(dict.fromkeys(h.left for h in belief.hypotheses)),
                  tuple(dict.fromkeys(h.right for h in belief.hypotheses)))
        n, looks = len(indices), len(belief.hypotheses) * worlds_per_combination
        counts = tuple(np.broadcast_to(np.eye(len(lab)) * looks / len(lab),
                                       (n, len(lab), len(lab))).copy() for lab in labels)
        for done in range(1, n + 1):
            progress(done, n)
        return Calibration(viewpoints.points[indices].copy(), labels, counts,
                           worlds_per_combination, seed, scenario_fingerprint(s), {},
                           float(s.search_spacing))

    monkeypatch.setattr(calibrate_module, "calibrate", fake)
    return calls
