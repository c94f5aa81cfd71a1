"""A coupled tool run's invariants (issue 26, item 6), over whole crank turns after the settle.

References, each independent of the code under test: Newton's second law for the tool
(hand force - work force = rate of change of its momentum), the logged driving-point
force (another code path, on the output samples), the per-blow messages on /hav/blows
(the momentum flux recomputed from them, the striker's mass from each blow's 2 E / v^2),
the striker's impulse-momentum balance (the mean impact-contact force equals the flux of
the blows' momentum: the seal has no friction in the estimate set) and the /hav/energy
ledger channels (the per-destination ledger regrouped into the ledger's loss groups).
"""

import json
import math
from pathlib import Path

import numpy as np
import pytest
from mcap.reader import make_reader

from hav_sim import scenario
from hav_sim.io import mcap_log
from hav_sim.runner import pipeline

SCENARIO = Path(__file__).resolve().parents[2] / "scenarios" / "chipping_hammer_coupled_high_speed_78N.toml"


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    scn = scenario.load(SCENARIO).with_overrides(duration_s=1.0, settle_s=0.5)
    out = tmp_path_factory.mktemp("invariants") / "run.mcap"
    summary = pipeline.run_scenario(scn, out)  # warns: the hand-arm set at 78 N is extrapolated (25-75 N)
    log = mcap_log.read_log(out)
    with open(out, "rb") as f:
        blows = [json.loads(m.data) for _, _, m in make_reader(f).iter_messages(topics=["/hav/blows"])]
    run_meta = log.metadata["hav_sim.run"]
    return {
        "summary": summary,
        "log": log,
        "inv": json.loads(log.metadata["hav_sim.tool"]["invariants"]),
        "blows": blows,
        "dt": float(run_meta["timestep_s"]),
        "crank_hz": json.loads(run_meta["excitation"])["crank_hz"],
        "settle_s": float(run_meta["settle_s"]),
        "duration_s": float(run_meta["duration_s"]),
    }


def test_push_balance_over_whole_turns(run):
    inv, dt, f = run["inv"], run["dt"], run["crank_hz"]
    w, p = inv["window"], inv["push"]
    # whole turns: from the first turn boundary after the settle, each end within half a step of k / f
    assert w["turns"] >= 20 and w["turns"] == round(w["turns"])
    assert w["start_s"] == pytest.approx(math.ceil(run["settle_s"] * f) / f, abs=0.5 * dt)
    assert w["span_s"] == pytest.approx(w["turns"] / f, abs=dt) and w["end_s"] <= run["duration_s"]
    ratio = p["work_to_push"]
    print(f"work-contact force / push = {ratio:.5f} ({p['work_force_n']:.3f} N of {p['push_n']:g} N)")
    assert math.isfinite(ratio) and ratio == pytest.approx(p["work_force_n"] / 78.0, rel=1e-12)
    assert (abs(ratio - 1) > 0.01) == bool(inv["warnings"])
    assert any(line.startswith("invariants over") for line in run["summary"].lines)
    # Newton for the tool: what the quadrature of the forces leaves must be far below the 1 % check
    assert abs(p["balance_residual_n"]) < 2e-3 * p["push_n"]
    # the hand's mean force as the log's driving-point channel has it (the force on the hand: -)
    fs = run["log"].sample_rate_hz
    i0, i1 = round(w["start_s"] * fs), round(w["end_s"] * fs)
    logged = -float(np.mean(run["log"].channels["driving_point_force_z"][i0:i1]))
    assert logged == pytest.approx(p["hand_force_n"], rel=1e-3)


def test_momentum_flux_from_the_blow_messages(run):
    inv = run["inv"]
    w, b = inv["window"], inv["blow_momentum"]
    sel = [m for m in run["blows"] if w["start_s"] <= m["time_s"] < w["end_s"]]
    assert len(sel) == b["blows"] == w["turns"]  # one blow per turn
    mass = np.array([2 * m["energy_j"] / m["impact_velocity_m_s"] ** 2 for m in sel])
    assert mass == pytest.approx(b["striker_mass_kg"], rel=1e-9)
    flux = sum(mi * (m["impact_velocity_m_s"] + m["rebound_velocity_m_s"]) for mi, m in zip(mass, sel)) / w["span_s"]
    assert b["flux_n"] == pytest.approx(flux, rel=1e-9)
    assert b["flux_to_push"] == pytest.approx(flux / 78.0, rel=1e-9)
    # the striker hands on what it loses in the contact: its impulse is the mean impact-contact force
    assert b["flux_n"] == pytest.approx(inv["push"]["impact_force_n"], rel=0.01)


def test_ledger_per_destination_sums_to_the_per_blow_totals(run):
    e = run["inv"]["energy_per_blow"]
    dest = e["destinations"]
    assert sum(d["j"] for d in dest.values()) == pytest.approx(e["dissipated_j"], rel=1e-9)
    for d in dest.values():
        assert sum(p["j"] for p in d["parts"].values()) == pytest.approx(d["j"], rel=1e-9, abs=1e-12)
        assert d["pct_of_blow"] == pytest.approx(100 * d["j"] / e["blow_energy_j"], rel=1e-9, abs=1e-12)
    assert e["dissipated_j"] + e["stored_change_j"] + e["residual_j"] == pytest.approx(e["motor_work_j"], rel=1e-9)
    assert set(dest["contacts"]["parts"]) == {"striker_chisel", "chisel_anvil", "nose_buffer", "chisel_retainer"}
    # Regrouped into the ledger's loss groups (the model's: impact face; tip contact + ball column;
    # hand-arm; the rest), they match the /hav/energy channels between the output samples nearest
    # the window's ends (half a sample period, 50 us, off each end: between blows).
    parts = {k: p["j"] for d in dest.values() for k, p in d["parts"].items()}
    groups = {
        "impact": parts["striker_chisel"],
        "absorber": parts["chisel_anvil"] + parts["absorber"],
        "hand_arm": dest["hand_arm"]["j"],
    }
    groups["tool"] = e["dissipated_j"] - sum(groups.values())
    log, w = run["log"], run["inv"]["window"]
    i0, i1 = round(w["start_s"] * log.sample_rate_hz), round(w["end_s"] * log.sample_rate_hz)
    for g, value in groups.items():
        ch = log.channels[f"loss_{g}_j"]
        assert value == pytest.approx((ch[i1] - ch[i0]) / e["blows"], rel=1e-3), g
