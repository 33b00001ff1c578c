"""A field of uncertain gaps: the two-box experiment on a roadmap, many gaps at once (issue 22).

A robot crosses a roadmap (:mod:`networkx`) to its goal.  Some edges pass
through a gap between two walls whose width it knows only roughly; each gap
has its own belief (a normal, or a mixture over the correspondence
hypotheses of its corners, the paper's section V.B) and they are
independent.  From viewpoints nearby the robot can look at a gap with the
stereo model of :mod:`sensors.stereo` (the quantization covariance of
section V.A: the farther, the worse); a view from which the two corners hide
each other is excluded.  Fig. 2's risk rule decides when a gap may be
passed.  It is the Canadian Traveller Problem with remote sensing (Bnaya,
Felner and Shimony 2009) with the paper's sensor.

>>> import beliefplan
>>> from beliefplan.decompose import Factors
>>> field = beliefplan.make("gap-field", layout="series", gaps=2, nodes=9)
>>> len(field.gaps), field.capability(Factors).count
(2, 2)

The modules, one concept each, from the bottom up:

* :mod:`.params` -- every parameter, validated (:data:`~.params.LIMITS`);
* :mod:`.layouts` -- the roadmaps: series, parallel, Delaunay (Aksakalli et al. 2016), two-box;
* :mod:`.gaps` -- a gap's walls, corners, prior, viewpoints and looks (sections V.A-C);
* :mod:`.belief` -- one factor per gap and their product;
* :mod:`.sensor` -- what a look or a crossing predicts and reads (:class:`GapFieldSensor`);
* :mod:`.costs` -- eq. 3's costs (:class:`GapFieldCosts`);
* :mod:`.hints` -- the hindsight value as the search's bound (:class:`GapFieldHints`, a capability);
* :mod:`.world` -- the true widths, for simulation (:class:`GapFieldWorld`, a capability);
* :mod:`.factors` -- the declaration that the belief factors by gap (a capability);
* :mod:`.problem` -- :class:`GapFieldProblem`: actions, decisions, the roadmap's geometry;
* :mod:`.plots` -- the field, its gaps and a plan's route (``--plot``).
"""

from __future__ import annotations

import inspect
from typing import Any

from .belief import FieldBelief, GapBelief
from .costs import GapFieldCosts
from .hints import GapFieldHints
from .params import LAYOUTS, LIMITS, GapFieldParams
from .problem import DETOUR, GapFieldProblem
from .sensor import GapFieldSensor
from .world import GapFieldWorld

__all__ = ["make_gap_field", "GapFieldProblem", "GapFieldParams", "GapFieldSensor", "GapFieldCosts",
           "GapFieldHints", "GapFieldWorld", "GapBelief", "FieldBelief", "DETOUR", "LAYOUTS", "LIMITS"]


def make_gap_field(**params: Any) -> GapFieldProblem:
    """A roadmap of uncertain gaps (series, parallel, Delaunay or two-box): look, pass or go round."""
    from .gaps import build_gaps
    from .layouts import build_sketch

    p = GapFieldParams(**params)
    sketch = build_sketch(p)
    return GapFieldProblem(p, sketch, build_gaps(p, sketch))


make_gap_field.__signature__ = inspect.signature(GapFieldParams)  # type: ignore[attr-defined]
