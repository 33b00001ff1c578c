"""The two-box belief: joint hypotheses about the two box corners (section VI, eq. 4).

The first stereo pair leaves each feature (the front corner of a box) with a
mixture of normals, one per correspondence hypothesis of the LDH matcher
(Fig. 8).  :class:`TwoBoxBelief` holds their combinations ``L1-R1 ... L2-R2``:
the weight of a combination is the product of the two hypotheses' weights,
and the distance between the features is the normal of eq. 4 linearized from
the two feature normals.  After a look, the reported combination carries its
fused distance and the others are reweighted (:mod:`domains.two_box.sensor`).
Fig. 2's decisions need only :math:`P(gap \\ge W)` (:meth:`TwoBoxBelief.p_pass`).
"""

from __future__ import annotations

import math
from collections.abc import Hashable, Sequence
from typing import Any, NamedTuple

import numpy as np

from beliefplan import Belief, GaussianMixtureBelief, InvalidBelief

__all__ = ["Hypothesis", "TwoBoxBelief", "belief_from_mixtures", "cov_matrix", "cov_tuple"]


def cov_matrix(t: Sequence[float]) -> np.ndarray:
    """The 2x2 covariance held as the tuple ``(xx, xz, zz)``.

    >>> cov_matrix((4.0, 1.0, 9.0)).tolist()
    [[4.0, 1.0], [1.0, 9.0]]
    """
    return np.array([[t[0], t[1]], [t[1], t[2]]], dtype=float)


def cov_tuple(c: np.ndarray) -> tuple[float, float, float]:
    """A 2x2 covariance as the hashable tuple ``(xx, xz, zz)`` (the mean of the off-diagonals)."""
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
        """Unit vector from the left feature to the right one (the gradient of eq. 4's distance)."""
        d = np.subtract(self.right_mean, self.left_mean)
        return d / np.linalg.norm(d)

    def sample(self, rng: np.random.Generator) -> dict[str, Any]:
        """A true world under this hypothesis: its label and the true feature positions."""
        left = rng.multivariate_normal(self.left_mean, cov_matrix(self.left_cov))
        right = rng.multivariate_normal(self.right_mean, cov_matrix(self.right_cov))
        return {"combo": self.label, "left": left, "right": right}

    def p_pass(self, width: float) -> float:
        """:math:`P(gap \\ge W)` under this hypothesis."""
        return 0.5 * math.erfc((width - self.gap_mean) / math.sqrt(2.0 * self.gap_var))


class TwoBoxBelief(Belief):
    """Immutable joint belief over the correspondence combinations.

    Its key is the tuple of ``(label, weight, distance mean, distance variance)``
    rounded to 1e-9 (weights), 1e-7 m and 1e-12 m^2.

    Raises
    ------
    InvalidBelief
        For no hypothesis, weights that are negative or do not sum to one, or
        a distance normal that is not finite with a positive variance.
    """

    __slots__ = ("hypotheses", "_key", "_pp")
    hypotheses: tuple[Hypothesis, ...]
    _key: tuple[tuple[str, float, float, float], ...]
    _pp: dict[float, float]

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
    def trusted(cls, hypotheses: Sequence[Hypothesis]) -> TwoBoxBelief:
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
    """The joint belief over every combination of the two features' hypotheses.

    Parameters
    ----------
    left, right : GaussianMixtureBelief
        The features' mixtures from the first look (Fig. 8), with labels.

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
    hyps = []
    for wl, cl, ll in zip(left.weights, left.components, left.labels):
        for wr, cr, lr in zip(right.weights, right.components, right.labels):
            delta = cr.mean - cl.mean
            dist = float(np.linalg.norm(delta))
            g = delta / dist
            hyps.append(Hypothesis(
                label=f"{ll}-{lr}", weight=float(wl * wr), left=ll, right=lr,
                left_mean=tuple(map(float, cl.mean)), left_cov=cov_tuple(cl.cov),
                right_mean=tuple(map(float, cr.mean)), right_cov=cov_tuple(cr.cov),
                gap_mean=dist, gap_var=float(g @ (cl.cov + cr.cov) @ g),
            ))
    return TwoBoxBelief(hyps)
