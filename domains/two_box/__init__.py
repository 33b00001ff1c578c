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

import importlib
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from .model import Hypothesis, Roadmap, TwoBoxBelief, TwoBoxProblem
    from .scenario import DEFAULT_SCENARIO_PATH, TwoBoxScenario, load_scenario

# The model imports OpenCV and the stereo package: the names below are imported
# at their first use (PEP 562), so that importing this package -- for the
# ``two-box-calibrate`` command's parser, say -- stays cheap.
_LAZY = {
    "Hypothesis": ".model",
    "Roadmap": ".model",
    "TwoBoxBelief": ".model",
    "TwoBoxProblem": ".model",
    "DEFAULT_SCENARIO_PATH": ".scenario",
    "TwoBoxScenario": ".scenario",
    "load_scenario": ".scenario",
}


def __getattr__(name: str) -> Any:
    module = _LAZY.get(name)
    if module is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(importlib.import_module(module, __name__), name)
    globals()[name] = value  # once imported, an ordinary attribute
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_LAZY))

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
    from .model import TwoBoxProblem
    from .scenario import load_scenario

    return TwoBoxProblem(load_scenario(scenario, **overrides))
