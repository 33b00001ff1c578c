"""Planning many situations, serially or on a :mod:`dask.distributed` cluster.

:func:`plan_situation` is the task: it builds one problem from its own
parameters (``beliefplan.make(domain, **params)``; the two-box domain renders
and matches its own stereo pair) and plans it, and returns the row of
:mod:`beliefplan.sweeps.store`.  It never raises for a problem that cannot be
built or planned: the error is the row's.

:func:`sweep` plans every situation of a :class:`~.grid.SweepSpec` that its
folder does not hold yet, and stores each row as it finishes:

* ``workers=0`` plans in this process, one situation after the other;
* ``workers=N`` (default: every core) starts a ``LocalCluster`` of ``N``
  processes with one thread each and no dashboard, and closes it at the end;
* ``scheduler=ADDRESS`` sends the tasks to a running cluster.

All three give the same rows (but ``seconds``, and the plan's own
``stats.seconds``).  Rows are appended to ``rows.jsonl`` in the order they
finish; an interrupted sweep (Ctrl-C, SIGTERM, a dead worker) keeps every row
that finished, and rerunning the same sweep plans only the rest.  A worker
that dies while planning a situation (after the scheduler's retries,
``distributed.scheduler.allowed-failures``) gives that situation an error row.
"""

from __future__ import annotations

import json
import logging
import math
import os
import re
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

from .. import progress
from ..errors import InvalidProblem, ParseError
from ..jsonsafe import dumps
from .grid import SweepSpec
from .store import (
    PARQUET_FILE,
    ROWS_FILE,
    SPEC_FILE,
    append_row,
    check_row,
    error_row,
    load_jsonl,
    normalize_row,
    situation_id,
    write_parquet,
)

__all__ = ["plan_situation", "sweep", "SweepResult", "PROGRESS_FRACTION", "max_workers", "check_workers",
           "parse_scheduler", "check_scheduler", "CONNECT_TIMEOUT", "WORKERS_PER_CORE", "MAX_WORKERS"]

#: A progress line each time this fraction of the situations more is done (and one at the end).
PROGRESS_FRACTION = 0.02
#: Local worker processes per core at most (each holds a Python and its imports; docs/limits.md) ...
WORKERS_PER_CORE = 4
#: ... and at most this many in all, whatever the machine.
MAX_WORKERS = 256
#: Seconds to wait for a ``--scheduler`` to answer before the sweep is refused.
CONNECT_TIMEOUT = 5.0
#: The address schemes of ``dask.distributed`` a ``--scheduler`` may name.
SCHEMES = ("tcp", "tls", "ws", "wss", "ucx")
_ADDRESS = re.compile(r"(?:(?P<scheme>[A-Za-z][A-Za-z0-9+.-]*)://)?"
                      r"(?P<host>\[[0-9A-Fa-f:.]+\]|[A-Za-z0-9](?:[A-Za-z0-9._-]*[A-Za-z0-9])?)"
                      r":(?P<port>[0-9]+)")


def max_workers() -> int:
    """The most local worker processes a sweep starts: :data:`WORKERS_PER_CORE` per core, at most
    :data:`MAX_WORKERS` (8 on a machine of 2 cores)."""
    return min(MAX_WORKERS, WORKERS_PER_CORE * _cores())


def check_workers(workers: Any) -> int:
    """``workers`` if it is a whole number in ``[0, max_workers()]``, else :class:`InvalidProblem`."""
    if isinstance(workers, bool) or not isinstance(workers, int) or not 0 <= workers <= max_workers():
        raise InvalidProblem(f"--workers must be a whole number in [0, {max_workers()}] ({WORKERS_PER_CORE} "
                             f"per core, at most {MAX_WORKERS}), got {workers!r:.40}")
    return workers


def parse_scheduler(address: Any) -> tuple[str, str, int]:
    """``(scheme, host, port)`` of a scheduler's address ``[SCHEME://]HOST:PORT`` (scheme ``tcp`` by default).

    Raises
    ------
    InvalidProblem
        For anything else: no port, a port outside ``1..65535``, an unknown scheme, a malformed host.

    Examples
    --------
    >>> parse_scheduler("tcp://10.0.0.5:8786"), parse_scheduler("[::1]:8786")
    (('tcp', '10.0.0.5', 8786), ('tcp', '::1', 8786))
    """
    expected = "expected [tcp://]HOST:PORT with a port in 1..65535"
    m = _ADDRESS.fullmatch(address.strip()) if isinstance(address, str) else None
    if m is None:
        raise InvalidProblem(f"--scheduler {address!r:.80}: not a scheduler's address; {expected}")
    scheme = (m.group("scheme") or "tcp").lower()
    if scheme not in SCHEMES:
        raise InvalidProblem(f"--scheduler {address!r:.80}: unknown scheme {scheme!r}; expected one of "
                             f"{', '.join(SCHEMES)}")
    port = int(m.group("port"))
    if not 1 <= port <= 65535:
        raise InvalidProblem(f"--scheduler {address!r:.80}: port {m.group('port')} is outside 1..65535")
    return scheme, m.group("host").strip("[]"), port


def check_scheduler(address: str, *, timeout: float = CONNECT_TIMEOUT) -> str:
    """``address``, after checking its form (:func:`parse_scheduler`) and that something listens there.

    One TCP connection is tried with a ``timeout`` of a few seconds, so that a
    wrong address fails at once instead of after dask's own retries.

    Raises
    ------
    InvalidProblem
        For a malformed address; :class:`~beliefplan.errors.BeliefPlanError`
        when the host is unknown, refuses the connection or does not answer.
    """
    import socket

    from ..errors import BeliefPlanError

    scheme, host, port = parse_scheduler(address)
    try:
        with socket.create_connection((host, port), timeout=timeout):
            pass
    except OSError as exc:
        reason = (f"no answer within {timeout:g} s" if isinstance(exc, TimeoutError)
                  else exc.strerror or "unreachable")
        raise BeliefPlanError(f"--scheduler {address!r}: cannot connect to {host}:{port} "
                              f"({reason})") from None
    return address.strip()


def plan_situation(domain: str, params: Mapping[str, Any], *, scenario: str | None = None,
                   horizon: int | None = None) -> dict[str, Any]:
    """Build ``domain`` with ``params`` and plan it: one row of a sweep (:data:`~.store.ROW_FIELDS`).

    Parameters
    ----------
    domain : str
        A registered domain name.
    params : mapping
        Keyword parameters of :func:`beliefplan.make`.
    scenario : str, optional
        Passed to ``make`` as ``scenario=`` where given.
    horizon : int, optional
        Default: the problem's ``default_horizon`` (3 if it has none).

    Returns
    -------
    dict
        With ``status="ok"`` and the plan, or ``status="error"`` and
        ``error="<Type>: <message>"`` if building or planning raised an
        ``Exception`` (``KeyboardInterrupt`` is not caught).  ``seconds``
        covers both building and planning.

    Examples
    --------
    >>> row = plan_situation("tiger", {"accuracy": 0.85}, horizon=2)
    >>> row["status"], row["first_action"], row["pattern"]
    ('ok', 'listen', 'listen -> {hear-left: open-right; else: open-left}')
    >>> plan_situation("tiger", {"accuracy": 2})["error"]  # doctest: +ELLIPSIS
    'InvalidProblem: ...accuracy...'
    """
    from ..planner import plan
    from ..registry import make
    from .patterns import pattern

    params = dict(params)
    sid = situation_id(domain, params, scenario=scenario, horizon=horizon)
    start = time.perf_counter()
    try:
        kwargs = dict(params)
        if scenario is not None:
            kwargs["scenario"] = scenario
        problem = make(domain, **kwargs)
        h = horizon if horizon is not None else getattr(problem, "default_horizon", 3)
        result = plan(problem, horizon=h).compress()
        first = result.first_action
        row = {"id": sid, "params": params, "status": "ok", "error": None,
               "expected_cost": float(result.expected_cost),
               "first_action": None if first is None else first.name,
               "pattern": pattern(result), "seconds": 0.0, "nodes": int(result.stats.nodes_expanded),
               "plan": result.to_dict()}
    except Exception as exc:
        return error_row(sid, params, exc, seconds=time.perf_counter() - start)
    row["seconds"] = time.perf_counter() - start
    return row


Task = Callable[..., dict[str, Any]]


@dataclass(frozen=True)
class SweepResult:
    """What :func:`sweep` did.

    Attributes
    ----------
    out : str
        The sweep's folder.
    rows : list of dict
        The row of every situation of this sweep, in the order of
        :meth:`SweepSpec.situations` (those found in ``rows.jsonl`` included).
    planned : int
        Situations planned by this run.
    resumed : int
        Situations whose rows ``rows.jsonl`` already held.
    errors : int
        Rows with ``status="error"`` among ``rows``.
    seconds : float
        Wall-clock time of this run.
    workers : int or str
        0 (in this process), the number of local worker processes, or the scheduler's address.
    """

    out: str
    rows: list[dict[str, Any]] = field(repr=False)
    planned: int
    resumed: int
    errors: int
    seconds: float
    workers: int | str

    @property
    def total(self) -> int:
        return len(self.rows)

    @property
    def rows_path(self) -> str:
        return os.path.join(self.out, ROWS_FILE)

    @property
    def parquet_path(self) -> str:
        return os.path.join(self.out, PARQUET_FILE)

    @property
    def spec_path(self) -> str:
        return os.path.join(self.out, SPEC_FILE)

    def to_dict(self) -> dict[str, Any]:
        """The summary that ``beliefplan sweep --json`` prints."""
        ok = sum(1 for r in self.rows if r["status"] == "ok")
        return {"out": self.out, "situations": self.total, "planned": self.planned, "resumed": self.resumed,
                "ok": ok, "errors": self.errors, "seconds": self.seconds, "workers": self.workers,
                "rows": self.rows_path, "parquet": self.parquet_path, "spec": self.spec_path,
                "patterns": len({r["pattern"] for r in self.rows if r["pattern"] is not None})}


#: Characters of the progress bar.
_BAR = 20


class _Progress:
    """Progress lines on stderr (:func:`beliefplan.progress.report`): every few per cent and at the end."""

    def __init__(self, total: int, done: int) -> None:
        self.total, self.done, self.errors = total, done, 0
        self.first = done  # resumed rows
        self.every = max(1, math.ceil(PROGRESS_FRACTION * total))
        self.start = time.monotonic()
        self.since = 0

    def line(self) -> str:
        """``sweep: [#####---------------]  25% 300/1200 situations, 0 errors, 30.1 s, about 90 s left``."""
        share = self.done / self.total if self.total else 1.0
        filled = round(_BAR * share)
        elapsed = time.monotonic() - self.start
        fresh = self.done - self.first  # planned in this run: what the pace is measured on
        left = ""
        if 0 < fresh and self.done < self.total:
            left = f", about {elapsed / fresh * (self.total - self.done):.0f} s left"
        return (f"sweep: [{'#' * filled}{'-' * (_BAR - filled)}] {100 * share:3.0f}% "
                f"{self.done}/{self.total} situations, {self.errors} "
                f"{'error' if self.errors == 1 else 'errors'}, {elapsed:.1f} s{left}")

    def row(self, row: Mapping[str, Any]) -> None:
        self.done += 1
        self.errors += row["status"] == "error"
        self.since += 1
        if self.since >= self.every and self.done < self.total:
            self.since = 0
            progress.report(self.line())

    def finish(self) -> None:
        progress.report(self.line())


def _check_domain(spec: SweepSpec) -> None:
    """Refuse an unknown domain, or a parameter (or ``scenario``) it does not take, before any work."""
    from ..registry import registry

    reg = registry()
    dom = reg.get(spec.domain)
    if dom is None:
        from ..errors import UnknownDomain

        raise UnknownDomain(f"unknown domain {spec.domain!r}; registered: {', '.join(reg) or '(none)'}")
    if dom.takes_any_keyword():
        return  # nothing to check the names against: the first situation's build will
    known = dom.parameters()
    names = [p.name for p in spec.params] + (["scenario"] if spec.scenario is not None else [])
    for name in names:
        if name not in known:
            shown = ", ".join(list(known)[:12]) + (f", ... ({len(known)} in all)" if len(known) > 12 else "")
            raise InvalidProblem(f"domain {spec.domain!r} has no parameter {name!r}; "
                                 f"parameters: {shown or '(none)'}")


def _check_out(out: str, spec: SweepSpec) -> None:
    """Refuse an ``out`` that is a file, in a missing folder, a sweep of another setting, or a
    folder holding rows without the ``sweep.json`` that says what they are."""
    from ..files import read_input_bytes

    parent = os.path.dirname(out)
    if os.path.exists(out) and not os.path.isdir(out):
        raise InvalidProblem(f"--out {out!r} is a file; expected a sweep folder (new or to resume)")
    if not os.path.isdir(parent):
        raise InvalidProblem(f"--out {out!r}: folder {parent!r} does not exist")
    path = os.path.join(out, SPEC_FILE)
    if not os.path.lexists(path):
        held = [f for f in (ROWS_FILE, PARQUET_FILE) if os.path.lexists(os.path.join(out, f))]
        if held:
            raise InvalidProblem(f"--out {out!r} holds {held[0]} but no {SPEC_FILE}: rows of an unknown "
                                 "sweep, not added to; expected a sweep's folder to resume, or a new folder")
        return
    try:
        old = json.loads(read_input_bytes(path, what="sweep description", max_bytes=1 << 24).decode("utf-8"))
        if not isinstance(old, dict):
            raise ValueError("not a JSON object")
    except ParseError:
        raise
    except ValueError as exc:
        raise ParseError(f"not a sweep's description ({exc})", path=path) from None
    for key in ("domain", "scenario", "horizon"):
        if old.get(key) != getattr(spec, key):
            raise InvalidProblem(f"--out {out!r} holds a sweep with {key} {old.get(key)!r}, not "
                                 f"{getattr(spec, key)!r}; expected the same domain, scenario and horizon "
                                 "to resume, or a new folder")


def _write_spec(out: str, spec: SweepSpec) -> None:
    from ..plotting import write_atomically

    def write(tmp: str) -> None:
        with open(tmp, "w", encoding="utf-8") as f:
            f.write(dumps(spec.to_dict(), indent=2) + "\n")

    write_atomically(os.path.join(out, SPEC_FILE), write)


def _cores() -> int:
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not on Linux
        return os.cpu_count() or 1


def sweep(domain: str, params: Sequence[str] | Mapping[str, Any] = (), *, out: str | os.PathLike[str],
          scenario: str | os.PathLike[str] | None = None, horizon: int | None = None,
          samples: int | None = None, seed: int | None = None, workers: int | None = None,
          scheduler: str | None = None, task: Task = plan_situation) -> SweepResult:
    """Plan every situation of a sweep and store the rows in the folder ``out``.

    Parameters
    ----------
    domain : str
        A registered domain name.
    params : list of str or mapping
        ``NAME=SPEC`` strings (``robot_width=0.50:0.70:0.005``,
        ``observation_time=0.5,1,2``; :mod:`beliefplan.sweeps.grid`), or a
        mapping of names to spec strings or lists of values.
    out : path
        The sweep's folder (created; its parent must exist).  A folder that
        holds a sweep of the same domain, scenario and horizon is resumed.
    scenario : path, optional
        Passed to every ``make`` as ``scenario=`` (as an absolute path).
    horizon : int, optional
        Default: each problem's ``default_horizon``.
    samples, seed : int, optional
        ``samples`` random situations drawn with ``seed`` instead of the grid.
    workers : int, optional
        0: plan in this process; ``N``: a ``LocalCluster`` of ``N`` processes
        (default: every core).  Not with ``scheduler``.
    scheduler : str, optional
        The address of a running ``dask.distributed`` scheduler.
    task : callable, optional
        What plans one situation, with the signature of :func:`plan_situation`
        (the default) and importable where it runs; for tests and other planners.

    Returns
    -------
    SweepResult

    Raises
    ------
    InvalidProblem, UnknownDomain, ParseError
        Before any work: for a malformed spec (:meth:`SweepSpec.parse`), an
        unknown domain or parameter, a missing scenario file, bad ``workers``,
        or an ``out`` that holds a different sweep.
    KeyboardInterrupt
        Passed on after the cluster is closed; every finished row is stored.

    Examples
    --------
    >>> import tempfile
    >>> with tempfile.TemporaryDirectory() as d:
    ...     r = sweep("tiger", ["accuracy=0.7:0.9:0.1"], horizon=2, out=d + "/s", workers=0)
    ...     [row["first_action"] for row in r.rows], r.planned
    (['listen', 'listen', 'listen'], 3)
    """
    start = time.monotonic()
    spec = _checked_spec(domain, params, scenario, horizon, samples, seed, workers, scheduler)
    scheduler = None if scheduler is None else check_scheduler(scheduler)
    situations = spec.situations()
    out = _checked_out(out, spec)  # nothing is written before every check has passed
    rows_path = os.path.join(out, ROWS_FILE)
    found = _resumed_rows(rows_path, spec)
    ids = [situation_id(domain, s, scenario=spec.scenario, horizon=spec.horizon) for s in situations]
    todo = [(sid, s) for sid, s in zip(ids, situations) if sid not in found]
    if todo:
        _check_first_build(spec, todo[0][1])
    _prepare_out(out, spec)
    resumed = len(situations) - len(todo)
    local = _cores() if workers is None else workers  # a LocalCluster's processes (unused with a scheduler)
    n_workers: int | str = scheduler if scheduler is not None else local
    _announce(domain, len(situations), resumed, rows_path, len(todo), n_workers)
    meter = _Progress(len(situations), resumed)
    new = _plan_rows(task, spec, todo, rows_path, meter, local, scheduler)
    meter.finish()
    rows = {**found, **new}
    ordered = [rows[sid] for sid in ids]
    current = set(ids)
    write_parquet(os.path.join(out, PARQUET_FILE),
                  ordered + [r for sid, r in rows.items() if sid not in current])
    return SweepResult(out=out, rows=ordered, planned=len(new), resumed=resumed,
                       errors=sum(1 for r in ordered if r["status"] == "error"),
                       seconds=time.monotonic() - start, workers=n_workers)


def _announce(domain: str, n: int, resumed: int, rows_path: str, todo: int, n_workers: int | str) -> None:
    """The sweep's first progress line: how many situations, how many stored, and where the rest run."""
    where = ("in this process" if n_workers == 0 else f"on {n_workers}" if isinstance(n_workers, str)
             else f"on {n_workers} local worker{'s' if n_workers != 1 else ''}")
    progress.report(f"sweep: {n} situations of {domain}"
                    + (f", {resumed} already in {rows_path}" if resumed else "")
                    + (f"; planning {todo} {where}" if todo else ""))


def _checked_spec(domain: str, params: Sequence[str] | Mapping[str, Any],
                  scenario: str | os.PathLike[str] | None, horizon: int | None, samples: int | None,
                  seed: int | None, workers: int | None, scheduler: str | None) -> SweepSpec:
    """The sweep's spec, after every check that comes before any work (see :func:`sweep`)."""
    if not isinstance(domain, str):
        raise InvalidProblem(f"sweep: domain must be a registered domain's name (a str), got {domain!r:.60}")
    if not isinstance(params, (str, Sequence, Mapping)):
        raise InvalidProblem("sweep: params must be a list of NAME=SPEC strings or a mapping of names "
                             f"to specs, got {params!r:.60}")
    if scenario is not None and not isinstance(scenario, (str, os.PathLike)):
        raise InvalidProblem(f"sweep: scenario must be a file's path, got {scenario!r:.60}")
    if scenario is not None:
        scenario = os.path.abspath(os.fspath(scenario))
        from ..files import check_input_file

        check_input_file(scenario, what="scenario", max_bytes=None)  # the domain reads at most its limit
    spec = SweepSpec.parse(domain, params, scenario=scenario, horizon=horizon, samples=samples, seed=seed)
    if scheduler is not None and workers is not None:
        raise InvalidProblem(f"--workers {workers} and --scheduler {scheduler!r} exclude each other: "
                             "the scheduler's cluster has its own workers")
    if workers is not None:
        check_workers(workers)
    _check_domain(spec)
    return spec


def _checked_out(out: Any, spec: SweepSpec) -> str:
    """The sweep's folder as an absolute path, checked (:func:`_check_out`); nothing written yet."""
    from ..files import check_output_folder

    if not isinstance(out, (str, os.PathLike)):
        raise InvalidProblem(f"sweep: out must be the path of the sweep's folder (a str or path), "
                             f"got {out!r:.60}")
    check_output_folder("--out", out)
    path = os.path.abspath(os.fspath(out))
    _check_out(path, spec)
    return path


def _prepare_out(path: str, spec: SweepSpec) -> None:
    """Create the checked folder ``path``, cut a row the last run left half-written, write ``sweep.json``."""
    try:
        os.makedirs(path, exist_ok=True)
    except OSError as exc:
        from ..files import write_error

        raise write_error(path, exc) from None
    load_jsonl(os.path.join(path, ROWS_FILE), repair=True)
    _write_spec(path, spec)


def _resumed_rows(rows_path: str, spec: SweepSpec) -> dict[str, dict[str, Any]]:
    """The rows a folder holds already, each checked: its fields, and its id against its parameters.

    Raises
    ------
    ParseError
        ``rows.jsonl:LINE:``, for a row that is malformed or is not a row of
        this sweep's domain, scenario and horizon (before any work).
    """
    found: dict[str, dict[str, Any]] = {}
    for i, raw in enumerate(load_jsonl(rows_path)):
        row = check_row(raw, path=rows_path, line=i + 1)
        own = situation_id(spec.domain, row["params"], scenario=spec.scenario, horizon=spec.horizon)
        if row["id"] != own:
            raise ParseError(f"the row's id does not match its parameters for domain {spec.domain!r}, "
                             f"scenario {spec.scenario!r} and horizon {spec.horizon!r}: not a row of this "
                             "sweep; expected the rows a sweep wrote, or a new folder", line=i + 1,
                             path=rows_path)
        found.setdefault(row["id"], row)
    return found


def _check_first_build(spec: SweepSpec, first: Mapping[str, Any]) -> None:
    """Build the first situation to plan before any work; refuse the sweep if it fails for a reason
    of its own (a scenario file that is not TOML, an unknown name), not of its values.

    A failure that building the domain with only the sweep's scenario (no swept value) repeats is
    the sweep's and refused; one that only the swept values cause is that situation's error row.
    """
    from ..errors import BeliefPlanError
    from ..registry import make

    base = {} if spec.scenario is None else {"scenario": spec.scenario}
    try:
        make(spec.domain, **{**first, **base})
        return
    except Exception as exc:
        first_error = exc
    try:
        make(spec.domain, **base)
    except Exception:
        if isinstance(first_error, BeliefPlanError):
            raise first_error from None
        text = str(first_error).strip().splitlines()
        raise InvalidProblem(f"sweep: domain {spec.domain!r} cannot be built"
                             + (f": {text[0]}" if text else "")) from None


def _plan_rows(task: Task, spec: SweepSpec, todo: list[tuple[str, dict[str, Any]]], rows_path: str,
               meter: _Progress, workers: int, scheduler: str | None) -> dict[str, dict[str, Any]]:
    """Plan the situations ``todo`` (in this process for ``workers == 0`` without a scheduler),
    appending each row to ``rows_path`` as it comes; the new rows by id, as read back."""
    new: dict[str, dict[str, Any]] = {}
    with open(rows_path, "a", encoding="utf-8") as f:

        def store(row: dict[str, Any]) -> None:
            append_row(f, row)
            row = normalize_row(json.loads(dumps(row)))  # as read_rows gives it back
            new[row["id"]] = row
            meter.row(row)

        if todo and workers == 0 and scheduler is None:
            for _, s in todo:
                store(task(spec.domain, s, scenario=spec.scenario, horizon=spec.horizon))
        elif todo:
            _run_distributed(task, spec, todo, store, workers=workers, scheduler=scheduler)
    return new


def dask_setup(worker: Any) -> None:
    """Run in each worker process of a sweep's own ``LocalCluster`` (a dask preload): ignore SIGINT.

    Ctrl-C reaches every process of the terminal's process group; the sweep's
    process then closes the cluster, which ends the workers, instead of each
    worker printing its own ``KeyboardInterrupt``.
    """
    import signal

    try:
        signal.signal(signal.SIGINT, signal.SIG_IGN)
    except ValueError:  # not the worker process's main thread
        pass


def _run_distributed(task: Task, spec: SweepSpec, todo: list[tuple[str, dict[str, Any]]],
                     store: Callable[[dict[str, Any]], None], *, workers: int | None,
                     scheduler: str | None) -> None:
    """Plan ``todo`` on a new ``LocalCluster`` of ``workers`` processes, or on ``scheduler``.

    ``store`` is called with each row as it finishes.
    """
    from distributed import Client, LocalCluster, as_completed

    cluster = None
    client = None
    try:
        if scheduler is None:
            # no dashboard; the scheduler's plain HTTP server (health checks) on any free local port
            cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                                   dashboard_address=None, silence_logs=logging.ERROR,
                                   scheduler_kwargs={"dashboard_address": "127.0.0.1:0"},
                                   preload=[__name__])  # dask_setup: the workers leave Ctrl-C to us
            client = Client(cluster)
        else:
            client = Client(scheduler, timeout=CONNECT_TIMEOUT)
        keys = [f"beliefplan-sweep-{sid}" for sid, _ in todo]
        by_key = dict(zip(keys, todo))
        futures = client.map(task, [spec.domain] * len(todo), [s for _, s in todo], key=keys,
                             scenario=spec.scenario, horizon=spec.horizon)
        for fut in as_completed(futures):
            sid, s = by_key[fut.key]
            try:
                row = fut.result()
            except Exception as exc:  # KilledWorker, or a task that raised
                row = error_row(sid, s, exc)
            fut.release()
            store(row)
    finally:
        for closing in (client, cluster):
            if closing is not None:
                try:
                    closing.close()
                except Exception:  # closing a broken cluster must not hide why it broke
                    pass
