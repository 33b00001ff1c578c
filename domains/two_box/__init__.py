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

The modules, one concept each, from the bottom up:

* :mod:`.scenario` -- every number of the world (Fig. 11), validated, from TOML;
* :mod:`.vision` -- the scene, the rendered pairs and the LDH matcher (Figs. 6-8);
* :mod:`.belief` -- the joint hypotheses about the two corners (eq. 4);
* :mod:`.roadmap` -- the final motions on a :mod:`networkx` graph;
* :mod:`.costs` -- the times of eq. 3 and the final-motion bound;
* :mod:`.viewpoints` -- the observation grid and its excluded areas (Figs. 9-10);
* :mod:`.simulation` -- the real second look: render, match, fuse;
* :mod:`.calibration` -- that look's reports against the truth, as counts and a file;
* :mod:`.calibrate` -- measuring them on the real look, and the cache;
* :mod:`.sensor` -- the predicted second look (eq. 1-3) from the calibration;
* :mod:`.problem` -- :class:`TwoBoxProblem`, built by :meth:`TwoBoxProblem.from_scenario`;
* :mod:`.robustness` -- a plan made for one robot width, evaluated on others;
* :mod:`.bins_study` -- the expected cost and the plan as the measurement bins grow;
* :mod:`.plots` (the plan and the maps), :mod:`.figures` (Figs. 4, 6, 7, 8, 10, 11, 12:
  ``beliefplan two-box figures``) and :mod:`.cli` (``beliefplan two-box-calibrate``,
  ``beliefplan two-box``).
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from .belief import Hypothesis, TwoBoxBelief, belief_from_mixtures
    from .calibration import Calibration
    from .costs import TwoBoxCosts
    from .problem import TwoBoxProblem
    from .roadmap import Roadmap
    from .scenario import DEFAULT_SCENARIO_PATH, TwoBoxScenario, load_scenario
    from .sensor import TwoBoxSensor
    from .simulation import Look
    from .viewpoints import Viewpoints
    from .vision import FirstView

# The models import OpenCV and the stereo package: the names below are imported
# at their first use (PEP 562), so that importing this package -- for the
# ``two-box-calibrate`` command's parser, say -- stays cheap.
_LAZY = {
    "Hypothesis": ".belief",
    "TwoBoxBelief": ".belief",
    "belief_from_mixtures": ".belief",
    "Calibration": ".calibration",
    "TwoBoxCosts": ".costs",
    "TwoBoxProblem": ".problem",
    "Roadmap": ".roadmap",
    "DEFAULT_SCENARIO_PATH": ".scenario",
    "TwoBoxScenario": ".scenario",
    "load_scenario": ".scenario",
    "TwoBoxSensor": ".sensor",
    "Look": ".simulation",
    "Viewpoints": ".viewpoints",
    "FirstView": ".vision",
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
    "TwoBoxProblem",
    "TwoBoxScenario",
    "load_scenario",
    "DEFAULT_SCENARIO_PATH",
    "Hypothesis",
    "TwoBoxBelief",
    "belief_from_mixtures",
    "Roadmap",
    "TwoBoxCosts",
    "Viewpoints",
    "TwoBoxSensor",
    "Calibration",
    "FirstView",
    "Look",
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
    from .problem import TwoBoxProblem
    from .scenario import load_scenario

    return TwoBoxProblem.from_scenario(load_scenario(scenario, **overrides))


def _parameters() -> dict[str, Any]:
    """The keywords :func:`make_two_box` takes: ``scenario`` and the fields of :class:`TwoBoxScenario`."""
    from dataclasses import fields

    from .scenario import TwoBoxScenario

    return {"scenario": None, **{f.name: f.default for f in fields(TwoBoxScenario)}}


make_two_box.parameters = _parameters  # type: ignore[attr-defined]  # beliefplan's DomainSpec.parameters
