"""The coupled chipping-hammer model: a free-running tool held and pushed by a hand-arm model.

Runs go through the whole pipeline (scenario -> MCAP -> analysis). References: the crank
frequency (the blow rate of a working hammer), the 3-12 J blow-energy class of SDS-max
hammers, the 4-16 m/s^2 band of chipping-hammer handle vibration (about 8
declared, 12-16 in use; Table 5.1: 4.6-8.8), the model's own energy ledger, and the
hand-arm's frequency-domain VPA for the logged handle motion.

The shared runs hold the hand-arm at its reference 30 N / 50 N set (``model.push_n = 50``),
as the README's coupled table does, so that speed, push and hand-arm model are each
compared with one hand-arm state; the scenarios' default, the hand-arm at the tool's push
(tests/model/test_handforce.py), runs in test_too_small_push_is_reported.
"""

import json
from pathlib import Path

import pytest

from hav_sim import analysis, scenario
from hav_sim.io import mcap_log
from hav_sim.runner import pipeline
from hav_sim.errors import HavSimError

SCENARIOS = Path(__file__).resolve().parents[2] / "scenarios"


def _run(tmp_path_factory, name: str, **changes) -> dict:
    scn = scenario.load(SCENARIOS / f"{name}.toml")
    text = scn.source_text
    for key, value in changes.get("tool", {}).items():
        text = text.replace(f"{key} = {getattr(scn.tool, key)!r}", f"{key} = {value!r}")
    if "hand_arm" in changes:
        text = text.replace('hand_arm = "bent_arm"', f'hand_arm = "{changes["hand_arm"]}"')
    if "hand_push_n" in changes:
        text = text.replace('drive = "tool"', f'drive = "tool"\npush_n = {changes["hand_push_n"]!r}')
    scn = scenario.parse(text, scn.path).with_overrides(
        duration_s=changes.get("duration_s"), settle_s=changes.get("settle_s"), timestep_s=changes.get("timestep_s")
    )
    out = tmp_path_factory.mktemp("coupled") / "run.mcap"
    summary = pipeline.run_scenario(scn, out)
    result = analysis.analyze(out)
    meta = mcap_log.read_log(out).metadata["hav_sim.tool"]
    return {
        "summary": summary,
        "result": result,
        "ledger": json.loads(meta["energy_ledger_j"]),
        "stats": json.loads(meta["blow_statistics"]),
        "path": out,
    }


@pytest.fixture(scope="module")
def high_78(tmp_path_factory):
    # The scenario as shipped: 10 s of operation (the ledger's acceptance span).
    return _run(tmp_path_factory, "chipping_hammer_coupled_high_speed_78N", hand_push_n=50.0)


def _recorded_run(tmp_path_factory, condition: str) -> dict:
    """A run as tests/data/coupled_baseline.json recorded it: 2 s with a 1 s settle, RK4 at
    1e-5 s, the hand-arm at its 30 N / 50 N set (the low-speed fixtures serve both files' tests)."""
    return _run(
        tmp_path_factory,
        f"chipping_hammer_coupled_{condition}",
        duration_s=2.0,
        settle_s=1.0,
        timestep_s=1e-5,
        hand_push_n=50.0,
    )


@pytest.fixture(scope="module")
def low_78(tmp_path_factory):
    return _recorded_run(tmp_path_factory, "low_speed_78N")


@pytest.fixture(scope="module")
def low_118(tmp_path_factory):
    return _recorded_run(tmp_path_factory, "low_speed_118N")


@pytest.fixture(scope="module")
def high_78_extended(tmp_path_factory):
    return _run(
        tmp_path_factory,
        "chipping_hammer_coupled_high_speed_78N",
        duration_s=3.0,
        settle_s=1.0,
        hand_arm="extended_arm",
        hand_push_n=50.0,
    )


def test_one_blow_per_crank_turn(high_78, low_78):
    for run in (high_78, low_78):
        s = run["stats"]
        assert s["blow_rate_hz"] == pytest.approx(s["crank_hz"], rel=0.01)
        assert s["interval_s_cv"] < 0.05  # regular, not chattering


def test_blow_energy_in_the_sds_max_class(high_78, low_78, low_118):
    for run in (high_78, low_78, low_118):
        assert 3.0 <= run["stats"]["energy_j_mean"] <= 12.0
        assert run["stats"]["peak_force_n_mean"] > 1e3  # a real impact, not a push


def test_handle_vibration_in_the_chipping_hammer_band(high_78, low_78):
    for run in (high_78, low_78):
        assert 4.0 <= run["result"]["a_hw"] <= 16.0
        assert run["result"]["a_hw"] == pytest.approx(run["summary"].a_hw, rel=1e-6)


def test_energy_ledger_closes_over_10_s(high_78):
    led = high_78["ledger"]
    assert high_78["summary"].duration_s == 10.0
    assert abs(led["residual"]) < 0.01 * led["motor_work"]
    total = sum(led["dissipated"].values()) + led["stored_change"] + led["residual"]
    assert total == pytest.approx(led["motor_work"], rel=1e-9)
    # No energy blow-up: what the parts hold stays far below what went through them.
    assert abs(led["stored_change"]) < 0.01 * led["motor_work"]
    assert all(v >= 0 for v in led["dissipated"].values())


def test_handle_vibration_rises_with_speed(high_78, low_78):
    """Table 5.1: a_hw 4.55 -> 8.84 m/s^2 from dial 3 to dial 6 at 78 N.

    The model's rise (about 25 %) is smaller than the measured one (94 %); the test asks for
    a rise well clear of the scatter of a 2 s average over 60-90 blows. (The model runs
    periodically: measured at the contact onset its blow energies vary by well under 1 %
    from blow to blow; the 10 % once seen was the sampling at the first step inside the
    contact.)
    """
    assert high_78["result"]["a_hw"] > 1.1 * low_78["result"]["a_hw"]
    assert high_78["summary"].a_rms > 1.2 * low_78["summary"].a_rms
    # The cause: the cushion throws the striker harder as the drive nears its resonance.
    assert high_78["stats"]["energy_j_mean"] > 1.5 * low_78["stats"]["energy_j_mean"]


def test_hand_arm_and_push_change_the_handle_vibration(low_78, low_118, high_78, high_78_extended):
    # A harder push compresses the nose buffer further, which shortens the cushion: the
    # blows get harder and the handle's a_rms rises. (Its a_hw barely moves; see README.)
    assert low_118["stats"]["energy_j_mean"] > 1.1 * low_78["stats"]["energy_j_mean"]
    assert low_118["summary"].a_rms > 1.05 * low_78["summary"].a_rms
    assert abs(high_78_extended["result"]["a_hw"] / high_78["result"]["a_hw"] - 1) > 0.03
    assert abs(high_78_extended["result"]["vpa_time_mw"]["total"] / high_78["result"]["vpa_time_mw"]["total"] - 1) > 0.1


def test_time_domain_vpa_matches_the_hand_arm_frequency_domain(high_78):
    """The hand-arm is linear: its VPA follows from the logged handle motion alone."""
    r = high_78["result"]
    assert r["vpa_time_mw"]["total"] == pytest.approx(r["vpa_frequency_mw"]["total"], rel=0.05)
    assert r["tool"]["blow_statistics"]["blows"] > 300


def test_blows_are_logged_per_blow(high_78):
    from mcap.reader import make_reader

    with open(high_78["path"], "rb") as f:
        msgs = [json.loads(m.data) for _, c, m in make_reader(f).iter_messages(topics=["/hav/blows"])]
    assert len(msgs) >= high_78["stats"]["blows"]
    assert {"time_s", "impact_velocity_m_s", "energy_j", "peak_force_n", "duration_s", "interval_s"} <= set(msgs[0])


def test_auto_timestep_is_recorded_with_its_reason(high_78):
    meta = mcap_log.read_log(high_78["path"]).metadata["hav_sim.run"]
    assert float(meta["timestep_s"]) == pytest.approx(1.25e-5)
    assert "contact of striker_chisel" in meta["timestep_rule"]


def test_bad_tool_input(tmp_path):
    text = (SCENARIOS / "chipping_hammer_coupled_high_speed_78N.toml").read_text()
    bad = scenario.parse(text.replace("blows_per_min = 2600.0", "blows_per_min = 3200.0"))
    with pytest.raises(HavSimError, match="tool.blows_per_min: 3200 is outside the tool's range 1300-2600"):
        pipeline.run_scenario(bad, tmp_path / "x.mcap")
    with pytest.raises(HavSimError, match="tool.push_n: must be > 0"):
        scenario.parse(text.replace("push_n = 78.0", "push_n = -5.0"))
    with pytest.raises(HavSimError, match="remove \\[excitation\\]"):
        scenario.parse(text + '\n[excitation]\ntype = "sine"\n')
    gas = tmp_path / "bad_gas.toml"
    gas.write_text(
        '[selection]\nmodel = "chipping_hammer"\ninherits = "%s"\n[parameters]\nn_gas = "2.5 1"\n'
        % (SCENARIOS.parent / "models_mjcf/chipping_hammer/params/sds_max.toml")
    )
    bad = scenario.parse(text.replace('model = "chipping_hammer"', f'model = "chipping_hammer"\nparams = "{gas}"'))
    with pytest.raises(HavSimError, match="n_gas .* not physical"):
        pipeline.run_scenario(bad, tmp_path / "y.mcap")


def check_recorded_engine(run: dict, condition: str) -> None:
    """The compiled engine reproduces, at the recorded 1e-5 s step, the blow energy, a_hw and
    a_rms of a condition recorded with the earlier Python-callback engine within 0.5 %.

    Before the tool forces became compiled callbacks, each chipping_hammer_coupled_*
    condition was run with the Python-callback engine (tests/data/coupled_baseline.json
    records how). The recorded blow energy was sampled at the first step start inside the
    contact; the logs keep that figure as contact_step_energy_j for this comparison.
    """
    recorded = json.loads((Path(__file__).parents[1] / "data" / "coupled_baseline.json").read_text())
    ref = recorded["runs_2s"][f"chipping_hammer_coupled_{condition}"]
    assert run["stats"]["contact_step_energy_j_mean"] == pytest.approx(ref["energy_j"], rel=5e-3)
    assert run["summary"].a_hw == pytest.approx(ref["a_hw"], rel=5e-3)
    assert run["summary"].a_rms == pytest.approx(ref["a_rms"], rel=5e-3)
    assert run["stats"]["blows"] == ref["blows"]
    assert run["ledger"]["residual"] / run["ledger"]["motor_work"] == pytest.approx(ref["residual"], rel=0.05)


@pytest.mark.parametrize("condition", ["low_speed_78N", "low_speed_118N"])
def test_same_physics_as_the_recorded_engine(request, condition):
    """Low speed, on the shared runs; high speed in tests/validation/test_coupled_conditions.py."""
    check_recorded_engine(
        request.getfixturevalue({"low_speed_78N": "low_78", "low_speed_118N": "low_118"}[condition]), condition
    )
