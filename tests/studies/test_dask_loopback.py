"""A real distributed sweep under a fault: `dask scheduler` and two `dask worker` processes on loopback.

One worker is killed (SIGKILL) mid-sweep; the scheduler reruns its case on the other,
and the table equals the local executor's.
"""

from __future__ import annotations

import csv
import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest

from helpers import ROOT
from hav_sim.studies import sweep

pytest.importorskip("distributed")

SWEEP = f"""
scenario = "{ROOT / "scenarios" / "shaker_bent_arm.toml"}"
[grid]
"excitation.a_hw" = [2.0, 3.0, 4.0, 5.0]
"simulation.duration_s" = [1.0]
"simulation.settle_s" = [0.5]
"""


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _rows(path: Path) -> list[dict]:
    with open(path) as f:
        return list(csv.DictReader(f))


def _start(args: list[str], log: Path) -> subprocess.Popen:
    dask = Path(sys.executable).parent / "dask"
    return subprocess.Popen([str(dask), *args], stdout=open(log, "w"), stderr=subprocess.STDOUT, start_new_session=True)


def _wait_for(predicate, timeout_s: float, what: str) -> None:
    deadline = time.time() + timeout_s
    while not predicate():
        if time.time() > deadline:
            raise AssertionError(f"timed out waiting for {what}")
        time.sleep(0.05)


def test_sweep_survives_a_killed_worker(tmp_path):
    (tmp_path / "s.toml").write_text(SWEEP)
    port = _free_port()
    address = f"tcp://127.0.0.1:{port}"
    procs = [
        _start(["scheduler", "--host", "127.0.0.1", "--port", str(port), "--no-dashboard"], tmp_path / "scheduler.log")
    ]
    try:
        _wait_for(lambda: "Scheduler at" in (tmp_path / "scheduler.log").read_text(), 30, "the scheduler")
        for i in range(2):
            procs.append(
                _start(
                    ["worker", address, "--nthreads", "1", "--no-nanny", "--no-dashboard", "--host", "127.0.0.1"],
                    tmp_path / f"worker{i}.log",
                )
            )
        out = tmp_path / "dist"
        run = subprocess.Popen(
            [
                sys.executable,
                "-m",
                "hav_sim",
                "sweep",
                str(tmp_path / "s.toml"),
                "-o",
                str(out),
                "--scheduler",
                address,
                "--scheduler-timeout",
                "30",
            ],
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
        )
        _wait_for(
            lambda: (out / "case_0000.json").exists() or (out / "case_0001.json").exists() or run.poll() is not None,
            60,
            "the first finished case",
        )
        assert run.poll() is None, "the sweep finished before a worker could be killed"
        os.kill(procs[1].pid, signal.SIGKILL)  # the first worker, mid-sweep
        procs[1].wait()
        local = sweep.run(tmp_path / "s.toml", tmp_path / "local", workers=1)  # meanwhile
        _, err = run.communicate(timeout=120)
        assert run.returncode == 0, err
        assert _rows(out / "results.csv") == _rows(local)
        assert len(_rows(local)) == 4
    finally:
        for p in procs:
            if p.poll() is None:
                os.killpg(p.pid, signal.SIGTERM)
                try:
                    p.wait(timeout=10)
                except subprocess.TimeoutExpired:
                    os.killpg(p.pid, signal.SIGKILL)
