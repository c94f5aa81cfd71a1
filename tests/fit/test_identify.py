"""Model identification (Sec. 4.4, Eqs. 4.22-4.24) on synthesized targets."""

from __future__ import annotations

import copy

import numpy as np
import pytest

from helpers import ROOT, run_cli
from hav_sim.fit import identify
from hav_sim.frequency import biodynamics, sensitivity
from hav_sim.model import assembly, params
from hav_sim.errors import HavSimError

TRUE = ROOT / "models_mjcf" / "bent_arm" / "params" / "table_4_4_combined_after.toml"
FREQS = np.geomspace(2.5, 500.0, 56)  # the thesis: 56 frequencies, 2.5-500 Hz
# Table 4.4's identified masses lie up to 27 % (m_ua, combined) below Table 4.1's
# anthropometric values, so the mass limits need eta >= 0.3 to admit them.
ETA = 0.5


def _truth():
    ps = params.load(TRUE)
    asm = assembly.handle_driven("bent_arm", ps)
    r = biodynamics.respond(asm, FREQS)
    return ps, {"dpmi": biodynamics.dpmi(asm, r), **biodynamics.transmissibility(asm, r)}


@pytest.fixture(scope="module")
def problem():
    """Targets with 2 % magnitude and 1 deg phase noise, and a start perturbed by up to +-40 %."""
    ps, resp = _truth()
    rng = np.random.default_rng(1)
    targets = identify.Targets(
        FREQS,
        {k: np.abs(v) * (1 + 0.02 * rng.standard_normal(FREQS.size)) for k, v in resp.items()},
        {k: np.degrees(np.angle(v)) + rng.standard_normal(FREQS.size) for k, v in resp.items()},
        "synthetic",
    )
    start = copy.deepcopy(ps)
    for k, q in start.values.items():
        start.values[k] = params.Quantity(
            q.value * float(np.exp(rng.uniform(np.log(0.6), np.log(1.4)))), q.quantity, q.text
        )
    return ps, resp, targets, start


def _errors(values, resp, targets):
    fitted = identify.fitted_responses("bent_arm", params.load(TRUE), values, targets)
    return {k: float(np.sqrt(np.mean((np.abs(fitted[k]) / np.abs(v) - 1) ** 2))) for k, v in resp.items()}


def test_recovery(problem):
    """Responses within 2 % rms of the truth, sensitive parameters within 10 %."""
    ps, resp, targets, start = problem
    result = identify.fit("bent_arm", targets, start, "combined", eta=ETA, starts=1)
    for k, err in _errors(result.values, resp, targets).items():
        assert err < 0.02, (k, err)
    sens = sensitivity.summary(
        sensitivity.log_sensitivity("bent_arm", ps, np.geomspace(2.5, 1000, 200)), np.geomspace(2.5, 1000, 200)
    )
    truth = ps.si()
    for k in truth:
        if k not in sens["insensitive"]:
            assert result.values[k] == pytest.approx(truth[k], rel=0.10), k


def test_variants_reproduce_the_thesis_finding(problem):
    """DPMI-only fits the DPMI and not the transmissibility; transmissibility-only the reverse."""
    _, resp, targets, start = problem
    out = {}
    for variant in ("dpmi", "transmissibility"):
        r = identify.fit("bent_arm", targets, start, variant, eta=ETA, starts=1, max_nfev=150)
        e = _errors(r.values, resp, targets)
        out[variant] = (e["dpmi"], np.mean([v for k, v in e.items() if k != "dpmi"]))
    assert out["dpmi"][0] < 0.03 and out["dpmi"][1] > 3 * out["dpmi"][0]
    assert out["transmissibility"][1] < 0.03 and out["transmissibility"][0] > 3 * out["transmissibility"][1]


def test_cli_fit_from_frf_csv(tmp_path):
    """`hav-sim frf --csv` output is a valid target file; the fit writes a usable parameter file."""
    csv_path = tmp_path / "targets.csv"
    csv_path.write_text(run_cli("frf", "bent_arm", "--csv", "--fmax", "500", "--points", "40").stdout)
    out = tmp_path / "fitted.toml"
    res = run_cli(
        "fit",
        str(csv_path),
        "--start",
        str(ROOT / "models_mjcf/bent_arm/params/table_4_4_combined_before.toml"),
        "--eta",
        "0.5",
        "--starts",
        "1",
        "-o",
        str(out),
        "--report",
        str(tmp_path / "rep"),
    )
    assert res.returncode == 0, res.stderr
    assert (tmp_path / "rep" / "fit.png").is_file() and (tmp_path / "rep" / "report.md").is_file()
    res = run_cli("modes", "bent_arm", "--params", str(out), "--json")
    assert res.returncode == 0, res.stderr


def test_uff58_targets(tmp_path):
    import pyuff

    _, resp = _truth()
    path = tmp_path / "targets.uff"
    uff = pyuff.UFF(str(path))
    for name in ("dpmi", "wrist_z"):
        # pyuff's writer needs every header field; these are the neutral values.
        uff.write_sets(
            {
                "type": 58,
                "binary": 0,
                "func_type": 4,
                "func_id": 1,
                "ver_num": 0,
                "load_case_id": 0,
                "id1": name,
                "id2": "",
                "id3": "",
                "id4": "",
                "id5": "",
                "rsp_ent_name": "hand",
                "rsp_node": 1,
                "rsp_dir": 3,
                "ref_ent_name": "handle",
                "ref_node": 1,
                "ref_dir": 3,
                "abscissa_spacing": 0,
                "z_axis_value": 0.0,
                **{
                    f"{axis}_{field}": (0 if field != "axis_units_lab" else "")
                    for axis in ("abscissa", "ordinate", "orddenom", "z_axis")
                    for field in ("spec_data_type", "len_unit_exp", "force_unit_exp", "temp_unit_exp", "axis_units_lab")
                },
                "data": resp[name],
                "x": FREQS,
            },
            mode="add",
        )
    t = identify.read_targets(path)
    # ASCII UFF58 stores 6 significant digits (%13.5e).
    np.testing.assert_allclose(t.frequency_hz, FREQS, rtol=1e-5)
    np.testing.assert_allclose(t.magnitude["wrist_z"], np.abs(resp["wrist_z"]), rtol=1e-5)


@pytest.mark.parametrize(
    "text, words",
    [
        ("frequency_hz,dpmi_magnitude\n1,2\n2,nan\n3,4\n", "NaN"),
        ("frequency_hz,dpmi_magnitude\n1,2\n3,2\n2,4\n", "increasing"),
        ("f,dpmi_magnitude\n1,2\n2,2\n3,4\n", "frequency_hz"),
        ("frequency_hz,other\n1,2\n2,2\n3,4\n", "no target responses"),
    ],
)
def test_bad_targets(tmp_path, text, words):
    path = tmp_path / "t.csv"
    path.write_text(text)
    with pytest.raises(HavSimError, match=words):
        identify.read_targets(path)


def test_uff_of_wrong_type(tmp_path):
    import pyuff

    path = tmp_path / "nodes.uff"
    pyuff.UFF(str(path)).write_sets(
        pyuff.prepare_15(node_nums=[1], def_cs=[0], disp_cs=[0], color=[1], x=[0.0], y=[0.0], z=[0.0]), mode="add"
    )
    with pytest.raises(HavSimError, match="type-58"):
        identify.read_targets(path)


# --------------------------------------------------------------------------- fast, honest fits


def test_analytic_jacobian_matches_finite_differences(problem):
    """The fit's Jacobian (the model's own dM, dC, dK) against a central difference of the residual."""
    import mujoco
    from scipy.optimize._numdiff import approx_derivative

    from hav_sim.model import annotations, registry

    ps, resp, targets, start = problem
    asm = assembly.handle_driven("bent_arm", start)
    ann = annotations.parse(mujoco.MjSpec.from_file(str(registry.model_file("bent_arm"))))
    base = {k: q.value for k, q in params.resolve(start, ann).items()}
    ev = identify._Evaluator(asm, ann, targets)
    symbols = list(ann.params)
    res = identify._Residual(ev, targets, list(resp), {}, (), identify._mass_limits(0.2), 0.2, base, symbols)
    assert res.jac == res.jacobian
    x = np.log([base[s] for s in symbols]) + 0.1
    numeric = approx_derivative(res, x, method="3-point", rel_step=1e-6)
    assert np.max(np.abs(res.jacobian(x) - numeric)) < 1e-6 * np.max(np.abs(numeric))


def _dpmi_target(tmp_path, model, params_file=None, points=99):
    args = ["frf", model, "--csv", "--fmin", "10", "--fmax", "500", "--points", str(points)]
    csv_text = run_cli(*args, *(["--params", str(params_file)] if params_file else [])).stdout
    lines = [",".join(line.split(",")[:3]) for line in csv_text.splitlines()]
    path = tmp_path / f"{model}_dpmi.csv"
    path.write_text("\n".join(lines) + "\n")
    return path


def test_fit_reports_why_it_stopped_and_is_fast(tmp_path):
    """The issue's case: bent arm, 99-line DPMI-only target, one start."""
    import json
    import time

    target = _dpmi_target(tmp_path, "bent_arm", ROOT / "models_mjcf/bent_arm/params/table_4_4_dpmi.toml")
    t0 = time.perf_counter()
    res = run_cli("fit", str(target), "--starts", "1", "--json")
    wall = time.perf_counter() - t0
    assert res.returncode == 0, res.stderr
    doc = json.loads(res.stdout)
    assert doc["converged"] is (doc["evaluations"] < 600) and doc["stop_reason"]
    assert doc["usable"] and doc["rms_error"]["dpmi"] < 0.01
    assert wall < 20.0, f"fit took {wall:.1f} s"
    text = run_cli("fit", str(target), "--starts", "1").stdout
    assert "optimizer: converged" in text or "optimizer: did not converge" in text
    assert "usable" in text


def test_iso10068_fit_has_no_anthropometric_penalty(tmp_path):
    """ISO 10068 has none of Table 4.1's segment masses: no bounds from it, no penalty."""
    target = _dpmi_target(tmp_path, "iso10068", points=40)
    t = identify.read_targets(target)
    start = params.select(ROOT / "models_mjcf/iso10068/params", "iso10068")
    result = identify.fit("iso10068", t, start, "combined", starts=1)
    assert result.penalty == 0.0
    assert result.cost < 1e-8  # its own response: nothing left but rounding of the CSV
    assert result.usable and result.status > 0


def test_fit_help_lists_every_hand_arm_model():
    from hav_sim.model import registry

    text = run_cli("fit", "--help").stdout
    assert all(name in text for name in registry.HAND_ARM_MODELS)


def test_fit_figure_shows_the_phase():
    from hav_sim.analysis import plots

    f = np.geomspace(10, 500, 20)
    fig = plots.fit_figure(
        f, {"dpmi": f, "wrist_z": f}, {"dpmi": f, "wrist_z": f}, "t", {"dpmi": 0 * f}, {"dpmi": 0 * f, "wrist_z": 0 * f}
    )
    labels = [ax.get_ylabel() for ax in fig.axes if ax.axison]
    assert labels.count("phase (deg)") == 1 and len(fig.axes) == 4
