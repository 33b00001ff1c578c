"""The second look (eq. 1-3): what a look from each viewpoint may report, and the posteriors.

A look from an allowed viewpoint reports one combination of correspondences.
With the scenario's calibration (:mod:`domains.two_box.calibration`) it
reports ``o`` with probability :math:`\\sum_h w_h P(o \\mid h)`, the confusion
measured on the real renderer and matcher; the posterior weights are
:math:`w_h P(o \\mid h)` normalized (Bayes over reports, eq. 1-2).  Without a
calibration (the paper's ideal sensor) a look reports the truth.

The reported hypothesis is fused: its distance mean is normal around the prior
mean with the variance the look removes, :math:`\\sigma_0^2 - \\sigma_1^2`, split
into equal-probability bins whose representatives keep
:math:`P(gap \\ge W \\mid \\text{bin})` exact (:func:`beliefplan.beliefs.discretize_fused_mean`),
so that :math:`P(gap \\ge W)` is a martingale over every look.  A wrong report
tells nothing about the true gap: every bin is as likely and the other
hypotheses keep their prior normals.  The simulation maps a real look to one
of these outcomes (:mod:`domains.two_box.simulation`), and a robot's real
look (a stereo pair) is read by :meth:`TwoBoxSensor.reading`.

Motion noise (section III: "P2 is calculated considering such uncertainty")
---------------------------------------------------------------------------
With ``motion_noise`` :math:`k > 0` the robot arrives at viewpoint ``y`` with a
position error :math:`e \\sim N(0, v_y I_2)`, :math:`v_y = v_x + k^2 |x - y|`
(``v`` is the belief's ``pose_var``; 0 at the start, whose look defines the
frame).  It triangulates with its believed pose, so both corners it measures
are shifted by the same :math:`-e`: P2 of the pair ``(L, R)`` is
:math:`\\begin{pmatrix} Q_L + v_y I & v_y I \\\\ v_y I & Q_R + v_y I \\end{pmatrix}`
(``Q``: the quantization covariance of section V.A).  The two corners are
fused jointly with that P2 (a 4-d Kalman update: exact for the linear
Gaussian model, and the common shift cancels from the gap as it should);
the posterior keeps the corners' cross-covariance.  The pass test becomes
:math:`gap - W \\ge 2 |e_{lat}|` with the error the robot will have at the gap
(:func:`~domains.two_box.belief.pass_probability`), and the bins' representatives
keep that probability exact (:func:`motion_cells`), so :math:`P(pass)` stays a
martingale over a look made at a given pose.  ``docs/motion.md`` lists what
is approximated.
"""

from __future__ import annotations

import math
from collections.abc import Hashable, Mapping, Sequence
from dataclasses import dataclass
from numbers import Real
from typing import Any, NamedTuple

import numpy as np

from beliefplan import Action, Belief, Condition, InvalidProblem, Outcome, Pose, Reading, SensorModel
from beliefplan.beliefs import (
    discretize_fused_mean,
    discretize_normal,
    fused_mean_cells,
    normal_bin_edges,
    normal_cells,
)
from beliefplan.conditions import as_reading
from beliefplan.measurement import bin_index
from sensors.stereo import StereoPair, StereoRig, point_covariances

from .belief import Hypothesis, TwoBoxBelief, cov_matrix, cov_tuple, joint_cov, pass_probability
from .calibration import Calibration
from .scenario import TwoBoxScenario
from .simulation import Look, look_at_pair, look_at_uncertain_pose
from .viewpoints import Viewpoints, position
from .vision import FirstView

__all__ = ["TwoBoxSensor", "Prediction", "LookStats", "GAP", "motion_cells", "pass_inverse"]

#: The measured variable of a look's outcome: the fused gap between the boxes (metres).
GAP = "d"

#: Bins whose every conditional mean lies this many posterior deviations from W
#: on one side lead to the same decision and are merged into one outcome.
_MERGE_SIGMAS = 5.0
#: A cut point this close (relative) to a bin's own edge is that edge.
_CUT_RTOL = 1e-12
#: Gauss-Legendre nodes per bin of the fused mean (motion noise: the bins'
#: average pass probabilities are integrated numerically).
_GL_NODES = 64
#: The infinite end bins are integrated to this many spreads from the mean.
_GL_TAIL = 12.0


class LookStats(NamedTuple):
    """One hypothesis's look from every allowed viewpoint (arrays over viewpoints)."""

    pl: np.ndarray  # (v, 2, 2) fused left covariance
    pr: np.ndarray  # (v, 2, 2) fused right covariance
    var1: np.ndarray  # (v,) fused gap variance
    reps: np.ndarray  # (v, n) bin representatives (discretize_fused_mean)
    edges: np.ndarray  # (v, n - 1) inner bin edges on the fused distance
    single: np.ndarray  # (v,) the one representative when the bins are merged
    split: np.ndarray  # (v,) bool: bins kept apart
    means: np.ndarray  # (v, n) conditional mean of the fused distance per bin (labels)
    plr: np.ndarray | None = None  # (v, 2, 2) fused cross-covariance Cov(L, R) (motion noise)
    pose_var: np.ndarray | None = None  # (v,) position-error variance at each viewpoint
    lateral_var: np.ndarray | None = None  # (v,) sideways error variance at the gap from there


@dataclass(frozen=True)
class Prediction:
    """One reported combination's predicted outcomes at one viewpoint (shared by plan and simulation)."""

    label: str
    labels: tuple[str, ...]
    probs: tuple[float, ...]
    beliefs: tuple[TwoBoxBelief, ...]
    edges: tuple[float, ...]  # inner bin edges on the fused distance (empty: one outcome)

    def classify(self, distance: float) -> int:
        """Index of the outcome whose bin holds the real fused ``distance`` (bins closed below)."""
        return int(bin_index(self.edges, distance))

    def conditions(self) -> list[Condition]:
        """Each outcome's condition: this report and its bin ``[lo, hi)`` of the fused gap ``d`` (m)."""
        ends = (-math.inf, *self.edges, math.inf)
        return [Condition.interval(GAP, ends[k], ends[k + 1], hypothesis=self.label, unit="m")
                for k in range(len(self.probs))]


class TwoBoxSensor(SensorModel):
    """The second look: calibrated reports weighed by Bayes (eq. 1-2), fused distance in exact bins.

    Parameters
    ----------
    s : TwoBoxScenario
        ``outcome_bins`` and ``robot_width`` (the threshold the bins keep exact).
    viewpoints : Viewpoints
        Where a look may be made; predictions are vectorized over them.
    view : FirstView
        The first look's feature hypotheses, whose positions a look measures
        (with the quantization covariance of section V.A).
    calibration : Calibration, optional
        What a look reports against the truth; ``None``: the ideal sensor.
    """

    def __init__(self, s: TwoBoxScenario, viewpoints: Viewpoints, view: FirstView,
                 calibration: Calibration | None = None) -> None:
        self.scenario = s
        self.viewpoints = viewpoints
        self.calibration = calibration
        #: Per first-view hypothesis label, the information (inverse covariance,
        #: section V.A) a look from each allowed viewpoint adds about that point.
        self.information: dict[str, np.ndarray] = {}
        poses = viewpoints.poses
        for mix in (view.left_mixture, view.right_mixture):
            for lab, comp in zip(mix.labels, mix.components):
                covs = point_covariances(comp.mean, poses, viewpoints.rig) if len(poses) else \
                    np.zeros((0, 2, 2))
                self.information[lab] = np.linalg.inv(covs) if len(poses) else covs
        self._reports: dict[tuple[Any, ...], tuple[list[str], np.ndarray]] = {}
        self._stats: dict[Hashable, LookStats] = {}
        #: Where the robot passes: the centre between the features (the roadmap's ``gap``).
        self.gap_point = np.array(s.gap_centre)
        self.start = (s.start_x, s.start_z)

    def motion_vars(self, belief: TwoBoxBelief, pose: Pose | None) -> tuple[np.ndarray, np.ndarray]:
        """Position-error variance at every viewpoint after the move from ``pose``, and at the gap from there.

        :math:`v_y = v_b + k^2 |x - y|` (per axis; ``v_b`` the belief's
        ``pose_var``) and :math:`v_y + k^2 |y - g|`, the variance of the
        sideways error when the robot then drives to the gap ``g`` and passes.
        ``pose`` ``None``: the start.
        """
        s, pts = self.scenario, self.viewpoints.points
        pv = s.pose_var_after(belief.pose_var, self.start if pose is None else pose, pts)
        return pv, s.pose_var_after(pv, self.gap_point, pts)

    def grid_stats(self, belief: TwoBoxBelief, pose: Pose | None = None) -> list[LookStats]:
        """Per hypothesis, at every allowed viewpoint at once: what a look there predicts.

        One vectorized call scores the whole grid (the hot path of the search);
        results are cached per hypothesis (weights do not enter).  ``pose``
        (default: the start) is where the robot moves from: with motion noise
        the look's P2 and the pass test depend on the path.
        """
        if self.scenario.motion_noise > 0:
            pv, lv = self.motion_vars(belief, pose)
            ctx: Hashable = (belief.pose_var, tuple(self.start if pose is None else pose))  # type: ignore[arg-type]
            return [self._motion_stats(h, pv, lv, ctx) for h in belief.hypotheses]
        return [self._hyp_stats(h) for h in belief.hypotheses]

    def _motion_stats(self, h: Hypothesis, pv: np.ndarray, lv: np.ndarray,
                      ctx: Hashable) -> LookStats:
        """:meth:`_hyp_stats` with a pose error: the corners fused jointly with P2's common shift."""
        key = (h, ctx)
        hit = self._stats.get(key)
        if hit is not None:
            return hit
        s, info = self.scenario, self.information
        nv = len(pv)
        prior = joint_cov(h.left_cov, h.right_cov, h.lr_cov)
        eye = np.eye(2)
        p2 = np.zeros((nv, 4, 4))
        p2[:, :2, :2] = np.linalg.inv(info[h.left])
        p2[:, 2:, 2:] = np.linalg.inv(info[h.right])
        p2 += pv[:, None, None] * np.block([[eye, eye], [eye, eye]])
        # Kalman update with H = I: P - P (P + P2)^-1 P
        post = prior - prior @ np.linalg.solve(prior + p2, np.broadcast_to(prior, p2.shape))
        post = 0.5 * (post + np.swapaxes(post, -1, -2))
        g = h.direction
        a = np.concatenate([-g, g])
        var1 = np.einsum("i,nij,j->n", a, post, a)
        n, w = s.outcome_bins, s.robot_width
        mu, var0 = h.gap_mean, h.gap_var
        informative = var1 < var0 * (1.0 - 1e-12)
        reps = np.full((nv, n), mu)
        edges = np.full((nv, max(n - 1, 0)), mu)
        single = np.full(nv, mu)
        split = np.zeros(nv, dtype=bool)
        spread = np.sqrt(np.maximum(var0 - var1, 0.0))
        if informative.any():
            m = informative
            edges[m] = mu + spread[m, None] * normal_bin_edges(n)[1:-1]
            _, reps[m], avg = motion_cells(mu, var0, var1[m], lv[m], edges[m], w)
            p0 = pass_probability(mu, var0, w, lv[m])
            single[m] = pass_inverse(np.asarray(p0)[:, None], var1[m, None], w, lv[m, None])[:, 0]
            tail = math.erfc(_MERGE_SIGMAS / math.sqrt(2.0)) / 2.0
            split[m] = ~(np.all(avg >= 1.0 - tail, axis=1) | np.all(avg <= tail, axis=1))
        if n == 1:
            split[:] = False
        means = mu + spread[:, None] * discretize_normal(0.0, 1.0, n)[1]
        hit = LookStats(post[:, :2, :2], post[:, 2:, 2:], var1, reps, edges, single, split, means,
                        post[:, :2, 2:], pv, lv)
        if len(self._stats) > 65536:
            self._stats.clear()
        self._stats[key] = hit
        return hit

    def _hyp_stats(self, h: Hypothesis) -> LookStats:
        key = (h.label, h.left_mean, h.left_cov, h.right_mean, h.right_cov, h.gap_mean, h.gap_var)
        hit = self._stats.get(key)
        if hit is not None:
            return hit
        s, info = self.scenario, self.information
        pl = np.linalg.inv(np.linalg.inv(cov_matrix(h.left_cov)) + info[h.left])
        pr = np.linalg.inv(np.linalg.inv(cov_matrix(h.right_cov)) + info[h.right])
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
        hit = LookStats(pl, pr, var1, reps, edges, single, split, means)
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
        cal = self.calibration
        mats = []
        for side, present in ((0, left), (1, right)):
            if cal is None:
                mats.append(np.eye(len(present)))
                continue
            full = cal.confusion(side, self.viewpoints.targets[i])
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

    def predict(self, belief: TwoBoxBelief, action: Action,
                cuts: Mapping[str, Sequence[float]] | None = None, *,
                pose: Pose | None = None) -> list[Prediction]:
        """Every reported combination's outcomes at ``action`` (shared by planning and simulation).

        Eq. 1-2 over the reports: a look reports combination ``o`` with
        probability :math:`\\sum_h w_h P(o \\mid h)` and the posterior weight of
        hypothesis ``h`` is :math:`w_h P(o \\mid h)` normalized.  The reported
        hypothesis is fused: its distance mean is normal around the prior mean
        with the variance the look removes, split into equal-probability bins;
        a wrong report carries no information about the true gap (each bin is
        as likely), so the other hypotheses keep their prior normals.

        Parameters
        ----------
        belief : TwoBoxBelief
        action : Action
            A look at one of the allowed viewpoints.
        cuts : mapping, optional
            Per reported combination, more points of the fused gap ``d`` at
            which to cut its bins (:meth:`outcomes_cut`): its outcomes are then
            the cells between the union of its own inner edges and these,
            each with its exact probability and a representative that keeps
            :math:`P(gap \\ge W \\mid \\text{cell})` exact
            (:func:`beliefplan.beliefs.fused_mean_cells`).
        pose : tuple, optional
            Where the robot moves from to make the look (default: the start);
            it matters only with motion noise (:meth:`grid_stats`).

        Raises
        ------
        InvalidProblem
            If ``action`` does not look from an allowed viewpoint, or a cut is
            not a finite number.
        """
        i = self.viewpoints.index_of(action.target)
        cuts = {} if cuts is None else cuts
        hyps = belief.hypotheses
        by_label = {h.label: k for k, h in enumerate(hyps)}
        look_stats = self.grid_stats(belief, pose)
        moving = self.scenario.motion_noise > 0
        pose_var = float(look_stats[0].pose_var[i]) if moving else 0.0  # type: ignore[index]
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
                if cuts.get(lab):
                    raise _Uncuttable(lab)
                out.append(Prediction(lab, (lab,), (total,),
                                      (TwoBoxBelief.trusted([h for _, h in kept], pose_var),), ()))
                continue
            out.append(self._fused(belief, lab, total, k, post, kept, look_stats[k], i, cuts, pose_var))
        return out

    def _fused(self, belief: TwoBoxBelief, lab: str, total: float, k: int, post: list[float],
               kept: list[tuple[int, Hypothesis]], st: LookStats, i: int, cuts: Mapping[str, Sequence[float]],
               pose_var: float) -> Prediction:
        """:meth:`predict`'s outcomes of a report of hypothesis ``k`` (probability ``total``): that
        hypothesis fused in its bins (cut at ``cuts`` and, with decision cuts, where a decision
        changes), the others kept at their posterior weights ``post``."""
        h = belief.hypotheses[k]
        w, moving = self.scenario.robot_width, self.scenario.motion_noise > 0
        var1 = float(st.var1[i])
        own: tuple[float, ...] = tuple(st.edges[i].tolist()) if st.split[i] else ()
        lat = float(st.lateral_var[i]) if moving else 0.0  # type: ignore[index]
        cut_here = bool(own) and bool(self.scenario.decision_cuts)
        if cut_here:
            rest = [(post[m], x) for m, x in enumerate(belief.hypotheses) if m != k]
            own = _union_cuts(own, decision_cuts(h, post[k], rest, var1, w, self.scenario.delta,
                                                 lat))
        if cuts.get(lab) or cut_here:
            edges = _union_cuts(own, cuts.get(lab, ()))
            probs, reps, shown = _cells(h, var1, edges, w, lat)
        elif st.split[i]:
            reps = st.reps[i].tolist()
            probs = [1.0 / len(reps)] * len(reps)
            edges = own
            shown = st.means[i].tolist()
        else:
            reps, probs, edges, shown = [float(st.single[i])], [1.0], (), [h.gap_mean]
        pls, prs = st.pl, st.pr
        pl, pr = cov_tuple(pls[i]), cov_tuple(prs[i])
        labels = [f"{lab} d={r:.4f}" for r in shown]
        if len(set(labels)) < len(labels):
            labels = [f"{x} [{n + 1}/{len(shown)}]" for n, x in enumerate(labels)]
        base = Hypothesis(label=h.label, weight=post[k], left=h.left, right=h.right,
                          left_mean=h.left_mean, left_cov=pl, right_mean=h.right_mean,
                          right_cov=pr, gap_mean=h.gap_mean, gap_var=var1)
        if moving:
            base = base._replace(lr_cov=tuple(float(x) for x in st.plr[i].ravel()))  # type: ignore
        beliefs = []
        for r in reps:
            fused = base._replace(gap_mean=r)
            beliefs.append(TwoBoxBelief.trusted([fused if m == k else x for m, x in kept],
                                                pose_var))
        return Prediction(lab, tuple(labels), tuple(total * x for x in probs), tuple(beliefs), edges)

    def prediction_for(self, belief: TwoBoxBelief, action: Action, reported: str, *,
                       pose: Pose | None = None) -> Prediction:
        """The predicted outcomes of ``action`` that a real look reporting ``reported`` falls in.

        A report the model gives no probability (the ideal sensor, when the real
        look errs) takes the likeliest reported combination instead; the
        returned :attr:`Prediction.label` then differs from ``reported``.
        """
        preds = {pr.label: pr for pr in self.predict(belief, action, pose=pose)}
        if reported not in preds:
            reported = max(preds, key=lambda c: sum(preds[c].probs))
        return preds[reported]

    def outcomes(self, belief: Belief, pose: Pose, action: Action) -> Sequence[Outcome]:
        """Every report's bins as the planner's outcomes, at the viewpoint (eq. 1-2).

        Each outcome's condition is the reported combination and the interval
        ``[lo, hi)`` of the fused gap ``d`` (metres) its bin covers.
        """
        return _as_outcomes(self.predict(belief, action, pose=pose), action)  # type: ignore[arg-type]

    def outcomes_cut(self, belief: Belief, pose: Pose, action: Action,
                     cuts: Mapping[Any, Sequence[float]]) -> list[Outcome] | None:
        """:meth:`outcomes` with some reports' bins also cut at given points of ``d``.

        ``cuts`` maps an outcome's :attr:`Condition.discrete` key (that of
        ``Condition.interval("d", hypothesis=report)``) to points of the fused gap; each such report's
        bins are split at the union of its own inner edges and those points
        (:meth:`predict`), every other report's outcomes are unchanged.  What
        :func:`beliefplan.evaluate` asks for when it runs a plan made for
        another robot width.  ``None`` when a cut is asked for on a report
        that carries no information about the gap (a combination the belief
        does not hold), which has no distribution of ``d`` to cut.
        """
        by_report: dict[str, Sequence[float]] = {}
        for key, points in cuts.items():  # keys of other shapes (other domains' variables) are not ours
            if isinstance(key, tuple) and key and isinstance(key[0], str) \
                    and key == Condition.interval(GAP, hypothesis=key[0]).discrete:
                by_report[key[0]] = points
        try:
            preds = self.predict(belief, action, by_report, pose=pose)  # type: ignore[arg-type]
        except _Uncuttable:
            return None
        return _as_outcomes(preds, action)

    # ------------------------------------------------------------ real looks
    def rig(self, action: Action) -> StereoRig:
        """The stereo rig at the action's viewpoint."""
        vp = self.viewpoints
        return vp.rig_at(vp.index_of(action.target))

    def pose_var(self, belief: Belief, pose: Pose, action: Action) -> float:
        """Position-error variance per axis at the action's viewpoint after the move from ``pose``."""
        return self.scenario.pose_var_after(belief.pose_var, pose,  # type: ignore[attr-defined]
                                            position(action.target))

    def pair_rig(self, pair: StereoPair, action: Action) -> StereoRig:
        """The rig at the action's viewpoint, checking that ``pair`` was taken there.

        Raises
        ------
        InvalidProblem
            If the pair was not taken from the action's viewpoint.
        """
        rig = self.rig(action)
        if not np.allclose(pair.rig.pose, rig.pose, rtol=0.0, atol=1e-6):
            raise InvalidProblem(f"the stereo pair was taken at pose {tuple(pair.rig.pose)!r}, "
                                 f"not at the viewpoint of {action.name!r} ({tuple(rig.pose)!r})")
        return rig

    def look_at(self, pair: StereoPair, action: Action, belief: Belief) -> Look:
        """Match and fuse the stereo ``pair`` taken by ``action``: what the look reports.

        :func:`~domains.two_box.simulation.look_at_pair` with the rig at the
        action's viewpoint; ``belief`` is where the matcher searches (the
        plan's belief at the node).

        Raises
        ------
        InvalidProblem
            If the pair was not taken from the action's viewpoint.
        """
        return look_at_pair(self.scenario, self.pair_rig(pair, action), pair, belief)  # type: ignore[arg-type]

    def look_reading(self, belief: TwoBoxBelief, action: Action, seen: Look,
                     pose: Pose = None) -> tuple[Reading, Prediction]:
        """The reading of a look and the predicted outcomes it falls in.

        A report the model gives no probability (the ideal sensor, when the
        real look errs) reads as the likeliest reported combination
        (:meth:`prediction_for`), in the simulation as on a robot.
        """
        pr = self.prediction_for(belief, action, seen.combination, pose=pose)
        return Reading(name=pr.label, value=seen.distance), pr

    def reading(self, belief: Belief | None, pose: Pose, action: Action, measurement: Any) -> Reading:
        """The reading of a look: the reported combination and the fused gap ``d`` (m).

        ``measurement`` is what the robot has after the look:

        * a :class:`~sensors.stereo.StereoPair` taken at the action's
          viewpoint: matched and fused here (:meth:`look_at`), as the
          simulation does (needs the plan's ``belief``, which a plan read
          from JSON lacks);
        * a :class:`~domains.two_box.simulation.Look` (a pair already matched);
        * a :class:`~beliefplan.Reading`, a combination name, a
          ``(name, d)`` pair or a mapping
          (:func:`beliefplan.conditions.as_reading`).

        A pair or look whose report the model gives no probability reads as
        the likeliest report, as in the simulation (only with a ``belief``).

        Raises
        ------
        InvalidProblem
            For anything else, naming it; for a pair taken elsewhere or
            without a belief.
        """
        if isinstance(measurement, StereoPair):
            if belief is None:
                raise InvalidProblem(
                    f"cannot match a stereo pair for {action.name!r} without the plan's belief at the node "
                    "(a plan read from JSON has none): pass the matched Look or a Reading instead")
            if self.scenario.motion_noise > 0:  # matched and fused allowing for the pose error
                measurement = look_at_uncertain_pose(self.scenario, self.pair_rig(measurement, action),
                                                     measurement,
                                                     belief, self.pose_var(belief, pose, action))  # type: ignore
            else:
                measurement = self.look_at(measurement, action, belief)
        if isinstance(measurement, Look):
            if belief is None:
                return Reading(name=measurement.combination, value=measurement.distance)
            return self.look_reading(belief, action, measurement, pose)[0]  # type: ignore[arg-type]
        try:
            return as_reading(measurement)
        except InvalidProblem:
            raise InvalidProblem(
                f"cannot read the measurement {measurement!r} of {action.name!r}: expected a StereoPair "
                "taken at its viewpoint, a Look, a Reading, a combination name such as 'L1-R1', "
                "a (name, d) pair or a mapping with 'name' and 'value'") from None


class _Uncuttable(Exception):
    """A cut was asked for on a report that tells nothing about the gap (internal)."""


def _as_outcomes(preds: Sequence[Prediction], action: Action) -> list[Outcome]:
    """The outcomes of a look; the robot is then at the look's point (whatever its heading)."""
    at = position(action.target)
    res = []
    for pr in preds:
        for prob, b, lab, cond in zip(pr.probs, pr.beliefs, pr.labels, pr.conditions()):
            res.append(Outcome(prob, b, at, lab, cond))
    return res


#: Least probability of the readings beyond a decision cut (:func:`decision_cuts`).
_CUT_TAIL = 1e-12


def _union_cuts(own: Sequence[float], extra: Sequence[float]) -> tuple[float, ...]:
    """``own`` edges and the ``extra`` points, sorted; extra points within round-off of another dropped."""
    out = [float(x) for x in own]
    for x in extra:
        if isinstance(x, bool) or not isinstance(x, Real) or not math.isfinite(x):
            raise InvalidProblem(f"a cut point of {GAP!r} must be a finite number, got {x!r}")
        x = float(x)
        if not any(x == y or abs(x - y) <= _CUT_RTOL * max(abs(x), abs(y)) for y in out):
            out.append(x)
    return tuple(sorted(out))


def _cells(h: Hypothesis, var1: float, edges: Sequence[float], threshold: float,
           lateral_var: float = 0.0) -> tuple[list[float], list[float], list[float]]:
    """The fused gap's cells between ``edges``: probabilities, representatives, conditional means.

    As :meth:`TwoBoxSensor.predict` bins it: the fused mean is
    :math:`N(\\mu, \\sigma_0^2 - \\sigma_1^2)`; each representative keeps
    :math:`P(gap \\ge W \\mid \\text{cell})` exact.  A look that removes
    (almost) nothing measures the prior mean: the cell holding it has all the
    mass and every representative is the prior mean.
    """
    if not var1 < h.gap_var * (1.0 - 1e-12):
        probs = [0.0] * (len(edges) + 1)
        probs[int(bin_index(np.asarray(edges), h.gap_mean))] = 1.0
        same = [h.gap_mean] * len(probs)
        return probs, same, same
    sd0 = math.sqrt(h.gap_var)
    if lateral_var > 0:
        p, reps, _ = motion_cells(h.gap_mean, h.gap_var, np.array([var1]), np.array([lateral_var]),
                                  np.asarray(edges, dtype=float)[None], threshold)
        p, reps = p[0], reps[0]
    else:
        p, reps = fused_mean_cells(h.gap_mean, sd0, math.sqrt(var1), edges, threshold=threshold)
    _, shown = normal_cells(h.gap_mean, math.sqrt(h.gap_var - var1), edges)
    return p.tolist(), reps.tolist(), shown.tolist()


def decision_cuts(h: Hypothesis, weight: float, rest: Sequence[tuple[float, Hypothesis]],
                  var1: float, width: float, delta: float, lateral_var: float = 0.0) -> list[float]:
    r"""The fused gaps at which the posterior :math:`P(gap \ge W)` crosses Fig. 2's thresholds.

    After a report, the fused hypothesis ``h`` has posterior ``weight`` and
    the gap :math:`N(m, \sigma_1^2)`; the others (``rest``: weight and
    hypothesis) keep their normals.  The belief's pass probability
    :math:`w P_h(m) + \sum_j w_j P_j` is increasing in the fused gap ``m``;
    it equals :math:`t \in \{\delta, 1 - \delta\}` at
    :math:`P_h(m) = (t - \sum_j w_j P_j) / w`, solved in closed form
    (:math:`m = W + \sigma_1 \Phi^{-1}(\cdot)`) or, with motion noise
    (``lateral_var`` > 0), by :func:`pass_inverse`.  Thresholds the belief
    cannot reach give no cut, nor does one with less than :data:`_CUT_TAIL`
    of the readings (the fused mean, :math:`N(\mu, \sigma_0^2 - \sigma_1^2)`)
    beyond it: its outcome would be empty, and its decision weigh nothing.

    Examples
    --------
    >>> h = Hypothesis("L1-R1", 1.0, "L1", "R1", (0.0, 3.0), (1e-4, 0.0, 1e-4), (0.6, 3.0),
    ...                (1e-4, 0.0, 1e-4), 0.6, 2e-4)
    >>> [round(m, 6) for m in decision_cuts(h, 1.0, [], 1e-4, 0.61, 0.05)]
    [0.593551, 0.626449]
    """
    from scipy.special import ndtr, ndtri

    others = sum(wj * hj.p_pass(width, lateral_var) for wj, hj in rest)
    spread = math.sqrt(max(h.gap_var - var1, 0.0))
    out = []
    for t in (delta, 1.0 - delta):
        q = (t - others) / weight if weight > 0 else math.nan
        if not 0.0 < q < 1.0:
            continue
        if lateral_var > 0:
            m = float(pass_inverse(np.array(q), np.array(var1), width, np.array(lateral_var)))
        else:
            m = width + math.sqrt(var1) * float(ndtri(q))
        z = (m - h.gap_mean) / spread if spread > 0 else math.inf
        if min(ndtr(z), ndtr(-z)) >= _CUT_TAIL:
            out.append(m)
    return out


def pass_inverse(p: np.ndarray, var1: np.ndarray, width: float, lateral_var: np.ndarray) -> np.ndarray:
    """The gap mean ``r`` with :math:`P(N(r, \\sigma_1^2) - 2|e| \\ge W) = p`, :math:`e \\sim N(0, s^2)`.

    :func:`~domains.two_box.belief.pass_probability` is :math:`F(h) = \\Phi(h) -
    2T(h, \\alpha)`, :math:`h = (r - W) / \\sqrt{\\sigma_1^2 + 4s^2}`, increasing in
    ``h`` (:math:`F'(h) = 2\\phi(h)\\Phi(\\alpha h)`): bisection in ``h`` (broadcast
    over the arrays; ``lateral_var`` > 0).
    """
    from scipy.special import ndtr, owens_t

    p, var1, lv = np.broadcast_arrays(np.asarray(p, float), np.asarray(var1, float),
                                      np.asarray(lateral_var, float))
    alpha = 2.0 * np.sqrt(lv / var1)
    lo, hi = np.full(p.shape, -40.0), np.full(p.shape, 40.0)
    for _ in range(80):
        mid = 0.5 * (lo + hi)
        below = ndtr(mid) - 2.0 * owens_t(mid, alpha) < p
        lo, hi = np.where(below, mid, lo), np.where(below, hi, mid)
    return width + 0.5 * (lo + hi) * np.sqrt(var1 + 4.0 * lv)


def motion_cells(mean: float, var0: float, var1: np.ndarray, lateral_var: np.ndarray,
                 edges: np.ndarray, width: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Cells of the fused gap mean with representatives that keep the motion pass test exact.

    The fused mean is :math:`m \\sim N(\\mu, \\sigma_0^2 - \\sigma_1^2)`; given
    ``m`` the gap is :math:`N(m, \\sigma_1^2)` and the pass probability
    :math:`f(m) = P(gap - 2|e| \\ge W)`, :math:`e \\sim N(0, s^2)`.  Each cell's
    representative :math:`r_k` solves :math:`f(r_k) = E[f(m) \\mid m \\in
    \\text{cell}_k]` (:func:`pass_inverse`), the conditional mean integrated by
    Gauss-Legendre on each cell (end cells to 12 spreads): so
    :math:`\\sum_k P_k f(r_k) = f_0`, the prior pass probability, to the
    quadrature's accuracy (:math:`\\sim 10^{-13}`): the martingale of eq. 1-2
    with the motion pass test.  Vectorized over viewpoints.

    Parameters
    ----------
    mean, var0 : float
        The prior gap normal.
    var1, lateral_var : ndarray (v,)
        The fused gap variance and the sideways error variance at the gap.
    edges : ndarray (v, c)
        Inner cell edges on ``m`` (sorted).
    width : float
        W.

    Returns
    -------
    probs, reps, avg : ndarray (v, c + 1)
        Cell probabilities, representatives, and the cells' mean pass probabilities.
    """
    from scipy.special import ndtr

    var1 = np.asarray(var1, float)
    lv = np.asarray(lateral_var, float)
    tau = np.sqrt(np.maximum(var0 - var1, 0.0))[:, None]
    lo, hi = mean - _GL_TAIL * tau, mean + _GL_TAIL * tau
    inner = np.clip(edges, lo, hi)
    ends = np.concatenate([lo, inner, hi], axis=1)  # (v, c + 2)
    cdf = ndtr((np.concatenate([np.full_like(lo, -np.inf), edges, np.full_like(hi, np.inf)], 1)
                - mean) / tau)
    probs = np.diff(cdf, axis=1)
    x, wq = np.polynomial.legendre.leggauss(_GL_NODES)
    a, b = ends[:, :-1, None], ends[:, 1:, None]
    m = 0.5 * (a + b) + 0.5 * (b - a) * x  # (v, c + 1, q)
    dens = np.exp(-0.5 * ((m - mean) / tau[..., None]) ** 2) * 0.5 * (b - a) * wq
    f = pass_probability(m, var1[:, None, None], width, lv[:, None, None])
    mass = dens.sum(-1)
    # a cell beyond the integrated range (only a far cut makes one) takes f at its middle
    f_mid = pass_probability(0.5 * (a + b)[..., 0], var1[:, None], width, lv[:, None])
    avg = np.where(mass > 0, (dens * f).sum(-1) / np.where(mass > 0, mass, 1.0), f_mid)
    avg = np.clip(avg, 0.0, 1.0)
    reps = pass_inverse(avg, var1[:, None], width, lv[:, None])
    return probs, reps, avg
