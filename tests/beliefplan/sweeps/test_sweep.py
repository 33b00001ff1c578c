"""Sweeps: serial and distributed agree, resume loses and repeats nothing, errors are rows."""

from __future__ import annotations

import hashlib
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from beliefplan import InvalidProblem
from beliefplan.cli import main
from beliefplan.sweeps.run import plan_situation, sweep
from beliefplan.sweeps.store import ROW_FIELDS, load_jsonl, read_rows, situation_id, write_parquet

TIGER = ["accuracy=0.7,0.85,2", "listen_cost=1,2"]  # accuracy 2 cannot be built: two error rows
ROOT = Path(__file__).resolve().parents[3]


def comparable(rows):
    """Rows by id without what varies from run to run (the times)."""
    out = {}
    for r in rows:
        r = json.loads(json.dumps(r))
        r["seconds"] = None
        if r["plan"] is not None:
            r["plan"]["stats"]["seconds"] = None
        out[r["id"]] = r
    return out


@pytest.fixture(scope="module")
def serial(tmp_path_factory):
    return sweep("tiger", TIGER, horizon=3, out=tmp_path_factory.mktemp("serial") / "s", workers=0)


@pytest.fixture(scope="module")
def cluster():
    import dask
    from distributed import LocalCluster

    # one death of a worker is enough to give up on a task (the default retries it on 3 more), and a
    # worker holds one task at a time, so that the one that kills it is the only one to fail
    config = {"distributed.scheduler.allowed-failures": 0, "distributed.scheduler.worker-saturation": 1.0}
    with dask.config.set(config):
        with LocalCluster(n_workers=2, processes=True, threads_per_worker=1, dashboard_address=None,
                          scheduler_kwargs={"dashboard_address": "127.0.0.1:0"}) as c:
            yield c


def test_rows_follow_the_schema(serial):
    assert serial.planned == 6 and serial.resumed == 0 and serial.errors == 2
    for row in serial.rows:
        assert tuple(row) == ROW_FIELDS
        assert row["id"] == situation_id("tiger", row["params"], horizon=3)
        if row["status"] == "ok":
            assert row["error"] is None and row["first_action"] == "listen" and row["nodes"] > 0
            assert row["plan"]["first_action"] == "listen" and isinstance(row["expected_cost"], float)
        else:
            assert row["params"]["accuracy"] == 2
            assert row["error"].startswith("InvalidProblem: ") and "accuracy" in row["error"]
            assert all(row[k] is None for k in ("expected_cost", "first_action", "pattern", "nodes", "plan"))
        assert row["seconds"] >= 0


def test_id_is_sha1_of_the_canonical_json():
    text = '{"domain":"tiger","horizon":3,"params":{"accuracy":0.7,"listen_cost":1},"scenario":null}'
    assert situation_id("tiger", {"listen_cost": 1, "accuracy": 0.7}, horizon=3) == \
        hashlib.sha1(text.encode()).hexdigest()


def test_serial_equals_distributed(serial, cluster, tmp_path):
    on_cluster = sweep("tiger", TIGER, horizon=3, out=tmp_path / "c", scheduler=cluster.scheduler_address)
    assert on_cluster.workers == cluster.scheduler_address
    assert comparable(on_cluster.rows) == comparable(serial.rows)
    assert comparable(read_rows(tmp_path / "c")) == comparable(serial.rows)


@pytest.mark.slow
def test_serial_equals_distributed_on_its_own_local_cluster(serial, tmp_path):
    """As above on the LocalCluster that ``workers=2`` starts (two more worker processes)."""
    local = sweep("tiger", TIGER, horizon=3, out=tmp_path / "l", workers=2)  # its own LocalCluster
    assert local.workers == 2 and comparable(local.rows) == comparable(serial.rows)


def die_on_listen_cost_2(domain, params, **options):
    if params["listen_cost"] == 2 and params["accuracy"] == 0.85:
        os._exit(1)  # the worker process dies
    return plan_situation(domain, params, **options)


def test_a_killed_worker_is_an_error_row(serial, cluster, tmp_path):
    r = sweep("tiger", TIGER, horizon=3, out=tmp_path / "k", scheduler=cluster.scheduler_address,
              task=die_on_listen_cost_2)
    rows = comparable(r.rows)
    killed = [x for x in rows.values() if x["params"] == {"accuracy": 0.85, "listen_cost": 2}]
    assert len(killed) == 1 and killed[0]["error"].startswith("KilledWorker: ")
    expected = comparable(serial.rows)
    assert {k: v for k, v in rows.items() if v is not killed[0]} == \
        {k: v for k, v in expected.items() if k != killed[0]["id"]}


class Counting:
    """A task that counts its calls and is interrupted (like Ctrl-C) at call ``stop``."""

    def __init__(self, stop=None):
        self.calls = []
        self.stop = stop

    def __call__(self, domain, params, **options):
        if len(self.calls) == self.stop:
            raise KeyboardInterrupt
        self.calls.append(situation_id(domain, params, **options))
        return plan_situation(domain, params, **options)


def test_resume_after_an_interruption(serial, tmp_path):
    out = tmp_path / "r"
    first = Counting(stop=4)
    with pytest.raises(KeyboardInterrupt):
        sweep("tiger", TIGER, horizon=3, out=out, workers=0, task=first)
    assert [r["id"] for r in load_jsonl(out / "rows.jsonl")] == first.calls  # every finished row kept
    assert not (out / "rows.parquet").exists()
    again = Counting()
    r = sweep("tiger", TIGER, horizon=3, out=out, workers=0, task=again)
    assert len(again.calls) == 2 and not set(again.calls) & set(first.calls)
    assert r.resumed == 4 and r.planned == 2
    assert comparable(r.rows) == comparable(serial.rows)
    assert [x["id"] for x in r.rows] == [x["id"] for x in serial.rows]  # in the order of the situations
    third = Counting()
    sweep("tiger", TIGER, horizon=3, out=out, workers=0, task=third)
    assert third.calls == []


def test_resume_repairs_a_line_cut_by_a_kill(serial, tmp_path):
    out = tmp_path / "t"
    sweep("tiger", TIGER, horizon=3, out=out, workers=0)
    path = out / "rows.jsonl"
    lines = path.read_bytes().splitlines(keepends=True)
    path.write_bytes(b"".join(lines[:3]) + lines[3][: len(lines[3]) // 2])  # killed mid-write of row 4
    cut = json.loads(lines[3])["id"]
    assert [r["id"] for r in read_rows(out)] == [json.loads(x)["id"] for x in lines[:3]]
    again = Counting()
    r = sweep("tiger", TIGER, horizon=3, out=out, workers=0, task=again)
    assert again.calls[0] == cut and len(again.calls) == 3
    assert comparable(r.rows) == comparable(serial.rows)
    assert comparable(read_rows(out)) == comparable(serial.rows)  # the file is whole again
    assert all(line.endswith(b"\n") for line in path.read_bytes().splitlines(keepends=True))


def test_a_different_sweep_in_the_same_folder_is_refused(serial, tmp_path):
    out = tmp_path / "d"
    sweep("tiger", ["accuracy=0.8"], horizon=2, out=out, workers=0)
    for options in ({"horizon": 3}, {"domain": "tiger-reset", "horizon": 2}):
        with pytest.raises(InvalidProblem, match="holds a sweep with"):
            sweep(options.pop("domain", "tiger"), ["accuracy=0.8"], out=out, workers=0, **options)
    assert main(["sweep", "tiger", "--param", "accuracy=0.8", "--out", str(out), "--workers", "0"]) == 2


def test_parquet_round_trip_equals_jsonl(serial):
    from_jsonl = read_rows(serial.out)
    from_parquet = read_rows(serial.parquet_path)
    assert from_parquet == serial.rows  # the situations' order
    assert sorted(from_jsonl, key=lambda r: r["id"]) == sorted(from_parquet, key=lambda r: r["id"])
    import pyarrow.parquet as pq

    names = pq.read_schema(serial.parquet_path).names
    assert {"param.accuracy", "param.listen_cost", "plan", "pattern"} <= set(names)


def test_parquet_keeps_mixed_and_missing_parameters(tmp_path):
    base = dict(status="ok", error=None, expected_cost=float("inf"), first_action="a", pattern="a",
                seconds=0.5, nodes=3, plan={"nodes": [], "bound": "inf"})
    rows = [{**base, "id": "1", "params": {"x": 1, "name": "left", "flag": True}},
            {**base, "id": "2", "params": {"x": "wide", "name": "right", "flag": False, "extra": None},
             "expected_cost": None, "nodes": None, "plan": None, "status": "error", "error": "E: e"}]
    write_parquet(tmp_path / "r.parquet", rows)
    assert read_rows(tmp_path / "r.parquet") == rows


def test_two_box_sweep(tmp_path):
    r = sweep("two-box", ["robot_width=0.58,0.61", "observation_time=1"], out=tmp_path / "tb", workers=0)
    assert r.errors == 0 and r.total == 2
    by_width = {row["params"]["robot_width"]: row for row in r.rows}
    assert by_width[0.61]["first_action"].startswith("look@")  # the paper's situation looks again
    assert by_width[0.61]["pattern"].startswith("look -> ")
    assert comparable(read_rows(r.parquet_path)) == comparable(r.rows)


def test_cli_json_summary(tmp_path, capsys):
    from cli_contract import strict_json

    out = tmp_path / "j"
    args = ["sweep", "tiger", "--param", "accuracy=0.7:0.8:0.05", "--horizon", "2", "--workers", "0",
            "--out", str(out)]
    assert main([*args, "--json"]) == 0
    got = capsys.readouterr()
    summary = strict_json(got.out)
    assert got.err == ""  # quiet with --json
    assert summary["situations"] == 3 and summary["planned"] == 3 and summary["errors"] == 0
    assert summary["parquet"] == str(out / "rows.parquet")
    assert main(args) == 0
    got = capsys.readouterr()
    assert "3/3 situations" in got.err and "3 resumed" in got.out


def test_cli_sigterm_keeps_the_finished_rows(tmp_path):
    out = tmp_path / "sig"
    cmd = [sys.executable, "-m", "beliefplan.cli", "sweep", "tiger", "--param", "accuracy=0.6:0.9:0.0005",
           "--horizon", "6", "--workers", "0", "--out", str(out)]
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)
    rows = out / "rows.jsonl"
    deadline = time.monotonic() + 30
    while time.monotonic() < deadline and (not rows.exists() or rows.stat().st_size < 200):
        time.sleep(0.05)
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=30)
    assert proc.returncode == 2
    assert err.strip().splitlines()[-1] == "beliefplan: terminated"
    kept = load_jsonl(rows)
    assert 0 < len(kept) < 601 and rows.read_bytes().endswith(b"\n")
