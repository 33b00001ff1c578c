"""The two-box belief: joint hypotheses about the two box corners (section VI, eq. 4).

The first stereo pair leaves each feature (the front corner of a box) with a
mixture of normals, one per correspondence hypothesis of the LDH matcher
(Fig. 8).  :class:`TwoBoxBelief` holds their combinations ``L1-R1 ... L2-R2``:
the weight of a combination is the product of the two hypotheses' weights,
and the distance between the features is the normal of eq. 4 linearized from
the two feature normals.  After a look, the reported combination carries its
fused distance and the others are reweighted (:mod:`domains.two_box.sensor`).
Fig. 2's decisions need only :math:`P(gap \\ge W)` (:meth:`TwoBoxBelief.p_pass`).

With motion noise (``motion_noise`` > 0, ``docs/motion.md``) the belief also
holds the robot's position-error variance ``pose_var`` (per axis, from dead
reckoning since the start), a hypothesis the cross-covariance of its two
corners that a look from an uncertain pose leaves, and the pass test becomes
:math:`gap - W \\ge 2 |e_{lat}|` (:func:`pass_probability`).
"""

from __future__ import annotations

import math
from collections.abc import Hashable, Sequence
from typing import Any, NamedTuple, cast

import numpy as np

from beliefplan import Belief, GaussianMixtureBelief, InvalidBelief

__all__ = ["Hypothesis", "TwoBoxBelief", "belief_from_mixtures", "cov_matrix", "cov_tuple",
           "joint_cov", "pass_probability"]


def cov_matrix(t: Sequence[float]) -> np.ndarray:
    """The 2x2 covariance held as the tuple ``(xx, xz, zz)``.

    >>> cov_matrix((4.0, 1.0, 9.0)).tolist()
    [[4.0, 1.0], [1.0, 9.0]]
    """
    return np.array([[t[0], t[1]], [t[1], t[2]]], dtype=float)


def joint_cov(left_cov: Sequence[float], right_cov: Sequence[float],
              lr_cov: Sequence[float] | None = None) -> np.ndarray:
    """The 4x4 covariance of the two corners ``(L, R)``: the two 2x2 blocks and their cross-covariance.

    ``lr_cov`` is :attr:`Hypothesis.lr_cov` (row-major :math:`Cov(L, R)`);
    ``None`` when the corners come from different combinations (no cross term).

    >>> joint_cov((4.0, 1.0, 9.0), (1.0, 0.0, 1.0), (0.5, 0.0, 0.0, 0.5))[0].tolist()
    [4.0, 1.0, 0.5, 0.0]
    """
    out = np.zeros((4, 4))
    out[:2, :2], out[2:, 2:] = cov_matrix(left_cov), cov_matrix(right_cov)
    if lr_cov is not None:
        out[:2, 2:] = np.reshape(lr_cov, (2, 2))
        out[2:, :2] = out[:2, 2:].T
    return out


def cov_tuple(c: np.ndarray) -> tuple[float, float, float]:
    """A 2x2 covariance as the hashable tuple ``(xx, xz, zz)`` (the mean of the off-diagonals)."""
    return (float(c[0, 0]), float((c[0, 1] + c[1, 0]) / 2), float(c[1, 1]))


def pass_probability(mean: Any, var: Any, width: float, lateral_var: Any = 0.0) -> Any:
    """:math:`P(X - 2|e| \\ge W)`, :math:`X \\sim N(\\mu, \\sigma^2)`, :math:`e \\sim N(0, s^2)` independent.

    The robot of width ``W`` drives for the centre of a gap ``X`` wide and ends
    ``e`` to the side (``lateral_var`` :math:`= s^2`): it fits when both
    clearances :math:`X/2 \\pm e - W/2` are non-negative.  With
    :math:`U = X - W - 2e` and :math:`V = X - W + 2e` (correlation
    :math:`\\rho = (\\sigma^2 - 4s^2) / (\\sigma^2 + 4s^2)`) this is the orthant
    :math:`P(U \\ge 0, V \\ge 0) = \\Phi(h) - 2 T(h, 2s/\\sigma)`,
    :math:`h = (\\mu - W) / \\sqrt{\\sigma^2 + 4 s^2}` (Owen's T); with
    :math:`s = 0` it is Fig. 2's :math:`\\Phi((\\mu - W) / \\sigma)`, computed as
    before.  Vectorized over arrays.

    Examples
    --------
    >>> round(float(pass_probability(0.7, 0.01, 0.6)), 6)
    0.841345
    >>> round(float(pass_probability(0.7, 0.01, 0.6, 1e-4)), 6)
    0.797995
    """
    if (isinstance(mean, float) and isinstance(var, float)
            and isinstance(lateral_var, (int, float)) and not lateral_var > 0):
        # the planner's hot path (Fig. 2's test on one hypothesis): the scalar branch below,
        # without its array checks
        return 0.5 * math.erfc((width - mean) / math.sqrt(2.0 * var))
    lv = np.asarray(lateral_var, dtype=float)
    if not np.any(lv > 0):
        if np.ndim(mean) == 0 and np.ndim(var) == 0:
            return 0.5 * math.erfc((width - mean) / math.sqrt(2.0 * var))
        from scipy.special import erfc
        return 0.5 * erfc((width - np.asarray(mean)) / np.sqrt(2.0 * np.asarray(var)))
    from scipy.special import ndtr, owens_t
    var = np.asarray(var, dtype=float)
    h = (np.asarray(mean, dtype=float) - width) / np.sqrt(var + 4.0 * lv)
    p = np.clip(ndtr(h) - 2.0 * owens_t(h, 2.0 * np.sqrt(lv / var)), 0.0, 1.0)
    return float(p) if p.ndim == 0 else p


class Hypothesis(NamedTuple):
    """One combination of correspondences, e.g. ``L1-R2``, with its feature normals.

    ``gap_mean`` and ``gap_var`` are the normal of the distance between the
    features (eq. 4, linearized); after a look, ``gap_mean`` is the fused value.
    An immutable named tuple (``h._replace(weight=...)`` makes a reweighted copy).
    ``lr_cov`` is the cross-covariance :math:`Cov(L, R)` of the two corners
    (row-major ``(xx, xz, zx, zz)``): zero after the first look, non-zero after
    a look from an uncertain pose (its common pose error correlates them).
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
    lr_cov: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 0.0)

    @property
    def direction(self) -> np.ndarray:
        """Unit vector from the left feature to the right one (the gradient of eq. 4's distance)."""
        d = np.subtract(self.right_mean, self.left_mean)
        return d / np.linalg.norm(d)

    def sample(self, rng: np.random.Generator) -> dict[str, Any]:
        """A true world under this hypothesis: its label and the true feature positions."""
        left = rng.multivariate_normal(self.left_mean, cov_matrix(self.left_cov))
        right = rng.multivariate_normal(self.right_mean, cov_matrix(self.right_cov))
        return {"combo": self.label, "left": left, "right": right}

    def p_pass(self, width: float, lateral_var: float = 0.0) -> float:
        """:math:`P(gap - 2|e_{lat}| \\ge W)` under this hypothesis (:func:`pass_probability`).

        ``lateral_var``: the variance of the robot's sideways error at the gap
        (0: Fig. 2's :math:`P(gap \\ge W)`).
        """
        return float(pass_probability(self.gap_mean, self.gap_var, width, lateral_var))


class TwoBoxBelief(Belief):
    """Immutable joint belief over the correspondence combinations.

    Its key is the tuple of ``(label, weight, distance mean, distance variance)``
    rounded to 1e-9 (weights), 1e-7 m and 1e-12 m^2, and with motion noise the
    robot's position-error variance ``pose_var`` (m^2 per axis, rounded to 1e-15).

    Parameters
    ----------
    hypotheses : sequence of Hypothesis
    pose_var : float
        Variance per axis of the robot's position error (dead reckoning since
        the start, where the first look defines the world frame); 0 by default.

    Raises
    ------
    InvalidBelief
        For no hypothesis, weights that are negative or do not sum to one, or
        a distance normal that is not finite with a positive variance.
    """

    __slots__ = ("hypotheses", "pose_var", "_key", "_pp")
    hypotheses: tuple[Hypothesis, ...]
    pose_var: float
    _key: tuple[Any, ...] | None
    _pp: dict[tuple[float, float], float]

    def __init__(self, hypotheses: Sequence[Hypothesis], pose_var: float = 0.0) -> None:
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
        if not (math.isfinite(pose_var) and pose_var >= 0):
            raise InvalidBelief(f"pose_var must be a finite number >= 0, got {pose_var!r}")
        self._fill(hyps, float(pose_var))

    def _fill(self, hyps: tuple[Hypothesis, ...], pose_var: float = 0.0) -> None:
        object.__setattr__(self, "hypotheses", hyps)
        object.__setattr__(self, "pose_var", pose_var)
        object.__setattr__(self, "_pp", {})
        object.__setattr__(self, "_key", None)  # made on first use: most posteriors are never keyed

    @classmethod
    def trusted(cls, hypotheses: Sequence[Hypothesis], pose_var: float = 0.0) -> TwoBoxBelief:
        """Build without validation, for the sensor model's posteriors of a valid belief."""
        self = object.__new__(cls)
        self._fill(tuple(hypotheses), float(pose_var))
        return self

    @property
    def key(self) -> Hashable:
        if self._key is None:
            key: tuple[Any, ...] = tuple(
                (h.label, round(h.weight, 9) + 0.0, round(h.gap_mean, 7) + 0.0,
                 round(h.gap_var, 12) + 0.0)
                for h in self.hypotheses
            )
            if self.pose_var > 0:  # the paper's beliefs (no motion noise) keep their keys
                key += (("pose_var", round(self.pose_var, 15)),)
            object.__setattr__(self, "_key", key)
        return self._key

    @property
    def labels(self) -> tuple[str, ...]:
        return tuple(h.label for h in self.hypotheses)

    def p_pass(self, width: float, lateral_var: float = 0.0) -> float:
        """:math:`P(gap \\ge W) = \\sum_h w_h \\Phi((\\mu_h - W) / \\sigma_h)` (Fig. 2).

        With ``lateral_var`` > 0, the variance of the robot's sideways error at
        the gap, :math:`\\sum_h w_h P(gap_h - 2|e_{lat}| \\ge W)` (:func:`pass_probability`).
        """
        p = self._pp.get((width, lateral_var))
        if p is None:
            p = self._pp[(width, lateral_var)] = float(
                sum(h.weight * h.p_pass(width, lateral_var) for h in self.hypotheses))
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
        tail = f", pose_var={self.pose_var:.3g}" if self.pose_var > 0 else ""
        return f"TwoBoxBelief({inner}{tail})"


def belief_from_mixtures(left: GaussianMixtureBelief, right: GaussianMixtureBelief, *,
                         exact_gap: bool = False) -> TwoBoxBelief:
    """The joint belief over every combination of the two features' hypotheses.

    Parameters
    ----------
    left, right : GaussianMixtureBelief
        The features' mixtures from the first look (Fig. 8), with labels.
    exact_gap : bool
        Give each combination's gap normal the exact median of the distance
        (no linearization of the norm, :func:`domains.two_box.gap.gap_normal`);
        ``False`` (the default here): eq. 4 linearized.

    Returns
    -------
    TwoBoxBelief
        Weight :math:`w_l w_r` per combination; the distance normal of eq. 4
        linearized along the line between the two means,
        :math:`\\sigma^2 = g^T (\\Sigma_l + \\Sigma_r) g`.

    Examples
    --------
    >>> from beliefplan import GaussianBelief
    >>> left = GaussianMixtureBelief([1.0], [GaussianBelief([0.0, 3.0], 1e-4 * np.eye(2))], ["L1"])
    >>> right = GaussianMixtureBelief([0.5, 0.5], [GaussianBelief([0.6, 3.0], 1e-4 * np.eye(2)),
    ...                                            GaussianBelief([0.9, 3.0], 1e-4 * np.eye(2))],
    ...                               ["R1", "R2"])
    >>> b = belief_from_mixtures(left, right)
    >>> b.labels, round(b.p_pass(0.6), 3)
    (('L1-R1', 'L1-R2'), 0.75)
    """
    from .gap import gap_normal  # (sensors.stereo, only when a belief is made)

    hyps = []
    for wl, cl, ll in zip(left.weights, left.components, left.labels):
        for wr, cr, lr in zip(right.weights, right.components, right.labels):
            mean, var = gap_normal(cl.mean, cl.cov, cr.mean, cr.cov, exact=exact_gap)
            hyps.append(Hypothesis(
                label=f"{ll}-{lr}", weight=float(wl * wr), left=ll, right=lr,
                # the corners' means are (x, z)
                left_mean=cast("tuple[float, float]", tuple(map(float, cl.mean))),
                left_cov=cov_tuple(cl.cov),
                right_mean=cast("tuple[float, float]", tuple(map(float, cr.mean))),
                right_cov=cov_tuple(cr.cov),
                gap_mean=mean, gap_var=var,
            ))
    return TwoBoxBelief(hyps)
