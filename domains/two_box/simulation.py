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
:meth:`domains.two_box.problem.TwoBoxProblem.reading`).  The same look serves
the simulation (:meth:`domains.two_box.problem.TwoBoxProblem.step`) and the
calibration (:func:`domains.two_box.calibrate.calibrate`), which counts its
reports.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from beliefplan import GaussianBelief, GaussianMixtureBelief
from sensors.stereo import StereoPair, StereoRig

from .belief import TwoBoxBelief, cov_matrix
from .scenario import TwoBoxScenario
from .vision import measure_view, render_view, scene_boxes

__all__ = ["Look", "look", "render_look", "look_at_pair"]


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
    (:meth:`domains.two_box.problem.TwoBoxProblem.reading` calls it).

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
