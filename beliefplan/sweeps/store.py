"""The rows of a sweep: one per situation, stored as they finish, read back as the same dicts.

A sweep plans one problem per *situation* (a choice of domain parameters) and
stores one row per situation.  A sweep's folder ``SWEEP`` holds

* ``SWEEP/sweep.json``: what was swept (domain, scenario, horizon, the
  parameter specs, the number of situations), written atomically at the start;
* ``SWEEP/rows.jsonl``: the rows as JSON Lines, each appended, flushed and
  fsynced as it arrives, so that an interrupted sweep loses no finished row
  (a line cut short by a kill is dropped, and the file repaired, on resume);
* ``SWEEP/rows.parquet``: every row at the end, written atomically, with the
  parameters as columns ``param.<name>`` and the plan as a JSON string.

A row is a dict with exactly the keys :data:`ROW_FIELDS`:

``id`` : str
    :func:`situation_id`, the SHA-1 of the canonical JSON of domain, scenario,
    horizon and parameters: the key by which a rerun skips finished rows.
``params`` : dict
    The situation's parameters by name, as passed to :func:`beliefplan.make`.
``status`` : ``"ok"`` or ``"error"``
``error`` : str or None
    ``"<Type>: <message>"`` (the first line of the message) when building or
    planning raised, or when the worker running it died.
``expected_cost`` : float or None
    The plan's expected cost (eq. 3); ``inf``/``-inf`` as floats.
``first_action`` : str or None
    The name of the action (or the final decision) to take first.
``pattern`` : str or None
    :func:`beliefplan.sweeps.patterns.pattern` of the plan.
``seconds`` : float
    Wall-clock time of the situation: building the problem and planning.
``nodes`` : int or None
    ``plan.stats.nodes_expanded``.
``plan`` : dict or None
    ``plan.compress().to_dict()`` (its ``stats.seconds`` varies from run to run).

A row of an error has ``None`` in every field from ``expected_cost`` to
``plan`` except ``seconds``.

>>> row = error_row("a" * 40, {"accuracy": 2}, ValueError("accuracy must be <= 1"), seconds=0.1)
>>> [k for k in ROW_FIELDS if row[k] is not None]
['id', 'params', 'status', 'error', 'seconds']
>>> row["error"]
'ValueError: accuracy must be <= 1'
"""

from __future__ import annotations

import hashlib
import json
import math
import os
from collections.abc import Iterable, Mapping
from typing import IO, Any

from ..errors import ParseError
from ..jsonsafe import dumps, jsonable

__all__ = [
    "ROW_FIELDS",
    "ROWS_FILE",
    "PARQUET_FILE",
    "SPEC_FILE",
    "situation_id",
    "error_row",
    "append_row",
    "normalize_row",
    "check_row",
    "load_jsonl",
    "read_rows",
    "write_parquet",
]

#: The keys of a row, in this order (see the module docstring).
ROW_FIELDS = ("id", "params", "status", "error", "expected_cost", "first_action", "pattern",
              "seconds", "nodes", "plan")

#: File names inside a sweep's folder.
ROWS_FILE = "rows.jsonl"
PARQUET_FILE = "rows.parquet"
SPEC_FILE = "sweep.json"

#: Prefix of the parameter columns in ``rows.parquet``.
PARAM_PREFIX = "param."
#: Field metadata of a parameter column holding JSON text (mixed types, or missing in some rows).
_JSON_KEY = b"beliefplan.json"

_NUMBER_FIELDS = ("expected_cost",)


def situation_id(domain: str, params: Mapping[str, Any], *, scenario: str | None = None,
                 horizon: int | None = None) -> str:
    """The stable id of a situation: SHA-1 of the canonical JSON of domain, scenario, horizon and params.

    Canonical: keys sorted, no spaces, numbers as :mod:`json` writes them
    (so ``1`` and ``1.0`` are different situations, as they are to ``make``).

    Examples
    --------
    >>> a = situation_id("tiger", {"accuracy": 0.9, "listen_cost": 1})
    >>> a == situation_id("tiger", {"listen_cost": 1, "accuracy": 0.9}), len(a)
    (True, 40)
    >>> a == situation_id("tiger", {"accuracy": 0.9, "listen_cost": 1}, horizon=3)
    False
    """
    key = {"domain": domain, "scenario": scenario, "horizon": horizon, "params": dict(params)}
    text = dumps(key, sort_keys=True, separators=(",", ":"))
    return hashlib.sha1(text.encode("utf-8")).hexdigest()


def error_row(id: str, params: Mapping[str, Any], exc: BaseException, *,
              seconds: float = 0.0) -> dict[str, Any]:
    """The row of a situation whose building or planning raised ``exc`` (or whose worker died)."""
    lines = str(exc).strip().splitlines()
    message = f"{type(exc).__name__}: {lines[0]}" if lines else type(exc).__name__
    return {"id": id, "params": dict(params), "status": "error", "error": message, "expected_cost": None,
            "first_action": None, "pattern": None, "seconds": float(seconds), "nodes": None, "plan": None}


def append_row(f: IO[str], row: Mapping[str, Any]) -> None:
    """Write ``row`` as one strict JSON line to the open file ``f``, then flush and fsync it."""
    f.write(dumps(row) + "\n")
    f.flush()
    os.fsync(f.fileno())


def _number(v: Any) -> Any:
    """``"inf"``/``"-inf"`` (the JSON convention of :mod:`beliefplan.jsonsafe`) back as floats."""
    if isinstance(v, str) and v in ("inf", "-inf"):
        return float(v)
    return v


def normalize_row(row: Mapping[str, Any]) -> dict[str, Any]:
    """``row`` with the keys :data:`ROW_FIELDS` in order, and an infinite ``expected_cost`` as a float."""
    out = {k: row.get(k) for k in ROW_FIELDS}
    out["params"] = dict(out["params"] or {})
    for k in _NUMBER_FIELDS:
        out[k] = _number(out[k])
    return out


def _is_real(v: Any, *, infinite: bool = False) -> bool:
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        return infinite and v in ("inf", "-inf")
    return math.isfinite(v) or (infinite and not math.isnan(v))


def _row_problem(row: Mapping[str, Any]) -> str | None:
    """What is wrong with a row read from a file (a field and what it must be), or ``None``."""
    missing = [k for k in ROW_FIELDS if k not in row]
    if missing:
        return f"no field {missing[0]!r}; a row has the fields {', '.join(ROW_FIELDS)}"
    checks = [
        ("id", isinstance(row["id"], str) and len(row["id"]) == 40
         and all(c in "0123456789abcdef" for c in row["id"]), "a SHA-1 of 40 hex digits"),
        ("params", isinstance(row["params"], dict), "an object of parameters"),
        ("status", row["status"] in ("ok", "error"), '"ok" or "error"'),
        ("error", row["error"] is None or isinstance(row["error"], str), "a string or null"),
        ("expected_cost", row["expected_cost"] is None or _is_real(row["expected_cost"], infinite=True),
         "a number or null"),
        ("first_action", row["first_action"] is None or isinstance(row["first_action"], str),
         "a string or null"),
        ("pattern", row["pattern"] is None or isinstance(row["pattern"], str), "a string or null"),
        ("seconds", _is_real(row["seconds"]) and row["seconds"] >= 0, "a number >= 0"),
        ("nodes", row["nodes"] is None or (type(row["nodes"]) is int and row["nodes"] >= 0),
         "a whole number >= 0 or null"),
        ("plan", row["plan"] is None or isinstance(row["plan"], dict), "an object or null"),
    ]
    for name, ok, expected in checks:
        if not ok:
            return f"field {name!r} must be {expected}, got {row[name]!r:.60}"
    if row["status"] == "ok":
        for name in ("expected_cost", "pattern", "plan"):
            if row[name] is None:
                return f"a row of status \"ok\" needs its field {name!r}, got null"
    elif not isinstance(row["error"], str):
        return "a row of status \"error\" needs its field 'error' (a string), got null"
    return None


def check_row(row: Any, *, path: str | None = None, line: int | None = None) -> dict[str, Any]:
    """``row`` (read from a file) normalized, after checking each field's type (:data:`ROW_FIELDS`).

    Raises
    ------
    ParseError
        Naming the file, the line and the field, for a row that parses but is not a sweep's row.
    """
    problem = "not a JSON object" if not isinstance(row, dict) else _row_problem(row)
    if problem is not None:
        raise ParseError(f"not a row of a sweep: {problem}", line=line, path=path)
    return normalize_row(row)


def load_jsonl(path: str | os.PathLike[str], *, repair: bool = False) -> list[dict[str, Any]]:
    """The rows of a ``rows.jsonl`` file, in file order; ``[]`` if there is none.

    A last line without its newline, or that does not parse, is what a kill
    mid-write leaves: it is dropped, and with ``repair=True`` cut from the file
    so that appending goes on after the last whole row.

    Raises
    ------
    ParseError
        For a line before the last that is not a JSON object (``FILE:LINE:``).
    """
    from ..files import read_input_bytes

    path = os.fspath(path)
    if not os.path.lexists(path):
        return []
    data = read_input_bytes(path, what="sweep rows")  # a regular file: not a device, not a pipe
    rows: list[dict[str, Any]] = []
    good = 0  # bytes of whole rows
    lines = data.split(b"\n")
    for i, raw in enumerate(lines):
        last = i == len(lines) - 1  # after the final newline: b"" when the file ends whole
        if last and not raw:
            break
        try:
            row = json.loads(raw.decode("utf-8"))
            if not isinstance(row, dict) or "id" not in row:
                raise ValueError("not a row")
        except ValueError as exc:
            if last:
                break  # the cut-off last row
            raise ParseError(f"not a row of a sweep ({exc})", line=i + 1, path=path) from None
        if last:
            break  # parsed, but its newline was never written: rewrite it whole
        rows.append(row)
        good += len(raw) + 1
    if repair and good < len(data):
        with open(path, "r+b") as f:
            f.truncate(good)
            f.flush()
            os.fsync(f.fileno())
    return rows


def read_rows(path: str | os.PathLike[str]) -> list[dict[str, Any]]:
    """The rows of a sweep, from its folder (``rows.jsonl``), a ``.jsonl`` or a ``.parquet`` file.

    Every row has the keys :data:`ROW_FIELDS` with the types described in the
    module docstring; an infinite ``expected_cost`` is a float.  Rows are in
    the order of the file: ``rows.jsonl`` in the order they finished,
    ``rows.parquet`` in the order of the sweep's situations.

    Raises
    ------
    ParseError
        For a file that is not a sweep's rows.
    FileNotFoundError
        If there is no such file.
    """
    path = os.fspath(path)
    if os.path.isdir(path):
        path = os.path.join(path, ROWS_FILE)
        if not os.path.exists(path):
            raise FileNotFoundError(f"no {ROWS_FILE} in the sweep folder {os.path.dirname(path)!r}")
    if not os.path.exists(path):
        raise FileNotFoundError(f"no such file: {path!r}")
    if path.lower().endswith(".parquet"):
        return _read_parquet(path)
    return [check_row(r, path=path, line=i + 1) for i, r in enumerate(load_jsonl(path))]


# ------------------------------------------------------------------ parquet
def _param_column(values: list[Any], present: list[bool]) -> tuple[Any, bool]:
    """The pyarrow array of one parameter, and whether it holds JSON text.

    A parameter given in every row with values of one type (bool, int, float,
    str) is a column of that type; otherwise each value is its JSON (a row
    without the parameter holds null), so that reading gives back the exact values.
    """
    import pyarrow as pa

    kinds = {type(v) for v in values}
    if all(present) and len(kinds) == 1 and kinds <= {bool, int, float, str}:
        kind = kinds.pop()
        typ = {bool: pa.bool_(), int: pa.int64(), float: pa.float64(), str: pa.string()}[kind]
        try:
            return pa.array(values, type=typ), False
        except (OverflowError, pa.ArrowInvalid):  # an int beyond int64
            pass
    return pa.array([dumps(v) if p else None for v, p in zip(values, present)], type=pa.string()), True


def write_parquet(path: str | os.PathLike[str], rows: Iterable[Mapping[str, Any]]) -> None:
    """Write ``rows`` to ``path`` as Parquet, atomically (:func:`beliefplan.plotting.write_atomically`).

    Columns: ``id``, ``status``, ``error``, ``expected_cost``, ``first_action``,
    ``pattern``, ``seconds``, ``nodes``, ``plan`` (JSON text), then
    ``param.<name>`` for every parameter (in order of first appearance).
    """
    import pyarrow as pa
    import pyarrow.parquet as pq

    from ..plotting import write_atomically

    rows = [normalize_row(r) for r in rows]
    names: dict[str, None] = {}
    for r in rows:
        names.update(dict.fromkeys(r["params"]))
    fields = []
    arrays = []

    def add(name: str, array: Any, metadata: dict[bytes, bytes] | None = None) -> None:
        fields.append(pa.field(name, array.type, metadata=metadata))
        arrays.append(array)

    add("id", pa.array([r["id"] for r in rows], type=pa.string()))
    add("status", pa.array([r["status"] for r in rows], type=pa.string()))
    add("error", pa.array([r["error"] for r in rows], type=pa.string()))
    add("expected_cost", pa.array([None if r["expected_cost"] is None else float(r["expected_cost"])
                                   for r in rows], type=pa.float64()))
    add("first_action", pa.array([r["first_action"] for r in rows], type=pa.string()))
    add("pattern", pa.array([r["pattern"] for r in rows], type=pa.string()))
    add("seconds", pa.array([float(r["seconds"]) for r in rows], type=pa.float64()))
    add("nodes", pa.array([r["nodes"] for r in rows], type=pa.int64()))
    add("plan", pa.array([None if r["plan"] is None else dumps(r["plan"]) for r in rows], type=pa.string()))
    for name in names:
        present = [name in r["params"] for r in rows]
        values = [jsonable(r["params"].get(name)) for r in rows]
        array, is_json = _param_column(values, present)
        add(PARAM_PREFIX + name, array, {_JSON_KEY: b"1"} if is_json else None)
    table = pa.Table.from_arrays(arrays, schema=pa.schema(fields))
    write_atomically(path, lambda tmp: pq.write_table(table, tmp))


def _read_parquet(path: str) -> list[dict[str, Any]]:
    import pyarrow as pa
    import pyarrow.parquet as pq

    from ..files import check_input_file

    check_input_file(path, what="Parquet rows")
    try:
        table = pq.read_table(path)
    except (pa.ArrowInvalid, OSError) as exc:
        raise ParseError(f"not a Parquet file of sweep rows ({exc})", path=path) from None
    missing = [k for k in ROW_FIELDS if k != "params" and k not in table.column_names]
    if missing:
        raise ParseError(f"not a sweep's rows: no column {missing[0]!r}", path=path)
    cols = {name: table.column(name).to_pylist() for name in table.column_names}
    params = [(f.name[len(PARAM_PREFIX):], f.name, bool(f.metadata and f.metadata.get(_JSON_KEY)))
              for f in table.schema if f.name.startswith(PARAM_PREFIX)]
    rows = []
    for i in range(table.num_rows):
        row: dict[str, Any] = {k: cols[k][i] for k in ROW_FIELDS if k != "params"}
        p: dict[str, Any] = {}
        for name, column, is_json in params:
            v = cols[column][i]
            if is_json:
                if v is not None:
                    p[name] = json.loads(v)
            else:
                p[name] = v
        row["params"] = p
        if row["plan"] is not None:
            row["plan"] = json.loads(row["plan"])
        e = row["expected_cost"]
        if e is not None and math.isnan(e):
            row["expected_cost"] = None
        rows.append(normalize_row(row))
    return rows
