"""A module bound to a name now and imported on first use (start-up time).

``import beliefplan`` must stay cheap: :mod:`scipy.stats` alone costs about a
second of CPU to import, and most programs (``beliefplan domains``, a
``.pomdp`` file) never touch it.  Code that refers to such a module through a
module-level name can bind :func:`deferred_module` instead of importing it.
"""

from __future__ import annotations

import importlib
from types import ModuleType
from typing import Any

__all__ = ["deferred_module"]


class _DeferredModule:
    """Stands for the module ``name`` and imports it at the first attribute access."""

    __slots__ = ("_name", "_module")

    def __init__(self, name: str) -> None:
        self._name = name
        self._module: ModuleType | None = None

    def __getattr__(self, attr: str) -> Any:
        if attr in _DeferredModule.__slots__:  # not yet set (e.g. during copying)
            raise AttributeError(attr)
        module = self._module
        if module is None:
            module = self._module = importlib.import_module(self._name)
        return getattr(module, attr)

    def __repr__(self) -> str:
        state = "imported" if self._module is not None else "not imported yet"
        return f"<deferred module {self._name!r} ({state})>"


def deferred_module(name: str) -> Any:
    """Return a stand-in for the module ``name`` that imports it when an attribute is first read.

    Parameters
    ----------
    name : str
        The module's full dotted name, e.g. ``"scipy.stats"``.

    Returns
    -------
    object
        Attribute reads are forwarded to the module (imported then, once);
        until then ``name`` is not in :data:`sys.modules`.

    Examples
    --------
    >>> json = deferred_module("json")
    >>> json.dumps([1, 2])
    '[1, 2]'
    """
    return _DeferredModule(name)
