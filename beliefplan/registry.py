"""The domain registry: ``register`` and ``make``, in the spirit of Gymnasium.

Domains register a factory under a name; ``make(name, **params)`` calls it and
returns the :class:`~beliefplan.Problem`.  Besides explicit :func:`register`
calls, factories are found through the entry-point group ``beliefplan.domains``
(the built-in domains of this distribution are declared there too, so the
core never imports them).  A broken plug-in is reported with a warning and
skipped; it never stops the registry from loading.
"""

from __future__ import annotations

import inspect
import re
import warnings
from collections.abc import Callable
from dataclasses import dataclass
from importlib import metadata
from typing import Any

from .errors import InvalidProblem, UnknownDomain
from .interfaces import Problem

__all__ = ["DomainSpec", "register", "make", "registry", "domain_names", "ENTRY_POINT_GROUP"]

ENTRY_POINT_GROUP = "beliefplan.domains"
_NAME = re.compile(r"^[a-z0-9][a-z0-9_.-]*$")


@dataclass(frozen=True)
class DomainSpec:
    """A registered domain: its name, factory and one-line description."""

    name: str
    factory: Callable[..., Problem]
    description: str = ""

    def parameters(self) -> dict[str, Any]:
        """The factory's keyword parameters and their defaults."""
        sig = inspect.signature(self.factory)
        return {
            k: (None if v.default is inspect.Parameter.empty else v.default)
            for k, v in sig.parameters.items()
            if v.kind in (v.KEYWORD_ONLY, v.POSITIONAL_OR_KEYWORD)
        }


_REGISTRY: dict[str, DomainSpec] = {}
_ENTRY_POINTS_LOADED = False


def _describe(factory: Callable[..., Any]) -> str:
    doc = inspect.getdoc(factory) or ""
    return doc.strip().splitlines()[0] if doc.strip() else ""


def register(
    name: str, factory: Callable[..., Problem], *, description: str | None = None, override: bool = False
) -> None:
    """Register ``factory`` under ``name``.

    Parameters
    ----------
    name : str
        Lower-case letters, digits, ``-``, ``_`` and ``.``.
    factory : callable
        Called with keyword parameters; returns a :class:`~beliefplan.Problem`.
    description : str, optional
        One line for ``beliefplan domains`` (default: the factory's docstring's first line).
    override : bool, optional
        Replace an existing registration silently (otherwise a warning is issued).
    """
    if not isinstance(name, str) or not _NAME.match(name):
        raise InvalidProblem(f"domain name must match {_NAME.pattern}, got {name!r}")
    if not callable(factory):
        raise InvalidProblem(f"factory for {name!r} must be callable, got {factory!r}")
    if name in _REGISTRY and not override and _REGISTRY[name].factory is not factory:
        warnings.warn(f"domain {name!r} registered again; the new factory replaces the old", stacklevel=2)
    _REGISTRY[name] = DomainSpec(name, factory, description or _describe(factory))


def _load_entry_points() -> None:
    global _ENTRY_POINTS_LOADED
    if _ENTRY_POINTS_LOADED:
        return
    _ENTRY_POINTS_LOADED = True
    for ep in metadata.entry_points(group=ENTRY_POINT_GROUP):
        if ep.name in _REGISTRY:
            continue
        try:
            factory = ep.load()
            register(ep.name, factory)
        except Exception as exc:  # a broken plug-in must not break the registry
            warnings.warn(f"could not load domain plug-in {ep.name!r} ({ep.value}): {exc}", stacklevel=2)


def registry() -> dict[str, DomainSpec]:
    """All registered domains by name (loading entry points on first use)."""
    _load_entry_points()
    return dict(sorted(_REGISTRY.items()))


def domain_names() -> list[str]:
    """Sorted names of the registered domains."""
    return list(registry())


def make(name: str, **params: Any) -> Problem:
    """Build the registered domain ``name`` with keyword ``params``.

    Raises
    ------
    UnknownDomain
        If ``name`` is not registered (the message lists the registered names).
    InvalidProblem
        If a parameter is not one the factory takes.

    Examples
    --------
    >>> import beliefplan
    >>> beliefplan.make("tiger-reset").discount
    0.95
    """
    reg = registry()
    spec = reg.get(name)
    if spec is None:
        raise UnknownDomain(f"unknown domain {name!r}; registered: {', '.join(reg) or '(none)'}")
    sig = inspect.signature(spec.factory)
    takes_any = any(p.kind is p.VAR_KEYWORD for p in sig.parameters.values())
    if not takes_any:
        unknown = [k for k in params if k not in sig.parameters]
        if unknown:
            raise InvalidProblem(
                f"domain {name!r} has no parameter {unknown[0]!r}; "
                f"parameters: {', '.join(spec.parameters()) or '(none)'}"
            )
    missing = [
        k
        for k, p in sig.parameters.items()
        if p.default is p.empty and p.kind in (p.KEYWORD_ONLY, p.POSITIONAL_OR_KEYWORD) and k not in params
    ]
    if missing:
        raise InvalidProblem(
            f"domain {name!r} needs the parameter {missing[0]!r} (e.g. --param {missing[0]}=...)"
        )
    return spec.factory(**params)
