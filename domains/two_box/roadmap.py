"""The final motions of the two-box world (section VI, Fig. 11) as a :mod:`networkx` roadmap.

The paper's assumptions: motion time is proportional to distance, paths are
straight segments, the robot passes the centre between the boxes, and the
costs outside the search area are predetermined.  So the final motions run on
a small graph (``gap -> gap-exit -> destination`` to pass,
``passage-in -> passage-out -> destination`` to detour, ``gap -> passage-in``
when the pass is found blocked), whose shortest times to the destination are
computed once; from any pose only the straight segment to the first node is
added.
"""

from __future__ import annotations

import math
from typing import Any

import networkx as nx
import numpy as np

from .scenario import TwoBoxScenario

__all__ = ["Roadmap"]


class Roadmap:
    """The final motions as a :mod:`networkx` graph with edge weights in seconds.

    Nodes: ``gap`` (the centre between the two features: the robot passes
    there), ``gap-exit`` (behind the boxes), ``passage-in`` / ``passage-out``
    (the passageway), ``destination``.  Costs outside the search area are
    predetermined: the shortest times from ``gap`` and ``passage-in`` to the
    destination are computed once.

    Parameters
    ----------
    s : TwoBoxScenario
        The boxes, the passageway, the destination and ``time_per_meter``.

    Examples
    --------
    >>> from domains.two_box.scenario import load_scenario
    >>> r = Roadmap(load_scenario())
    >>> start = (-0.5, 0.0)
    >>> [round(c, 2) for c in (r.pass_cost(start), r.detour_cost(start), r.blocked_cost(start))]
    [6.04, 8.24, 10.92]
    """

    def __init__(self, s: TwoBoxScenario) -> None:
        gap = s.gap_centre
        pos = {
            "gap": gap,
            "gap-exit": (gap[0], max(s.left_box_z_max, s.right_box_z_max)),
            "passage-in": (s.passage_x, s.passage_z_min),
            "passage-out": (s.passage_x, s.passage_z_max),
            "destination": (s.destination_x, s.destination_z),
        }
        g = nx.Graph()
        for n, p in pos.items():
            g.add_node(n, pos=p)
        for u, v, kind in (("gap", "gap-exit", "pass"), ("gap-exit", "destination", "pass"),
                           ("passage-in", "passage-out", "detour"),
                           ("passage-out", "destination", "detour"),
                           ("gap", "passage-in", "blocked")):
            length = math.dist(pos[u], pos[v])
            g.add_edge(u, v, length=length, time=length * s.time_per_meter, kind=kind)
        self.graph = g
        self.pos = pos
        self.speed_cost = s.time_per_meter
        through = g.edge_subgraph([("gap", "gap-exit"), ("gap-exit", "destination")])
        self.pass_tail = nx.shortest_path_length(through, "gap", "destination", weight="time")
        self.detour_tail = nx.shortest_path_length(
            g.subgraph(["passage-in", "passage-out", "destination"]), "passage-in", "destination",
            weight="time",
        )
        self.blocked_tail = g.edges["gap", "passage-in"]["time"] + self.detour_tail
        self.pass_path = ["gap", "gap-exit", "destination"]
        self.detour_path = ["passage-in", "passage-out", "destination"]
        self.blocked_path = ["gap", "passage-in", "passage-out", "destination"]

    def _to(self, p: Any, node: str) -> float:
        return math.dist(tuple(p), self.pos[node]) * self.speed_cost

    def pass_cost(self, p: Any) -> float:
        """Time of the pass from ``p`` when the gap is wide enough."""
        return self._to(p, "gap") + self.pass_tail

    def blocked_cost(self, p: Any) -> float:
        """Time of trying the pass from ``p``, finding it blocked and detouring from the gap."""
        return self._to(p, "gap") + self.blocked_tail

    def detour_cost(self, p: Any) -> float:
        """Time of the detour through the passageway from ``p``."""
        return self._to(p, "passage-in") + self.detour_tail

    def polyline(self, p: Any, decision: str, *, blocked: bool = False) -> np.ndarray:
        """The straight segments of a final motion from ``p``."""
        nodes = self.blocked_path if blocked else (
            self.pass_path if decision == "pass" else self.detour_path)
        return np.array([tuple(p)] + [self.pos[n] for n in nodes])

