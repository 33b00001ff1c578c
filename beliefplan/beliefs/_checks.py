"""Validation and canonical keys shared by the belief types (internal)."""

from __future__ import annotations

from typing import Any

import numpy as np

from ..errors import InvalidBelief

#: How far from one the probabilities of a belief, of a model's rows or of an action's outcomes may
#: sum (and how far below zero one may be) before they are refused: the one tolerance of the core,
#: :data:`beliefplan.beliefs.PROBABILITY_TOL`.
PROBABILITY_TOL = 1e-6


def as_array(name: str, value: Any, ndim: int | None = None) -> np.ndarray:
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


def check_probabilities(name: str, p: np.ndarray, tol: float) -> np.ndarray:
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


def check_covariance(name: str, cov: np.ndarray, dim: int) -> np.ndarray:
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


def check_labels(labels: Any, n: int, what: str) -> tuple[str, ...]:
    """``labels`` as a tuple of ``n`` names (``"0"``, ``"1"``, ... when ``None``)."""
    out = tuple(str(i) for i in range(n)) if labels is None else tuple(labels)
    if len(out) != n:
        raise InvalidBelief(f"labels has {len(out)} names for {n} {what}")
    return out


def round_key(arr: np.ndarray, decimals: int) -> tuple[float, ...]:
    # + 0.0 folds -0.0 into 0.0 so that equal values hash equally
    flat = np.asarray(arr, dtype=float).ravel()
    if flat.size <= 16:  # Python's round is faster on a few values; same result
        return tuple(round(v, decimals) + 0.0 for v in flat.tolist())
    return tuple((np.round(flat, decimals) + 0.0).tolist())


