"""The two-box problem (section VI): belief, roadmap, sensor and cost models, and the Problem.

Belief
    :class:`TwoBoxBelief` holds the joint hypotheses about the two features:
    before the second look the four combinations ``L1-R1 ... L2-R2`` of the
    matcher's hypotheses (weight = product of the LDH weights, eq. 4's distance
    normal from the two feature normals); after a look, the reported
    combination with its fused distance and the others, reweighted.
Sensor (eq. 1-3)
    A look from an allowed viewpoint reports one combination.  With the
    scenario's calibration (:mod:`domains.two_box.calibration`) it reports
    ``o`` with probability :math:`\\sum_h w_h P(o \\mid h)`, the confusion
    measured on the real renderer and matcher; the posterior weights are
    :math:`w_h P(o \\mid h)` normalized (Bayes over reports).  The reported
    hypothesis is fused: its distance mean is normal around the prior mean
    with the variance the look removes, :math:`\\sigma_0^2 - \\sigma_1^2`, split
    into equal-probability bins whose representatives keep
    :math:`P(gap \\ge W \\mid \\text{bin})` exact
    (:func:`beliefplan.beliefs.discretize_fused_mean`).  Without a calibration
    (the paper's ideal sensor) a look reports the truth.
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
from collections.abc import Callable, Hashable, Sequence
from dataclasses import dataclass
from functools import cached_property
from typing import Any, NamedTuple

import networkx as nx
import numpy as np

from beliefplan.beliefs import (
    GaussianBelief,
    GaussianMixtureBelief,
    discretize_fused_mean,
    discretize_normal,
)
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
from sensors.stereo.geometry import heading_towards, point_covariances, world_to_local

from .calibration import Calibration, load_calibration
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
#: Subtracted from the admissible bounds: the martingale holds to rounding, not exactly.
_BOUND_SLACK = 1e-9


def _cov(t: Sequence[float]) -> np.ndarray:
    return np.array([[t[0], t[1]], [t[1], t[2]]], dtype=float)


def _tcov(c: np.ndarray) -> tuple[float, float, float]:
    return (float(c[0, 0]), float((c[0, 1] + c[1, 0]) / 2), float(c[1, 1]))


class Hypothesis(NamedTuple):
    """One combination of correspondences, e.g. ``L1-R2``, with its feature normals.

    ``gap_mean`` and ``gap_var`` are the normal of the distance between the
    features (eq. 4, linearized); after a look, ``gap_mean`` is the fused value.
    An immutable named tuple (``h._replace(weight=...)`` makes a reweighted copy).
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

    def sample(self, rng: np.random.Generator) -> dict[str, Any]:
        """A true world under this hypothesis: its label and the true feature positions."""
        left = rng.multivariate_normal(self.left_mean, _cov(self.left_cov))
        right = rng.multivariate_normal(self.right_mean, _cov(self.right_cov))
        return {"combo": self.label, "left": left, "right": right}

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
        self._fill(hyps)

    def _fill(self, hyps: tuple[Hypothesis, ...]) -> None:
        object.__setattr__(self, "hypotheses", hyps)
        object.__setattr__(self, "_pp", {})
        object.__setattr__(self, "_key", tuple(
            (h.label, round(h.weight, 9) + 0.0, round(h.gap_mean, 7) + 0.0,
             round(h.gap_var, 12) + 0.0)
            for h in hyps
        ))

    @classmethod
    def _trusted(cls, hypotheses: Sequence[Hypothesis]) -> TwoBoxBelief:
        """Build without validation, for the sensor model's posteriors of a valid belief."""
        self = object.__new__(cls)
        self._fill(tuple(hypotheses))
        return self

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
        return self.hypotheses[int(rng.choice(w.size, p=w / w.sum()))].sample(rng)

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
class Look:
    """What one real look reported: per feature (left, right) the label, fused mean and status.

    ``status`` is ``"clean"`` (one hypothesis left), ``"split"`` (more than one
    kept more than 1e-3 of the mass; the heaviest is reported) or ``"lost"`` (no
    match passed the gate; the heaviest prior hypothesis is reported).
    """

    reported: tuple[str, str]
    means: tuple[np.ndarray, np.ndarray]
    status: tuple[str, str]


class _LookStats(NamedTuple):
    """One hypothesis's look from every allowed viewpoint (arrays over viewpoints)."""

    pl: np.ndarray  # (v, 2, 2) fused left covariance
    pr: np.ndarray  # (v, 2, 2) fused right covariance
    var1: np.ndarray  # (v,) fused gap variance
    reps: np.ndarray  # (v, n) bin representatives (discretize_fused_mean)
    edges: np.ndarray  # (v, n - 1) inner bin edges on the fused distance
    single: np.ndarray  # (v,) the one representative when the bins are merged
    split: np.ndarray  # (v,) bool: bins kept apart
    means: np.ndarray  # (v, n) conditional mean of the fused distance per bin (labels)


@dataclass(frozen=True)
class _Predicted:
    """One reported combination's predicted outcomes at one viewpoint (shared by plan and simulation)."""

    label: str
    labels: tuple[str, ...]
    probs: tuple[float, ...]
    beliefs: tuple[TwoBoxBelief, ...]
    edges: tuple[float, ...]  # inner bin edges on the fused distance (empty: one outcome)


class TwoBoxSensor(SensorModel):
    """The second look: calibrated reports weighed by Bayes (eq. 1-2), fused distance in exact bins."""

    def __init__(self, problem: TwoBoxProblem) -> None:
        self.p = problem
        self._reports: dict[tuple[Any, ...], tuple[list[str], np.ndarray]] = {}
        self._stats: dict[Hashable, _LookStats] = {}

    def grid_stats(self, belief: TwoBoxBelief) -> list[_LookStats]:
        """Per hypothesis, at every allowed viewpoint at once: what a look there predicts.

        One vectorized call scores the whole grid (the hot path of the search);
        results are cached per hypothesis (weights do not enter).
        """
        return [self._hyp_stats(h) for h in belief.hypotheses]

    def _hyp_stats(self, h: Hypothesis) -> _LookStats:
        key = (h.label, h.left_mean, h.left_cov, h.right_mean, h.right_cov, h.gap_mean, h.gap_var)
        hit = self._stats.get(key)
        if hit is not None:
            return hit
        p, s = self.p, self.p.scenario
        pl = np.linalg.inv(np.linalg.inv(_cov(h.left_cov)) + p.inv_covs[h.left])
        pr = np.linalg.inv(np.linalg.inv(_cov(h.right_cov)) + p.inv_covs[h.right])
        g = h.direction
        var1 = np.einsum("i,nij,j->n", g, pl + pr, g)
        sd0 = math.sqrt(h.gap_var)
        sd1 = np.sqrt(var1)
        n, w = s.outcome_bins, s.robot_width
        # a look that removes (almost) nothing has one outcome: the prior itself
        informative = var1 < h.gap_var * (1.0 - 1e-12)
        reps = np.full((len(var1), n), h.gap_mean)
        edges = np.full((len(var1), max(n - 1, 0)), h.gap_mean)
        single = np.full(len(var1), h.gap_mean)
        if informative.any():
            _, r, e = discretize_fused_mean(h.gap_mean, sd0, sd1[informative], n, threshold=w)
            reps[informative], edges[informative] = r, e
            # merged bins: the whole range as one bin
            single[informative] = discretize_fused_mean(h.gap_mean, sd0, sd1[informative], 1,
                                                        threshold=w)[1][:, 0]
        z = (reps - w) / sd1[:, None]
        split = informative & ~(np.all(z >= _MERGE_SIGMAS, axis=1) | np.all(z <= -_MERGE_SIGMAS, axis=1))
        if n == 1:
            split[:] = False
        spread = np.sqrt(np.maximum(h.gap_var - var1, 0.0))
        means = h.gap_mean + spread[:, None] * discretize_normal(0.0, 1.0, n)[1]
        hit = _LookStats(pl, pr, var1, reps, edges, single, split, means)
        if len(self._stats) > 65536:
            self._stats.clear()
        self._stats[key] = hit
        return hit

    def report_probs(self, belief: TwoBoxBelief, i: int) -> tuple[list[str], np.ndarray]:
        """The combinations a look from viewpoint ``i`` can report and :math:`P(o \\mid h)`.

        Returns the reported labels ``o`` and an array ``q[h, o]`` over the
        belief's hypotheses.  With a calibration the two features' reports are
        independent given the truth, each from the calibrated confusion
        restricted to the hypotheses the belief still holds (the look only
        searches for those); without one, a look reports the truth.
        """
        hyps = belief.hypotheses
        key = (i, tuple(h.label for h in hyps))
        hit = self._reports.get(key)
        if hit is not None:
            return hit
        left = list(dict.fromkeys(h.left for h in hyps))
        right = list(dict.fromkeys(h.right for h in hyps))
        cal = self.p.calibration
        mats = []
        for side, present in ((0, left), (1, right)):
            if cal is None:
                mats.append(np.eye(len(present)))
                continue
            full = cal.confusion(side, self.p.targets[i])
            idx = [cal.labels[side].index(lab) for lab in present]
            sub = full[np.ix_(idx, idx)]
            mats.append(sub / sub.sum(axis=1, keepdims=True))
        ml, mr = mats
        labels = [f"{a}-{b}" for a in left for b in right]
        q = np.array([np.outer(ml[left.index(h.left)], mr[right.index(h.right)]).ravel()
                      for h in hyps])
        if len(self._reports) > 65536:
            self._reports.clear()
        hit = self._reports[key] = (labels, q)
        return hit

    def predict(self, belief: TwoBoxBelief, action: Action) -> list[_Predicted]:
        """Every reported combination's outcomes at ``action`` (shared by planning and simulation).

        Eq. 1-2 over the reports: a look reports combination ``o`` with
        probability :math:`\\sum_h w_h P(o \\mid h)` and the posterior weight of
        hypothesis ``h`` is :math:`w_h P(o \\mid h)` normalized.  The reported
        hypothesis is fused: its distance mean is normal around the prior mean
        with the variance the look removes, split into equal-probability bins;
        a wrong report carries no information about the true gap (each bin is
        as likely), so the other hypotheses keep their prior normals.
        """
        i = self.p.index[action.target]
        hyps = belief.hypotheses
        by_label = {h.label: k for k, h in enumerate(hyps)}
        look_stats = self.grid_stats(belief)
        report_labels, q = self.report_probs(belief, i)
        joint = np.array([h.weight for h in hyps])[:, None] * q
        totals = joint.sum(axis=0)
        out = []
        for j, lab in enumerate(report_labels):
            total = float(totals[j])
            if total <= 0.0:
                continue
            post = (joint[:, j] / total).tolist()
            k = by_label.get(lab)
            kept = [(m, h._replace(weight=post[m])) for m, h in enumerate(hyps) if post[m] > 0.0]
            if k is None or post[k] <= 0.0:
                out.append(_Predicted(lab, (lab,), (total,),
                                      (TwoBoxBelief._trusted([h for _, h in kept]),), ()))
                continue
            h = hyps[k]
            st = look_stats[k]
            var1 = float(st.var1[i])
            if st.split[i]:
                reps = st.reps[i].tolist()
                probs = [1.0 / len(reps)] * len(reps)
                edges = tuple(st.edges[i].tolist())
                shown = st.means[i].tolist()
            else:
                reps, probs, edges, shown = [float(st.single[i])], [1.0], (), [h.gap_mean]
            pls, prs = st.pl, st.pr
            pl, pr = _tcov(pls[i]), _tcov(prs[i])
            labels = [f"{lab} d={r:.4f}" for r in shown]
            if len(set(labels)) < len(labels):
                labels = [f"{x} [{n + 1}/{len(shown)}]" for n, x in enumerate(labels)]
            base = Hypothesis(label=h.label, weight=post[k], left=h.left, right=h.right,
                              left_mean=h.left_mean, left_cov=pl, right_mean=h.right_mean,
                              right_cov=pr, gap_mean=h.gap_mean, gap_var=var1)
            beliefs = []
            for r in reps:
                fused = base._replace(gap_mean=r)
                beliefs.append(TwoBoxBelief._trusted([fused if m == k else x for m, x in kept]))
            out.append(_Predicted(lab, tuple(labels), tuple(total * x for x in probs),
                                  tuple(beliefs), edges))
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
    calibration : Calibration or False, optional
        What a second look reports against the truth
        (:mod:`domains.two_box.calibration`).  Default: the scenario's
        (``calibration_worlds`` > 0: the shipped or cached one, computed now if
        there is none; 0: the ideal sensor).  ``False`` forces the ideal sensor.
    progress : callable, optional
        ``progress(done, total)`` while a calibration is computed.
    """

    def __init__(self, scenario: TwoBoxScenario, *, view: FirstView | None = None,
                 calibration: Calibration | bool | None = None,
                 progress: Callable[[int, int], None] | None = None) -> None:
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
        #: The calibrated reports of a second look (None: the ideal sensor).
        self.calibration: Calibration | None = None
        if isinstance(calibration, Calibration):
            self.calibration = calibration
        elif calibration is None and s.calibration_worlds > 0 and pts.size:
            self.calibration = load_calibration(self, progress=progress)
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
                # the matcher only searches disparities in [disparity_min, disparity_max]
                disp = s.rig_baseline * s.rig_focal_px / world_to_local(comp.mean, poses)[1]
                invisible |= (disp < s.disparity_min) | (disp > s.disparity_max)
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

    def _final_bound(self, belief: Belief, pose: Pose) -> float:
        """:math:`F(b, x) = p\\,\\min(P_x, D_x) + (1 - p)\\,D_x`, :math:`p = P(gap \\ge W)`.

        :math:`P_x, D_x`: pass and detour times from ``x``.  Every final motion
        from ``x`` costs at least :math:`F` in expectation: a pass through a gap
        that is too narrow ends in the detour from the gap, which is no shorter
        than :math:`D_x` (triangle inequality).
        """
        r = self.roadmap
        p = belief.p_pass(self.scenario.robot_width)  # type: ignore[attr-defined]
        d = r.detour_cost(pose)
        return d - p * (d - min(r.pass_cost(pose), d))

    def lower_bound(self, belief: Belief, pose: Pose, horizon: int) -> float:
        """Admissible: decide now, or look and then at least :math:`F` (see :meth:`_final_bound`).

        Why a look cannot beat ``observation_time + F(b, x)``: moving to ``y``
        and then making a final motion from ``y`` costs at least the final
        motion from ``x`` (triangle inequality), :math:`F` is linear in
        :math:`p`, and the sensor model keeps :math:`p` a martingale (the
        expected posterior :math:`p` over a look's outcomes equals the prior
        :math:`p` exactly: :func:`beliefplan.beliefs.discretize_fused_mean`,
        and a wrong report leaves the other hypotheses' normals unchanged).
        The costs are undiscounted times (the problem's discount is 1).
        """
        final = self.final_decision(belief, pose)
        if final is not None:
            return self.decision_cost(belief, pose, final)
        if horizon == 0:
            return self.horizon_cost(belief, pose)[0]
        decide = min(self.decision_cost(belief, pose, d) for d in self.decisions(belief, pose))
        look = self.scenario.observation_time + self._final_bound(belief, pose)
        return min(decide, look) - _BOUND_SLACK

    def action_lower_bound(self, belief: Belief, pose: Pose, action: Action, horizon: int) -> float:
        """Admissible without predicting the look: get there, look, then at least :math:`F(b, y)`.

        After the look at ``y`` every continuation costs at least
        :math:`F(b_o, y)`, and :math:`\\sum_o P(o) F(b_o, y) = F(b, y)` by the
        martingale property (see :meth:`lower_bound`).
        """
        cost = self.costs.action_cost(belief, pose, action)
        return cost + self._final_bound(belief, action.target) - _BOUND_SLACK

    # ------------------------------------------------------------ simulation
    def sample_world(self, rng: np.random.Generator) -> dict[str, Any]:
        """Which combination is true and the true corners, drawn from the initial belief."""
        return self.initial_belief.sample(rng)

    def _count(self, key: str) -> None:
        self.sim_counts[key] = self.sim_counts.get(key, 0) + 1

    def look(self, world: Any, belief: Belief, action: Action,
             rng: np.random.Generator) -> Look:
        """The real second look: render the pair from ``action.target`` in ``world``, match, fuse.

        For each feature the matcher runs around the projection of every prior
        hypothesis; the matches are fused with the prior mixture (eq. 5 gate) and
        the hypothesis with the most posterior mass is reported.  A feature for
        which no match passes the gate is *lost*: the heaviest prior hypothesis is
        reported with its prior mean.  Shared by :meth:`step` and
        :func:`domains.two_box.calibration.calibrate`.
        """
        s = self.scenario
        i = self.index[action.target]
        rig = self.rig.with_pose(tuple(self.poses[i]))
        boxes = scene_boxes(s, np.subtract(world["left"], s.left_feature),
                            np.subtract(world["right"], s.right_feature))
        hyps = belief.hypotheses  # type: ignore[attr-defined]
        pair = None
        reported: list[str] = []
        means: list[np.ndarray] = []
        status: list[str] = []
        for side in ("left", "right"):
            comps: dict[str, tuple[float, tuple, tuple]] = {}
            for h in hyps:
                lab = getattr(h, side)
                w, m, c = comps.get(lab, (0.0, getattr(h, f"{side}_mean"), getattr(h, f"{side}_cov")))
                comps[lab] = (w + h.weight, m, c)
            labels = list(comps)
            prior = GaussianMixtureBelief(
                np.array([comps[k][0] for k in labels]),
                [GaussianBelief(comps[k][1], _cov(comps[k][2])) for k in labels], labels)
            post, pair = measure_view(s, rig, boxes, prior, [comps[k][1] for k in labels], rng,
                                      pair=pair)
            if post is None:
                k = labels[int(np.argmax([comps[x][0] for x in labels]))]
                reported.append(k)
                means.append(np.asarray(comps[k][1], dtype=float))
                status.append("lost")
                continue
            mass: dict[str, float] = {}
            for w, lab in zip(post.weights, post.labels):
                base = lab.split("*")[0]
                mass[base] = mass.get(base, 0.0) + float(w)
            winner = max(mass, key=mass.__getitem__)
            j = max((j for j, lab in enumerate(post.labels) if lab.split("*")[0] == winner),
                    key=lambda j: post.weights[j])
            reported.append(winner)
            means.append(np.asarray(post.components[j].mean, dtype=float))
            status.append("split" if sum(v > 1e-3 for v in mass.values()) > 1 else "clean")
        return Look((reported[0], reported[1]), (means[0], means[1]), (status[0], status[1]))

    def step(self, world: Any, belief: Belief, pose: Pose, action: Action,
             rng: np.random.Generator) -> Step:
        """Look for real (:meth:`look`) and report the planned outcome it falls in."""
        res = self.look(world, belief, action, rng)
        true = world["combo"].split("-")
        for side, st, rep, tr in zip(("left", "right"), res.status, res.reported, true):
            self._count(f"{side} {st}")
            self._count(f"{side} {'right' if rep == tr else 'wrong'}")
        combo = f"{res.reported[0]}-{res.reported[1]}"
        self._count("resolved-true" if combo == world["combo"] else "resolved-wrong")
        preds = {pr.label: pr for pr in self.sensor.predict(belief, action)}  # type: ignore
        if combo not in preds:  # a report the model gives no probability (the ideal sensor)
            combo = max(preds, key=lambda c: sum(preds[c].probs))
            self._count("fallback")
        pr = preds[combo]
        d = float(np.linalg.norm(res.means[1] - res.means[0]))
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
