"""Parameter sweeps: grid expansion, the results table, resume after a kill, bad input."""

from __future__ import annotations

import csv
import json
import subprocess
import sys
import time

import numpy as np
import pytest

from helpers import ROOT, run_cli
from hav_sim.spectral import metrics
from hav_sim.studies import sweep
from hav_sim.errors import HavSimError

SWEEP = f"""
scenario = "{ROOT / "scenarios" / "shaker_bent_arm.toml"}"
[grid]
"model.grip_n" = [10.0, 30.0, 50.0]
"simulation.duration_s" = [1.5]
"simulation.settle_s" = [0.5]
"""


def _rows(path):
    with open(path) as f:
        return list(csv.DictReader(f))


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("sweep")
    (tmp / "s.toml").write_text(SWEEP)
    return _rows(sweep.run(tmp / "s.toml", tmp / "out", workers=1))


def test_grid_results_table(reference):
    assert [r["model.grip_n"] for r in reference] == ["10.0", "30.0", "50.0"]
    for r in reference:
        assert float(r["a_hw"]) == pytest.approx(5.25, rel=1e-6)
        assert float(r["vpa_time_total_mw"]) == pytest.approx(float(r["vpa_frequency_total_mw"]), rel=1e-3)
    # Different hand forces are different parameter sets (Table 4.12), so VPA differs.
    assert len({round(float(r["vpa_time_total_mw"]), 3) for r in reference}) == 3


def test_resume_after_kill(tmp_path, reference):
    (tmp_path / "s.toml").write_text(SWEEP)
    out = tmp_path / "out"
    proc = subprocess.Popen(
        [sys.executable, "-m", "hav_sim", "sweep", str(tmp_path / "s.toml"), "-o", str(out)],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        cwd=ROOT,
    )
    deadline = time.time() + 120
    while not (out / "case_0000.json").exists() and time.time() < deadline:
        time.sleep(0.05)
    proc.kill()
    proc.wait()
    finished = (out / "case_0000.json").stat().st_mtime
    assert not (out / "case_0002.json").exists()
    res = run_cli("sweep", str(tmp_path / "s.toml"), "-o", str(out))
    assert res.returncode == 0, res.stderr
    assert (out / "case_0000.json").stat().st_mtime == finished  # not redone
    assert _rows(out / "results.csv") == reference


def test_two_workers_give_the_same_table(tmp_path, reference):
    (tmp_path / "s.toml").write_text(SWEEP)
    assert _rows(sweep.run(tmp_path / "s.toml", tmp_path / "out", workers=2)) == reference


@pytest.mark.parametrize(
    "text, words",
    [
        (SWEEP.replace('"model.grip_n"', '"model.grip_force"'), "model.grip_force"),
        (SWEEP.replace('"model.grip_n"', '"grip_n"'), "scenario schema"),
        (SWEEP.replace("[10.0, 30.0, 50.0]", "[]"), "empty"),
        (SWEEP.replace("[10.0, 30.0, 50.0]", "[-20.0]"), "model.grip_n"),
    ],
)
def test_bad_sweeps(tmp_path, text, words):
    (tmp_path / "s.toml").write_text(text)
    with pytest.raises(HavSimError, match=words):
        sweep.load(tmp_path / "s.toml")
    res = run_cli("sweep", str(tmp_path / "s.toml"), "-o", str(tmp_path / "out"))
    assert res.returncode == 2 and len(res.stderr.strip().splitlines()) >= 1
    assert res.stderr.strip().splitlines()[-1].startswith("hav-sim: error:")


def test_dask_cluster_gives_the_same_table(tmp_path, reference):
    """A real Dask LocalCluster on loopback TCP (threads, one worker), reached by address."""
    from distributed import LocalCluster

    (tmp_path / "s.toml").write_text(SWEEP)
    with LocalCluster(
        n_workers=1, threads_per_worker=1, processes=False, protocol="tcp", host="127.0.0.1", dashboard_address=None
    ) as cluster:
        assert cluster.scheduler_address.startswith("tcp://127.0.0.1:")
        table = sweep.run(tmp_path / "s.toml", tmp_path / "out", scheduler=cluster.scheduler_address)
    assert _rows(table) == reference


def test_unreachable_scheduler_is_one_line_error(tmp_path):
    (tmp_path / "s.toml").write_text(SWEEP)
    with pytest.raises(HavSimError, match="cannot reach the Dask scheduler at tcp://127.0.0.1:1"):
        sweep.run(tmp_path / "s.toml", tmp_path / "out", scheduler="tcp://127.0.0.1:1", scheduler_timeout_s=1.0)
    res = run_cli(
        "sweep",
        str(tmp_path / "s.toml"),
        "-o",
        str(tmp_path / "out"),
        "--scheduler",
        "tcp://127.0.0.1:1",
        "--scheduler-timeout",
        "1",
    )
    assert res.returncode == 2
    last = res.stderr.strip().splitlines()[-1]
    assert last.startswith("hav-sim: error: --scheduler: cannot reach") and "tcp://127.0.0.1:1" in last
    assert not (tmp_path / "out" / "case_0000.json").exists()


def test_power_law_fit_exact():
    x = np.array([1.0, 2.5, 5.25, 9.0, 20.0])
    a, b, r2 = metrics.power_law_fit(x, 0.0144 * x**2.12)
    np.testing.assert_allclose([a, b, r2], [0.0144, 2.12, 1.0], rtol=1e-12)


def test_power_law_fit_noisy_matches_polyfit():
    rng = np.random.default_rng(5)
    x = np.geomspace(1.0, 30.0, 40)
    y = 0.057 * x**1.5 * np.exp(rng.normal(scale=0.2, size=x.size))
    a, b, r2 = metrics.power_law_fit(x, y)
    slope, intercept = np.polyfit(np.log(x), np.log(y), 1)
    np.testing.assert_allclose([a, b], [np.exp(intercept), slope], rtol=1e-10)
    np.testing.assert_allclose(r2, np.corrcoef(np.log(x), np.log(y))[0, 1] ** 2, rtol=1e-10)
    assert 0.8 < r2 < 1.0


@pytest.mark.parametrize(
    "x, y, words",
    [
        ([1.0, 1.0], [2.0, 3.0], "two distinct"),
        ([1.0, -2.0], [1.0, 2.0], "> 0"),
        ([1.0], [1.0, 2.0], "same"),
    ],
)
def test_power_law_fit_bad_input(x, y, words):
    with pytest.raises(HavSimError, match=words):
        metrics.power_law_fit(x, y)


def test_summary_fits_vpa_vs_ahw(tmp_path):
    """For a linear model under a fixed spectrum shape, VPA scales exactly as a_hw^2 (b = 2, R^2 = 1)."""
    (tmp_path / "s.toml").write_text(
        SWEEP.replace('"model.grip_n" = [10.0, 30.0, 50.0]', '"excitation.a_hw" = [2.5, 5.25, 8.0]')
    )
    out = tmp_path / "out"
    table = sweep.run(tmp_path / "s.toml", out, workers=2)
    rows = _rows(table)
    # Tolerances: the analysis reads float32 logs (4e-8 relative per sample).
    assert [float(r["a_hw"]) for r in rows] == pytest.approx([2.5, 5.25, 8.0], rel=1e-6)
    fit = json.loads((out / "summary.json").read_text())["vpa_vs_ahw"]
    assert fit["b"] == pytest.approx(2.0, abs=1e-6) and fit["r2"] == pytest.approx(1.0, abs=1e-9)
    vpa = float(rows[1]["vpa_time_total_mw"])
    assert fit["a"] == pytest.approx(vpa / 5.25**2, rel=1e-6)
    assert (out / "vpa_vs_ahw.png").stat().st_size > 10_000


def test_dask_without_address_starts_a_local_cluster(tmp_path, reference):
    """--executor dask with no --scheduler: a LocalCluster of worker processes, through the CLI."""
    (tmp_path / "s.toml").write_text(SWEEP)
    res = run_cli(
        "sweep", str(tmp_path / "s.toml"), "-o", str(tmp_path / "out"), "--executor", "dask", "--workers", "1"
    )
    assert res.returncode == 0, res.stderr
    assert _rows(tmp_path / "out" / "results.csv") == reference
    assert res.stderr == ""  # not a terminal: no progress bar (its count: tests/interface/test_progress.py)
