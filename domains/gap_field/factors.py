"""The field's declaration that its belief is the product of its gaps' factors (a capability).

:func:`field_factors` builds the :class:`beliefplan.decompose.Factors` the
field declares in its capabilities, which the decomposed planner and its
baselines ask for (``problem.capability(Factors)``): a look or a crossing of
gap ``i`` touches factor ``i`` only; the detour none; a pass is a crossing
and the detour.  The roadmap holds the certain edges both ways and each
gap's crossing as a passage; a series field also declares its cut nodes and
rooms (:func:`beliefplan.decompose.check_series` verifies them).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import TYPE_CHECKING, Any, cast

import networkx as nx
import numpy as np

from beliefplan import Action, Belief, Pose
from beliefplan.decompose import Crossing, Factors

if TYPE_CHECKING:  # pragma: no cover
    from .problem import GapFieldProblem
    from .world import GapFieldWorld

__all__ = ["field_factors", "JOINT_LIMIT"]

#: Most live gaps the joint-belief search is offered (beliefplan.plan refuses more without a budget):
#: measured on series fields of 4 gaps with 3 viewpoints each at about a minute (docs/gap-field.md).
JOINT_LIMIT = 4


def roadmap(field: GapFieldProblem) -> nx.DiGraph:
    """Poses as nodes, the certain edges both ways with their times, each crossing an edge with ``factor``."""
    g = nx.DiGraph()
    pos, tpm = field.positions, field.tpm
    g.add_nodes_from(range(len(pos)))
    for u, v in field.sketch.edges:
        c = float(np.linalg.norm(pos[u] - pos[v])) * tpm
        g.add_edge(u, v, cost=c)
        g.add_edge(v, u, cost=c)
    for i, gap in enumerate(field.gaps):
        for s, e in field.crossing_ends(i):
            g.add_edge(s, e, cost=gap.sketch.pass_length * tpm, factor=i)
    return g


def _series(field: GapFieldProblem) -> tuple[Any, Callable[[Pose], int] | None,
                                             Callable[[int], set[Pose]] | None]:
    """A series field's cut nodes, rooms and each gap's poses (``None`` elsewhere)."""
    sketch = field.sketch
    if sketch.cuts is None or sketch.regions is None:
        return None, None, None
    series = tuple((i, int(c)) for i, c in enumerate(sketch.cuts))
    table = list(sketch.regions)

    def poses(i: int) -> set[Pose]:
        return {a.target for a in field.looks(i)} | {s for s, _ in field.crossing_ends(i)}

    # the field's poses are node indices into the table
    return series, cast("Callable[[Pose], int]", table.__getitem__), poses


def field_factors(field: GapFieldProblem, world: GapFieldWorld) -> Factors:
    """The field's :class:`~beliefplan.decompose.Factors` (module docstring)."""
    crossings: dict[str, Crossing] = {}
    for i, gap in enumerate(field.gaps):
        least = min(gap.sketch.pass_length, gap.sketch.blocked_length) * field.tpm
        for act, (s, e) in zip(field.crossings(i), field.crossing_ends(i)):
            crossings[act.name] = Crossing(i, s, (e, s), least)

    def touches(a: Action) -> frozenset[int]:
        hit = field.kind_of(a)
        return frozenset() if hit is None else frozenset((hit[1],))

    def actions(b: Belief, x: Pose, i: int) -> Sequence[Action]:
        return field.gap_actions(b, i) if b.gaps[i].live else []  # type: ignore[attr-defined, arg-type]

    series, regions, poses = _series(field)
    return Factors(
        names=tuple(gap.name for gap in field.gaps),
        part=lambda b, i: b.gaps[i],  # type: ignore[attr-defined]
        replace=lambda b, i, part: b.replace(i, part),  # type: ignore[attr-defined]
        live=lambda b: b.live,  # type: ignore[attr-defined]
        touches=touches,
        crossing=lambda a: crossings.get(a.name),
        pass_probability=field.p_open,  # type: ignore[arg-type]
        passable=world.is_open,
        travel=field.travel,
        roadmap=roadmap(field),
        goal=int(field.sketch.goal),
        steps=field.params.looks + 1,
        series=series,
        regions=regions,
        poses=poses,
        actions=actions,
        joint_limit=JOINT_LIMIT,
    )
