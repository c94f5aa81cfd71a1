"""The CLI's JSON contract (README, "CLI reference"), checked against the reference equations."""

from __future__ import annotations

import json

import numpy as np

import pytest

import reference_equations as ref
from helpers import run_cli

MODE_KEYS = {"natural_hz", "damped_hz", "damping_ratio", "dominant_dof"}


@pytest.mark.parametrize(
    "model, mck, p, n",
    [
        ("bent_arm", ref.bent_arm_mck, ref.TABLE_4_4_AFTER, 6),
        ("extended_arm", ref.extended_arm_mck, ref.TABLE_4_7_COMBINED, 7),
    ],
)
def test_modes_json(model, mck, p, n):
    res = run_cli("modes", model, "--json")
    assert res.returncode == 0, res.stderr
    doc = json.loads(res.stdout)
    assert doc["model"] == model
    modes = doc["modes"]
    assert len(modes) == n and all(MODE_KEYS <= set(m) for m in modes)
    natural = [m["natural_hz"] for m in modes]
    assert natural == sorted(natural, reverse=True)
    M, C, K = mck(p)
    fn, _ = ref.undamped_modes(M, K)
    assert natural == pytest.approx(list(fn), rel=5e-3)  # acceptance: within 0.5 %
    fd, _ = ref.damped_modes(M, C, K)
    got = sorted(m["damped_hz"] for m in modes if m["damped_hz"] is not None)
    assert got == pytest.approx(sorted(fd), rel=5e-3)
    for m in modes:
        if m["damped_hz"] is None:
            assert m["damping_ratio"] > 1.0
        else:
            assert 0.0 < m["damping_ratio"] < 1.0


def test_modes_iso10068_json():
    doc = json.loads(run_cli("modes", "iso10068", "--json").stdout)
    damped = sorted((m["damped_hz"], m["damping_ratio"]) for m in doc["modes"])
    assert damped[0] == pytest.approx((4.81, 0.77), rel=0.01)
    assert damped[1] == pytest.approx((87.32, 0.67), rel=0.01)


def test_modes_fit_and_forces_select_tables():
    doc = json.loads(run_cli("modes", "bent_arm", "--fit", "dpmi", "--grip", "50", "--json").stdout)
    assert doc["parameters"]["hand_arm"]["table"] == "Table 4.10"
    doc = json.loads(run_cli("modes", "bent_arm", "--stage", "before_sensitivity", "--json").stdout)
    assert doc["parameters"]["hand_arm"]["file"] == "table_4_4_combined_before.toml"
    natural = [m["natural_hz"] for m in doc["modes"]]
    # Table 4.5 "before sensitivity" column (+-4 %, see test_thesis_tables).
    assert sorted(natural) == pytest.approx(sorted([142.77, 73.31, 99.09, 17.72, 11.22, 3.31]), rel=0.04)


def test_handle_json():
    res = run_cli("handle", "--json")
    assert res.returncode == 0, res.stderr
    doc = json.loads(res.stdout)
    assert {"fn_hz", "second_mode_hz", "k_h", "c_h", "fl_base_hz", "fl_handle_hz"} <= set(doc)
    h = ref.handle_chain(**ref.HANDLE_CH2)
    assert doc["k_h"] == pytest.approx(h["k_h"], rel=5e-3)
    assert doc["c_h"] == pytest.approx(h["c_h"], rel=5e-3)
    assert doc["second_mode_hz"] == pytest.approx(h["f2_hz"], rel=5e-3)

    f = np.arange(10.0, 1500.0, 0.25)
    assert doc["fl_base_hz"] == pytest.approx(ref.limiting_frequency(f, h["apms_b"](f)), abs=0.3)
    assert doc["fl_handle_hz"] == pytest.approx(ref.limiting_frequency(f, h["apms_h"](f)), abs=0.3)


def test_human_readable_output():
    res = run_cli("modes", "bent_arm")
    assert res.returncode == 0 and "natural (Hz)" in res.stdout and "Table 4.4" in res.stdout
    res = run_cli("handle")
    assert res.returncode == 0 and "f_L" in res.stdout


def test_handle_design():
    """#7 item 3: the required f_n is consistent with the model's own f_L relation (Table 2.6)."""
    res = run_cli("handle", "--design", "--fmax", "1000", "--json")
    assert res.returncode == 0, res.stderr
    doc = json.loads(res.stdout)
    # Table 2.6 (model): f_n / f_L = 1305/290, 2000/445, 4000/875 (base); 1305/685, 2000/1045, 4000/2100 (handle).
    base = np.mean([1305 / 290, 2000 / 445, 4000 / 875])
    handle = np.mean([1305 / 685, 2000 / 1045, 4000 / 2100])
    assert doc["ratio_base"] == pytest.approx(base, rel=0.02)
    assert doc["ratio_handle"] == pytest.approx(handle, rel=0.02)
    from hav_sim.frequency.fixture import handle_document

    check = handle_document(doc["fn_base_hz"])
    assert check["fl_base_hz"] == pytest.approx(1000.0, rel=1e-3)
    res = run_cli("handle", "--design")
    assert res.returncode == 2 and "--fmax" in res.stderr
