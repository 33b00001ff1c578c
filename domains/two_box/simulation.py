"""The real second look: render the pair in a true world, match it, fuse it (execution).

Planning predicts what a look reports (:mod:`domains.two_box.sensor`); here the
look is made.  The textured boxes are moved so that their corners sit where
the true world puts them, the stereo pair is rendered from the viewpoint, and
for each feature the LDH matcher runs around the projection of every prior
hypothesis (the robot does not know which is true).  The matches are fused
with the prior mixture, pairs failing the Mahalanobis gate of eq. 5 dropped,
and the hypothesis with the most posterior mass is reported with its fused
position.  :func:`render_look` makes the pair and :func:`look_at_pair` matches
and fuses it; :func:`look` is the two in turn.  A robot has the pair from its
cameras and runs only the second (through
:meth:`domains.two_box.sensor.TwoBoxSensor.reading`).  The same look serves
the simulation (:meth:`domains.two_box.world.TwoBoxWorld.step`) and the
calibration (:func:`domains.two_box.calibrate.calibrate`), which counts its
reports.

With motion noise (``docs/motion.md``) the robot reaches a viewpoint with a
position error: :func:`look_from` renders the pair from the true, perturbed
pose while the robot matches and triangulates with the nominal pose it
believes, and then fuses the two corners jointly with the pose covariance
(:func:`refuse_with_pose`), as the planner's P2 says.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from beliefplan import GaussianBelief, GaussianMixtureBelief
from sensors.stereo import StereoPair, StereoRig

from .belief import TwoBoxBelief, cov_matrix, joint_cov
from .scenario import TwoBoxScenario
from .vision import measure_view, render_view, scene_boxes

__all__ = ["Look", "look", "render_look", "look_at_pair", "look_from", "look_at_uncertain_pose",
           "refuse_with_pose"]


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

    @property
    def combination(self) -> str:
        """The reported combination, e.g. ``"L1-R2"``."""
        return f"{self.reported[0]}-{self.reported[1]}"

    @property
    def distance(self) -> float:
        """The fused distance between the two reported feature positions (eq. 4)."""
        return float(np.linalg.norm(self.means[1] - self.means[0]))

    def events(self, world: dict[str, Any]) -> tuple[str, ...]:
        """What the look did in ``world``, as :attr:`beliefplan.Step.events` names.

        Per feature its status (``"left clean"``, ``"right lost"`` ...) and
        whether it reported the true hypothesis (``"left right"`` /
        ``"left wrong"``); then ``"resolved-true"`` or ``"resolved-wrong"`` for
        the combination.
        """
        out: list[str] = []
        for side, st, rep, tr in zip(("left", "right"), self.status, self.reported,
                                     world["combo"].split("-")):
            out += [f"{side} {st}", f"{side} {'right' if rep == tr else 'wrong'}"]
        out.append("resolved-true" if self.combination == world["combo"] else "resolved-wrong")
        return tuple(out)


def render_look(s: TwoBoxScenario, rig: StereoRig, world: dict[str, Any],
                rng: np.random.Generator) -> StereoPair:
    """The stereo pair the posed ``rig`` sees in the true ``world``: the first half of :func:`look`.

    The textured boxes are moved so that their feature corners sit where
    ``world`` puts them and the pair is rendered with the scenario's image
    noise (the ``match_rows`` band the matcher reads).
    """
    boxes = scene_boxes(s, np.subtract(world["left"], s.left_feature),
                        np.subtract(world["right"], s.right_feature))
    return render_view(s, rig, boxes, rng)


def look_at_pair(s: TwoBoxScenario, rig: StereoRig, pair: StereoPair, belief: TwoBoxBelief) -> Look:
    """Match and fuse a stereo ``pair`` taken by ``rig``: what the look reports.

    The second half of :func:`look`, and what a robot runs on the pair its
    cameras took at the viewpoint
    (:meth:`domains.two_box.sensor.TwoBoxSensor.reading` calls it).

    Parameters
    ----------
    s : TwoBoxScenario
        The matcher's range and the gate's confidence.
    rig : StereoRig
        Posed at the viewpoint where ``pair`` was taken.
    pair : StereoPair
        The pair (rendered by :func:`render_look`, or a real one).
    belief : TwoBoxBelief
        The prior: its hypotheses are where the matcher searches.

    Returns
    -------
    Look
        A feature for which no match passes the gate is *lost*: the heaviest
        prior hypothesis is reported with its prior mean.
    """
    reported: list[str] = []
    means: list[np.ndarray] = []
    status: list[str] = []
    for side in ("left", "right"):
        comps: dict[str, tuple[float, tuple, tuple]] = {}
        for h in belief.hypotheses:
            lab = getattr(h, side)
            w, m, c = comps.get(lab, (0.0, getattr(h, f"{side}_mean"), getattr(h, f"{side}_cov")))
            comps[lab] = (w + h.weight, m, c)
        labels = list(comps)
        prior = GaussianMixtureBelief(
            np.array([comps[k][0] for k in labels]),
            [GaussianBelief(comps[k][1], cov_matrix(comps[k][2])) for k in labels], labels)
        post, _ = measure_view(s, rig, [], prior, [comps[k][1] for k in labels], None, pair=pair)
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


def look(s: TwoBoxScenario, rig: StereoRig, world: dict[str, Any], belief: TwoBoxBelief,
         rng: np.random.Generator) -> Look:
    """The real second look from the posed ``rig`` in the true ``world``: render, match, fuse.

    :func:`render_look` and then :func:`look_at_pair`.

    Parameters
    ----------
    s : TwoBoxScenario
        The scene, the renderer's noise, the matcher's range and the gate's confidence.
    rig : StereoRig
        Posed at the viewpoint (:meth:`domains.two_box.viewpoints.Viewpoints.rig_at`).
    world : dict
        A true world (:meth:`TwoBoxBelief.sample`): ``combo``, ``left``, ``right``.
    belief : TwoBoxBelief
        The prior: its hypotheses are where the matcher searches.
    rng : numpy.random.Generator
        The image noise.

    Returns
    -------
    Look
    """
    return look_at_pair(s, rig, render_look(s, rig, world, rng), belief)


def _measured_point(rig: StereoRig, fused: np.ndarray, prior_mean: np.ndarray,
                    prior_cov: np.ndarray) -> np.ndarray:
    """The triangulated point whose fusion with the prior gave ``fused`` (:meth:`GaussianBelief.update`).

    :math:`m = (P^{-1} + Q^{-1})^{-1}(P^{-1}\\mu + Q^{-1}y)` gives
    :math:`y = m + Q P^{-1}(m - \\mu)`, with :math:`Q` the rig's covariance at
    ``y`` itself (fixed-point iteration; ``Q`` varies slowly with ``y``).
    """
    y = np.asarray(fused, dtype=float)
    pinv_d = np.linalg.solve(prior_cov, y - prior_mean)
    for _ in range(8):
        y = fused + rig.point_covariance(y) @ pinv_d
    return y


def refuse_with_pose(rig: StereoRig, seen: Look, belief: TwoBoxBelief, pose_var: float,
                     matched_var: float = 0.0) -> Look:
    """Fuse a look's two corners jointly with the pose error's covariance (the planner's P2).

    :func:`look_at_pair` fuses each corner alone with its quantization
    covariance ``Q``.  From an uncertain pose both measurements carry the same
    shift :math:`-e`, :math:`e \\sim N(0, v I)`: the measured points are
    recovered from the fused ones (:func:`_measured_point`) and fused again
    with the reported combination's joint prior (corner covariances and their
    cross-covariance) and the measurement covariance
    :math:`\\begin{pmatrix} Q_L + vI & vI \\\\ vI & Q_R + vI \\end{pmatrix}`
    (a lost corner is not measured).  The reported labels and statuses are kept.
    ``matched_var`` is what was added to the prior's corner covariances when
    the pair was matched (:func:`look_at_uncertain_pose`): the measured points
    are recovered with that prior.
    """
    if pose_var <= 0:
        return seen
    hyps = belief.hypotheses
    combo = next((h for h in hyps if (h.left, h.right) == seen.reported), None)
    left = combo or next(h for h in hyps if h.left == seen.reported[0])
    right = combo or next(h for h in hyps if h.right == seen.reported[1])
    mean = np.concatenate([left.left_mean, right.right_mean])
    prior = joint_cov(left.left_cov, right.right_cov, None if combo is None else combo.lr_cov)
    sides = [k for k in (0, 1) if seen.status[k] != "lost"]
    if not sides:
        return seen
    idx = np.concatenate([[2 * k, 2 * k + 1] for k in sides])
    ys, qs = [], []
    for k in sides:
        block = prior[2 * k:2 * k + 2, 2 * k:2 * k + 2] + matched_var * np.eye(2)
        y = _measured_point(rig, seen.means[k], mean[2 * k:2 * k + 2], block)
        ys.append(y)
        qs.append(rig.point_covariance(y))
    r = np.full((len(idx), len(idx)), 0.0)
    for a in range(len(sides)):
        for b in range(len(sides)):
            r[2 * a:2 * a + 2, 2 * b:2 * b + 2] = pose_var * np.eye(2) + (qs[a] if a == b else 0.0)
    ph = prior[:, idx]
    post = mean + ph @ np.linalg.solve(prior[np.ix_(idx, idx)] + r, np.concatenate(ys) - mean[idx])
    return Look(seen.reported, (post[:2], post[2:]), seen.status)


def look_from(s: TwoBoxScenario, rig: StereoRig, world: dict[str, Any], belief: TwoBoxBelief,
              rng: np.random.Generator, pose_error: Any, pose_var: float) -> Look:
    """The real look from a pose off by ``pose_error``: rendered there, matched and fused at ``rig``.

    The pair is rendered from the rig shifted by ``pose_error`` (the true pose;
    the heading is kept: the model has no heading error), then handed to the
    matcher as if taken at ``rig`` (the pose the robot believes it is at), so
    every triangulated point is off by :math:`-e`; the corners are then fused
    with the pose covariance ``pose_var`` (:func:`refuse_with_pose`).

    Parameters
    ----------
    s, rig, world, belief, rng
        As :func:`look`; ``rig`` is posed at the nominal viewpoint.
    pose_error : array_like (2,)
        The true position error :math:`e` (m).
    pose_var : float
        Its variance per axis as the robot knows it.
    """
    x, z, heading = rig.pose
    ex, ez = (float(v) for v in pose_error)
    pair = render_look(s, rig.with_pose((x + ex, z + ez, heading)), world, rng)
    return look_at_uncertain_pose(s, rig, replace(pair, rig=rig), belief, pose_var)


def look_at_uncertain_pose(s: TwoBoxScenario, rig: StereoRig, pair: StereoPair,
                           belief: TwoBoxBelief, pose_var: float) -> Look:
    """:func:`look_at_pair` for a pair taken where the robot is only known to within ``pose_var``.

    The matcher's Mahalanobis gate (eq. 5) and the hypotheses' weights must
    allow for the pose error: the pair is matched against the prior with
    ``pose_var`` added to every corner covariance (the marginal of one corner's
    measurement is :math:`N(\\mu, P + vI + Q)`), then both corners are fused
    jointly with the exact prior (:func:`refuse_with_pose`).  ``pose_var`` 0:
    :func:`look_at_pair`.
    """
    if pose_var <= 0:
        return look_at_pair(s, rig, pair, belief)
    add = (pose_var, 0.0, pose_var)
    wide = TwoBoxBelief.trusted(
        [h._replace(left_cov=tuple(np.add(h.left_cov, add)), right_cov=tuple(np.add(h.right_cov, add)))
         for h in belief.hypotheses], belief.pose_var)
    seen = look_at_pair(s, rig, pair, wide)
    return refuse_with_pose(rig, seen, belief, pose_var, matched_var=pose_var)
