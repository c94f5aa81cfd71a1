"""Robustness, round 3 (issue #24): fits, tool spectra, validation against ISO 10068 and plots.

Every test here failed before the fix: an internal error, a memory exhaustion (run under
a 2 GiB address-space limit, so it never happens for real), a silent "last one wins", or
one of the traps a new user fell into.
"""

from __future__ import annotations

import json
import resource
import subprocess
import sys

import mujoco
import numpy as np
import pytest

from helpers import ROOT, parameter_files, run_cli
from hav_sim.model import annotations, params, registry
from hav_sim.errors import HavSimError


def _limited_cli(*args: str, timeout: float = 30.0) -> subprocess.CompletedProcess:
    """``python -m hav_sim`` under a 2 GiB address-space limit: a runaway allocation fails, it never happens."""

    def limit() -> None:
        resource.setrlimit(resource.RLIMIT_AS, (2 * 2**30,) * 2)

    try:
        return subprocess.run(
            [sys.executable, "-m", "hav_sim", *args],
            capture_output=True,
            text=True,
            cwd=ROOT,
            preexec_fn=limit,
            timeout=timeout,
        )
    except subprocess.TimeoutExpired:
        pytest.fail(f"hav-sim {' '.join(args)} still ran after {timeout:g} s (no bound before it started)")


def _one_line_error(res: subprocess.CompletedProcess, *words: str) -> None:
    lines = res.stderr.strip().splitlines()
    assert res.returncode == 2, res.stderr[-2000:]
    assert len(lines) == 1 and lines[0].startswith("hav-sim: error: "), res.stderr[-2000:]
    for w in words:
        assert w in lines[0], (w, lines[0])


# --------------------------------------------------------------------------- fit: options


@pytest.mark.parametrize(
    "option, words",
    [
        (("--characteristic=nan",), ("--characteristic", "nan")),
        (("--characteristic=0",), ("--characteristic", "positive")),
        (("--characteristic=-5",), ("--characteristic", "-5")),
        (("--characteristic=40,40",), ("--characteristic", "twice")),
        (("--seed", "-1"), ("--seed", ">= 0")),
        (("--weights", "dpmi=1,dpmi=2"), ("--weights", "'dpmi'", "twice")),
    ],
)
def test_fit_bad_option_is_one_line(option, words):
    _one_line_error(run_cli("fit", "iso10068_2012", "--starts", "1", *option), *words)


def test_fit_starts_is_bounded_before_anything_runs():
    _one_line_error(_limited_cli("fit", "iso10068_2012", "--starts", "1000000000"), "--starts", "<= 1000")


def test_fit_api_refuses_a_zero_characteristic_frequency():
    from hav_sim.fit import identify, iso10068

    targets = iso10068.fit_targets("iso10068")
    start = params.select(ROOT / "models_mjcf/iso10068/params", "iso10068")
    with pytest.raises(HavSimError, match="--characteristic"):
        identify.fit("iso10068", targets, start, starts=1, characteristic_hz=(0.0,))


# --------------------------------------------------------------------------- fit: target files


def test_fit_target_rows_are_bounded_before_parsing(tmp_path):
    """2.5 million rows (24 MB, under the 64 MiB size limit) needed 22.8 GiB."""
    path = tmp_path / "huge.csv"
    path.write_text("frequency_hz,dpmi_magnitude\n" + "".join(f"{i},1\n" for i in range(1, 2_500_001)))
    _one_line_error(_limited_cli("fit", str(path), "--starts", "1"), "huge.csv", "at most 100000 rows")


@pytest.mark.parametrize(
    "header, words",
    [
        ("frequency_hz,dpmi_magnitude,dpmi_magnitude", ("'dpmi_magnitude'", "2 times")),
        ("frequency_hz,dpmi_magnitude,wrist_z_phase_deg", ("'wrist_z_phase_deg'", "wrist_z_magnitude")),
    ],
)
def test_fit_target_columns_are_each_used_once(tmp_path, header, words):
    path = tmp_path / "targets.csv"
    rows = "".join(f"{f},{50 + f},{60 + f}\n" for f in (10, 20, 40, 80))
    path.write_text(header + "\n" + rows)
    _one_line_error(run_cli("fit", str(path), "--model", "iso10068", "--starts", "1"), "targets.csv", *words)


# --------------------------------------------------------------------------- fit: the traps


def test_default_bounds_contain_every_shipped_set():
    """Segment masses within Eq. 4.24 at the default eta, every other value within the bounds."""
    from hav_sim.fit import identify

    checked = 0
    for model in registry.HAND_ARM_MODELS:
        bounds = identify.default_bounds(model)
        ann = annotations.parse(mujoco.MjSpec.from_file(str(registry.model_file(model))))
        for path in parameter_files(model):
            values = {k: q.value for k, q in params.resolve(params.load(path), ann).items()}
            for s, (lo, hi) in bounds.items():
                assert lo <= values[s] <= hi, (model, path.name, s, values[s], lo, hi)
            checked += 1
    assert checked >= 20  # Tables 4.4, 4.7, 4.10-4.13, ISO 10068 (1998, 2012 x/y/z)


def test_fit_of_own_frf_recovers_it_with_the_defaults(tmp_path):
    """The default eta used to stop the bent arm's own FRF at its mass bounds, 4.8 % off."""
    target = tmp_path / "own.csv"
    target.write_text(run_cli("frf", "bent_arm", "--csv", "--fmax", "500", "--points", "40").stdout)
    res = run_cli("fit", str(target), "--starts", "1", "--json")
    assert res.returncode == 0, res.stderr
    doc = json.loads(res.stdout)
    assert max(doc["rms_error"].values()) < 0.005, doc["rms_error"]
    assert doc["start_outside_bounds"] == []


def test_fit_reports_a_parameter_ending_at_a_bound(tmp_path):
    target = tmp_path / "own.csv"
    target.write_text(run_cli("frf", "bent_arm", "--csv", "--fmax", "500", "--points", "40").stdout)
    res = run_cli("fit", str(target), "--starts", "1", "--eta", "0.2", "--json")
    assert res.returncode == 0, res.stderr
    doc = json.loads(res.stdout)
    at = {r["parameter"]: r for r in doc["at_bound"]}
    assert at["m_ua"]["bound"] == "lower" and at["m_ua"]["value"] == pytest.approx(at["m_ua"]["limit"], rel=1e-3)
    assert "fit: m_ua ended at its lower bound" in res.stderr
    # the default set itself (Table 4.4) lies outside eta 0.2: said, not silently clipped
    assert "m_ua" in {r["parameter"] for r in doc["start_outside_bounds"]}
    assert "the start's m_ua" in res.stderr


# --------------------------------------------------------------------------- tool-spectrum


@pytest.mark.parametrize(
    "args, words",
    [
        (("--vpa", "palm=0,wrist=0"), ("vpa_mw", "> 0 mW")),
        (("--vpa", "palm=1,palm=3"), ("--vpa", "'palm'", "twice")),
        (("--vpa", "palm=1e300"), ("vpa_mw.palm", "<= 100000 mW")),
        (("--vpa", "palm=1", "--weights", "palm=1,palm=2"), ("--weights", "'palm'", "twice")),
    ],
)
def test_tool_spectrum_bad_targets_are_one_line(args, words):
    res = run_cli("tool-spectrum", "--blow-rate", "30", "--a-rms", "20", "--a-hw", "4", *args)
    _one_line_error(res, *words)


@pytest.mark.parametrize(
    "rates, words",
    [
        (("--blow-rate", "5e-324", "--a-rms", "20", "--a-hw", "4"), ("blow_rate_hz", "at least 0.1 Hz")),
        (("--blow-rate", "30", "--a-rms", "1e300", "--a-hw", "4"), ("a_rms",)),
    ],
)
def test_tool_spectrum_bad_levels_are_one_line(rates, words):
    # 5e-324 / 2 underflows to 0: the line count must not divide by the half rate
    res = run_cli("tool-spectrum", *rates, "--vpa", "palm=1")
    _one_line_error(res, *words)


@pytest.mark.parametrize(
    "args, words",
    [
        (("--fmax", "1"), ("--fmax", "20 to 5000 Hz")),
        (("--fmax", "1e20"), ("--fmax", "20 to 5000 Hz")),
        (("--fmax", "500", "--error", "1e-300"), ("--error", "0.01 to 0.2")),
        (("--fmax", "20", "--error", "0.2"), ("--fmax/--error", "a smaller --error")),
    ],
)
def test_handle_design_outside_its_span_is_one_line(args, words):
    res = run_cli("handle", "--design", *args)
    _one_line_error(res, *words)


# --------------------------------------------------------------------------- the sweep figure's laws


def test_vpa_laws_are_drawn_in_mw_against_table_5_6():
    """The thesis's laws are in W; drawn on the mW axis they must meet Table 5.6's totals (mW).

    The chipping-hammer law was fitted to these four conditions: within 10 % of each total;
    the across-tools law is a looser summary: within a factor of 2.
    """
    from hav_sim.analysis import plots
    from hav_sim.fit import spectrum_id

    conditions = list(spectrum_id.TABLE_5_6_TOTAL_MW)
    a_hw = np.array([spectrum_id.TARGETS[c].a_hw for c in conditions])
    total = np.array([spectrum_id.TABLE_5_6_TOTAL_MW[c] for c in conditions])
    fig = plots.vpa_vs_ahw_figure(a_hw, total, None)
    lines = {line.get_label(): line for line in fig.axes[0].get_lines()}
    for law, factor in (("chipping hammer (thesis)", 1.10), ("across tools (thesis)", 2.0)):
        (line,) = [v for k, v in lines.items() if k.startswith(law)]
        x, y = np.log(line.get_xdata()), np.log(line.get_ydata())
        drawn = np.exp(np.interp(np.log(a_hw), x, y))  # a power law is straight in log-log
        ratio = drawn / total
        assert np.all((ratio > 1 / factor) & (ratio < factor)), (law, ratio)


# --------------------------------------------------------------------------- validate --strict


def test_validate_counts_bands_outside_and_strict_fails():
    res = run_cli("validate", "bent_arm")
    assert res.returncode == 0, res.stderr
    assert "3 of 18 bands lie outside the ISO 10068:2012 range" in res.stderr
    strict = run_cli("validate", "bent_arm", "--strict", "--json")
    assert strict.returncode == 3, strict.stderr
    assert json.loads(strict.stdout)["bands_inside"] == 15  # stdout stays the JSON
    assert run_cli("validate", "iso10068_2012_z", "--strict").returncode == 0  # 18/18 inside


# --------------------------------------------------------------------------- PSD functions


@pytest.mark.parametrize("value", [-1.0, np.nan])
def test_psd_function_with_negative_or_nan_values_is_refused(value):
    import hav_sim as hs

    with pytest.raises(HavSimError, match="psd: returned"):
        hs.load_model("bent_arm").vpa(lambda f: np.full(np.shape(f), value))
