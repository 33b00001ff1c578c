"""Alpha-vector policies in APPL's policy XML, the files SARSOP's ``pomdpsol`` writes.

The format (APPL 0.96, ``policyx.xsd``)::

    <?xml version="1.0" encoding="ISO-8859-1"?>
    <Policy version="0.1" type="value" model="Tiger.pomdp" ...>
    <AlphaVector vectorLength="2" numObsValue="1" numVectors="5">
    <Vector action="1" obsValue="0">-81.5975 28.4025 </Vector>
    ...
    </AlphaVector> </Policy>

Each ``Vector`` is an alpha vector with its action's index; ``obsValue`` is
the value of the model's fully observed part it belongs to (mixed
observability, Ong et al. 2009), and ``vectorLength`` the number of hidden
states per observed value.  A flat model has one observed value (``0``) and
vectors over all states.  ``SparseVector`` elements (``<Entry>i v</Entry>``)
are read too.  :func:`write_policy` writes our vectors with 17 significant
digits, so that they read back to the bit; SARSOP's ``pomdpsim`` and
``pomdpeval`` run the file (``benchmarks/suite_pomdp_standard.py`` does).

Within an observed value, states are ordered as in the model's state list
(the order of :class:`~beliefplan.pomdp.factored.Factored`'s groups).
"""

from __future__ import annotations

import os
import xml.etree.ElementTree as ET
from typing import Any

import numpy as np

from ..errors import ParseError
from ..plotting import write_atomically

__all__ = ["write_policy", "read_policy_vectors", "MAX_POLICY_BYTES"]

#: Largest policy file :func:`read_policy_vectors` reads.
MAX_POLICY_BYTES = 2**30


def write_policy(
    path: str | os.PathLike[str], vectors: list[np.ndarray], actions: list[np.ndarray], *, model: str = ""
) -> None:
    """Write per-group vectors ``vectors[x]`` (shape ``(n, m_x)``) and actions as APPL policy XML."""
    n = {V.shape[0] for V in vectors if V.shape[1]}
    length = n.pop() if len(n) == 1 else (vectors[0].shape[0] if vectors else 0)
    total = sum(V.shape[1] for V in vectors)
    model_attr = model.replace("&", "&amp;").replace('"', "&quot;").replace("<", "&lt;")

    def write(tmp: str) -> None:
        with open(tmp, "w", encoding="ISO-8859-1") as fh:
            fh.write('<?xml version="1.0" encoding="ISO-8859-1"?>\n')
            fh.write(
                f'<Policy version="0.1" type="value" model="{model_attr}" '
                'xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" '
                'xsi:noNamespaceSchemaLocation="policyx.xsd">\n'
            )
            fh.write(
                f'<AlphaVector vectorLength="{length}" numObsValue="{len(vectors)}" numVectors="{total}">\n'
            )
            for x, (V, act) in enumerate(zip(vectors, actions)):
                for j in range(V.shape[1]):
                    text = " ".join(f"{v:.17g}" for v in V[:, j])
                    fh.write(f'<Vector action="{int(act[j])}" obsValue="{x}">{text} </Vector>\n')
            fh.write("</AlphaVector> </Policy>\n")

    write_atomically(path, write)


def _int(el: ET.Element, name: str, where: str, path: str) -> int:
    raw = el.get(name)
    if raw is None:
        raise ParseError(f"{where} has no attribute {name!r}", path=path)
    try:
        return int(raw)
    except ValueError:
        raise ParseError(f"{where}: attribute {name}={raw!r} is not a whole number", path=path) from None


def read_policy_vectors(
    path: str | os.PathLike[str], *, n_actions: int | None = None, group_sizes: list[int] | None = None
) -> tuple[list[np.ndarray], list[np.ndarray]]:
    """Read an APPL policy file: per observed value, the vectors (columns) and their actions.

    Parameters
    ----------
    path : path-like
    n_actions : int, optional
        Refuse action indices outside ``0..n_actions-1``.
    group_sizes : list of int, optional
        The model's states per observed value: refuse a file made for another model.

    Raises
    ------
    ParseError
        In one line naming the file and the element: not XML (with its line),
        no ``AlphaVector``, a vector of the wrong length, a number that does
        not parse or is not finite, an action or observed value out of range.
    """
    p = os.fspath(path)
    root = _policy_root(p)
    if root.tag != "Policy":
        raise ParseError(f"the root element is <{root.tag}>, expected <Policy>", path=p)
    av = root.find("AlphaVector")
    if av is None:
        raise ParseError("element <Policy> has no <AlphaVector>", path=p)
    length = _int(av, "vectorLength", "element <AlphaVector>", p)
    n_obs = _int(av, "numObsValue", "element <AlphaVector>", p)
    if length < 1 or n_obs < 1:
        raise ParseError(
            f"element <AlphaVector>: vectorLength={length} and numObsValue={n_obs} must be >= 1", path=p
        )
    if group_sizes is not None:
        if len(group_sizes) != n_obs:
            raise ParseError(
                f"element <AlphaVector>: numObsValue={n_obs}, but the model has "
                f"{len(group_sizes)} observed values",
                path=p,
            )
    cols: list[list[np.ndarray]] = [[] for _ in range(n_obs)]
    acts: list[list[int]] = [[] for _ in range(n_obs)]
    for i, el in enumerate(av):
        where = f"element <{el.tag}> #{i + 1}"
        if el.tag not in ("Vector", "SparseVector"):
            raise ParseError(f"{where}: expected <Vector> or <SparseVector>", path=p)
        a = _int(el, "action", where, p)
        x = _int(el, "obsValue", where, p)
        if not 0 <= x < n_obs:
            raise ParseError(f"{where}: obsValue={x} outside 0..{n_obs - 1}", path=p)
        if a < 0 or (n_actions is not None and a >= n_actions):
            top = "" if n_actions is None else f" (the model has {n_actions} actions and decisions)"
            raise ParseError(f"{where}: action={a} out of range{top}", path=p)
        n = length if group_sizes is None else group_sizes[x]
        vec = _vector(el, n, where, p)
        if not np.all(np.isfinite(vec)):
            raise ParseError(f"{where}: values must be finite", path=p)
        cols[x].append(vec)
        acts[x].append(a)
    if not any(acts):
        raise ParseError("element <AlphaVector> holds no vectors", path=p)
    sizes = group_sizes or [length] * n_obs
    vectors = [np.column_stack(c) if c else np.zeros((sizes[x], 0)) for x, c in enumerate(cols)]
    actions = [np.array(a, dtype=np.int64) for a in acts]
    return vectors, actions


def _policy_root(p: str) -> Any:
    """The root element of the policy file ``p``, or a :class:`ParseError` naming the file."""
    try:
        if os.path.isdir(p):
            raise ParseError("is a folder, not a policy file", path=p)
        size = os.path.getsize(p)
        if size > MAX_POLICY_BYTES:
            raise ParseError(f"the policy file is {size} bytes; at most {MAX_POLICY_BYTES} are read", path=p)
        root = ET.parse(p).getroot()
    except ET.ParseError as exc:
        line = exc.position[0] if getattr(exc, "position", None) else None
        raise ParseError(
            f"not well-formed policy XML ({exc.msg if hasattr(exc, 'msg') else exc})", path=p, line=line
        ) from None
    except OSError as exc:
        raise ParseError(f"cannot read the policy: {exc.strerror or exc}", path=p) from None
    return root


def _vector(el: Any, n: int, where: str, p: str) -> np.ndarray:
    """The ``n`` values of a ``<Vector>`` or ``<SparseVector>`` element."""
    try:
        if el.tag == "Vector":
            vec = np.array((el.text or "").split(), dtype=float)
            if vec.shape[0] != n:
                raise ParseError(f"{where}: {vec.shape[0]} numbers, expected {n}", path=p)
            return vec
        vec = np.zeros(n)
        for e in el.findall("Entry"):
            k, v = (e.text or "").split()
            if not 0 <= int(k) < n:
                raise ParseError(f"{where}: <Entry> index {k} outside 0..{n - 1}", path=p)
            vec[int(k)] = float(v)
        return vec
    except ParseError:
        raise
    except ValueError:  # a number that does not parse
        raise ParseError(f"{where}: a value is not a number", path=p) from None


def policy_model_name(path: str | os.PathLike[str]) -> Any:
    """The ``model`` attribute of a policy file's root (``None`` if absent or unreadable)."""
    try:
        for _, el in ET.iterparse(os.fspath(path), events=("start",)):
            return el.get("model")
    except (ET.ParseError, OSError):
        return None
    return None
