"""Belief types: the paper's "distribution information" D.

Four families cover the paper and the classic POMDP benchmarks:

* :class:`DiscreteBelief` -- a probability vector over finitely many hypotheses
  (Tiger, ``.pomdp`` files, which correspondence L1-R1 ... L2-R2 is true);
* :class:`GridBelief` -- a distribution discretized on a regular grid, the form
  the paper computes with; Bayes fusion (eq. 2) is an array product;
* :class:`GaussianBelief` -- a normal distribution, fused with a linear-Gaussian
  observation by the Kalman update (filterpy), which is eq. 2 for normals;
* :class:`GaussianMixtureBelief` -- weighted normals, the paper's model of
  ambiguous stereo correspondences (section V.B); fusion pairs components and
  drops the pairs that fail the Mahalanobis test of eq. 5.

All beliefs are immutable: their arrays are read-only copies, and equality and
hashing go through a canonical :attr:`~beliefplan.Belief.key` rounded to
``key_decimals`` decimals, so that the planner's memo finds equal beliefs.
Invalid numbers raise :class:`~beliefplan.errors.InvalidBelief` naming the value.
"""

from __future__ import annotations

import functools
from collections.abc import Hashable, Sequence
from typing import Any

import numpy as np

from ._lazy import deferred_module
from .errors import FusionError, InvalidBelief
from .interfaces import Belief

# scipy.stats takes about a second to import; only some belief methods need it
# (multivariate normal densities), so it is imported at their first use.  The
# functions below use scipy.special, imported inside them.
stats = deferred_module("scipy.stats")

__all__ = [
    "DiscreteBelief",
    "GridBelief",
    "GaussianBelief",
    "GaussianMixtureBelief",
    "mahalanobis2",
    "chi2_gate",
    "discretize_normal",
    "discretize_fused_mean",
    "bivariate_normal_cdf",
    "DEFAULT_TOL",
]

#: Tolerance within which probabilities must sum to one.
DEFAULT_TOL = 1e-6


# ------------------------------------------------------------------ validation
def _as_array(name: str, value: Any, ndim: int | None = None) -> np.ndarray:
    try:
        arr = np.array(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise InvalidBelief(f"{name} must be numeric, got {value!r}") from exc
    if ndim is not None and arr.ndim != ndim:
        raise InvalidBelief(f"{name} must be {ndim}-dimensional, got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        bad = arr[~np.isfinite(arr)].ravel()[0]
        raise InvalidBelief(f"{name} must be finite, found {bad} in {value!r}")
    arr.setflags(write=False)
    return arr


def _check_probabilities(name: str, p: np.ndarray, tol: float) -> np.ndarray:
    if p.size == 0:
        raise InvalidBelief(f"{name} must not be empty")
    if np.any(p < -tol):
        raise InvalidBelief(f"{name} must be >= 0, found {p.min()!r} in {p.tolist()!r}")
    total = float(p.sum())
    if abs(total - 1.0) > tol:
        raise InvalidBelief(f"{name} must sum to 1 (within {tol:g}), got sum {total!r}")
    q = np.clip(p, 0.0, None) / total
    q.setflags(write=False)
    return q


def _check_covariance(name: str, cov: np.ndarray, dim: int) -> np.ndarray:
    if cov.shape != (dim, dim):
        raise InvalidBelief(f"{name} must have shape ({dim}, {dim}), got {cov.shape}")
    scale = max(1.0, float(np.abs(cov).max()))
    if not np.allclose(cov, cov.T, atol=1e-9 * scale, rtol=1e-9):
        raise InvalidBelief(f"{name} must be symmetric, got {cov.tolist()!r}")
    try:
        np.linalg.cholesky(cov)
    except np.linalg.LinAlgError:
        eig = np.linalg.eigvalsh(cov).min()
        raise InvalidBelief(
            f"{name} must be positive definite, got {cov.tolist()!r} (smallest eigenvalue {eig:g})"
        ) from None
    sym = (cov + cov.T) / 2.0
    sym.setflags(write=False)
    return sym


def _round_key(arr: np.ndarray, decimals: int) -> tuple[float, ...]:
    # + 0.0 folds -0.0 into 0.0 so that equal values hash equally
    flat = np.asarray(arr, dtype=float).ravel()
    if flat.size <= 16:  # Python's round is faster on a few values; same result
        return tuple(round(v, decimals) + 0.0 for v in flat.tolist())
    return tuple((np.round(flat, decimals) + 0.0).tolist())


# ------------------------------------------------------------- Mahalanobis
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


def chi2_gate(confidence: float, dof: int) -> float:
    """Threshold on :func:`mahalanobis2` at ``confidence``: the chi-square quantile with ``dof`` degrees.

    Computed as ``2 * scipy.special.gammaincinv(dof / 2, confidence)``, which is
    what ``scipy.stats.chi2.ppf`` evaluates, without importing :mod:`scipy.stats`.

    Raises
    ------
    ValueError
        If ``confidence`` is not in (0, 1) or ``dof`` is not > 0.

    Examples
    --------
    >>> round(chi2_gate(0.95, 2), 4)
    5.9915
    """
    if not 0.0 < confidence < 1.0:
        raise ValueError(f"confidence must be in (0, 1), got {confidence!r}")
    if not dof > 0:
        raise ValueError(f"dof (degrees of freedom) must be > 0, got {dof!r}")
    from scipy.special import gammaincinv

    # the chi-square quantile: chi2(k) is Gamma(k/2, scale 2), so Q_k(p) = 2 P^-1(k/2, p)
    return float(2.0 * gammaincinv(dof / 2.0, confidence))


def discretize_normal(mean: float, std: float, n: int) -> tuple[np.ndarray, np.ndarray]:
    """Split a normal into ``n`` equal-probability bins; return their masses and conditional means.

    This is how a continuous predicted measurement becomes the finite outcome
    set that an expectimin search enumerates: bin ``k`` has probability ``1/n``
    and stands at :math:`E[Z \\mid Z \\in \\text{bin}_k]`, so the mixture of the
    representatives keeps the mean of :math:`Z` exactly.

    Examples
    --------
    >>> p, z = discretize_normal(0.0, 1.0, 2)
    >>> p.tolist(), [round(v, 6) for v in z.tolist()]
    ([0.5, 0.5], [-0.797885, 0.797885])
    """
    if n < 1:
        raise ValueError(f"n must be >= 1, got {n!r}")
    if not std > 0:
        raise ValueError(f"std must be > 0, got {std!r}")
    probs, cond = _standard_bins(int(n))
    return probs.copy(), mean + std * cond


_SQRT_2PI = float(np.sqrt(2.0 * np.pi))


def _normal_quantiles(n: int) -> np.ndarray:
    """Standard normal quantiles at ``0, 1/n, ..., 1`` (``-inf`` and ``+inf`` at the ends)."""
    from scipy.special import ndtri

    return np.asarray(ndtri(np.linspace(0.0, 1.0, n + 1)), dtype=float)


@functools.lru_cache(maxsize=64)
def _standard_bins(n: int) -> tuple[np.ndarray, np.ndarray]:
    if n == 1:
        return np.ones(1), np.zeros(1)
    edges = _normal_quantiles(n)
    pdf = np.exp(-(edges**2) / 2.0) / _SQRT_2PI  # the standard normal density; 0 at +-inf
    probs = np.full(n, 1.0 / n)
    cond = (pdf[:-1] - pdf[1:]) / probs
    cond.setflags(write=False)
    return probs, cond


def bivariate_normal_cdf(h: Any, k: Any, rho: Any) -> np.ndarray:
    """:math:`P(Z_1 \\le h, Z_2 \\le k)` for standard normals with correlation ``rho`` (broadcast).

    Exact to rounding, by Owen's T function (Owen 1956, eq. 2.1;
    :func:`scipy.special.owens_t`), with the limits at ``h = 0``, ``k = 0``
    and infinite arguments taken explicitly.  ``|rho| < 1``.

    Examples
    --------
    >>> round(float(bivariate_normal_cdf(0.0, 0.0, 0.5)), 12)  # 1/4 + asin(rho) / (2 pi)
    0.333333333333
    """
    from scipy import special

    h, k, r = np.broadcast_arrays(*(np.asarray(x, dtype=float) for x in (h, k, rho)))
    if np.any(np.abs(r) >= 1.0) or np.any(np.isnan(h)) or np.any(np.isnan(k)):
        raise ValueError("need |rho| < 1 and h, k not NaN")
    s = np.sqrt(1.0 - r * r)
    out = np.empty(h.shape)
    with np.errstate(divide="ignore", invalid="ignore"):
        hz, kz = h == 0.0, k == 0.0
        both = hz & kz
        out[both] = 0.25 + np.arcsin(r[both]) / (2.0 * np.pi)
        m = hz & ~kz  # Phi2(0, k) = Phi(k) / 2 - T(k, -rho / s)
        out[m] = 0.5 * special.ndtr(k[m]) - special.owens_t(k[m], -r[m] / s[m])
        m = kz & ~hz
        out[m] = 0.5 * special.ndtr(h[m]) - special.owens_t(h[m], -r[m] / s[m])
        m = ~(hz | kz)
        hm, km, rm, sm = h[m], k[m], r[m], s[m]
        beta = np.where(hm * km > 0, 0.0, 0.5)
        val = (0.5 * special.ndtr(hm) + 0.5 * special.ndtr(km)
               - special.owens_t(hm, (km - rm * hm) / (hm * sm))
               - special.owens_t(km, (hm - rm * km) / (km * sm)) - beta)
        out[m] = val
    # infinite arguments: the marginals
    out = np.where(np.isneginf(h) | np.isneginf(k), 0.0, out)
    out = np.where(np.isposinf(h) & np.isfinite(k), special.ndtr(k), out)
    out = np.where(np.isposinf(k) & np.isfinite(h), special.ndtr(h), out)
    out = np.where(np.isposinf(h) & np.isposinf(k), 1.0, out)
    return np.clip(out, 0.0, 1.0)


def discretize_fused_mean(
    mean: float, prior_std: float, post_std: Any, n: int, *, threshold: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Bins of a predicted fused mean whose representatives keep :math:`P(X \\ge t)` exact.

    Before a look, the unknown :math:`X \\sim N(\\mu, \\sigma_0^2)`; after it, the
    posterior is :math:`N(m, \\sigma_1^2)` where the fused mean
    :math:`m \\sim N(\\mu, \\sigma_0^2 - \\sigma_1^2)`.  The range of ``m`` is split into
    ``n`` equal-probability bins.  Bin ``k`` is represented by the posterior
    :math:`N(m_k, \\sigma_1^2)` whose :math:`P(X \\ge t)` equals the exact
    :math:`P(X \\ge t \\mid m \\in \\text{bin}_k)`, a bivariate normal probability
    (:func:`bivariate_normal_cdf`; the correlation of ``m`` and ``X`` is
    :math:`\\sqrt{1 - \\sigma_1^2 / \\sigma_0^2}`).

    So the binned outcomes keep the decision-relevant probability a martingale:
    :math:`\\sum_k P(\\text{bin}_k) P(X \\ge t \\mid k) = P(X \\ge t)`, the
    expected cost of any decision linear in that probability (Fig. 2 a/c) is
    exact for the binned plan, and a bound linear in it is admissible.  The
    conditional-mean representatives of :func:`discretize_normal` keep the
    mean instead and misstate that probability (by up to a few per cent near
    the threshold).  Each :math:`m_k` lies inside its bin.

    Parameters
    ----------
    mean, prior_std : float
        :math:`\\mu, \\sigma_0`.
    post_std : float or array_like (v,)
        :math:`\\sigma_1 < \\sigma_0` (vectorized, e.g. over viewpoints).
    n : int
        Number of bins (1: the whole range, :math:`m_1 = t + \\sigma_1 (\\mu - t) / \\sigma_0`).
    threshold : float
        :math:`t`.

    Returns
    -------
    probs : ndarray (n,)
        ``1/n`` each.
    reps : ndarray (..., n)
        :math:`m_k`.
    edges : ndarray (..., n - 1)
        Inner bin edges on ``m``.

    Examples
    --------
    >>> from scipy import stats
    >>> p, m, e = discretize_fused_mean(0.0, 1.0, 0.6, 4, threshold=0.1)
    >>> bool(abs((p * stats.norm.sf((0.1 - m) / 0.6)).sum() - stats.norm.sf(0.1)) < 1e-12)
    True
    """
    from scipy.special import ndtri

    if n < 1:
        raise ValueError(f"n must be >= 1, got {n!r}")
    if not prior_std > 0:
        raise ValueError(f"prior_std must be > 0, got {prior_std!r}")
    s1 = np.asarray(post_std, dtype=float)
    if np.any(~(s1 > 0)) or np.any(s1 >= prior_std):
        raise ValueError(f"post_std must be in (0, prior_std={prior_std!r}), got {post_std!r}")
    spread = np.sqrt(prior_std**2 - s1**2)
    rho = spread / prior_std
    c = (threshold - mean) / prior_std
    probs = np.full(n, 1.0 / n)
    e = _normal_quantiles(n)  # standard edges incl. -inf, +inf
    below = np.diff(bivariate_normal_cdf(e, np.asarray(c)[..., None] if np.ndim(c) else c,
                                         rho[..., None]), axis=-1)  # P(bin, X < t)
    q = np.clip(below * n, 0.0, 1.0)  # P(X < t | bin)
    tiny = np.finfo(float).tiny
    p_hi = np.clip(1.0 - q, tiny, 1.0)
    q_lo = np.clip(q, tiny, 1.0)
    z = np.where(q < 0.5, -ndtri(q_lo), ndtri(p_hi))
    reps = threshold + s1[..., None] * z
    edges = mean + spread[..., None] * e[1:-1]
    return probs, reps, edges


# ------------------------------------------------------------ DiscreteBelief
class DiscreteBelief(Belief):
    """A probability vector over ``n`` hypotheses.

    Parameters
    ----------
    probs : array_like, shape (n,)
        Non-negative, summing to one within ``tol``.
    labels : sequence of str, optional
        Names of the hypotheses (default ``"0"``, ``"1"``, ...).
    tol : float, optional
    key_decimals : int, optional
        Decimals kept in the canonical key.

    Examples
    --------
    >>> b = DiscreteBelief([0.5, 0.5], labels=("tiger-left", "tiger-right"))
    >>> post, evidence = b.update([0.85, 0.15])
    >>> [round(float(p), 3) for p in post.probs], round(evidence, 3)
    ([0.85, 0.15], 0.5)
    """

    __slots__ = ("probs", "labels", "key_decimals", "_key")
    _key: tuple[tuple[str, ...], tuple[float, ...]]

    def __init__(
        self,
        probs: Any,
        labels: Sequence[str] | None = None,
        *,
        tol: float = DEFAULT_TOL,
        key_decimals: int = 10,
    ) -> None:
        p = _check_probabilities("probs", _as_array("probs", probs, ndim=1), tol)
        if labels is None:
            labels = tuple(str(i) for i in range(p.size))
        labels = tuple(labels)
        if len(labels) != p.size:
            raise InvalidBelief(f"labels has {len(labels)} names for {p.size} probabilities")
        self.probs = p
        self.labels = labels
        self.key_decimals = key_decimals

    @classmethod
    def _trusted(cls, probs: np.ndarray, labels: tuple[str, ...], key_decimals: int) -> DiscreteBelief:
        """A belief from a vector that the core computed itself, without validation.

        For the planner's posteriors (:mod:`beliefplan.discrete_search`):
        ``probs`` is a fresh float array, non-negative and summing to one up to
        round-off, and ``labels`` has its length; the caller guarantees both.
        Beliefs from users always go through the validating constructor.
        """
        b = object.__new__(cls)
        probs.setflags(write=False)
        object.__setattr__(b, "probs", probs)
        object.__setattr__(b, "labels", labels)
        object.__setattr__(b, "key_decimals", key_decimals)
        return b

    @property
    def key(self) -> Hashable:
        """``(labels, probs rounded to key_decimals)``, computed on first use."""
        try:
            return self._key
        except AttributeError:
            k = (self.labels, _round_key(self.probs, self.key_decimals))
            object.__setattr__(self, "_key", k)
            return k

    def sample(self, rng: np.random.Generator) -> int:
        """Index of a hypothesis drawn with probability ``probs[i]``."""
        return int(rng.choice(self.probs.size, p=self.probs))

    def update(self, likelihood: Any) -> tuple[DiscreteBelief, float]:
        """Bayes rule (eq. 1): posterior :math:`\\propto P(x) P(Y|x)` and the evidence :math:`P(Y)`.

        Raises
        ------
        FusionError
            If the observation has zero probability under the belief.
        """
        lik = _as_array("likelihood", likelihood, ndim=1)
        if lik.shape != self.probs.shape:
            raise InvalidBelief(f"likelihood has shape {lik.shape}, expected {self.probs.shape}")
        joint = self.probs * lik
        evidence = float(joint.sum())
        if evidence <= 0.0:
            raise FusionError("observation has zero probability under the belief")
        return self._replace(joint / evidence), evidence

    def predict(self, transition: Any) -> DiscreteBelief:
        """Push the belief through a row-stochastic matrix ``T[s, s']``."""
        t = np.asarray(transition, dtype=float)
        return self._replace(self.probs @ t)

    def _replace(self, probs: np.ndarray) -> DiscreteBelief:
        return DiscreteBelief(
            probs / probs.sum(), self.labels, tol=1e-6, key_decimals=self.key_decimals
        )

    def __repr__(self) -> str:
        return f"DiscreteBelief({self.probs.tolist()!r}, labels={self.labels!r})"


# --------------------------------------------------------------- GridBelief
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
    >>> post = g.fuse_observation([1.0], lambda u: np.exp(-0.5 * u[0] ** 2))
    >>> round(float(post.mean()[0]), 6)
    0.5
    """

    __slots__ = ("axes", "probs", "key_decimals", "_key")

    def __init__(
        self, axes: Sequence[Any], probs: Any, *, tol: float = DEFAULT_TOL, key_decimals: int = 10
    ) -> None:
        axes_t = tuple(_as_array(f"axes[{i}]", a, ndim=1) for i, a in enumerate(axes))
        for i, a in enumerate(axes_t):
            if a.size < 1 or (a.size > 1 and np.any(np.diff(a) <= 0)):
                raise InvalidBelief(f"axes[{i}] must be non-empty and strictly increasing")
        p = _as_array("probs", probs)
        shape = tuple(a.size for a in axes_t)
        if p.shape != shape:
            raise InvalidBelief(f"probs has shape {p.shape}, expected {shape} from the axes")
        flat = _check_probabilities("probs", p.ravel(), tol)
        self.axes = axes_t
        self.probs = flat.reshape(shape)
        self.probs.setflags(write=False)
        self.key_decimals = key_decimals
        self._key = (
            tuple(_round_key(a, key_decimals) for a in axes_t),
            _round_key(self.probs, key_decimals),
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

    def fuse(self, likelihood: Any) -> tuple[GridBelief, float]:
        """Posterior :math:`\\propto` prior times ``likelihood`` (an array of the grid's shape).

        Returns the posterior and the evidence :math:`\\sum_x P(x) L(x)`.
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

    def fuse_observation(self, y0: Any, density: Any) -> GridBelief:
        """Eq. 2: fuse the observation ``y0`` with noise density ``density(u)``, ``u = y0 - x``.

        ``density`` receives an array of shape ``(ndim, *grid_shape)`` and returns
        the (unnormalized) density at every grid point.
        """
        u = np.asarray(y0, float).reshape((-1,) + (1,) * len(self.axes)) - np.moveaxis(
            self.points(), -1, 0
        )
        return self.fuse(np.asarray(density(u), float))[0]

    def __repr__(self) -> str:
        return f"GridBelief(shape={self.probs.shape}, mean={self.mean().round(6).tolist()})"


# ----------------------------------------------------------- GaussianBelief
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
    >>> b = a.update([2.0], [[4.0]])
    >>> b.mean.tolist(), b.cov.tolist()
    ([1.0], [[2.0]])
    """

    __slots__ = ("mean", "cov", "key_decimals", "_key")

    def __init__(self, mean: Any, cov: Any, *, key_decimals: int = 9) -> None:
        m = _as_array("mean", mean, ndim=1)
        c = _as_array("cov", cov)
        if c.ndim == 0:
            c = c.reshape(1, 1)
        self.mean = m
        self.cov = _check_covariance("cov", c, m.size)
        self.key_decimals = key_decimals
        self._key = (_round_key(m, key_decimals), _round_key(self.cov, key_decimals))

    @classmethod
    def _trusted(cls, mean: np.ndarray, cov: np.ndarray, key_decimals: int) -> GaussianBelief:
        """Build without validation, for results of operations on valid beliefs."""
        self = object.__new__(cls)
        mean = np.array(mean, dtype=float).ravel()
        cov = np.array(cov, dtype=float)
        mean.setflags(write=False)
        cov.setflags(write=False)
        self.mean, self.cov, self.key_decimals = mean, cov, key_decimals
        self._key = (_round_key(mean, key_decimals), _round_key(cov, key_decimals))
        return self

    @property
    def key(self) -> Hashable:
        return self._key

    @property
    def dim(self) -> int:
        return int(self.mean.size)

    def sample(self, rng: np.random.Generator) -> np.ndarray:
        return rng.multivariate_normal(self.mean, self.cov)

    def update(self, z: Any, R: Any, H: Any = None) -> GaussianBelief:
        """Kalman measurement update with ``z = H x + v``, ``v ~ N(0, R)`` (filterpy).

        For ``H = I`` this is the product of two normals: eq. 2 of the paper
        when both :math:`P_1` and :math:`P_2` are normal.
        """
        post = self.update_batch(np.atleast_1d(np.asarray(z, float))[None, :], R, H)[0]
        return GaussianBelief(post.mean, post.cov, key_decimals=self.key_decimals)  # validated

    def update_batch(self, zs: Any, R: Any, H: Any = None) -> list[GaussianBelief]:
        r"""Kalman updates for many measurements ``zs`` (shape ``(n, m)``) with one noise ``R``.

        The gain and the posterior covariance do not depend on the measured
        value, so filterpy computes them once; each posterior mean is then
        :math:`\mu + K (z - H \mu)`.  Equal to calling :meth:`update` for each row.
        """
        from filterpy.kalman import update as kf_update

        zs = np.asarray(zs, float)
        if zs.ndim == 1:
            zs = zs[:, None]
        R = np.atleast_2d(np.asarray(R, float))
        H = np.eye(self.dim) if H is None else np.atleast_2d(np.asarray(H, float))
        x0, P = kf_update(self.mean.copy(), self.cov.copy(), zs[0], R, H)
        P = (P + P.T) / 2.0
        K = P @ H.T @ np.linalg.inv(R)  # the Kalman gain, K = P+ H^T R^-1
        # filterpy's mean for the first row; mu + K (z - H mu) = x0 + K (z - z0) for the others
        means = np.asarray(x0, float).ravel() + (zs - zs[0]) @ K.T
        return [GaussianBelief._trusted(m, P, self.key_decimals) for m in means]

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

    def fuse(self, other: GaussianBelief) -> GaussianBelief:
        """Product of two normals over the same vector (eq. 2 for normals)."""
        return self.update(other.mean, other.cov)

    def mahalanobis2(self, other: GaussianBelief) -> float:
        """Eq. 5 between this distribution and ``other``."""
        return mahalanobis2(self.mean, self.cov, other.mean, other.cov)

    def pdf(self, x: Any) -> Any:
        return stats.multivariate_normal(self.mean, self.cov).pdf(x)

    def __repr__(self) -> str:
        return f"GaussianBelief({self.mean.tolist()!r}, {self.cov.tolist()!r})"


# ---------------------------------------------------- GaussianMixtureBelief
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
    :meth:`fuse` integrates a second measurement, itself a mixture or a normal.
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
        tol: float = DEFAULT_TOL,
    ) -> None:
        w = _check_probabilities("weights", _as_array("weights", weights, ndim=1), tol)
        comps = tuple(components)
        if len(comps) != w.size:
            raise InvalidBelief(f"{len(comps)} components for {w.size} weights")
        if not all(isinstance(c, GaussianBelief) for c in comps):
            raise InvalidBelief("components must be GaussianBelief instances")
        if len({c.dim for c in comps}) != 1:
            raise InvalidBelief(f"components differ in dimension: {[c.dim for c in comps]}")
        if labels is None:
            labels = tuple(str(i) for i in range(w.size))
        labels = tuple(labels)
        if len(labels) != w.size:
            raise InvalidBelief(f"labels has {len(labels)} names for {w.size} components")
        self.weights = w
        self.components = comps
        self.labels = labels
        self._key = (_round_key(w, 9), tuple(c.key for c in comps), labels)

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

    def fuse(
        self, other: GaussianBelief | GaussianMixtureBelief, *, confidence: float = 0.99
    ) -> GaussianMixtureBelief:
        """Fuse a measurement, gating every component pair by eq. 5.

        Raises
        ------
        FusionError
            If no pair passes the gate.
        """
        if isinstance(other, GaussianBelief):
            other = GaussianMixtureBelief([1.0], [other])
        gate = chi2_gate(confidence, self.dim)
        weights, comps, labels = [], [], []
        for wi, ci, li in zip(self.weights, self.components, self.labels):
            for wj, cj, lj in zip(other.weights, other.components, other.labels):
                d2 = ci.mahalanobis2(cj)
                if d2 > gate:
                    continue
                s = ci.cov + cj.cov
                lik = float(stats.multivariate_normal(np.zeros(ci.dim), s).pdf(ci.mean - cj.mean))
                weights.append(wi * wj * lik)
                comps.append(ci.fuse(cj))
                labels.append(li if len(other.labels) == 1 else f"{li}*{lj}")
        total = float(np.sum(weights)) if weights else 0.0
        if total <= 0.0:
            raise FusionError(
                f"no component pair passes the Mahalanobis gate {gate:.4g} (confidence {confidence})"
            )
        return GaussianMixtureBelief(np.array(weights) / total, comps, labels)

    def __repr__(self) -> str:
        return (
            f"GaussianMixtureBelief({self.weights.tolist()!r}, {list(self.components)!r}, "
            f"labels={self.labels!r})"
        )
