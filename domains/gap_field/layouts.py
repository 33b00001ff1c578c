"""The roadmaps of the gap field: where the nodes, the certain edges and the gaps are.

A layout returns a :class:`Sketch`: node positions (metres, ``(x, z)`` with
``z`` the robot's forward direction in the paper's frame), the certain edges
(driven at ``time_per_meter``), and for every uncertain gap its two mouths
(roadmap nodes before and after it), its centre and the direction in which
it is crossed, and which nodes may look at it.  :mod:`domains.gap_field.gaps`
then puts the walls, the corners and the stereo looks around each gap.

``series``
    Rooms one after the other.  The wall between room ``i`` and room ``i + 1``
    has an uncertain gap and, near its end, a certain passage; both lead to
    the next room's entry ``a_{i+1}``, the only node through which room
    ``i + 1`` is reached, so every route meets the gaps in order and the cost
    of the rooms adds (:attr:`Sketch.cuts`).  A gap is looked at from its own
    room.
``parallel``
    Side-by-side corridors from the start to the goal, one gap in each, and
    a certain way round beyond them; the gaps are looked at from the start's
    side.
``delaunay``
    Aksakalli et al. (2016), "The CTP with remote sensing" instances: points
    uniform on ``[1, extent]^2``, their Delaunay graph (:mod:`scipy.spatial`)
    with Euclidean lengths, start and goal the farthest pair, each edge
    uncertain with probability ``uncertain_fraction`` (or exactly ``gaps``
    edges).  An edge whose loss would disconnect the certain graph is kept
    certain, so that the goal is always reachable without a gap (the
    pessimistic policy exists); every node may look at a gap.
``two-box``
    The paper's Fig. 11 (the two-box domain's default numbers): the gap
    between the boxes, the passageway to the left, the search area in front
    as a grid of viewpoints 0.25 m apart joined by straight segments.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import TypedDict

import numpy as np

from beliefplan import InvalidProblem

from .params import OWNER, GapFieldParams

__all__ = ["Sketch", "GapSketch", "build_sketch", "WALL_THICKNESS"]

#: Thickness of the walls that make a gap (m): their inner corners are the features (the two-box
#: domain's boxes are 0.4 m deep).
WALL_THICKNESS = 0.4
#: Series rooms: length along the way (m), half width, and where the entry stands.
ROOM_LENGTH, ROOM_HALF_WIDTH, ENTRY_OFFSET = 10.0, 8.0, 2.0
#: Parallel corridors: start-to-goal distance, corridor spacing, and the corridors' length.
PARALLEL_LENGTH, CORRIDOR_SPACING, CORRIDOR_HALF_LENGTH = 40.0, 6.0, 4.0
#: How far the parallel layout's certain way round passes beyond the outermost corridor (m).
WAY_ROUND_MARGIN = 10.0


@dataclass
class GapSketch:
    """One uncertain gap of a layout.

    Attributes
    ----------
    mouths : (int, int)
        The roadmap nodes before (side ``a``) and after (side ``b``) the gap.
    centre : (float, float)
        Where the robot passes between the corners.
    direction : (float, float)
        Unit vector from side ``a`` to side ``b``: the way through.
    one_way : bool
        Crossed only from ``a`` to ``b`` (series, parallel, two-box: the way back is never shorter).
    pass_length, blocked_length : float
        Metres driven from the mouth when the gap is passed (to the other
        mouth) and when it is found too narrow (to the gap and back).
    candidates : tuple of int, optional
        The nodes that may look at it (``None``: every node).
    wall_z : (float, float)
        The walls' extent along ``direction`` around the centre (their front and back faces).
    width : float, optional
        The corners' distance where the layout fixes it (``two-box``); else
        drawn from the blocking probability.
    wall_length : float, optional
        The walls' length where the layout fixes it (``two-box``: the boxes'); else ``wall_length``.
    """

    mouths: tuple[int, int]
    centre: tuple[float, float]
    direction: tuple[float, float]
    one_way: bool
    pass_length: float
    blocked_length: float
    candidates: tuple[int, ...] | None = None
    wall_z: tuple[float, float] = (-WALL_THICKNESS / 2, WALL_THICKNESS / 2)
    width: float | None = None
    wall_length: float | None = None


@dataclass
class Sketch:
    """Nodes, certain edges and gaps of a layout (see the module docstring)."""

    layout: str
    positions: list[tuple[float, float]]
    kinds: list[str]
    edges: list[tuple[int, int]]
    gaps: list[GapSketch]
    start: int
    goal: int
    #: Series only: the node after each gap through which every later route passes (``a_{i+1}``).
    cuts: tuple[int, ...] | None = None
    #: Where the first look at each gap was taken (the two-box start; the nearest node elsewhere).
    first_views: dict[int, int] = field(default_factory=dict)
    #: Series only: the stretch each node lies in (room ``i``: ``i``; a cut node starts the next).
    regions: list[int] | None = None

    def add(self, xy: tuple[float, float], kind: str) -> int:
        self.positions.append((float(xy[0]), float(xy[1])))
        self.kinds.append(kind)
        return len(self.positions) - 1

    def link(self, u: int, v: int) -> None:
        if u != v:
            self.edges.append((u, v))

    def clique(self, nodes: list[int]) -> None:
        for i, u in enumerate(nodes):
            for v in nodes[i + 1:]:
                self.link(u, v)


def _split(total: int, parts: int) -> list[int]:
    base, extra = divmod(max(total, 0), parts)
    return [base + (1 if i < extra else 0) for i in range(parts)]


def _mouth_distance(p: GapFieldParams, length: float) -> float:
    """The mouths' distance from the centre: ``mouth_distance``, or a quarter of a short edge."""
    return min(p.mouth_distance, length / 4.0)


def series(p: GapFieldParams, rng: np.random.Generator) -> Sketch:
    """Rooms in a row, each wall with an uncertain gap and a certain passage (module docstring)."""
    k = p.gap_count
    s = Sketch("series", [], [], [], [], start=0, goal=0)
    region: dict[int, int] = {}
    views = _split(p.nodes - p.least_nodes, k)
    md = _mouth_distance(p, ROOM_LENGTH)
    entry = s.add((ENTRY_OFFSET, 0.0), "start")
    region[entry] = 0
    s.start = entry
    cuts = []
    for i in range(k):
        x0 = i * ROOM_LENGTH
        wall = x0 + ROOM_LENGTH
        gy = float(rng.uniform(-1.0, 1.0))
        side = 1.0 if rng.random() < 0.5 else -1.0
        py = side * (ROOM_HALF_WIDTH - 1.0)
        room = [entry]
        for _ in range(views[i]):
            xy = (float(rng.uniform(x0 + 1.0, wall - 1.5)),
                  float(rng.uniform(-ROOM_HALF_WIDTH + 0.5, ROOM_HALF_WIDTH - 0.5)))
            room.append(s.add(xy, "viewpoint"))
        p_in = s.add((wall - 1.0, py), "passage")
        near = s.add((wall - md, gy), "mouth")
        room += [p_in, near]
        s.clique(room)  # a room is free space: straight segments between its nodes
        nxt = s.add((wall + ENTRY_OFFSET, 0.0), "entry" if i + 1 < k else "goal")
        p_out = s.add((wall + 1.0, py), "passage")
        far = s.add((wall + md, gy), "mouth")
        for node in (*room, p_out, far):
            region.setdefault(node, i)
        region[nxt] = i + 1
        s.link(p_in, p_out)
        s.link(p_out, nxt)
        s.link(far, nxt)
        s.gaps.append(GapSketch((near, far), (wall, gy), (1.0, 0.0), True, 2 * md, 2 * md,
                                candidates=tuple(room)))
        s.first_views[i] = entry
        cuts.append(nxt)
        entry = nxt
    s.goal = entry
    s.kinds[s.goal] = "goal"
    s.cuts = tuple(cuts)
    s.regions = [region[n] for n in range(len(s.positions))]
    return s


def parallel(p: GapFieldParams, rng: np.random.Generator) -> Sketch:
    """Corridors side by side, one gap each, and a certain way round (module docstring)."""
    k = p.gap_count
    s = Sketch("parallel", [], [], [], [], start=0, goal=0)
    half = PARALLEL_LENGTH / 2
    md = _mouth_distance(p, 2 * CORRIDOR_HALF_LENGTH)
    s.start = s.add((0.0, 0.0), "start")
    s.goal = s.add((PARALLEL_LENGTH, 0.0), "goal")
    ys = (np.arange(k) - (k - 1) / 2) * CORRIDOR_SPACING + rng.uniform(-1.0, 1.0, k)
    top = float(np.max(np.abs(ys))) + WAY_ROUND_MARGIN
    way = s.add((half, top if rng.random() < 0.5 else -top), "passage")
    s.link(s.start, way)
    s.link(way, s.goal)
    front = [s.start]
    n_views = p.nodes - p.least_nodes
    for _ in range(n_views):
        front.append(s.add((float(rng.uniform(2.0, half - CORRIDOR_HALF_LENGTH - 1.0)),
                            float(rng.uniform(-top + 2.0, top - 2.0))), "viewpoint"))
    for y in ys.tolist():
        entry = s.add((half - CORRIDOR_HALF_LENGTH, y), "entry")
        near = s.add((half - md, y), "mouth")
        far = s.add((half + md, y), "mouth")
        exit_ = s.add((half + CORRIDOR_HALF_LENGTH, y), "exit")
        s.link(entry, near)
        s.link(far, exit_)
        s.link(exit_, s.goal)
        front.append(entry)
        s.gaps.append(GapSketch((near, far), (half, y), (1.0, 0.0), True, 2 * md, 2 * md))
    s.clique(front)
    cand = tuple(front)
    for g in s.gaps:
        g.candidates = (*cand, g.mouths[0])
        s.first_views[len(s.first_views)] = s.start
    return s


def delaunay(p: GapFieldParams, rng: np.random.Generator) -> Sketch:
    """Aksakalli et al.'s random Delaunay instances (module docstring)."""
    import networkx as nx
    from scipy.spatial import Delaunay, QhullError

    n = p.nodes
    pts = rng.uniform(1.0, p.extent, size=(n, 2))
    try:
        tri = Delaunay(pts)
    except QhullError:  # (degenerate draws: all points on a line)
        raise InvalidProblem(f"{OWNER}: the nodes={n} random points of seed={p.seed} on "
                             f"[1, extent={p.extent:g}]^2 have no Delaunay triangulation "
                             "(try another seed)") from None
    edges = set()
    for simplex in tri.simplices:
        for a in range(3):
            u, v = int(simplex[a]), int(simplex[(a + 1) % 3])
            edges.add((min(u, v), max(u, v)))
    ordered = sorted(edges)
    d = np.linalg.norm(pts[:, None] - pts[None], axis=-1)
    far_a, far_b = np.unravel_index(int(np.argmax(d)), d.shape)
    start, goal = int(min(far_a, far_b)), int(max(far_a, far_b))
    certain = nx.Graph()
    certain.add_nodes_from(range(n))
    certain.add_edges_from(ordered)
    order = rng.permutation(len(ordered))
    draws = rng.random(len(ordered))
    chosen: list[tuple[int, int]] = []
    for idx in order.tolist():
        if p.gaps is not None and len(chosen) >= p.gaps:
            break
        if p.gaps is None and draws[idx] >= p.uncertain_fraction:
            continue
        u, v = ordered[idx]
        certain.remove_edge(u, v)
        if nx.has_path(certain, u, v):
            chosen.append((u, v))
        else:  # a bridge of the certain graph stays certain
            certain.add_edge(u, v)
    if p.gaps is not None and len(chosen) < p.gaps:
        raise InvalidProblem(f"{OWNER}: gaps={p.gaps} uncertain gaps, but only {len(chosen)} of the "
                             f"{len(ordered)} edges of the Delaunay graph of {n} points can be uncertain "
                             "without cutting the goal off the certain roadmap")
    s = Sketch("delaunay", [(float(x), float(y)) for x, y in pts], ["point"] * n, [], [], start, goal)
    s.kinds[start], s.kinds[goal] = "start", "goal"
    uncertain = set(chosen)
    s.edges = [e for e in ordered if e not in uncertain]
    for u, v in sorted(chosen):
        a, b = pts[u], pts[v]
        length = float(np.linalg.norm(b - a))
        direction = (b - a) / length
        md = _mouth_distance(p, length)
        centre = (a + b) / 2
        lo, hi = centre - md * direction, centre + md * direction
        near = s.add((lo[0], lo[1]), "mouth")
        far = s.add((hi[0], hi[1]), "mouth")
        s.link(u, near)
        s.link(far, v)
        s.gaps.append(GapSketch((near, far), (float(centre[0]), float(centre[1])),
                                (float(direction[0]), float(direction[1])), False, 2 * md, 2 * md,
                                candidates=tuple(range(n)) + (near, far)))
        s.first_views[len(s.gaps) - 1] = u
    return s


class _TwoBoxWorld(TypedDict):
    start: tuple[float, float]  # (x, z)
    destination: tuple[float, float]
    passage: tuple[float, float, float]  # x, z from, z to
    left_box: tuple[float, float, float, float]  # x0, x1, z0, z1
    right_box: tuple[float, float, float, float]
    search: tuple[float, float, float, float, float]  # x0, x1, z0, z1, step


#: The two-box domain's default world (domains/two_box/data/default.toml), metres.
TWO_BOX: _TwoBoxWorld = {
    "start": (-0.5, 0.0), "destination": (0.0, 6.0), "passage": (-2.5, 2.0, 4.5),
    "left_box": (-1.3, -0.3025, 2.83, 3.23), "right_box": (0.3025, 1.3, 2.83, 3.23),
    "search": (-1.5, 1.5, 0.0, 2.0, 0.25),
}


def two_box(p: GapFieldParams, rng: np.random.Generator) -> Sketch:
    """The paper's Fig. 11 as a one-gap field (module docstring)."""
    t = TWO_BOX
    s = Sketch("two-box", [], [], [], [], start=0, goal=0)
    s.start = s.add(t["start"], "start")
    x0, x1, z0, z1, step = t["search"]
    front = [s.start]
    for z in np.arange(z0, z1 + 1e-9, step):
        for x in np.arange(x0, x1 + 1e-9, step):
            if math.dist((x, z), t["start"]) > 1e-9:
                front.append(s.add((round(float(x), 6), round(float(z), 6)), "viewpoint"))
    lb, rb = t["left_box"], t["right_box"]
    gap_x = (lb[1] + rb[0]) / 2
    near = s.add((gap_x, lb[2]), "mouth")  # the centre between the two front corners
    far = s.add((gap_x, max(lb[3], rb[3])), "mouth")  # behind the boxes
    px, pz0, pz1 = t["passage"]
    p_in = s.add((px, pz0), "passage")
    p_out = s.add((px, pz1), "passage")
    s.goal = s.add(t["destination"], "goal")
    front += [near, p_in]
    s.clique(front)
    s.link(p_in, p_out)
    s.link(p_out, s.goal)
    s.link(far, s.goal)
    depth = max(lb[3], rb[3]) - lb[2]
    s.gaps.append(GapSketch((near, far), (gap_x, lb[2]), (0.0, 1.0), True, depth, 0.0,
                            candidates=tuple(front[:-2]), wall_z=(0.0, depth), width=rb[0] - lb[1],
                            wall_length=min(lb[1] - lb[0], rb[1] - rb[0])))
    s.first_views[0] = s.start
    return s


_BUILDERS = {"series": series, "parallel": parallel, "delaunay": delaunay, "two-box": two_box}


def build_sketch(p: GapFieldParams) -> Sketch:
    """The layout ``p.layout`` drawn with ``p.seed``."""
    rng = np.random.default_rng(p.seed)
    return _BUILDERS[p.layout](p, rng)
