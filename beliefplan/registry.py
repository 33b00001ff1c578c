"""The domain registry: ``register`` and ``make``, in the spirit of Gymnasium.

Domains register a factory under a name; ``make(name, **params)`` calls it and
returns the :class:`~beliefplan.Problem`.  Besides explicit :func:`register`
calls, factories are found through the entry-point group ``beliefplan.domains``
(the built-in domains of this distribution are declared there too, so the
core never imports them).

An entry point is imported only when its domain is used (:func:`make`,
:meth:`DomainSpec.parameters`, :attr:`DomainSpec.factory`): listing the
domains reads each factory's one-line description from its module's source
without running it, so ``beliefplan domains`` does not pay for the imports of
every domain (OpenCV, SciPy's statistics, ...).  A plug-in whose description
cannot be read that way is imported to list it; one that fails to import is
then reported with a warning and skipped, and :func:`make` names it with the
error.
"""

from __future__ import annotations

import ast
import importlib.util
import inspect
import re
import warnings
from collections.abc import Callable
from typing import TYPE_CHECKING, Any

from .errors import InvalidProblem, UnknownDomain
from .interfaces import Problem

if TYPE_CHECKING:  # importlib.metadata is imported when the entry points are first read
    from importlib.metadata import EntryPoint

__all__ = ["DomainSpec", "register", "make", "registry", "domain_names", "ENTRY_POINT_GROUP"]

ENTRY_POINT_GROUP = "beliefplan.domains"
_NAME = re.compile(r"^[a-z0-9][a-z0-9_.-]*$")


class DomainSpec:
    """A registered domain: its name, factory and one-line description.

    Parameters
    ----------
    name : str
        The registered name.
    factory : callable, optional
        Called with keyword parameters; returns a :class:`~beliefplan.Problem`.
        Omitted for a domain from an entry point, which is loaded at the first
        access of :attr:`factory`.
    description : str, optional
        One line for ``beliefplan domains``.
    entry_point : importlib.metadata.EntryPoint, optional
        Where to load the factory from when ``factory`` is omitted.
    """

    __slots__ = ("name", "description", "_factory", "_entry_point")

    def takes_any_keyword(self) -> bool:
        """Whether the factory takes ``**kwargs`` and declares no parameters (see :meth:`parameters`)."""
        if callable(getattr(self.factory, "parameters", None)):
            return False
        sig = inspect.signature(self.factory)
        return any(p.kind is p.VAR_KEYWORD for p in sig.parameters.values())

    def __init__(
        self,
        name: str,
        factory: Callable[..., Problem] | None = None,
        description: str = "",
        *,
        entry_point: EntryPoint | None = None,
    ) -> None:
        if factory is None and entry_point is None:
            raise InvalidProblem(f"domain {name!r} needs a factory or an entry point to load it from")
        self.name = name
        self.description = description
        self._factory = factory
        self._entry_point = entry_point

    @property
    def factory(self) -> Callable[..., Problem]:
        """The factory, imported from the entry point on first access.

        Raises
        ------
        InvalidProblem
            If the entry point cannot be imported or does not name a callable.
        """
        if self._factory is None:
            ep = self._entry_point
            assert ep is not None
            try:
                factory = ep.load()
            except Exception as exc:
                raise InvalidProblem(
                    f"domain {self.name!r} could not be loaded from {ep.value!r}: "
                    f"{type(exc).__name__}: {exc}"
                ) from exc
            if not callable(factory):
                raise InvalidProblem(
                    f"domain {self.name!r}: entry point {ep.value!r} is not callable, got {factory!r}"
                )
            self._factory = factory
        return self._factory

    @property
    def loaded(self) -> bool:
        """Whether the factory has been imported (always, for :func:`register`-ed domains)."""
        return self._factory is not None

    def parameters(self) -> dict[str, Any]:
        """The factory's keyword parameters and their defaults (imports an entry point's factory).

        A factory that takes ``**kwargs`` may declare its real parameters with
        an attribute ``parameters``, a callable returning them as a mapping
        of names to defaults (the two-box factory takes the fields of its
        scenario so); they are returned then.
        """
        declared = getattr(self.factory, "parameters", None)
        if callable(declared):
            return dict(declared())
        sig = inspect.signature(self.factory)
        return {
            k: (None if v.default is inspect.Parameter.empty else v.default)
            for k, v in sig.parameters.items()
            if v.kind in (v.KEYWORD_ONLY, v.POSITIONAL_OR_KEYWORD)
        }

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, DomainSpec):
            return NotImplemented
        same_source = (
            self._factory is other._factory
            if self._factory is not None and other._factory is not None
            else self._entry_point == other._entry_point
        )
        return self.name == other.name and self.description == other.description and same_source

    def __hash__(self) -> int:
        return hash((self.name, self.description))

    def __repr__(self) -> str:
        source = repr(self._factory) if self._factory is not None else f"entry point {self._entry_point!r}"
        return f"DomainSpec(name={self.name!r}, factory={source}, description={self.description!r})"


_REGISTRY: dict[str, DomainSpec] = {}
_ENTRY_POINTS_LOADED = False


def _first_line(doc: str | None) -> str:
    return doc.strip().splitlines()[0] if doc and doc.strip() else ""


def _describe(factory: Callable[..., Any]) -> str:
    return _first_line(inspect.getdoc(factory))


def _loaded_or_none(spec: DomainSpec) -> Callable[..., Problem] | None:
    """The spec's factory (importing it if need be), or ``None`` when it cannot be imported."""
    try:
        return spec.factory
    except InvalidProblem:
        return None


def _describe_from_source(module: str, attr: str | None) -> str | None:
    """First docstring line of ``module.attr`` read from the source without importing it.

    ``None`` when the source cannot be found or parsed, or does not define
    ``attr`` as a top-level function or class (a re-export, an assignment,
    ``Class.method``, ...): the caller then imports the entry point instead.
    """
    if not attr or "." in attr:
        return None
    try:
        spec = importlib.util.find_spec(module)  # imports the parent packages only
    except (ImportError, ValueError):
        return None
    if spec is None or not spec.origin or not spec.origin.endswith(".py"):
        return None
    try:
        with open(spec.origin, encoding="utf-8") as f:
            tree = ast.parse(f.read(), filename=spec.origin)
    except (OSError, SyntaxError, ValueError):
        return None
    for node in tree.body:
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)) and node.name == attr:
            return _first_line(ast.get_docstring(node))
    return None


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
    if name in _REGISTRY and not override and _loaded_or_none(_REGISTRY[name]) is not factory:
        warnings.warn(f"domain {name!r} registered again; the new factory replaces the old", stacklevel=2)
    _REGISTRY[name] = DomainSpec(name, factory, description or _describe(factory))


def _load_entry_points() -> None:
    """Register every entry point of the group, lazily (see the module docstring)."""
    global _ENTRY_POINTS_LOADED
    if _ENTRY_POINTS_LOADED:
        return
    _ENTRY_POINTS_LOADED = True
    from importlib import metadata

    for ep in metadata.entry_points(group=ENTRY_POINT_GROUP):
        if ep.name in _REGISTRY:
            continue
        if not _NAME.match(ep.name):
            warnings.warn(
                f"domain plug-in {ep.name!r} ({ep.value}) skipped: its name must match {_NAME.pattern}",
                stacklevel=2,
            )
            continue
        description = _describe_from_source(ep.module, ep.attr)
        if description is not None:
            _REGISTRY[ep.name] = DomainSpec(ep.name, description=description, entry_point=ep)
            continue
        try:  # the description is only known after importing the plug-in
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
        If a parameter is not one the factory takes, or a plug-in domain cannot be imported.

    Examples
    --------
    >>> import beliefplan
    >>> beliefplan.make("tiger-reset").discount
    0.95
    """
    reg = registry()
    spec = reg.get(name) if isinstance(name, str) else None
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
