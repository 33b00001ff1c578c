"""The paper's two-box experiment (Miura & Shirai 1992, section VI, Figs. 6-12).

A robot must reach its destination past two boxes: through the gap between
them if it is wider than the robot, otherwise through the passageway.  Its
first stereo pair leaves each box corner with two hypotheses (a true and a
false correspondence), so it plans where, if anywhere, to look again.

>>> import beliefplan
>>> problem = beliefplan.make("two-box")
>>> plan = beliefplan.plan(problem, horizon=problem.scenario.horizon)
>>> plan.first_action.name.startswith("look@")
True
"""

from __future__ import annotations

from typing import Any

from .model import Hypothesis, Roadmap, TwoBoxBelief, TwoBoxProblem
from .scenario import DEFAULT_SCENARIO_PATH, TwoBoxScenario, load_scenario

__all__ = [
    "make_two_box",
    "TwoBoxScenario",
    "TwoBoxProblem",
    "TwoBoxBelief",
    "Hypothesis",
    "Roadmap",
    "load_scenario",
    "DEFAULT_SCENARIO_PATH",
]


def make_two_box(*, scenario: str | None = None, **overrides: Any) -> TwoBoxProblem:
    """Two boxes (paper section VI): pass between them or detour, after looking again with stereo.

    Parameters
    ----------
    scenario : str, optional
        Path of a scenario TOML file (default: the packaged ``data/default.toml``).
    **overrides
        Fields of :class:`TwoBoxScenario` (``robot_width=0.58``, ``search_spacing=0.125``, ...).

    Raises
    ------
    ParseError
        For an unreadable or malformed scenario file.
    InvalidProblem
        For an unknown parameter or a value out of range.
    """
    return TwoBoxProblem(load_scenario(scenario, **overrides))
