"""The API's results as tables (pandas, xarray), its one FRF convention, and the model as a state space.

Each conversion is checked value for value against the result it converts (exact: the
tables hold the result's own numbers); the FRFs against the JSON the CLI writes (the same
lists, bit for bit); the state space against the frequency-domain core it must reproduce
(Model.frf, to 1e-9) and python-control's own evaluation of it.
"""

from __future__ import annotations

import json
import warnings

import numpy as np
import pytest

import hav_sim as hs
from hav_sim import analysis as analysis_mod
from hav_sim.frequency import biodynamics
from helpers import mini_scenario

MINI = mini_scenario()
F = np.geomspace(2.5, 1000.0, 40)


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    folder = tmp_path_factory.mktemp("tables")
    (folder / "mini.toml").write_text(MINI)
    log = hs.run(folder / "mini.toml", folder / "mini.mcap")
    # the analysis layer's own document (what `hav-sim analyze --json` prints), and the API's view of it
    doc = analysis_mod.analyze(log, (2.5, 500.0), 4.0)
    return log, doc, hs.analyze(log, (2.5, 500.0), resolution_hz=4.0)


@pytest.fixture(scope="module")
def arm():
    return hs.load_model("bent_arm")


def _same(a, b) -> bool:
    return np.array_equal(np.asarray(a), np.asarray(b))


def test_model_frf_tables_hold_its_complex_responses(arm):
    r = arm.frf(F)
    df, ds = r.to_dataframe(), r.to_xarray()
    assert r.tables == ["frf"] and df.index.name == "frequency_hz [Hz]" and _same(df.index, F)
    assert ds["frequency_hz"].attrs["units"] == "Hz" and _same(ds["frequency_hz"], F)
    want = {
        "dpmi": ("N s/m", r["dpmi"]),
        "dpmi_palm": ("N s/m", r["dpmi_palm"]),
        "apparent_mass": ("kg", r["apparent_mass"]),
    }
    want |= {f"transmissibility_{k}": ("1", v) for k, v in r["transmissibility"].items()}
    assert set(ds.data_vars) == set(want) | {"dpmi_fingers"}
    for name, (unit, values) in want.items():
        assert df[f"{name} [{unit}]"].dtype == complex and _same(df[f"{name} [{unit}]"], values), name
        assert ds[name].attrs["units"] == unit and _same(ds[name], values), name
    assert df.attrs["units"]["dpmi [N s/m]"] == "N s/m"


def test_analysis_tables_hold_its_values(run):
    _, doc, result = run
    assert result.tables[0] == "frf" and {"frf_model", "excitation_psd", "third_octave_acceleration", "vpa"} <= set(
        result.tables
    )
    frf = result.to_dataframe()
    assert _same(frf.index, doc["frf"]["frequency_hz"])
    curve = doc["frf"]["dpmi"]
    assert _same(frf["dpmi [N s/m]"], np.asarray(curve["magnitude"]) * np.exp(1j * np.radians(curve["phase_deg"])))
    vpa = result.to_dataframe("vpa")
    for key in ("vpa_time_mw", "vpa_frequency_mw", "difference_pct"):
        unit = "%" if key.endswith("pct") else "mW"
        assert vpa[f"{key} [{unit}]"].to_dict() == doc[key], key
    bands = result.to_xarray("third_octave_acceleration")
    assert _same(bands["center_hz"], doc["third_octave_acceleration"]["center_hz"])
    assert bands["rms"].attrs["units"] == "m/s^2" and _same(bands["rms"], doc["third_octave_acceleration"]["rms"])


def test_an_analysis_gives_every_response_as_a_complex_frf(run):
    _, doc, result = run
    dpmi = result["frf"]["dpmi"]
    assert isinstance(dpmi, hs.FRF) and dpmi.dtype.kind == "c" and dpmi.unit == "N s/m"
    assert result["frf"]["transmissibility"]["wrist_z"].unit == "1" and result["frf"]["apparent_mass"].unit == "kg"
    # magnitude and phase are the JSON's numbers, not recomputed; to_dict() is the JSON itself
    assert dpmi.magnitude.tolist() == doc["frf"]["dpmi"]["magnitude"]
    assert dpmi.phase_deg.tolist() == doc["frf"]["dpmi"]["phase_deg"]
    assert json.loads(json.dumps(result.to_dict())) == json.loads(json.dumps(doc))


def test_model_frf_to_dict_is_the_cli_json(arm):
    r = arm.frf(F)
    cli = json.loads(json.dumps(biodynamics.frf_document(arm.assembly, F)))
    mine = json.loads(json.dumps(r.to_dict()))
    for key in ("frequency_hz", "dpmi", "dpmi_fingers", "apparent_mass", "transmissibility"):
        assert mine[key] == cli[key], key
    h = r["dpmi"]
    assert _same(h.magnitude, np.abs(np.asarray(h))) and _same(h.phase_deg, np.degrees(np.angle(np.asarray(h))))
    assert np.all(np.abs(np.diff(h.phase_unwrapped_deg)) < 180)


def test_the_old_curve_keys_warn_at_the_callers_line(run):
    _, doc, result = run
    with pytest.warns(DeprecationWarning, match=r"frf\['magnitude'\] is deprecated.*frf.magnitude") as caught:
        old = result["frf"]["dpmi"]["magnitude"]
    assert caught[0].filename == __file__
    assert old.tolist() == doc["frf"]["dpmi"]["magnitude"]
    with pytest.raises(hs.HavSimError, match=r"^FRF\['gain'\]: .*magnitude, phase_deg \(attributes\)$"):
        result["frf"]["dpmi"]["gain"]


def test_modes_vpa_matrices_and_exposure_tables(arm):
    modes = arm.modes()
    df = modes.to_dataframe()
    assert _same(df["natural_hz [Hz]"], [m.natural_hz for m in modes])
    damped = df["damped_hz [Hz]"].to_numpy()
    assert [None if np.isnan(d) else d for d in damped] == [m.damped_hz for m in modes]
    shapes = modes.to_xarray()
    for i, m in enumerate(modes):
        assert [float(shapes[f"shape_{d}"][i]) for d in ("finger_z", "palm_z")] == list(m.shape[:2])
        assert shapes["dominant_dof"].values[i] == m.dominant_dof
    power = arm.vpa(1.0)
    assert power.to_dataframe()["vpa_mw [mW]"].to_dict() == dict(power)
    m = arm.matrices()
    assert _same(m.to_dataframe("K").to_numpy(), m.K) and list(m.to_dataframe("K").columns) == [
        f"{d} [N/m (N m/rad)]" for d in m.dof_names
    ]
    assert _same(m.to_xarray()["M"], m.M) and list(m.to_xarray()["row"].values) == list(m.dof_names)
    e = hs.exposure([(4.6, 2.0), (3.0, 4.0)])
    assert e.to_dataframe("tasks")["a8_m_s2 [m/s^2]"].tolist() == [t["a8_m_s2"] for t in e["tasks"]]


def test_log_tables_are_its_channels_over_time(run):
    log = hs.read_log(run[0], channels=["drive_acc_z", "grip_vel_z", "driving_point_force_z"])
    df, ds = log.to_dataframe(), log.to_xarray()
    assert df.index.name == "time_s [s]" and _same(df.index, log.time_s["drive_acc_z"])
    for name in log.channels:
        assert _same(df[f"{name} [{log.units[name]}]"], log.channels[name]) and _same(ds[name], log.channels[name])
        assert ds[name].attrs["units"] == log.units[name]
    assert ds["time_s"].attrs["units"] == "s" and df.attrs["units"]["drive_acc_z [m/s^2]"] == "m/s^2"


def test_a_table_that_is_not_there_is_a_one_line_error(arm):
    with pytest.raises(hs.HavSimError, match=r"^table: got 'nope' \(allowed: one of frf\)$"):
        arm.frf(F).to_dataframe("nope")
    with pytest.raises(hs.HavSimError, match=r"^Result: this result has no table"):
        hs.Result({"model": "bent_arm"}).to_xarray()
    with pytest.raises(hs.HavSimError, match="frequency_hz"):
        arm.to_state_space().frequency_response([-1.0])


@pytest.mark.parametrize("name", ["bent_arm", "iso10068"])
def test_state_space_reproduces_the_frequency_core(name):
    arm = hs.load_model(name)
    ss = arm.to_state_space()
    r = arm.frf(F)
    n = arm.matrices().M.shape[0]
    assert ss.A.shape == (2 * n, 2 * n) and ss.B.shape == (2 * n, 1) and ss.D.shape == (len(ss.outputs), 1)
    assert ss.inputs == ("handle_acc",) and ss.input_units == ("m/s^2",)
    h = dict(zip(ss.outputs, np.moveaxis(ss.frequency_response(F)[:, :, 0], 1, 0)))
    jw = 2j * np.pi * F
    np.testing.assert_allclose(h["driving_point_force"], r["apparent_mass"], rtol=1e-9)
    np.testing.assert_allclose(jw * h["driving_point_force"], r["dpmi"], rtol=1e-9)
    for c in arm.assembly.annotations.contacts if name == "bent_arm" else ():
        np.testing.assert_allclose(jw * h[f"driving_point_force_{c}"], r[f"dpmi_{c}"], rtol=1e-9)
    for out, t in r["transmissibility"].items():
        np.testing.assert_allclose(h[f"{out}_acc"], t, rtol=1e-9)
    sys = ss.to_control()
    assert list(sys.input_labels) == list(ss.inputs) and list(sys.output_labels) == list(ss.outputs)
    theirs = np.moveaxis(sys(jw, squeeze=False), 2, 0)
    np.testing.assert_allclose(theirs, ss.frequency_response(F), rtol=1e-12)
    assert len(repr(ss)) <= 2000


def test_warnings_filter_of_the_deprecation_is_the_callers():
    h = hs.FRF.from_magnitude_phase([2.0], [90.0], "N s/m")
    with warnings.catch_warnings():
        warnings.simplefilter("error", DeprecationWarning)
        with pytest.raises(DeprecationWarning):
            h["phase_deg"]
    assert h.magnitude.tolist() == [2.0] and h.phase_deg.tolist() == [90.0] and abs(h[0] - 2j) < 1e-15


def test_acceleration_drive_matches_base_motion_with_inertial_coupling():
    # the shipped models have no mass coupling to the handle (M_fb = 0); a coupled M, C, K
    # (symmetric positive definite, as any linearization gives) exercises the -M_fb u term
    from hav_sim.model import linear

    rng = np.random.default_rng(0)
    n = 5
    a, c, k = (rng.normal(size=(n, n)) for _ in range(3))
    M, C, K = a @ a.T + n * np.eye(n), c @ c.T + np.eye(n), 1e3 * (k @ k.T + n * np.eye(n))
    lin = linear.LinearModel(M, C, K, tuple(f"j{i}" for i in range(n)), 2, np.array([0, 1, 3, 4]))
    A, B = linear.acceleration_drive(lin)
    w = 2 * np.pi * F
    x = np.linalg.solve(1j * w[:, None, None] * np.eye(2 * n) - A, np.broadcast_to(B, (F.size, 2 * n, 1)))[..., 0]
    # q per unit handle displacement Z, times Z = a / (-w^2): per unit handle acceleration
    want = linear.base_motion_response(lin, F) / -(w[:, None] ** 2)
    np.testing.assert_allclose(x[:, :n], want, rtol=1e-9)
    np.testing.assert_allclose(x[:, n:], 1j * w[:, None] * want, rtol=1e-9)
