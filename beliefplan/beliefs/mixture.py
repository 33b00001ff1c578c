"""GaussianMixtureBelief: the paper's model of ambiguous stereo correspondences (section V.B)."""

from __future__ import annotations

from collections.abc import Hashable, Sequence
from typing import Any

import numpy as np

from ..errors import FusionError, InvalidBelief
from ..interfaces import Belief
from ._checks import PROBABILITY_TOL, as_array, check_labels, check_probabilities, round_key
from .gaussian import GaussianBelief, GaussianLikelihood, chi2_gate

__all__ = ["GaussianMixtureBelief"]


class GaussianMixtureBelief(Belief):
    """Weighted normal components: the model of ambiguous correspondences (V.B).

    Parameters
    ----------
    weights : array_like, shape (k,)
        Non-negative, summing to one.
    components : sequence of GaussianBelief
        All of one dimension.
    labels : sequence of str, optional
        Names of the components (e.g. ``("L1", "L2")``).

    Notes
    -----
    :meth:`update` integrates a second measurement, itself a mixture or a normal.
    Each pair of components is tested by eq. 5 against the chi-square quantile
    at ``confidence``; pairs that cannot be integrated are dropped, the others
    are fused by the Gaussian product, and the weights are renormalized
    (Bayes: :math:`w_i v_j N(\\mu_i - \\mu_j; 0, C_i + C_j)`).
    """

    __slots__ = ("weights", "components", "labels", "_key")

    def __init__(
        self,
        weights: Any,
        components: Sequence[GaussianBelief],
        labels: Sequence[str] | None = None,
        *,
        tol: float = PROBABILITY_TOL,
    ) -> None:
        w = check_probabilities("weights", as_array("weights", weights, ndim=1), tol)
        comps = tuple(components)
        if len(comps) != w.size:
            raise InvalidBelief(f"{len(comps)} components for {w.size} weights")
        if not all(isinstance(c, GaussianBelief) for c in comps):
            raise InvalidBelief("components must be GaussianBelief instances")
        if len({c.dim for c in comps}) != 1:
            raise InvalidBelief(f"components differ in dimension: {[c.dim for c in comps]}")
        labels = check_labels(labels, w.size, "components")
        self.weights = w
        self.components = comps
        self.labels = labels
        self._key = (round_key(w, 9), tuple(c.key for c in comps), labels)

    @property
    def key(self) -> Hashable:
        return self._key

    @property
    def dim(self) -> int:
        return self.components[0].dim

    def sample(self, rng: np.random.Generator) -> tuple[int, np.ndarray]:
        """``(component index, point)`` drawn from the mixture."""
        i = int(rng.choice(self.weights.size, p=self.weights))
        return i, self.components[i].sample(rng)

    def mean(self) -> np.ndarray:
        return self.weights @ np.array([c.mean for c in self.components])

    def pdf(self, x: Any) -> Any:
        return sum(w * c.pdf(x) for w, c in zip(self.weights, self.components))

    def update(
        self,
        likelihood: GaussianBelief | GaussianMixtureBelief | GaussianLikelihood,
        *,
        confidence: float = 0.99,
    ) -> tuple[GaussianMixtureBelief, float]:
        """Fuse a measurement, gating every component pair by eq. 5 (Bayes over the pairs).

        Parameters
        ----------
        likelihood : GaussianBelief, GaussianMixtureBelief or GaussianLikelihood
            The measurement's distribution over the same vector: a normal, a
            mixture of normals (another view's hypotheses), or a direct
            ``GaussianLikelihood(z, R)`` (``H`` the identity).
        confidence : float
            Pairs whose :func:`~beliefplan.beliefs.mahalanobis2` exceeds the chi-square
            quantile at ``confidence`` cannot be one point and are dropped.

        Returns
        -------
        posterior : GaussianMixtureBelief
            Components: the Gaussian products of the kept pairs; weights
            :math:`w_i v_j N(\\mu_i - \\mu_j; 0, C_i + C_j)` normalized.
        evidence : float
            The sum of those unnormalized weights: the measurement's density
            under the prior, restricted to the gated pairs.

        Raises
        ------
        FusionError
            If no pair passes the gate.
        """
        other = self._as_mixture(likelihood)
        gate = chi2_gate(confidence, self.dim)
        weights, comps, labels = [], [], []
        for wi, ci, li in zip(self.weights, self.components, self.labels):
            for wj, cj, lj in zip(other.weights, other.components, other.labels):
                if ci.mahalanobis2(cj) > gate:
                    continue
                post, evidence = ci.update(cj)
                weights.append(wi * wj * evidence)
                comps.append(post)
                labels.append(li if len(other.labels) == 1 else f"{li}*{lj}")
        total = float(np.sum(weights)) if weights else 0.0
        if total <= 0.0:
            raise FusionError(
                f"no component pair passes the Mahalanobis gate {gate:.4g} (confidence {confidence})"
            )
        return GaussianMixtureBelief(np.array(weights) / total, comps, labels), total

    def _as_mixture(self, likelihood: Any) -> GaussianMixtureBelief:
        if isinstance(likelihood, GaussianMixtureBelief):
            return likelihood
        if isinstance(likelihood, GaussianLikelihood):
            if likelihood.H is not None and not np.array_equal(np.atleast_2d(likelihood.H), np.eye(self.dim)):
                raise InvalidBelief("a GaussianMixtureBelief fuses direct measurements only (H the identity)")
            lik = GaussianLikelihood.coerce(likelihood, self.dim)
            likelihood = GaussianBelief(lik.z, lik.R)
        if isinstance(likelihood, GaussianBelief):
            if likelihood.dim != self.dim:
                raise InvalidBelief(f"measurement has dimension {likelihood.dim}, the mixture {self.dim}")
            return GaussianMixtureBelief([1.0], [likelihood])
        raise InvalidBelief(
            "a GaussianMixtureBelief is updated with a GaussianBelief, a GaussianMixtureBelief or a "
            f"GaussianLikelihood, got {type(likelihood).__name__}"
        )

    def __repr__(self) -> str:
        return (
            f"GaussianMixtureBelief({self.weights.tolist()!r}, {list(self.components)!r}, "
            f"labels={self.labels!r})"
        )
