"""ISO 10068:2012: the Model 2 models per axis, the Annex A data, `hav-sim validate` and the fit target.

The expected values come from ``reference_iso2012`` (the printed tables typed by hand and
Model 2's equations written out, numpy only) and, for the 1998 model, from
``reference_equations``; hav-sim's numbers come from the compiled MJCF models through the
frequency-domain core.
"""

from __future__ import annotations

import doctest
import json
import re

import numpy as np
import pytest

import reference_equations as ref98
import reference_iso2012 as ref
from helpers import ROOT, assert_rel
from hav_sim import cli
from hav_sim.analysis import results
from hav_sim.engine import simulate
from hav_sim.fit import iso10068
from hav_sim.model import annotations, assembly, linear, params, registry
from hav_sim.spectral import metrics
from hav_sim.errors import HavSimError

AXES = ("x", "y", "z")
RTOL = 1e-9
# Acceptance: Model 2 against the Annex A means (RMS of ln |Z| / |Z_mean|), per axis.
RMS_LIMIT = {"x": 0.13, "y": 0.06, "z": 0.05}
PHASE_LIMIT_DEG = 10.0


def _cli(capsys, *args: str) -> tuple[int, str, str]:
    code = cli.main(list(args))
    out, err = capsys.readouterr()
    return code, out, err


@pytest.mark.parametrize("axis", AXES)
def test_model2_matrices_are_the_hand_written_ones(axis):
    """M, C, K of the compiled model equal Model 2's equations, handle prescribed and free."""
    asm = assembly.handle_driven(f"iso10068_2012_{axis}")
    p = ref.TABLE_C1[axis]
    lin = linear.linearize(asm.model, asm.driven)
    assert asm.driven == f"grip_{axis}" and asm.annotations.drive == axis
    idx = [lin.dof_names.index(f"{n}_{axis}") for n in ("arm", "fingers")]
    M, C, K, kb, cb = ref.model2_mck(p)
    ix = np.ix_(idx, idx)
    for got, want, name in ((lin.M[ix], M, "M"), (lin.C[ix], C, "C"), (lin.K[ix], K, "K")):
        assert_rel(got, want, RTOL, f"{axis} {name}")
    b = lin.driven
    assert_rel(-lin.K[idx, b], kb, RTOL, f"{axis} K coupling")
    assert_rel(-lin.C[idx, b], cb, RTOL, f"{axis} C coupling")
    assert lin.M[b, b] == pytest.approx(p["m_3"] + p["m_4"], rel=RTOL)
    free = linear.linearize(asm.model, None)
    idx3 = [free.dof_names.index(f"{n}_{axis}") for n in ("arm", "fingers", "grip")]
    M3, C3, K3, _, _ = ref.model2_mck(p, handle_free=True)
    ix3 = np.ix_(idx3, idx3)
    for got, want, name in ((free.M[ix3], M3, "M"), (free.C[ix3], C3, "C"), (free.K[ix3], K3, "K")):
        assert_rel(got, want, RTOL, f"{axis} handle-free {name}")


@pytest.mark.parametrize("axis", AXES)
def test_model2_reproduces_the_annex_a_means(axis):
    """Acceptance: Model 2 within the RMS limit of the means, 18/18 bands inside, phase within 10 deg."""
    z_analytic = ref.model2_dpmi(ref.TABLE_C1[axis])
    assert ref.rms_log_error(z_analytic, axis) < RMS_LIMIT[axis]
    assert ref.bands_inside(z_analytic, axis) == 18
    phase_error = np.degrees(np.angle(z_analytic * np.exp(-1j * np.radians(ref.ANNEX_A[axis]["phase"]))))
    assert np.abs(phase_error).max() < PHASE_LIMIT_DEG
    # hav-sim's figures (compiled model, shipped data) are the same to rounding.
    c = iso10068.compare(assembly.handle_driven(f"iso10068_2012_{axis}"))
    np.testing.assert_allclose(c.impedance, z_analytic, rtol=1e-8)
    assert c.bands_inside == 18 and c.phase_inside.all()
    assert c.rms_log_error == pytest.approx(ref.rms_log_error(z_analytic, axis), rel=1e-8)
    assert np.abs(c.phase_error_deg).max() == pytest.approx(np.abs(phase_error).max(), abs=1e-6)


def test_table_c1_columns_belong_to_their_axes():
    """The column-to-axis assignment is unambiguous: on another axis a column misses the range."""
    for column in AXES:
        z = ref.model2_dpmi(ref.TABLE_C1[column])
        for axis in AXES:
            if axis != column:
                assert ref.bands_inside(z, axis) <= 10 and ref.rms_log_error(z, axis) > 0.75, (column, axis)


@pytest.mark.parametrize("axis", AXES)
def test_shipped_data_are_the_printed_tables(axis):
    """The reference data file and the parameter files hold the printed values."""
    r = iso10068.reference(axis)
    a = ref.ANNEX_A[axis]
    np.testing.assert_array_equal(r.frequency_hz, ref.FREQUENCY_HZ)
    for got, key in (
        (r.magnitude_mean, "mean"),
        (r.magnitude_lower, "lower"),
        (r.magnitude_upper, "upper"),
        (r.phase_mean_deg, "phase"),
        (r.phase_lower_deg, "phase_lower"),
        (r.phase_upper_deg, "phase_upper"),
    ):
        np.testing.assert_array_equal(got, a[key], err_msg=f"{axis} {key}")
    ps = params.select(registry.params_dir(registry.model_file(f"iso10068_2012_{axis}")), f"iso10068_2012_{axis}")
    assert ps.si() == pytest.approx(ref.TABLE_C1[axis], rel=1e-12)
    assert "Table C.1" in ps.source["table"] and axis in ps.source["column"]


def test_x_upper_limit_at_400_hz_is_kept_as_printed():
    assert iso10068.reference("x").magnitude_upper[16] == 260.0


def test_validate_reproduces_the_1998_and_bent_arm_figures(capsys):
    """Acceptance: 1998 model 15/18 inside, RMS 0.165; bent arm (Table 4.4, 30 N / 50 N) 15/18, RMS 0.245."""
    code, out, _ = _cli(capsys, "validate", "iso10068", "--json")
    doc = json.loads(out)
    assert code == 0 and doc["axis"] == "z" and doc["parameters"] == "iso10068_1998.toml"
    assert doc["bands_inside"] == 15 and doc["rms_log_error"] == pytest.approx(0.165, abs=0.005)
    # The same from the 1998 model's hand-written equations and the printed table.
    z98 = ref98.iso10068_dpmi(ref98.ISO10068, np.asarray(ref.FREQUENCY_HZ))
    assert ref.bands_inside(z98, "z") == 15
    assert ref.rms_log_error(z98, "z") == pytest.approx(doc["rms_log_error"], rel=1e-8)
    low = {b["frequency_hz"]: b["magnitude"] / b["magnitude_mean"] - 1 for b in doc["per_band"]}
    assert -0.31 <= low[31.5] <= -0.29 and -0.31 <= low[40.0] <= -0.29  # 29-31 % low
    assert [b["frequency_hz"] for b in doc["per_band"] if not b["inside"]] == [31.5, 40.0, 50.0]
    code, out, _ = _cli(capsys, "validate", "bent_arm", "--grip", "30", "--push", "50", "--json")
    doc = json.loads(out)
    assert doc["parameters"] == "table_4_4_combined_after.toml"
    assert doc["bands_inside"] == 15 and doc["rms_log_error"] == pytest.approx(0.245, abs=0.005)


def test_validate_takes_a_user_model_and_a_parameter_file(capsys, tmp_path):
    """A user's MJCF file (MJCF defaults) and a fitted-style parameter file give their own figures."""
    xml = tmp_path / "my_hand.xml"
    xml.write_text(registry.model_file("iso10068_2012_y").read_text())
    code, out, _ = _cli(capsys, "validate", str(xml), "--json")
    doc = json.loads(out)
    assert code == 0 and doc["parameters"] == "MJCF defaults" and doc["axis"] == "y"
    z = ref.model2_dpmi(ref.TABLE_C1["y"])
    assert doc["rms_log_error"] == pytest.approx(ref.rms_log_error(z, "y"), rel=1e-8)
    stiff = dict(ref.TABLE_C1["z"], k_1=5000.0, c_2=80.0)
    pfile = tmp_path / "fitted.toml"
    units = {"m": "kg", "k": "N/m", "c": "N*s/m"}
    pfile.write_text(
        '[selection]\nmodel = "iso10068_2012_z"\n[parameters]\n'
        + "".join(f'{k} = "{v!r} {units[k[0]]}"\n' for k, v in stiff.items())
    )
    code, out, _ = _cli(capsys, "validate", "iso10068_2012_z", "--params", str(pfile), "--json")
    doc = json.loads(out)
    assert code == 0 and doc["parameters"] == "fitted.toml"
    want = ref.model2_dpmi(stiff)
    np.testing.assert_allclose([b["magnitude"] for b in doc["per_band"]], np.abs(want), rtol=1e-8)
    assert doc["bands_inside"] == ref.bands_inside(want, "z")


def test_validate_bad_input_is_one_line(capsys, tmp_path):
    cases = [
        (["validate", "bent_arm", "--axis", "x"], "no driving point on x_h"),
        (["validate", "iso10068_2012_y", "--axis", "z"], "no driving point on z_h"),
        (["validate", "iso10068", "--axis", "w"], "--axis: got 'w' (allowed: x, y, z)"),
        (["validate"], "give a MODEL or --all"),
        (["fit", "iso10068_2012", "--model", "bent_arm", "--axis", "y"], "no driving point on y_h"),
    ]
    no_contact = tmp_path / "no_contact.xml"
    shipped = registry.model_file("iso10068").read_text()
    no_contact.write_text(re.sub(r'\s*<text name="hav:contact:[^>]*/>', "", shipped))
    cases.append((["validate", str(no_contact)], "declares no hav:contact"))
    for args, words in cases:
        code, out, err = _cli(capsys, *args)
        assert code == 2 and out == "" and len(err.strip().splitlines()) == 1, (args, err)
        assert words in err, (args, err)
    with pytest.raises(HavSimError, match="no driving point on x_h"):
        iso10068.compare(assembly.handle_driven("iso10068"), "x")


def test_validate_all_markdown_is_the_readme_table(capsys):
    """`hav-sim validate --all --markdown` lists every shipped hand-arm model; the validation page shows its output."""
    code, out, _ = _cli(capsys, "validate", "--all", "--markdown")
    assert code == 0
    rows = [line for line in out.splitlines() if line.startswith("| `")]
    assert [r.split("`")[1] for r in rows] == list(registry.HAND_ARM_MODELS)
    assert out.strip() in (ROOT / "docs" / "explanation" / "validation.md").read_text()


def test_validate_plot_is_written_once(capsys, tmp_path):
    """--plot draws the model over the shaded range (magnitude and phase); no overwrite without --force."""
    svg = tmp_path / "z.svg"
    code, _, _ = _cli(capsys, "validate", "iso10068_2012_z", "--plot", str(svg))
    text = svg.read_text()
    assert code == 0 and "<svg" in text and text.count("ISO 10068:2012 range") == 2
    code, _, err = _cli(capsys, "validate", "iso10068_2012_z", "--plot", str(svg))
    assert code == 2 and "--force" in err and len(err.strip().splitlines()) == 1
    code, _, err = _cli(capsys, "validate", "iso10068_2012_z", "--plot", str(tmp_path / "z.txt"))
    assert code == 2 and "--plot" in err


def test_fit_takes_the_iso_mean_as_target(capsys, tmp_path):
    """`hav-sim fit iso10068_2012` fits the 1998 model to the z_h mean: better than its printed set."""
    out_file = tmp_path / "fit.toml"
    code, _, err = _cli(capsys, "fit", "iso10068_2012", "--model", "iso10068", "--starts", "1", "-o", str(out_file))
    assert code == 0, err
    before = iso10068.compare(assembly.handle_driven("iso10068"))
    after = iso10068.compare(assembly.handle_driven("iso10068", params.load(out_file)))
    assert after.rms_log_error < 0.6 * before.rms_log_error and after.bands_inside == 18
    t = iso10068.fit_targets("iso10068_2012_x")
    np.testing.assert_array_equal(t.magnitude["dpmi"], ref.ANNEX_A["x"]["mean"])


def test_drive_axis_annotation(tmp_path):
    """hav:drive names the handle's axis; a wrong value, or a handle sliding elsewhere, is one line."""
    text = registry.model_file("iso10068_2012_x").read_text()
    bad = tmp_path / "bad.xml"
    bad.write_text(text.replace('<text name="hav:drive" data="x"/>', '<text name="hav:drive" data="w"/>'))
    with pytest.raises(HavSimError, match=r"hav:drive.*allowed: one of x, y, z"):
        assembly.handle_driven(bad)
    bad.write_text(text.replace('axis="0 -1 0"/>\n    </default>', 'axis="0 0 1"/>\n    </default>', 1))
    with pytest.raises(HavSimError, match="grip_x.*allowed: along hav:axis:x"):
        assembly.handle_driven(bad)
    with pytest.raises(HavSimError, match="drives x_h.*holds its handle along z_h"):
        assembly.fixture_driven("iso10068_2012_x")
    assert annotations.parse(assembly.handle_driven("bent_arm").spec).grip_joint == annotations.GRIP_JOINT
    with pytest.raises(HavSimError, match="drives y_h.*time-domain runs drive the handle along z_h"):
        simulate.prepare(assembly.handle_driven("iso10068_2012_y"))


def test_doctests():
    for module, least in ((iso10068, 10), (metrics, 2), (results, 2)):
        result = doctest.testmod(module, optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE)
        assert result.failed == 0 and result.attempted >= least, module.__name__
