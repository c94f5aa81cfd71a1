"""The glove element and the virtual ISO 10819:2013 test (issue 28, item 2).

References: a hand-written 4-DOF solution of the gloved ISO 10068:2012 z_h model (the splice's
topology, independent of it), the driving-point power identity (Eq. 1.3) with the glove's own
damper, the criteria of ISO 10819:2013 (TR_M <= 0.90 and TR_H <= 0.60) and the published
shape of a soft glove's TR. The time-domain TR is checked against the exact one on three bands
here and on all 18 in tests/validation/test_glove_iso10819.py.
"""

from __future__ import annotations

import json
import tomllib

import numpy as np
import pytest

from helpers import run_cli
from hav_sim.errors import HavSimError
from hav_sim.frequency import biodynamics, vpa
from hav_sim.frequency import glove as fglove
from hav_sim.model import assembly, linear
from hav_sim.model import glove as glove_model
from hav_sim.runner import glove as shaker

BANDS = np.array(fglove.BANDS_HZ, dtype=float)
GLOVES = glove_model.glove_names()


@pytest.fixture(scope="module")
def tests():
    return {name: fglove.glove_test(name) for name in GLOVES}


def _tendon(asm, name):
    return complex(*linear.tendon_stiffness_damping(asm.model, name))


def test_splice_matches_a_hand_written_4dof_model():
    """Gloved ISO 10068:2012 z_h: x1 arm, x2 fingers, xa adapter (m_a + m3 + half the palm layer),
    xf finger layer (m4 + half its layer); springs k + j w c written out from the bare model's values."""
    g = glove_model.load("gel_av")
    bare = assembly.handle_driven("iso10068_2012_z")
    mass = {b: float(bare.model.body(b).mass[0]) for b in ("arm", "fingers", "palm_skin", "finger_skin")}
    f = np.array([25.0, 80.0, 250.0, 1000.0])
    got = fglove.adapter_transfer(glove_model.gloved("iso10068_2012_z", g), f)
    lay_p, lay_f = g.layers["palm"], g.layers["fingers"]
    m = np.diag([mass["arm"], mass["fingers"], glove_model.ADAPTER_KG + mass["palm_skin"] + lay_p.mass_kg,
                 mass["finger_skin"] + lay_f.mass_kg])  # fmt: skip
    want = []
    for w in 2 * np.pi * f:
        k = {
            t: _tendon(bare, t).real + 1j * w * _tendon(bare, t).imag
            for t in ("arm_earth", "palm_pad", "finger_link", "finger_pad")
        }
        gp, gf = lay_p.stiffness_n_m + 1j * w * lay_p.damping_ns_m, lay_f.stiffness_n_m + 1j * w * lay_f.damping_ns_m
        D = (
            np.array(
                [
                    [k["arm_earth"] + k["palm_pad"] + k["finger_link"], -k["finger_link"], -k["palm_pad"], 0],
                    [-k["finger_link"], k["finger_link"] + k["finger_pad"], 0, -k["finger_pad"]],
                    [-k["palm_pad"], 0, k["palm_pad"] + gp, 0],
                    [0, -k["finger_pad"], 0, k["finger_pad"] + gf],
                ]
            )
            - w**2 * m
        )
        want.append(np.linalg.solve(D, [0, 0, gp, gf])[2])
    np.testing.assert_allclose(got, want, rtol=1e-9)


def test_bare_adapter_rides_on_the_handle():
    asm = glove_model.gloved("bent_arm", None)
    f = fglove.line_grid(5.0)
    assert np.max(np.abs(fglove.adapter_transfer(asm, f) - 1.0)) < 1e-12
    assert "glove" not in asm.annotations.substructures


@pytest.mark.parametrize("model", ["bent_arm", "extended_arm", "iso10068_2012_x", "iso10068_2012_z"])
def test_power_absorbed_includes_the_glove(model):
    """Eq. 1.3 on the gloved model: the dampers' power, the glove's among them, is the driving-point power."""
    asm = glove_model.gloved(model, glove_model.load("air_av"))
    f = np.geomspace(20.0, 1500.0, 4001)
    dens = vpa.power_density(asm, f, 1.0)
    total = sum(np.trapezoid(v, f) for v in dens.values())
    r = biodynamics.respond(asm, f)
    dp = np.trapezoid(np.real(biodynamics.dpmi(asm, r)) / r.omega**2, f)
    assert total == pytest.approx(dp, rel=1e-9)
    assert asm.annotations.substructures["glove"] == ("glove_palm", "glove_fingers")


def test_every_glove_is_transparent_at_the_lowest_bands(tests):
    """Gloves barely change the hand's vibration at low frequency (published; 25 and 31.5 Hz here,
    the 40-50 Hz bands depart for the soft gloves: docs/tutorials/glove.md, "What the model shows")."""
    for name, t in tests.items():
        assert np.all(np.abs(t.tr[BANDS < 40] - 1.0) <= 0.1), (name, t.tr[BANDS < 40])


def test_thin_glove_is_transparent_below_63_hz_and_not_anti_vibration(tests):
    t = tests["work_thin"]
    assert np.all(np.abs(t.tr[BANDS < 63] - 1.0) <= 0.1)
    assert t.summary["tr_h"] > fglove.CRITERIA["tr_h"] and not t.summary["anti_vibration"]


def test_air_glove_is_anti_vibration_with_its_resonance_above_one(tests):
    t = tests["air_av"]
    assert t.summary["tr_h"] <= fglove.CRITERIA["tr_h"] and t.summary["anti_vibration"]
    mid = (BANDS >= 63) & (BANDS <= 400)
    assert t.tr[mid].max() > 1.0
    assert t.tr[-1] < 0.1  # isolation above its resonance: TR falls as 1/f^2


def test_tr_m_and_tr_h_are_the_band_means(tests):
    t = tests["gel_av"]
    assert t.summary["tr_m"] == pytest.approx(np.mean(t.tr[:10]), rel=1e-14)
    assert t.summary["tr_h"] == pytest.approx(np.mean(t.tr[9:]), rel=1e-14)
    at_limits = np.r_[np.full(9, 1.2), np.full(9, 0.6)]  # TR_M = (9 x 1.2 + 0.6) / 10 = 1.14
    assert not fglove.summarize(at_limits)["anti_vibration"]
    at_limits[:9] = (0.90 * 10 - 0.6) / 9  # TR_M = 0.90 exactly, TR_H = 0.60
    assert fglove.summarize(at_limits)["anti_vibration"]
    at_limits[-1] += 0.09  # TR_H = 0.61
    assert not fglove.summarize(at_limits)["anti_vibration"]


def test_tr_depends_on_the_spectrum_only_inside_each_band():
    """A spectrum that is flat inside every band but steps between bands leaves TR unchanged."""
    steps = fglove.band_edges()[0]

    def stepped(f):
        """one level per band"""
        return 10.0 ** np.searchsorted(steps, f)

    flat, other = fglove.glove_test("gel_av"), fglove.glove_test("gel_av", psd=stepped)
    np.testing.assert_allclose(other.tr, flat.tr, rtol=1e-12)
    assert other.vpa_w["gloved"]["total"] > 10 * flat.vpa_w["gloved"]["total"]


def test_shipped_gloves_state_their_sources():
    for name in GLOVES:
        table = tomllib.loads((glove_model.gloves_dir() / f"{name}.toml").read_text())
        assert 0.002 <= table["material"]["thickness_m"] <= 0.008, name
        for key in [*table["material"], "contact_area_m2"]:
            assert table["sources"].get(key), f"{name}: no source for {key}"


@pytest.mark.parametrize(
    "change, field",
    [
        ({"thickness_m": 0.0}, "material.thickness_m"),
        ({"modulus_pa": -3e5}, "material.modulus_pa"),
        ({"loss_factor": float("nan")}, "material.loss_factor"),
        ({"density_kg_m3": float("inf")}, "material.density_kg_m3"),
        (
            {"stiffness_per_area_n_m3": -5e7, "damping_per_area_ns_m3": 1e4, "modulus_pa": None},
            "material.stiffness_per_area_n_m3",
        ),
        ({"youngs": 1.0}, "material.youngs"),
    ],
)
def test_bad_glove_is_a_one_line_error_naming_the_field(tmp_path, change, field):
    table = tomllib.loads((glove_model.gloves_dir() / "gel_av.toml").read_text())
    table["material"].update(change)
    if change.get("modulus_pa", 0) is None:
        for key in ("modulus_pa", "loss_factor", "loss_factor_hz"):
            table["material"].pop(key)
    with pytest.raises(HavSimError) as err:
        glove_model.from_table(table, "bad")
    assert field in str(err.value) and "\n" not in str(err.value)


def test_a_model_without_palm_contact_is_refused():
    with pytest.raises(HavSimError, match="no hav:contact:palm"):
        glove_model.gloved("iso10068", glove_model.load("gel_av"))


def test_time_domain_tr_agrees_on_three_bands():
    """The virtual shaker (RK4, the engine's "auto" step) against the exact TR on the same lines."""
    r = shaker.shaker_tr("air_av", bands_hz=(31.5, 250, 1000))
    assert r["max_relative_error"] < 0.02, r["relative_error"]
    exact = fglove.glove_test("air_av", resolution_hz=2.5)
    np.testing.assert_allclose(r["tr_frequency"], exact.tr[[1, 10, 16]], rtol=1e-12)


def test_cli_list_and_test(tmp_path):
    listed = run_cli("glove", "--list", "--json")
    assert listed.returncode == 0 and [g["name"] for g in json.loads(listed.stdout)["gloves"]] == GLOVES
    res = run_cli("glove", "air_av", "--json", "--plot", str(tmp_path / "g.png"))
    assert res.returncode == 0, res.stderr
    doc = json.loads(res.stdout)
    assert doc["bands_hz"] == list(BANDS) and len(doc["tr"]) == 18 and doc["anti_vibration"] is True
    assert {"tr_m", "tr_h", "verdict"} <= set(doc) and "glove" in doc["vpa_w"]["gloved"]
    assert (tmp_path / "g.png").stat().st_size > 0
    again = run_cli("glove", "air_av", "--plot", str(tmp_path / "g.png"))
    assert again.returncode == 2 and len(again.stderr.splitlines()) == 1
    bad = tmp_path / "zero.toml"
    bad.write_text(
        (glove_model.gloves_dir() / "gel_av.toml").read_text().replace("thickness_m = 0.006", "thickness_m = 0")
    )
    res = run_cli("glove", str(bad))
    assert res.returncode == 2 and res.stderr.startswith("hav-sim: error: zero.toml: material.thickness_m: got 0")
