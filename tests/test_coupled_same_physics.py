"""The compiled engine against the recorded one: same physics for the four coupled conditions.

Before the tool forces became compiled callbacks, each chipping_hammer_coupled_* condition
was run with the Python-callback engine (tests/data/coupled_baseline.json records how);
these runs repeat them at the recorded step.
"""

import json
from pathlib import Path

import pytest

from test_coupled_hammer import _run


@pytest.mark.parametrize("condition", ["low_speed_78N", "low_speed_118N", "high_speed_78N", "high_speed_118N"])
def test_same_physics_as_the_recorded_engine(tmp_path_factory, condition):
    """The compiled engine reproduces, at the recorded 1e-5 s step, the blow energy, a_hw and
    a_rms of each condition recorded with the earlier Python-callback engine within 0.5 %.

    The recorded blow energy was sampled at the first step start inside the contact; the
    logs keep that figure as contact_step_energy_j for this comparison.
    """
    recorded = json.loads((Path(__file__).parent / "data" / "coupled_baseline.json").read_text())
    ref = recorded["runs_2s"][f"chipping_hammer_coupled_{condition}"]
    run = _run(tmp_path_factory, f"chipping_hammer_coupled_{condition}", duration_s=2.0, settle_s=1.0, timestep_s=1e-5)
    assert run["stats"]["contact_step_energy_j_mean"] == pytest.approx(ref["energy_j"], rel=5e-3)
    assert run["summary"].a_hw == pytest.approx(ref["a_hw"], rel=5e-3)
    assert run["summary"].a_rms == pytest.approx(ref["a_rms"], rel=5e-3)
    assert run["stats"]["blows"] == ref["blows"]
    assert run["ledger"]["residual"] / run["ledger"]["motor_work"] == pytest.approx(ref["residual"], rel=0.05)
