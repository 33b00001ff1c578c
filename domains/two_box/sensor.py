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
:math:`P(gap \\ge W \\mid \\text{bin})` exact (:func:`beliefplan.discretize_fused_mean`),
so that :math:`P(gap \\ge W)` is a martingale over every look.  A wrong report
tells nothing about the true gap: every bin is as likely and the other
hypotheses keep their prior normals.  The simulation maps a real look to one
of these outcomes (:mod:`domains.two_box.simulation`).
"""

from __future__ import annotations

import math
from collections.abc import Hashable, Mapping, Sequence
from dataclasses import dataclass
from numbers import Real
from typing import Any, NamedTuple

import numpy as np

from beliefplan import (
    Action,
    Belief,
    Condition,
    InvalidProblem,
    Outcome,
    Pose,
    SensorModel,
    bin_index,
    discretize_fused_mean,
    discretize_normal,
    fused_mean_cells,
    normal_cells,
)
from sensors.stereo import point_covariances

from .belief import Hypothesis, TwoBoxBelief, cov_matrix, cov_tuple
from .calibration import Calibration
from .scenario import TwoBoxScenario
from .viewpoints import Viewpoints
from .vision import FirstView

__all__ = ["TwoBoxSensor", "Prediction", "LookStats", "GAP"]

#: The measured variable of a look's outcome: the fused gap between the boxes (metres).
GAP = "d"

#: Bins whose every conditional mean lies this many posterior deviations from W
#: on one side lead to the same decision and are merged into one outcome.
_MERGE_SIGMAS = 5.0
#: A cut point this close (relative) to a bin's own edge is that edge.
_CUT_RTOL = 1e-12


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

    def grid_stats(self, belief: TwoBoxBelief) -> list[LookStats]:
        """Per hypothesis, at every allowed viewpoint at once: what a look there predicts.

        One vectorized call scores the whole grid (the hot path of the search);
        results are cached per hypothesis (weights do not enter).
        """
        return [self._hyp_stats(h) for h in belief.hypotheses]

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
                cuts: Mapping[str, Sequence[float]] | None = None) -> list[Prediction]:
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
            (:func:`beliefplan.fused_mean_cells`).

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
        look_stats = self.grid_stats(belief)
        report_labels, q = self.report_probs(belief, i)
        joint = np.array([h.weight for h in hyps])[:, None] * q
        totals = joint.sum(axis=0)
        w = self.scenario.robot_width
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
                                      (TwoBoxBelief.trusted([h for _, h in kept]),), ()))
                continue
            h = hyps[k]
            st = look_stats[k]
            var1 = float(st.var1[i])
            own: tuple[float, ...] = tuple(st.edges[i].tolist()) if st.split[i] else ()
            if cuts.get(lab):
                edges = _union_cuts(own, cuts[lab])
                probs, reps, shown = _cells(h, var1, edges, w)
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
            beliefs = []
            for r in reps:
                fused = base._replace(gap_mean=r)
                beliefs.append(TwoBoxBelief.trusted([fused if m == k else x for m, x in kept]))
            out.append(Prediction(lab, tuple(labels), tuple(total * x for x in probs),
                                  tuple(beliefs), edges))
        return out

    def prediction_for(self, belief: TwoBoxBelief, action: Action, reported: str) -> Prediction:
        """The predicted outcomes of ``action`` that a real look reporting ``reported`` falls in.

        A report the model gives no probability (the ideal sensor, when the real
        look errs) takes the likeliest reported combination instead; the
        returned :attr:`Prediction.label` then differs from ``reported``.
        """
        preds = {pr.label: pr for pr in self.predict(belief, action)}
        if reported not in preds:
            reported = max(preds, key=lambda c: sum(preds[c].probs))
        return preds[reported]

    def outcomes(self, belief: Belief, pose: Pose, action: Action) -> Sequence[Outcome]:
        """Every report's bins as the planner's outcomes, at the viewpoint (eq. 1-2).

        Each outcome's condition is the reported combination and the interval
        ``[lo, hi)`` of the fused gap ``d`` (metres) its bin covers.
        """
        return _as_outcomes(self.predict(belief, action), action)  # type: ignore[arg-type]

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
            preds = self.predict(belief, action, by_report)  # type: ignore[arg-type]
        except _Uncuttable:
            return None
        return _as_outcomes(preds, action)


class _Uncuttable(Exception):
    """A cut was asked for on a report that tells nothing about the gap (internal)."""


def _as_outcomes(preds: Sequence[Prediction], action: Action) -> list[Outcome]:
    res = []
    for pr in preds:
        for prob, b, lab, cond in zip(pr.probs, pr.beliefs, pr.labels, pr.conditions()):
            res.append(Outcome(prob, b, action.target, lab, cond))
    return res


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


def _cells(h: Hypothesis, var1: float, edges: Sequence[float],
           threshold: float) -> tuple[list[float], list[float], list[float]]:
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
    p, reps = fused_mean_cells(h.gap_mean, sd0, math.sqrt(var1), edges, threshold=threshold)
    _, shown = normal_cells(h.gap_mean, math.sqrt(h.gap_var - var1), edges)
    return p.tolist(), reps.tolist(), shown.tolist()
