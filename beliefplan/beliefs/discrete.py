"""DiscreteBelief: a probability vector over finitely many hypotheses (eq. 1 of the paper)."""

from __future__ import annotations

from collections.abc import Hashable, Sequence
from typing import Any

import numpy as np

from ..errors import FusionError, InvalidBelief
from ..interfaces import Belief
from ._checks import PROBABILITY_TOL, as_array, check_labels, check_probabilities, round_key

__all__ = ["DiscreteBelief"]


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
        tol: float = PROBABILITY_TOL,
        key_decimals: int = 10,
    ) -> None:
        p = check_probabilities("probs", as_array("probs", probs, ndim=1), tol)
        self.probs = p
        self.labels = check_labels(labels, p.size, "probabilities")
        self.key_decimals = key_decimals

    @classmethod
    def _trusted(cls, probs: np.ndarray, labels: tuple[str, ...], key_decimals: int) -> DiscreteBelief:
        """A belief from a vector that the core computed itself, without validation.

        For the planner's posteriors (:mod:`beliefplan.pomdp.search`):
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
            k = (self.labels, round_key(self.probs, self.key_decimals))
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
        lik = as_array("likelihood", likelihood, ndim=1)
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
            probs / probs.sum(), self.labels, tol=PROBABILITY_TOL, key_decimals=self.key_decimals
        )

    def __repr__(self) -> str:
        return f"DiscreteBelief({self.probs.tolist()!r}, labels={self.labels!r})"
