"""Parameter sweeps: grid expansion, the results table, resume after a kill, bad input."""

from __future__ import annotations

import csv
import subprocess
import sys
import time

import pytest

from conftest import ROOT, run_cli
from hav_sim import sweep
from hav_sim.errors import HavSimError

SWEEP = f"""
scenario = "{ROOT / 'scenarios' / 'shaker_bent_arm.toml'}"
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
    proc = subprocess.Popen([sys.executable, "-m", "hav_sim", "sweep", str(tmp_path / "s.toml"), "-o", str(out)],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, cwd=ROOT)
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


@pytest.mark.parametrize("text, words", [
    (SWEEP.replace('"model.grip_n"', '"model.grip_force"'), "model.grip_force"),
    (SWEEP.replace('"model.grip_n"', '"grip_n"'), "scenario schema"),
    (SWEEP.replace("[10.0, 30.0, 50.0]", "[]"), "empty"),
    (SWEEP.replace("[10.0, 30.0, 50.0]", "[20.0]"), "no parameter set"),
])
def test_bad_sweeps(tmp_path, text, words):
    (tmp_path / "s.toml").write_text(text)
    with pytest.raises(HavSimError, match=words):
        sweep.load(tmp_path / "s.toml")
    res = run_cli("sweep", str(tmp_path / "s.toml"), "-o", str(tmp_path / "out"))
    assert res.returncode == 2 and len(res.stderr.strip().splitlines()) >= 1
    assert res.stderr.strip().splitlines()[-1].startswith("hav-sim: error:")
