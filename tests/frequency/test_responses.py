"""Frequency responses of the compiled models against the hand-written equations.

DPMI (total, finger side, palm side), apparent mass and every transmissibility of the
linearized MuJoCo model equal Eqs. 4.15-4.20 evaluated independently
(``reference_equations``) to 1e-8 relative: the two are the same linear system, so the
only difference is rounding.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

import reference_equations as ref
from helpers import parameter_files, run_cli, si_values
from hav_sim.frequency import biodynamics
from hav_sim.model import assembly, params
from hav_sim.frequency.biodynamics import frf_document

FREQS = np.geomspace(2.5, 1000.0, 60)
RTOL = 1e-8


def _close(actual, desired, what):
    np.testing.assert_allclose(actual, desired, rtol=RTOL, atol=RTOL * np.max(np.abs(desired)), err_msg=what)


@pytest.mark.parametrize(
    "model, outputs", [("bent_arm", ref.bent_arm_outputs), ("extended_arm", ref.extended_arm_outputs)]
)
@pytest.mark.parametrize("which", ["default", "all"])
def test_outputs_match_equations(model, outputs, which):
    files = parameter_files(model) if which == "all" else [None]
    for path in files:
        ps = params.load(path) if path else None
        asm = assembly.handle_driven(model, ps)
        p = si_values(path) if path else asm.values["hand_arm"]
        want = outputs(p, freqs_hz=FREQS)
        r = biodynamics.respond(asm, FREQS)
        _close(biodynamics.dpmi(asm, r), want["dpmi"], f"{model} dpmi")
        _close(biodynamics.dpmi(asm, r, "fingers"), want["dpmi_fingers"], f"{model} dpmi_fingers")
        _close(biodynamics.dpmi(asm, r, "palm"), want["dpmi_palm"], f"{model} dpmi_palm")
        _close(biodynamics.apparent_mass(asm, r), want["dpmi"] / (2j * np.pi * FREQS), f"{model} apparent mass")
        got = biodynamics.transmissibility(asm, r)
        expected = {k: v for k, v in want.items() if k.endswith(("_z", "_y"))}
        assert set(got) == set(expected)
        for key, val in expected.items():
            _close(got[key], val, f"{model} {key}")
        if which == "default":
            break


def test_total_dpmi_is_drive_reaction():
    """Sum of the contact forces = the force the drive applies on grip_z (Eq. 4.20)."""
    from hav_sim.model import linear

    asm = assembly.handle_driven("bent_arm")
    r = biodynamics.respond(asm, FREQS)
    reaction = linear.driven_force(r.lin, FREQS, r.q)
    _close(biodynamics.dpmi(asm, r), reaction / (2j * np.pi * FREQS), "reaction")


def test_iso10068_dpmi():
    asm = assembly.handle_driven("iso10068")
    r = biodynamics.respond(asm, FREQS)
    _close(biodynamics.dpmi(asm, r), ref.iso10068_dpmi(ref.ISO10068, FREQS), "iso10068 dpmi")


def test_bare_handle_apms():
    h = ref.handle_chain(**ref.HANDLE_CH2)
    asm = assembly.fixture_driven(None)
    f = np.geomspace(10, 3000, 80)
    r = biodynamics.respond(asm, f)
    _close(biodynamics.apms(asm, r, "b"), h["apms_b"](f), "APMS b")
    _close(biodynamics.apms(asm, r, "h"), h["apms_h"](f), "APMS h")


def test_frf_cli_json_contract_and_values():
    res = run_cli("frf", "bent_arm", "--json", "--points", "40")
    assert res.returncode == 0, res.stderr
    doc = json.loads(res.stdout)
    f = np.array(doc["frequency_hz"])
    assert f.size == 40 and f[0] == pytest.approx(2.5) and f[-1] == pytest.approx(1000.0)
    want = ref.bent_arm_outputs(ref.TABLE_4_4_AFTER, freqs_hz=f)
    for key in ("dpmi", "dpmi_fingers", "dpmi_palm"):
        np.testing.assert_allclose(doc[key]["magnitude"], np.abs(want[key]), rtol=1e-6)
        np.testing.assert_allclose(doc[key]["phase_deg"], np.degrees(np.angle(want[key])), atol=1e-5)
    assert set(doc["transmissibility"]) == {"wrist_z", "elbow1_z", "elbow2_z", "shoulder_z"}
    for key, val in doc["transmissibility"].items():
        np.testing.assert_allclose(val["magnitude"], np.abs(want[key]), rtol=1e-6)
        np.testing.assert_allclose(val["phase_deg"], np.degrees(np.angle(want[key])), atol=1e-5)


def test_extended_arm_frf_document_has_y_outputs():
    doc = frf_document(assembly.handle_driven("extended_arm"), FREQS)
    assert {"wrist_y", "elbow1_y", "elbow2_y", "shoulder_y"} <= set(doc["transmissibility"])
    # The thesis: y_h transmissibility is tiny in this model.
    assert max(doc["transmissibility"]["wrist_y"]["magnitude"]) < 0.05


def test_frf_csv():
    res = run_cli("frf", "iso10068", "--csv", "--points", "5")
    assert res.returncode == 0, res.stderr
    rows = res.stdout.strip().splitlines()
    assert rows[0].startswith("frequency_hz,dpmi_magnitude,dpmi_phase_deg")
    assert len(rows) == 6
