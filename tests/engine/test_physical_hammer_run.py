"""One short coupled run of the physical hammer (chipping_hammer_physical) against physical statements.

Two crank turns at 2600 blows/min after one turn of settle: too short for a steady state
(the push balance over whole turns is the long runs' check), long enough for what must hold
at every instant. References, each independent of the code under test: the energy ledger
(motor work = stored change + every loss, RK4's own integration of each power); Newton's
second law for the tool over the turns (hand force - work force = rate of change of its
momentum); the striker's mass from its blows (2 E / v^2) against the steel rod's rho A L;
an elastic face (no restitution law: nothing lost at the striker-chisel face); and the collar
ring's standard-linear-solid damper, booked in the ledger as a loss of its own.
"""

import json
from pathlib import Path

import pytest
from mcap.reader import make_reader

from hav_sim import scenario
from hav_sim.engine import rod
from hav_sim.io import mcap_log
from hav_sim.runner import pipeline

SCENARIO = Path(__file__).resolve().parents[2] / "scenarios" / "chipping_hammer_coupled_high_speed_78N.toml"
#: The striker the model states (tools/build_physical_hammer.py, params [source.dimensions]).
BORE_M, STRIKER_KG = 0.037, 0.33


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    text = SCENARIO.read_text().replace('model = "chipping_hammer"', 'model = "chipping_hammer_physical"')
    turn = 60.0 / 2600.0  # one crank turn, s
    scn = scenario.parse(text, SCENARIO).with_overrides(duration_s=3.5 * turn, settle_s=turn)
    out = tmp_path_factory.mktemp("physical") / "run.mcap"
    summary = pipeline.run_scenario(scn, out)  # warns: the hand-arm set at 78 N is extrapolated (25-75 N)
    log = mcap_log.read_log(out)
    with open(out, "rb") as f:
        blows = [json.loads(m.data) for _, _, m in make_reader(f).iter_messages(topics=["/hav/blows"])]
    return summary, json.loads(log.metadata["hav_sim.tool"]["invariants"]), blows


def test_the_ledger_closes_and_the_ring_books_its_loss(run):
    summary, inv, _ = run
    assert abs(summary.energy_closure) < 0.01
    e = inv["energy_per_blow"]
    assert abs(e["residual_j"]) < 0.01 * e["motor_work_j"]
    contacts, tool = e["destinations"]["contacts"]["parts"], e["destinations"]["tool"]["parts"]
    # the elastic face: the striker-chisel contact is a spring alone, it loses nothing (the
    # absorber's contact has its restitution 0.2, and loses)
    assert contacts["striker_chisel"]["j"] == 0.0 and contacts["chisel_anvil"]["j"] > 0.0
    # the collar ring's Kelvin-Voigt damper is a loss of its own, and a real one
    assert tool["collar_stop_kv"]["j"] > 0.0


def test_newton_for_the_tool_and_the_striker_rods_mass(run):
    _, inv, blows = run
    p = inv["push"]
    assert inv["window"]["turns"] == 2
    # hand - work = dp/dt over the window, up to the quadrature of the step-start forces
    assert abs(p["balance_residual_n"]) < 0.01 * p["push_n"]
    # the striker is the whole rod: its mass from each blow's energy and speed
    m_rod = rod.rod_mass(BORE_M, rod.striker_length(STRIKER_KG, BORE_M))
    assert inv["blow_momentum"]["striker_mass_kg"] == pytest.approx(m_rod, rel=1e-9)
    fast = [b for b in blows if b["impact_velocity_m_s"] > 1.0]
    assert fast
    for b in fast:
        assert 2 * b["energy_j"] / b["impact_velocity_m_s"] ** 2 == pytest.approx(STRIKER_KG, rel=1e-6)
