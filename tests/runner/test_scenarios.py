"""Every shipped scenario file validates and runs: a short run of each through the pipeline (sweep files: validated).

The runs are short (0.2 s after a 0.1 s settle); what they check is that the file, its
models, parameter sets and excitation resolve and step, and that the log they leave is
complete and holds finite data, not the physics (the other suites check that).
"""

from __future__ import annotations

import tomllib

import numpy as np
import pytest

from helpers import ROOT
from hav_sim import scenario
from hav_sim.io import mcap_log
from hav_sim.runner import pipeline
from hav_sim.studies import sweep
from hav_sim.errors import HavSimError

ALL = sorted((ROOT / "scenarios").glob("*.toml"))
#: Sweep files (a base scenario and a grid or cases) sit beside the scenarios; they are validated, not run.
SWEEPS = [p for p in ALL if "scenario" in tomllib.loads(p.read_text())]
FILES = [p for p in ALL if p not in SWEEPS]


def test_the_scenario_folder_is_not_empty():
    assert len(FILES) >= 10


@pytest.mark.parametrize("path", FILES, ids=[p.stem for p in FILES])
def test_scenario_validates_and_runs(path, tmp_path):
    # a 0.4 s window: whole periods of every shipped multisine (2.5 and 5 Hz line spacing)
    scn = scenario.load(path).with_overrides(duration_s=0.5, settle_s=0.1)
    out = tmp_path / f"{path.stem}.mcap"
    summary = pipeline.run_scenario(scn, out)
    log = mcap_log.read_log(out)
    assert log.complete
    assert np.all(np.isfinite(log.channels["drive_acc_z"])) and log.channels["drive_acc_z"].size == 5000
    assert np.isfinite(summary.a_hw) and summary.a_hw > 0


@pytest.mark.parametrize("path", SWEEPS, ids=[p.stem for p in SWEEPS])
def test_sweep_file_validates(path, recwarn):
    """Every case of a shipped sweep file resolves (scenario, parameter sets, excitation); a run refuses it."""
    base, _, cases = sweep.load(path)
    assert base.is_file() and base in FILES and cases
    with pytest.raises(HavSimError, match="a sweep file .* hav-sim sweep"):
        scenario.load(path)
