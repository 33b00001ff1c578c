"""GaussianBelief and the linear-Gaussian likelihood it fuses; eq. 5's Mahalanobis gate.

For normals, eq. 2 of Miura & Shirai (the product of the prior and the
observation density) is the Kalman measurement update, computed by filterpy.
"""

from __future__ import annotations

from typing import Any, NamedTuple

import numpy as np

from .._lazy import deferred_module
from ..errors import InvalidBelief, InvalidProblem
from ..interfaces import Belief
from ._checks import as_array, check_covariance, round_key

# scipy.stats takes about a second to import; only pdf() needs it (scipy.special: chi2_gate)
stats = deferred_module("scipy.stats")
special = deferred_module("scipy.special")

__all__ = ["GaussianBelief", "GaussianLikelihood", "mahalanobis2", "chi2_gate"]


def mahalanobis2(mean_a: Any, cov_a: Any, mean_b: Any, cov_b: Any) -> float:
    """Squared Mahalanobis distance between two normals (eq. 5 of the paper).

    .. math:: d_m = (\\mu_F - \\mu_{F'})^T (C_F + C_{F'})^{-1} (\\mu_F - \\mu_{F'})

    Under the hypothesis that both are measurements of one point, :math:`d_m`
    has a :math:`\\chi^2` distribution with as many degrees of freedom as the
    dimension.

    Examples
    --------
    >>> mahalanobis2([0.0, 0.0], [[1.0, 0.0], [0.0, 1.0]], [2.0, 0.0], [[1.0, 0.0], [0.0, 1.0]])
    2.0
    """
    d = np.atleast_1d(np.asarray(mean_a, float) - np.asarray(mean_b, float))
    s = np.atleast_2d(np.asarray(cov_a, float) + np.asarray(cov_b, float))
    return float(d @ np.linalg.solve(s, d))


def chi2_gate(confidence: float, dof: float) -> float:
    """Threshold on :func:`mahalanobis2` at ``confidence``: the chi-square quantile with ``dof`` degrees.

    Computed as ``2 * scipy.special.gammaincinv(dof / 2, confidence)``, which is
    what ``scipy.stats.chi2.ppf`` evaluates, without importing :mod:`scipy.stats`.

    Raises
    ------
    InvalidProblem
        If ``confidence`` is not in (0, 1) or ``dof`` is not > 0.

    Examples
    --------
    >>> round(chi2_gate(0.95, 2), 4)
    5.9915
    """
    if not 0.0 < confidence < 1.0:
        raise InvalidProblem(f"confidence must be in (0, 1), got {confidence!r}")
    if not dof > 0:
        raise InvalidProblem(f"dof (degrees of freedom) must be > 0, got {dof!r}")
    # the chi-square quantile: chi2(k) is Gamma(k/2, scale 2), so Q_k(p) = 2 P^-1(k/2, p)
    return float(2.0 * special.gammaincinv(dof / 2.0, confidence))


class GaussianLikelihood(NamedTuple):
    """A linear-Gaussian observation ``z = H x + v``, ``v ~ N(0, R)``: the evidence of a Gaussian update.

    Parameters
    ----------
    z : array_like, shape (m,)
        The measured value.
    R : array_like, shape (m, m)
        Noise covariance, symmetric positive definite (a scalar for ``m = 1``).
    H : array_like, shape (m, d), optional
        Measurement matrix; ``None`` for the identity (a direct measurement).
    """

    z: Any
    R: Any
    H: Any = None

    @classmethod
    def coerce(cls, value: GaussianLikelihood | GaussianBelief, dim: int) -> GaussianLikelihood:
        """Validated arrays from a likelihood, or from a normal ``N(z, R)`` (a direct measurement)."""
        if isinstance(value, GaussianBelief):
            return cls(value.mean, value.cov, np.eye(dim))
        if not isinstance(value, GaussianLikelihood):
            raise InvalidBelief(
                "a GaussianBelief is updated with a GaussianLikelihood(z, R, H) or a GaussianBelief "
                f"N(z, R), got {type(value).__name__}"
            )
        z = np.atleast_1d(as_array("z", value.z))
        if z.ndim != 1:
            raise InvalidBelief(f"z must be a vector, got shape {z.shape}")
        R = as_array("R", value.R)
        R = check_covariance("R", np.atleast_2d(R), z.size)
        H = np.eye(dim) if value.H is None else np.atleast_2d(as_array("H", value.H))
        if H.shape != (z.size, dim):
            raise InvalidBelief(f"H must have shape ({z.size}, {dim}), got {H.shape}")
        return cls(z, R, H)


class GaussianBelief(Belief):
    """A normal distribution :math:`N(\\mu, \\Sigma)` over a vector.

    Parameters
    ----------
    mean : array_like, shape (d,)
    cov : array_like, shape (d, d)
        Symmetric positive definite.

    Examples
    --------
    >>> a = GaussianBelief([0.0], [[4.0]])
    >>> b, evidence = a.update(GaussianLikelihood(z=[2.0], R=[[4.0]]))
    >>> b.mean.tolist(), b.cov.tolist(), round(evidence, 6)   # evidence: N(2; 0, 8)
    ([1.0], [[2.0]], 0.109848)
    """

    __slots__ = ("mean", "cov", "key_decimals", "_key")

    def __init__(self, mean: Any, cov: Any, *, key_decimals: int = 9) -> None:
        m = as_array("mean", mean, ndim=1)
        c = as_array("cov", cov)
        if c.ndim == 0:
            c = c.reshape(1, 1)
        self.mean = m
        self.cov = check_covariance("cov", c, m.size)
        self.key_decimals = key_decimals
        self._key = (round_key(m, key_decimals), round_key(self.cov, key_decimals))

    @classmethod
    def _trusted(cls, mean: np.ndarray, cov: np.ndarray, key_decimals: int) -> GaussianBelief:
        """Build without validation, for results of operations on valid beliefs."""
        self = object.__new__(cls)
        mean = np.array(mean, dtype=float).ravel()
        cov = np.array(cov, dtype=float)
        mean.setflags(write=False)
        cov.setflags(write=False)
        self.mean, self.cov, self.key_decimals = mean, cov, key_decimals
        self._key = (round_key(mean, key_decimals), round_key(cov, key_decimals))
        return self

    @property
    def key(self) -> tuple[tuple[float, ...], tuple[float, ...]]:  # the rounded mean and covariance
        return self._key

    @property
    def dim(self) -> int:
        return int(self.mean.size)

    def sample(self, rng: np.random.Generator) -> np.ndarray:
        return rng.multivariate_normal(self.mean, self.cov)

    def update(self, likelihood: GaussianLikelihood | GaussianBelief) -> tuple[GaussianBelief, float]:
        """Bayes rule for a linear-Gaussian observation: the Kalman update (eq. 2 for normals).

        Parameters
        ----------
        likelihood : GaussianLikelihood or GaussianBelief
            The measurement ``z = H x + v``, ``v ~ N(0, R)``; a
            :class:`GaussianBelief` ``N(z, R)`` stands for a direct measurement
            (``H = I``): the product of two normals.

        Returns
        -------
        posterior : GaussianBelief
        evidence : float
            The density of ``z`` under the prediction, :math:`N(z; H\\mu, H \\Sigma H^T + R)`.

        Raises
        ------
        InvalidBelief
            If ``R`` is not symmetric positive definite or a shape disagrees.
        """
        lik = GaussianLikelihood.coerce(likelihood, self.dim)
        posts, evidence = self.update_batch(lik.z[None, :], lik.R, lik.H)
        post = posts[0]
        return GaussianBelief(post.mean, post.cov, key_decimals=self.key_decimals), float(evidence[0])

    def update_batch(self, zs: Any, R: Any, H: Any = None) -> tuple[list[GaussianBelief], np.ndarray]:
        r"""Kalman updates for many measurements ``zs`` (shape ``(n, m)``) with one noise ``R``.

        The gain and the posterior covariance do not depend on the measured
        value, so filterpy computes them once; each posterior mean is then
        :math:`\mu + K (z - H \mu)`.  Returns the posteriors and the evidence
        (predicted density) of each row; equal to calling :meth:`update` for each row.
        """
        from filterpy.kalman import update as kf_update

        zs = np.asarray(zs, float)
        if zs.ndim == 1:
            zs = zs[:, None]
        lik = GaussianLikelihood.coerce(GaussianLikelihood(zs[0], R, H), self.dim)
        R, H = lik.R, lik.H
        if zs.shape[1:] != (R.shape[0],):
            raise InvalidBelief(f"measurements have shape {zs.shape[1:]}, expected ({R.shape[0]},) from R")
        x0, P = kf_update(self.mean.copy(), self.cov.copy(), zs[0], R, H)
        P = (P + P.T) / 2.0
        K = P @ H.T @ np.linalg.inv(R)  # the Kalman gain, K = P+ H^T R^-1
        # filterpy's mean for the first row; mu + K (z - H mu) = x0 + K (z - z0) for the others
        means = np.asarray(x0, float).ravel() + (zs - zs[0]) @ K.T
        S = H @ self.cov @ H.T + R
        resid = zs - H @ self.mean
        d2 = np.einsum("ni,ij,nj->n", resid, np.linalg.inv(S), resid)
        _, logdet = np.linalg.slogdet(2.0 * np.pi * S)
        evidence = np.exp(-0.5 * (d2 + logdet))
        return [GaussianBelief._trusted(m, P, self.key_decimals) for m in means], evidence

    def predict(self, F: Any = None, Q: Any = None, u: Any = None, B: Any = None) -> GaussianBelief:
        """Kalman prediction ``x' = F x + B u + w``, ``w ~ N(0, Q)`` (filterpy)."""
        from filterpy.kalman import predict as kf_predict

        F = np.eye(self.dim) if F is None else np.atleast_2d(np.asarray(F, float))
        Q = np.zeros((self.dim, self.dim)) if Q is None else np.atleast_2d(np.asarray(Q, float))
        if u is None:  # no control input: filterpy's default B u = 0
            x, P = kf_predict(self.mean.copy(), self.cov.copy(), F, Q)
        else:
            u = np.atleast_1d(np.asarray(u, float))
            B = np.eye(self.dim) if B is None else np.atleast_2d(np.asarray(B, float))
            x, P = kf_predict(self.mean.copy(), self.cov.copy(), F, Q, u, B)
        return GaussianBelief(np.asarray(x).ravel(), (P + P.T) / 2.0, key_decimals=self.key_decimals)

    def mahalanobis2(self, other: GaussianBelief) -> float:
        """Eq. 5 between this distribution and ``other``."""
        return mahalanobis2(self.mean, self.cov, other.mean, other.cov)

    def pdf(self, x: Any) -> Any:
        return stats.multivariate_normal(self.mean, self.cov).pdf(x)

    def __repr__(self) -> str:
        return f"GaussianBelief({self.mean.tolist()!r}, {self.cov.tolist()!r})"
