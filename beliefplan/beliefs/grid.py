"""GridBelief: a distribution discretized on a regular grid, the paper's own representation."""

from __future__ import annotations

from collections.abc import Hashable, Sequence
from typing import Any

import numpy as np

from .._lazy import deferred_module
from ..errors import FusionError, InvalidBelief
from ..interfaces import Belief
from ._checks import PROBABILITY_TOL, as_array, check_probabilities, round_key

# scipy.stats takes about a second to import; only from_gaussian needs it
stats = deferred_module("scipy.stats")

__all__ = ["GridBelief"]


class GridBelief(Belief):
    """A distribution discretized on a regular grid (the paper's representation).

    Parameters
    ----------
    axes : sequence of 1-D array_like
        Coordinates of the grid along each dimension (strictly increasing).
    probs : array_like
        Probability mass of each cell, of shape ``tuple(len(a) for a in axes)``.

    Notes
    -----
    Fusion is eq. 2 as an array product: with the observation density
    :math:`P_2(u)` of the observed position relative to the true one,

    .. math:: P_{after}(x) \\propto P_1(x) \\, P_2(y_0 - x).

    Examples
    --------
    >>> g = GridBelief.from_gaussian([np.linspace(-5, 5, 201)], [0.0], [[1.0]])
    >>> post, evidence = g.fuse_observation([1.0], lambda u: np.exp(-0.5 * u[0] ** 2))
    >>> round(float(post.mean()[0]), 6)
    0.5
    """

    __slots__ = ("axes", "probs", "key_decimals", "_key")

    def __init__(
        self, axes: Sequence[Any], probs: Any, *, tol: float = PROBABILITY_TOL, key_decimals: int = 10
    ) -> None:
        axes_t = tuple(as_array(f"axes[{i}]", a, ndim=1) for i, a in enumerate(axes))
        for i, a in enumerate(axes_t):
            if a.size < 1 or (a.size > 1 and np.any(np.diff(a) <= 0)):
                raise InvalidBelief(f"axes[{i}] must be non-empty and strictly increasing")
        p = as_array("probs", probs)
        shape = tuple(a.size for a in axes_t)
        if p.shape != shape:
            raise InvalidBelief(f"probs has shape {p.shape}, expected {shape} from the axes")
        flat = check_probabilities("probs", p.ravel(), tol)
        self.axes = axes_t
        self.probs = flat.reshape(shape)
        self.probs.setflags(write=False)
        self.key_decimals = key_decimals
        self._key = (
            tuple(round_key(a, key_decimals) for a in axes_t),
            round_key(self.probs, key_decimals),
        )

    @classmethod
    def from_gaussian(cls, axes: Sequence[Any], mean: Any, cov: Any) -> GridBelief:
        """Discretize a normal distribution on the grid ``axes``."""
        mesh = np.stack(np.meshgrid(*[np.asarray(a, float) for a in axes], indexing="ij"), -1)
        dens = stats.multivariate_normal(np.asarray(mean, float), np.asarray(cov, float)).pdf(mesh)
        dens = np.asarray(dens).reshape(mesh.shape[:-1])
        if dens.sum() <= 0:
            raise InvalidBelief("the Gaussian puts no mass on the grid")
        return cls(axes, dens / dens.sum())

    @property
    def key(self) -> Hashable:
        return self._key

    def points(self) -> np.ndarray:
        """Grid coordinates, shape ``(*grid_shape, ndim)``."""
        return np.stack(np.meshgrid(*self.axes, indexing="ij"), -1)

    def sample(self, rng: np.random.Generator) -> np.ndarray:
        """Coordinates of a grid point drawn with its probability."""
        idx = rng.choice(self.probs.size, p=self.probs.ravel())
        return self.points().reshape(-1, len(self.axes))[idx]

    def mean(self) -> np.ndarray:
        pts = self.points().reshape(-1, len(self.axes))
        return self.probs.ravel() @ pts

    def cov(self) -> np.ndarray:
        pts = self.points().reshape(-1, len(self.axes))
        d = pts - self.mean()
        return (d * self.probs.ravel()[:, None]).T @ d

    def update(self, likelihood: Any) -> tuple[GridBelief, float]:
        """Bayes rule on the grid (eq. 2): posterior :math:`\\propto` prior times ``likelihood``.

        Parameters
        ----------
        likelihood : array_like
            :math:`P(Y \\mid x)` at every grid point (the grid's shape, finite, >= 0).

        Returns
        -------
        posterior : GridBelief
        evidence : float
            :math:`\\sum_x P(x) P(Y \\mid x)`.

        Raises
        ------
        FusionError
            If the observation has zero probability under the belief.
        """
        lik = np.asarray(likelihood, dtype=float)
        if lik.shape != self.probs.shape:
            raise InvalidBelief(f"likelihood has shape {lik.shape}, expected {self.probs.shape}")
        if not np.all(np.isfinite(lik)) or np.any(lik < 0):
            raise InvalidBelief("likelihood must be finite and >= 0")
        joint = self.probs * lik
        evidence = float(joint.sum())
        if evidence <= 0:
            raise FusionError("observation has zero probability under the grid belief")
        return GridBelief(self.axes, joint / evidence, key_decimals=self.key_decimals), evidence

    def fuse_observation(self, y0: Any, density: Any) -> tuple[GridBelief, float]:
        """Eq. 2: fuse the observation ``y0`` with noise density ``density(u)``, ``u = y0 - x``.

        ``density`` receives an array of shape ``(ndim, *grid_shape)`` and returns
        the (unnormalized) density at every grid point.  Returns ``(posterior,
        evidence)`` as :meth:`update` does.
        """
        u = np.asarray(y0, float).reshape((-1,) + (1,) * len(self.axes)) - np.moveaxis(
            self.points(), -1, 0
        )
        return self.update(np.asarray(density(u), float))

    def __repr__(self) -> str:
        return f"GridBelief(shape={self.probs.shape}, mean={self.mean().round(6).tolist()})"
