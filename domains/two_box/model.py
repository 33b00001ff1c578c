"""The two-box problem (section VI): belief, roadmap, sensor and cost models, and the Problem.

Belief
    :class:`TwoBoxBelief` holds the joint hypotheses about the two features:
    before the second look the four combinations ``L1-R1 ... L2-R2`` of the
    matcher's hypotheses (weight = product of the LDH weights, eq. 4's distance
    normal from the two feature normals); after a look, the one surviving
    combination with its fused distance.
Sensor (eq. 1-3)
    From an allowed viewpoint the worst-case test of Figs. 9-10 guarantees
    that a second look leaves only the true combination, so an observation has
    one outcome per combination (probability = its weight) and per bin of the
    predicted fused distance: the fused distance mean is normal around the prior
    mean with the variance the look removes, :math:`\\sigma_0^2 - \\sigma_1^2`,
    split into equal-probability bins at their conditional means
    (:func:`beliefplan.discretize_normal`).
Costs
    Time: motion at ``time_per_meter`` along straight segments and a constant
    ``observation_time`` per look; the final motions run on a
    :mod:`networkx` roadmap (pass through the centre of the gap, or detour
    through the passageway).  Choosing "pass" when the gap is in fact too
    narrow means driving to the gap, finding it blocked and detouring from there.
Decisions (Fig. 2)
    Pass when :math:`P(gap \\ge W) \\ge 1 - \\delta`, detour when it is
    :math:`\\le \\delta`; in between, observe again or detour, whichever costs
    less in expectation (the planner decides).
"""

from __future__ import annotations

import math
from collections.abc import Hashable, Sequence
from dataclasses import dataclass
from functools import cached_property, lru_cache
from typing import Any

import networkx as nx
import numpy as np
from scipy import stats

from beliefplan.beliefs import GaussianMixtureBelief, discretize_normal
from beliefplan.errors import InvalidBelief
from beliefplan.interfaces import (
    Action,
    Belief,
    CostModel,
    Decision,
    Outcome,
    Pose,
    Problem,
    SensorModel,
    Step,
)
from sensors.stereo.ambiguity import occludes, worst_case_resolves
from sensors.stereo.geometry import heading_towards, point_covariances

from .scenario import TwoBoxScenario
from .vision import FirstView, first_view, make_rig, measure_view, outline_boxes, scene_boxes

__all__ = [
    "Hypothesis",
    "TwoBoxBelief",
    "Roadmap",
    "TwoBoxSensor",
    "TwoBoxCosts",
    "TwoBoxProblem",
    "PASS",
    "DETOUR",
]

PASS = Decision("pass")
DETOUR = Decision("detour")
#: Bins whose every conditional mean lies this many posterior deviations from W
#: on one side lead to the same decision and are merged into one outcome.
_MERGE_SIGMAS = 5.0


@lru_cache(maxsize=64)
def _standard_bins(n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Masses, conditional means and inner edges of ``n`` equal-probability bins of N(0, 1)."""
    probs, reps = discretize_normal(0.0, 1.0, n)
    edges = stats.norm.ppf(np.linspace(0.0, 1.0, n + 1)[1:-1])
    return probs, reps, edges


def _cov(t: Sequence[float]) -> np.ndarray:
    return np.array([[t[0], t[1]], [t[1], t[2]]], dtype=float)


def _tcov(c: np.ndarray) -> tuple[float, float, float]:
    return (float(c[0, 0]), float((c[0, 1] + c[1, 0]) / 2), float(c[1, 1]))


@dataclass(frozen=True)
class Hypothesis:
    """One combination of correspondences, e.g. ``L1-R2``, with its feature normals.

    ``gap_mean`` and ``gap_var`` are the normal of the distance between the
    features (eq. 4, linearized); after a look, ``gap_mean`` is the fused value.
    """

    label: str
    weight: float
    left: str
    right: str
    left_mean: tuple[float, float]
    left_cov: tuple[float, float, float]
    right_mean: tuple[float, float]
    right_cov: tuple[float, float, float]
    gap_mean: float
    gap_var: float

    @property
    def direction(self) -> np.ndarray:
        d = np.subtract(self.right_mean, self.left_mean)
        return d / np.linalg.norm(d)

    def p_pass(self, width: float) -> float:
        """:math:`P(gap \\ge W)` under this hypothesis."""
        return 0.5 * math.erfc((width - self.gap_mean) / math.sqrt(2.0 * self.gap_var))


class TwoBoxBelief(Belief):
    """Immutable joint belief over the correspondence combinations.

    Its key is the tuple of ``(label, weight, distance mean, distance variance)``
    rounded to 1e-9 (weights), 1e-7 m and 1e-12 m^2.
    """

    __slots__ = ("hypotheses", "_key", "_pp")

    def __init__(self, hypotheses: Sequence[Hypothesis]) -> None:
        hyps = tuple(hypotheses)
        if not hyps:
            raise InvalidBelief("a TwoBoxBelief needs at least one hypothesis")
        total = sum(h.weight for h in hyps)
        if any(h.weight < 0 for h in hyps) or abs(total - 1.0) > 1e-6:
            raise InvalidBelief(f"hypothesis weights must be >= 0 and sum to 1, got {total!r}")
        for h in hyps:
            if not (h.gap_var > 0 and math.isfinite(h.gap_mean)):
                raise InvalidBelief(f"hypothesis {h.label}: bad distance normal "
                                    f"({h.gap_mean!r}, {h.gap_var!r})")
        self.hypotheses = hyps
        self._pp: dict[float, float] = {}
        self._key = tuple(
            (h.label, round(h.weight, 9) + 0.0, round(h.gap_mean, 7) + 0.0,
             round(h.gap_var, 12) + 0.0)
            for h in hyps
        )

    @property
    def key(self) -> Hashable:
        return self._key

    @property
    def labels(self) -> tuple[str, ...]:
        return tuple(h.label for h in self.hypotheses)

    def p_pass(self, width: float) -> float:
        """:math:`P(gap \\ge W) = \\sum_h w_h \\Phi((\\mu_h - W) / \\sigma_h)` (Fig. 2)."""
        p = self._pp.get(width)
        if p is None:
            p = self._pp[width] = float(sum(h.weight * h.p_pass(width) for h in self.hypotheses))
        return p

    def sample(self, rng: np.random.Generator) -> dict[str, Any]:
        """A true world: which combination is true and the true feature positions."""
        w = np.array([h.weight for h in self.hypotheses])
        h = self.hypotheses[int(rng.choice(w.size, p=w / w.sum()))]
        left = rng.multivariate_normal(h.left_mean, _cov(h.left_cov))
        right = rng.multivariate_normal(h.right_mean, _cov(h.right_cov))
        return {"combo": h.label, "left": left, "right": right}

    def __repr__(self) -> str:
        inner = ", ".join(
            f"{h.label}: w={h.weight:.4f} d={h.gap_mean:.4f}±{math.sqrt(h.gap_var):.4f}"
            for h in self.hypotheses
        )
        return f"TwoBoxBelief({inner})"


def belief_from_mixtures(left: GaussianMixtureBelief, right: GaussianMixtureBelief) -> TwoBoxBelief:
    """The joint belief over every combination of the two features' hypotheses."""
    hyps = []
    for wl, cl, ll in zip(left.weights, left.components, left.labels):
        for wr, cr, lr in zip(right.weights, right.components, right.labels):
            delta = cr.mean - cl.mean
            dist = float(np.linalg.norm(delta))
            g = delta / dist
            hyps.append(Hypothesis(
                label=f"{ll}-{lr}", weight=float(wl * wr), left=ll, right=lr,
                left_mean=tuple(map(float, cl.mean)), left_cov=_tcov(cl.cov),
                right_mean=tuple(map(float, cr.mean)), right_cov=_tcov(cr.cov),
                gap_mean=dist, gap_var=float(g @ (cl.cov + cr.cov) @ g),
            ))
    return TwoBoxBelief(hyps)


# ------------------------------------------------------------------ roadmap
class Roadmap:
    """The final motions as a :mod:`networkx` graph with edge weights in seconds.

    Nodes: ``gap`` (the centre between the two features: the robot passes
    there), ``gap-exit`` (behind the boxes), ``passage-in`` / ``passage-out``
    (the passageway), ``destination``.  Costs outside the search area are
    predetermined: the shortest times from ``gap`` and ``passage-in`` to the
    destination are computed once.
    """

    def __init__(self, s: TwoBoxScenario) -> None:
        (a, b), (c, d) = s.left_feature, s.right_feature
        gap = ((a + c) / 2.0, (b + d) / 2.0)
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


# ------------------------------------------------------------------ models
class TwoBoxCosts(CostModel):
    """Motion time + constant observation time; expected times of the final motions."""

    def __init__(self, s: TwoBoxScenario, roadmap: Roadmap, points: np.ndarray) -> None:
        self.s = s
        self.roadmap = roadmap
        start = np.array([[s.start_x, s.start_z]])
        allp = np.concatenate([start, points]) if points.size else start
        span = float(np.max(np.linalg.norm(allp[:, None] - allp[None], axis=-1)))
        self.action_cost_range = (s.observation_time, s.observation_time + span * s.time_per_meter)
        lows = [roadmap.pass_cost(p) for p in allp] + [roadmap.detour_cost(p) for p in allp]
        highs = [roadmap.blocked_cost(p) for p in allp] + [roadmap.detour_cost(p) for p in allp]
        self.decision_cost_range = (min(lows), max(highs))

    def action_cost(self, belief: Belief, pose: Pose, action: Action) -> float:
        return math.dist(pose, action.target) * self.s.time_per_meter + self.s.observation_time

    def decision_cost(self, belief: Belief, pose: Pose, decision: Decision) -> float:
        r = self.roadmap
        if decision.name == "pass":
            p = belief.p_pass(self.s.robot_width)  # type: ignore[attr-defined]
            return p * r.pass_cost(pose) + (1.0 - p) * r.blocked_cost(pose)
        if decision.name == "detour":
            return r.detour_cost(pose)
        raise ValueError(f"unknown decision {decision.name!r}")


@dataclass(frozen=True)
class _Predicted:
    """One hypothesis's predicted outcomes at one viewpoint (shared by plan and simulation)."""

    label: str
    labels: tuple[str, ...]
    probs: tuple[float, ...]
    beliefs: tuple[TwoBoxBelief, ...]
    edges: tuple[float, ...]  # inner bin edges on the fused distance (empty: one outcome)


class TwoBoxSensor(SensorModel):
    """The second look: ambiguity resolved, fused distance discretized (eq. 1-2)."""

    def __init__(self, problem: TwoBoxProblem) -> None:
        self.p = problem
        self._stats: dict[Hashable, list[tuple[np.ndarray, np.ndarray, np.ndarray]]] = {}

    def grid_stats(self, belief: TwoBoxBelief) -> list[tuple[np.ndarray, np.ndarray, np.ndarray]]:
        """Per hypothesis, at every allowed viewpoint at once: fused feature covariances and gap variance.

        One vectorized call scores the whole grid (the hot path of the search);
        results are cached per belief key.
        """
        hit = self._stats.get(belief.key)
        if hit is not None:
            return hit
        p = self.p
        out = []
        for h in belief.hypotheses:
            pl = np.linalg.inv(np.linalg.inv(_cov(h.left_cov)) + p.inv_covs[h.left])
            pr = np.linalg.inv(np.linalg.inv(_cov(h.right_cov)) + p.inv_covs[h.right])
            g = h.direction
            var1 = np.einsum("i,nij,j->n", g, pl + pr, g)
            out.append((pl, pr, var1))
        if len(self._stats) > 4096:
            self._stats.clear()
        self._stats[belief.key] = out
        return out

    def predict(self, belief: TwoBoxBelief, action: Action) -> list[_Predicted]:
        """Every surviving hypothesis's outcomes at ``action`` (shared by planning and simulation)."""
        s = self.p.scenario
        i = self.p.index[action.target]
        out = []
        for h, (pls, prs, var1s) in zip(belief.hypotheses, self.grid_stats(belief)):
            var1 = float(var1s[i])
            spread = max(h.gap_var - var1, 0.0)
            sd = math.sqrt(spread)
            sd1 = math.sqrt(var1)
            if sd <= 1e-12 * max(1.0, h.gap_mean):
                reps, probs, edges = np.array([h.gap_mean]), np.ones(1), ()
            else:
                # discretize_normal(gap_mean, sd, n), from the cached standard bins
                probs, std_reps, std_edges = _standard_bins(s.outcome_bins)
                reps = h.gap_mean + sd * std_reps
                z = (reps - s.robot_width) / sd1
                if np.all(z >= _MERGE_SIGMAS) or np.all(z <= -_MERGE_SIGMAS):
                    reps, probs, edges = np.array([h.gap_mean]), np.ones(1), ()
                else:
                    edges = tuple((h.gap_mean + sd * std_edges).tolist())
            pl, pr = _tcov(pls[i]), _tcov(prs[i])
            labels = [f"{h.label} d={r:.4f}" for r in reps]
            if len(set(labels)) < len(labels):
                labels = [f"{lab} [{k + 1}/{len(reps)}]" for k, lab in enumerate(labels)]
            beliefs = tuple(
                TwoBoxBelief([Hypothesis(
                    label=h.label, weight=1.0, left=h.left, right=h.right,
                    left_mean=h.left_mean, left_cov=pl,
                    right_mean=h.right_mean, right_cov=pr,
                    gap_mean=float(r), gap_var=var1,
                )])
                for r in reps
            )
            out.append(_Predicted(h.label, tuple(labels), tuple(float(h.weight * q) for q in probs),
                                  beliefs, edges))
        return out

    def outcomes(self, belief: Belief, pose: Pose, action: Action) -> Sequence[Outcome]:
        res = []
        for pr in self.predict(belief, action):  # type: ignore[arg-type]
            for prob, b, lab in zip(pr.probs, pr.beliefs, pr.labels):
                res.append(Outcome(prob, b, action.target, lab))
        return res


# ------------------------------------------------------------------ problem
class TwoBoxProblem(Problem):
    """Section VI of Miura & Shirai: where, if anywhere, to look again before passing or detouring.

    Parameters
    ----------
    scenario : TwoBoxScenario
    view : FirstView, optional
        The first stereo pair and its matches (default: rendered and matched now).
    """

    def __init__(self, scenario: TwoBoxScenario, *, view: FirstView | None = None) -> None:
        s = scenario
        self.scenario = s
        self.view = first_view(s) if view is None else view
        self.roadmap = Roadmap(s)
        self.rig = make_rig(s, band=True)
        self.look_at = np.asarray(self.view.look_at, dtype=float)
        nz, nx_ = s.grid_shape
        xs = s.search_x_min + s.search_spacing * np.arange(nx_)
        zs = s.search_z_min + s.search_spacing * np.arange(nz)
        self.xs, self.zs = xs, zs
        gx, gz = np.meshgrid(xs, zs)
        self.grid_points = np.stack([gx.ravel(), gz.ravel()], -1)
        belief = belief_from_mixtures(self.view.left_mixture, self.view.right_mixture)
        self._compute_exclusion()
        pts = self.grid_points[self.allowed]
        self.points = pts
        self.poses = np.concatenate(
            [pts, heading_towards(pts, self.look_at)[:, None]], -1) if pts.size else np.zeros((0, 3))
        self.targets = [(round(float(x), 6), round(float(z), 6)) for x, z in pts]
        self.index = {t: i for i, t in enumerate(self.targets)}
        self.all_actions = [Action(name=f"look@({x:.2f},{z:.2f})", target=t)
                            for t, (x, z) in zip(self.targets, pts)]
        self.inv_covs: dict[str, np.ndarray] = {}
        for mix in (self.view.left_mixture, self.view.right_mixture):
            for lab, comp in zip(mix.labels, mix.components):
                covs = point_covariances(comp.mean, self.poses, self.rig) if pts.size else \
                    np.zeros((0, 2, 2))
                self.inv_covs[lab] = np.linalg.inv(covs) if pts.size else covs
        costs = TwoBoxCosts(s, self.roadmap, pts)
        super().__init__(
            initial_belief=belief,
            initial_pose=(round(s.start_x, 6), round(s.start_z, 6)),
            sensor=TwoBoxSensor(self),
            costs=costs,
            name="two-box",
        )
        #: Planning horizon the CLI uses by default (the scenario's ``horizon``).
        self.default_horizon = s.horizon
        #: What the simulation's second looks did: resolved to the true or a wrong
        #: combination, left unresolved, or lost the feature (no pair passed eq. 5).
        self.sim_counts: dict[str, int] = {}

    # ------------------------------------------------------------ exclusion
    def _compute_exclusion(self) -> None:
        """Areas where a look may not resolve the correspondences (Figs. 9-10) or may be occluded."""
        s, rig = self.scenario, self.rig
        pts = self.grid_points
        poses = np.concatenate([pts, heading_towards(pts, self.look_at)[:, None]], -1)
        ambiguous = np.zeros(len(pts), dtype=bool)
        for mix in (self.view.left_mixture, self.view.right_mixture):
            comps = mix.components
            for a in range(len(comps)):
                for b in range(a + 1, len(comps)):
                    res = worst_case_resolves(
                        comps[a].mean, comps[b].mean, comps[b].cov, pts, rig,
                        cov_T=comps[a].cov, confidence=s.confidence,
                        disparity_range=(float(s.disparity_min), float(s.disparity_max)),
                    )
                    ambiguous |= ~res.resolves
        occluded = np.zeros(len(pts), dtype=bool)
        invisible = np.zeros(len(pts), dtype=bool)
        mixes = (self.view.left_mixture, self.view.right_mixture)
        corners = (np.asarray(s.left_feature), np.asarray(s.right_feature))
        for side in (0, 1):
            other = 1 - side
            for comp in mixes[side].components:
                invisible |= ~rig.visible_from(comp.mean, poses)
                # a front corner is never hidden by its own box from in front of it; the
                # other box may hide it, wherever that box's own hypotheses put it
                for oc in mixes[other].components:
                    shift = [(0.0, 0.0), (0.0, 0.0)]
                    shift[other] = tuple(oc.mean - corners[other])
                    box = outline_boxes(s, *shift)[other]
                    occluded |= occludes(pts, [box], comp.mean, rig=rig)
        self.ambiguous = ambiguous
        self.occluded = occluded
        self.invisible = invisible
        self.allowed = ~(self.ambiguous | self.occluded | self.invisible)

    # ------------------------------------------------------------ hooks
    def actions(self, belief: Belief, pose: Pose) -> Sequence[Action]:
        """Allowed grid points not behind the current pose (and not the pose itself)."""
        z0 = pose[1] - 1e-9
        return [a for a in self.all_actions if a.target[1] >= z0 and a.target != pose]

    def decisions(self, belief: Belief, pose: Pose) -> Sequence[Decision]:
        if belief.p_pass(self.scenario.robot_width) >= 1.0 - self.scenario.delta:  # type: ignore
            return (PASS, DETOUR)
        return (DETOUR,)

    def final_decision(self, belief: Belief, pose: Pose) -> Decision | None:
        p = belief.p_pass(self.scenario.robot_width)  # type: ignore[attr-defined]
        if p >= 1.0 - self.scenario.delta:
            return PASS
        if p <= self.scenario.delta:
            return DETOUR
        return None

    @cached_property
    def _graph(self) -> nx.Graph:
        g = nx.Graph()
        g.add_nodes_from(self.all_actions)
        step = self.scenario.search_spacing * 1.5
        for i, a in enumerate(self.all_actions):
            for j in range(i + 1, len(self.all_actions)):
                if math.dist(a.target, self.all_actions[j].target) <= step:
                    g.add_edge(a, self.all_actions[j])
        return g

    def viewpoint_graph(self) -> nx.Graph:
        """8-neighbour grid graph over the allowed observation points."""
        return self._graph

    def hill_climb_starts(self, belief: Belief, pose: Pose) -> Sequence[Action]:
        """The allowed point nearest the pose and the one that best measures the heaviest gap."""
        acts = self.actions(belief, pose)
        if not acts:
            return ()
        idx = np.array([self.index[a.target] for a in acts])
        near = acts[int(np.argmin(np.linalg.norm(self.points[idx] - np.asarray(pose), axis=1)))]
        h = max(belief.hypotheses, key=lambda h: h.weight)  # type: ignore[attr-defined]
        il = np.linalg.inv(_cov(h.left_cov)) + self.inv_covs[h.left][idx]
        ir = np.linalg.inv(_cov(h.right_cov)) + self.inv_covs[h.right][idx]
        g = h.direction
        var = np.einsum("i,nij,j->n", g, np.linalg.inv(il) + np.linalg.inv(ir), g)
        best = acts[int(np.argmin(var))]
        return (near, best)

    def lower_bound(self, belief: Belief, pose: Pose, horizon: int) -> float:
        """Admissible: the cheaper final motion from here, as if the gap were known wide."""
        r = self.roadmap
        final = self.final_decision(belief, pose)
        if final is not None:
            return self.decision_cost(belief, pose, final)
        if horizon == 0:
            return self.horizon_cost(belief, pose)[0]
        if PASS in self.decisions(belief, pose):
            return min(r.pass_cost(pose), r.detour_cost(pose))
        return min(r.detour_cost(pose), r.pass_cost(pose) + self.scenario.observation_time)

    def action_lower_bound(self, belief: Belief, pose: Pose, action: Action, horizon: int) -> float:
        """Admissible without predicting the look: get there, look, then the shortest final motion.

        Any plan after the look ends with a pass or a detour from some later
        point; the roadmap's path lengths obey the triangle inequality, so
        that costs at least the cheaper final motion from the viewpoint itself.
        """
        r = self.roadmap
        t = action.target
        return self.costs.action_cost(belief, pose, action) + self.discount * min(
            r.pass_cost(t), r.detour_cost(t)
        )

    # ------------------------------------------------------------ simulation
    def sample_world(self, rng: np.random.Generator) -> dict[str, Any]:
        """Which combination is true and the true corners, drawn from the initial belief."""
        return self.initial_belief.sample(rng)

    def _count(self, key: str) -> None:
        self.sim_counts[key] = self.sim_counts.get(key, 0) + 1

    def step(self, world: Any, belief: Belief, pose: Pose, action: Action,
             rng: np.random.Generator) -> Step:
        """Render the view from the target in the true world, match, fuse, and report the bin."""
        s = self.scenario
        i = self.index[action.target]
        rig = self.rig.with_pose(tuple(self.poses[i]))
        boxes = scene_boxes(s, np.subtract(world["left"], s.left_feature),
                            np.subtract(world["right"], s.right_feature))
        hyps = belief.hypotheses  # type: ignore[attr-defined]
        pair = None
        fused = []
        for side in ("left", "right"):
            comps: dict[str, tuple[float, tuple, tuple]] = {}
            for h in hyps:
                lab = getattr(h, side)
                w, m, c = comps.get(lab, (0.0, getattr(h, f"{side}_mean"), getattr(h, f"{side}_cov")))
                comps[lab] = (w + h.weight, m, c)
            labels = list(comps)
            from beliefplan.beliefs import GaussianBelief

            prior = GaussianMixtureBelief(
                np.array([comps[k][0] for k in labels]),
                [GaussianBelief(comps[k][1], _cov(comps[k][2])) for k in labels], labels)
            post, pair = measure_view(s, rig, boxes, prior, [comps[k][1] for k in labels], rng,
                                      pair=pair)
            if post is None:
                self._count("lost")
                k = labels[int(np.argmax([comps[x][0] for x in labels]))]
                fused.append((k, np.asarray(comps[k][1])))
                continue
            mass: dict[str, float] = {}
            for w, lab in zip(post.weights, post.labels):
                base = lab.split("*")[0]
                mass[base] = mass.get(base, 0.0) + float(w)
            winner = max(mass, key=mass.get)
            if len([v for v in mass.values() if v > 1e-3]) > 1:
                self._count("unresolved")
            j = max((j for j, lab in enumerate(post.labels) if lab.split("*")[0] == winner),
                    key=lambda j: post.weights[j])
            fused.append((winner, post.components[j].mean))
        combo = f"{fused[0][0]}-{fused[1][0]}"
        self._count("resolved-true" if combo == world["combo"] else "resolved-wrong")
        preds = {pr.label: pr for pr in self.sensor.predict(belief, action)}  # type: ignore
        if combo not in preds:
            combo = max(hyps, key=lambda h: h.weight).label
            self._count("fallback")
        pr = preds[combo]
        d = float(np.linalg.norm(fused[1][1] - fused[0][1]))
        k = int(np.searchsorted(np.asarray(pr.edges), d)) if pr.edges else 0
        cost = self.action_cost(belief, pose, action)
        return Step(pr.labels[k], cost, world)

    def realized_decision_cost(self, world: Any, pose: Pose, decision: Decision) -> float:
        """Pass: through the gap if it is truly wide enough, else to the gap and then the detour."""
        r = self.roadmap
        if decision.name == "detour":
            return r.detour_cost(pose)
        gap = float(np.linalg.norm(np.subtract(world["right"], world["left"])))
        return r.pass_cost(pose) if gap >= self.scenario.robot_width else r.blocked_cost(pose)

    # ------------------------------------------------------------ pictures
    def plot_plan(self, plan: Any, path: str) -> None:
        """Draw the plan as the paper's Fig. 12 (boxes, areas, observation point, paths)."""
        from .plots import plot_plan

        plot_plan(self, plan, path)
