"""Figures (hav_sim.analysis.plots) and the Markdown/JSON report (hav_sim.analysis.report) of an analysis result.

The result dicts are synthetic but physically consistent: a 7-mass lumped hand-arm chain
on a driven handle (fingers and palm tissue on the handle, then hand, forearm, upper arm,
shoulder, trunk), solved in closed form with numpy. The "time-domain" estimates are the
exact responses with seeded noise, as an analysis of a log would give.
"""

from __future__ import annotations

import copy
import json
import re

import numpy as np
import pytest
from matplotlib.container import BarContainer

from hav_sim.analysis import plots, report
from hav_sim.spectral import weighting
from hav_sim.errors import HavSimError

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"
SCENARIO = "shaker_bent_arm"
PARAMETERS = "table_4_4_combined_after.toml — Table 4.4: DPMI & transmissibility, after sensitivity analysis"
G = 1.1184  # flat handle-acceleration PSD of a_hw = 5.25 m/s^2 over 2.5-2500 Hz, (m/s^2)^2/Hz

# Lumped chain: masses (kg), and per damper (= substructure) the two masses it joins
# (-1 = the handle), stiffness (N/m) and damping (N s/m).
MASSES = np.array([0.03, 0.1, 0.4, 1.2, 2.0, 4.0, 30.0])
LINKS = {
    "fingers": (-1, 0, 9.5e4, 100.0),
    "palm": (-1, 1, 3.0e4, 60.0),
    "hand_back": (1, 2, 2.0e4, 40.0),
    "wrist": (2, 3, 1.0e4, 30.0),
    "elbow": (3, 4, 5.0e3, 20.0),
    "shoulder": (4, 5, 2.0e3, 8.0),
    "trunk": (5, 6, 1.0e3, 10.0),
}
OUTPUTS = {"wrist_z": 2, "elbow1_z": 3, "elbow2_z": 4, "shoulder_z": 5}

EXPECTED_FIGURES = {
    "dpmi",
    "apparent_mass",
    "transmissibility_linear",
    "transmissibility_log",
    "coherence",
    "vpa_spectra",
    "vpa_distribution",
    "vpa_third_octave",
    "excitation_psd",
    "acceleration_third_octave",
}


# --------------------------------------------------------------------------- synthetic result


def chain_response(f: np.ndarray, scale: float = 1.0) -> dict[str, np.ndarray]:
    """Closed-form response of the chain to a unit handle displacement.

    Returns the mass displacements ``x`` (nf, 7), each damper's stretch, the
    driving-point force per damper, and omega. ``scale`` stiffens the chain (a second
    "model" for the ISO 10068 curve).
    """
    w = 2 * np.pi * f
    n = MASSES.size
    A = np.zeros((f.size, n, n), complex)
    b = np.zeros((f.size, n), complex)
    A[:, range(n), range(n)] = -(w[:, None] ** 2) * MASSES
    for i, j, k, c in LINKS.values():
        z = scale * k + 1j * w * c
        A[:, j, j] += z
        if i < 0:
            b[:, j] += z  # handle displacement = 1
        else:
            A[:, i, i] += z
            A[:, i, j] -= z
            A[:, j, i] -= z
    x = np.linalg.solve(A, b[..., None])[..., 0]
    stretch = {name: (1.0 if i < 0 else x[:, i]) - x[:, j] for name, (i, j, _, _) in LINKS.items()}
    force = {name: (scale * k + 1j * w * c) * stretch[name] for name, (i, _, k, c) in LINKS.items() if i < 0}
    return {"x": x, "stretch": stretch, "force": force, "omega": w}


def mag_phase(h: np.ndarray) -> dict[str, list[float]]:
    return {"magnitude": np.abs(h).tolist(), "phase_deg": np.degrees(np.angle(h)).tolist()}


def frf_curves(f: np.ndarray, r: dict, noise: np.random.Generator | None) -> dict:
    """DPMI (total, fingers, palm), apparent mass, transmissibilities; noisy estimates if ``noise``."""
    jw = 1j * r["omega"]

    def est(h: np.ndarray) -> np.ndarray:
        return h if noise is None else h * (1 + 0.01 * noise.standard_normal(f.size))

    fingers, palm = r["force"]["fingers"] / jw, r["force"]["palm"] / jw
    out = {
        "dpmi": mag_phase(est(fingers + palm)),
        "dpmi_fingers": mag_phase(est(fingers)),
        "dpmi_palm": mag_phase(est(palm)),
        "apparent_mass": mag_phase(est((r["force"]["fingers"] + r["force"]["palm"]) / -(r["omega"] ** 2))),
        "transmissibility": {name: mag_phase(est(r["x"][:, i])) for name, i in OUTPUTS.items()},
    }
    out["transmissibility"]["wrist_y"] = mag_phase(est(0.3 * r["x"][:, 3]))  # an extended-arm-like y_h output
    return out


def coherence(f: np.ndarray, dip_hz: float) -> list[float]:
    return np.clip(1 - 0.3 * np.exp(-(((f - dip_hz) / (0.1 * dip_hz)) ** 2)) - 0.02, 0, 1).tolist()


def vpa_density(f: np.ndarray) -> dict[str, np.ndarray]:
    """Eq. 5.1: c |stretch|^2 G / omega^2 per damper, W/Hz."""
    r = chain_response(f)
    return {name: LINKS[name][3] * np.abs(r["stretch"][name]) ** 2 * G / r["omega"] ** 2 for name in LINKS}


def third_octave(f: np.ndarray, density: np.ndarray, centres: np.ndarray) -> np.ndarray:
    """Integral of a density over one-third-octave bands."""
    out = []
    for c in centres:
        m = (f >= c * 2 ** (-1 / 6)) & (f < c * 2 ** (1 / 6))
        out.append(np.trapezoid(density[m], f[m]) if m.sum() > 1 else 0.0)
    return np.array(out)


def build_result(complete: bool = True) -> dict:
    """A full analysis result with every optional key, as JSON would give it back."""
    rng = np.random.default_rng(7)
    f_est = np.arange(3.0, 1001.0, 1.0)  # 1 Hz resolution estimate
    f_model = np.geomspace(2.5, 1000.0, 300)
    frf = {"frequency_hz": f_est.tolist(), **frf_curves(f_est, chain_response(f_est), rng)}
    for key, dip in (("dpmi", 150), ("dpmi_fingers", 150), ("dpmi_palm", 60), ("apparent_mass", 150)):
        frf[key]["coherence"] = coherence(f_est, dip)
    for curve in frf["transmissibility"].values():
        curve["coherence"] = coherence(f_est, 20)
    model = {"frequency_hz": f_model.tolist(), **frf_curves(f_model, chain_response(f_model), None)}
    iso = chain_response(f_model, scale=1.3)
    model["iso10068_dpmi"] = mag_phase((iso["force"]["fingers"] + iso["force"]["palm"]) / (1j * iso["omega"]))

    f_fine = np.arange(2.5, 1000.25, 0.25)
    dens = vpa_density(f_fine)
    freq_mw = {k: float(np.trapezoid(v, f_fine) * 1e3) for k, v in dens.items()}
    freq_mw["total"] = sum(freq_mw.values())
    time_mw = {k: v * (1 + 0.03 * rng.standard_normal()) for k, v in freq_mw.items() if k != "total"}
    time_mw["total"] = sum(time_mw.values())
    sigma = {k: 0.02 * v for k, v in time_mw.items()}
    centres = 10 ** (np.arange(4, 31) / 10)
    dens_time = {k: v * (1 + 0.05 * rng.standard_normal(f_fine.size)) for k, v in dens.items()}

    f_psd = np.arange(1.0, 2501.0, 1.0)
    psd = np.where((f_psd >= 2.5) & (f_psd <= 2500.0), G, 0.0)  # zeros outside the band: log axes must cope
    wh2 = np.abs(weighting.w_h(f_psd)) ** 2
    wc = np.abs(weighting.w_h(centres))
    band_rms = np.sqrt(G * centres * (2 ** (1 / 6) - 2 ** (-1 / 6)))
    result = {
        "log": "logs/shaker_bent_arm-20240101T000000Z.mcap",
        "scenario": SCENARIO,
        "parameters": PARAMETERS,
        "complete": complete,
        "warnings": [] if complete else ["log truncated at 6.30 s of 10.00 s: read up to the last complete chunk"],
        "band_hz": [2.5, 1000.0],
        "window_s": [2.0, 10.0],
        "resolution_hz": 1.0,
        "location": "handle",
        "a_rms": float(np.sqrt(G * (2500 - 2.5))),
        "a_hw": 5.25,
        "vpa_time_mw": time_mw,
        "vpa_time_uncertainty_mw": sigma,
        "vpa_frequency_mw": freq_mw,
        "vpa_dpmi_mw": time_mw["total"] * 1.004,
        "vpa_spectra": {
            "frequency_hz": f_fine.tolist(),
            "time_w_per_hz": {k: v.tolist() for k, v in dens_time.items()},
            "frequency_w_per_hz": {k: v.tolist() for k, v in dens.items()},
        },
        "vpa_third_octave": {
            "center_hz": centres.tolist(),
            "time_mw": {k: (third_octave(f_fine, v, centres) * 1e3).tolist() for k, v in dens_time.items()},
            "frequency_mw": {k: (third_octave(f_fine, v, centres) * 1e3).tolist() for k, v in dens.items()},
        },
        "excitation_psd": {"frequency_hz": f_psd.tolist(), "psd": psd.tolist(), "psd_weighted": (psd * wh2).tolist()},
        "third_octave_acceleration": {
            "center_hz": centres.tolist(),
            "rms": band_rms.tolist(),
            "weighted_rms": (band_rms * wc).tolist(),
        },
        "frf": frf,
        "frf_model": model,
        "exposure": {"hours": 2.5, "a8_m_s2": 4.15, "verdict": "above the action value (2.5 m/s^2)"},
    }
    return json.loads(json.dumps(result))  # exactly what a consumer of the JSON result sees


def strip_optional(result: dict) -> dict:
    """The same result without any of the optional keys."""
    r = copy.deepcopy(result)
    for key in (
        "frf_model",
        "vpa_spectra",
        "vpa_third_octave",
        "excitation_psd",
        "third_octave_acceleration",
        "exposure",
        "vpa_time_uncertainty_mw",
        "vpa_dpmi_mw",
    ):
        del r[key]
    for key in ("dpmi_fingers", "dpmi_palm"):
        del r["frf"][key]
    del r["frf"]["apparent_mass"]["coherence"]
    del r["frf"]["transmissibility"]["wrist_y"]
    return r


@pytest.fixture(scope="module")
def full() -> dict:
    return build_result(complete=True)


@pytest.fixture(scope="module")
def truncated(full) -> dict:
    r = copy.deepcopy(full)
    r["complete"] = False
    r["warnings"] = ["log truncated at 6.30 s of 10.00 s: read up to the last complete chunk"]
    return r


@pytest.fixture(scope="module")
def minimal(full) -> dict:
    return strip_optional(full)


@pytest.fixture(scope="module")
def written(full, tmp_path_factory):
    outdir = tmp_path_factory.mktemp("figures")
    return plots.make_figures(full, outdir, dpi=40), outdir


# --------------------------------------------------------------------------- figures


def test_synthetic_vpa_is_energy_consistent(full):
    """Guard on the fixture itself: sum of damper powers = driving-point power (Eq. 1.3)."""
    f = np.arange(2.5, 1000.25, 0.25)
    r = chain_response(f)
    dpmi = (r["force"]["fingers"] + r["force"]["palm"]) / (1j * r["omega"])
    dp_mw = np.trapezoid(np.real(dpmi) * G / r["omega"] ** 2, f) * 1e3
    assert full["vpa_frequency_mw"]["total"] == pytest.approx(dp_mw, rel=1e-9)


def test_make_figures_writes_every_figure_as_png(written):
    paths, outdir = written
    assert set(paths) == EXPECTED_FIGURES
    assert list(paths) == [n for n in plots.FIGURE_NAMES if n in paths]
    for name, path in paths.items():
        assert path == outdir / f"{name}.png"
        assert path.read_bytes()[:8] == PNG_MAGIC, name


BUILDERS = {
    "dpmi": plots.dpmi_figure,
    "apparent_mass": plots.apparent_mass_figure,
    "transmissibility_linear": lambda r: plots.transmissibility_figure(r, scale="linear"),
    "transmissibility_log": lambda r: plots.transmissibility_figure(r, scale="log"),
    "coherence": plots.coherence_figure,
    "vpa_spectra": plots.vpa_spectra_figure,
    "vpa_distribution": plots.vpa_bar_figure,
    "vpa_third_octave": plots.vpa_third_octave_figure,
    "excitation_psd": plots.excitation_psd_figure,
    "acceleration_third_octave": plots.third_octave_acceleration_figure,
}

# Units each figure's y axes must name, axes in order.
Y_UNITS = {
    "dpmi": ["N s/m", "deg"],
    "apparent_mass": ["kg", "deg"],
    "transmissibility_linear": ["(–)", "(–)"],
    "transmissibility_log": ["(–)", "(–)"],
    "coherence": ["(–)"],
    "vpa_spectra": ["W/Hz"],
    "vpa_distribution": ["mW", "%"],
    "vpa_third_octave": ["mW"],
    "excitation_psd": ["(m/s²)²/Hz"],
    "acceleration_third_octave": ["m/s²"],
}


@pytest.mark.parametrize("name", sorted(BUILDERS))
def test_figure_labels_units_title_legend(full, name):
    fig = BUILDERS[name](full)
    assert fig.canvas.manager is None  # built without pyplot: no window, no global registry
    axes = fig.axes
    assert [u in ax.get_ylabel() for ax, u in zip(axes, Y_UNITS[name])] == [True] * len(Y_UNITS[name])
    assert len(axes) == len(Y_UNITS[name])
    for ax in axes:
        xlabel = ax.get_xlabel()
        assert "(Hz)" in xlabel or (name == "vpa_distribution" and xlabel == "Substructure"), xlabel
        assert re.search(r"\(.+\)", ax.get_ylabel()), ax.get_ylabel()
        assert ax.get_legend() is not None, (name, ax.get_ylabel())
    title = fig.get_suptitle()
    assert SCENARIO in title and "table_4_4_combined_after.toml" in title
    assert "INCOMPLETE" not in title


def test_dpmi_overlays_estimate_model_and_iso(full):
    fig = plots.dpmi_figure(full)
    labels = [line.get_label() for line in fig.axes[0].get_lines()]
    assert labels == [
        "total, estimated",
        "total, model",
        "fingers, estimated",
        "fingers, model",
        "palm, estimated",
        "palm, model",
        "ISO 10068 model",
    ]
    assert (fig.axes[0].get_xscale(), fig.axes[0].get_yscale()) == ("log", "log")
    assert (fig.axes[1].get_xscale(), fig.axes[1].get_yscale()) == ("log", "linear")
    model_line = fig.axes[0].get_lines()[1]
    assert model_line.get_linestyle() == "--"


def test_transmissibility_scales_and_axes(full):
    lin = plots.transmissibility_figure(full, scale="linear")
    log = plots.transmissibility_figure(full, scale="log")
    assert [a.get_xscale() for a in lin.axes] == ["linear", "linear"]
    assert [a.get_yscale() for a in log.axes] == ["log", "log"]
    assert "z_h" in lin.axes[0].get_ylabel() and "y_h" in lin.axes[1].get_ylabel()
    # 4 z outputs, estimate + dashed model each
    z_lines = lin.axes[0].get_lines()
    assert len(z_lines) == 8 and sum(line.get_linestyle() == "--" for line in z_lines) == 4
    with pytest.raises(HavSimError, match="scale"):
        plots.transmissibility_figure(full, scale="dB")


def bar_containers(ax) -> list[BarContainer]:
    return [c for c in ax.containers if isinstance(c, BarContainer)]


def test_vpa_bar_figure_shows_errors_and_percent_difference(full):
    fig = plots.vpa_bar_figure(full)
    top, bottom = fig.axes
    time_bars, freq_bars = bar_containers(top)  # time (with 1-sigma error bars) and frequency
    assert time_bars.errorbar is not None and freq_bars.errorbar is None
    ticks = [t.get_text() for t in bottom.get_xticklabels()]
    assert ticks == [*(s.replace("_", " ") for s in report.SUBSTRUCTURES), "total", "total (DPMI)"]
    heights = [p.get_height() for p in bar_containers(bottom)[0].patches]
    t, f = full["vpa_time_mw"]["fingers"], full["vpa_frequency_mw"]["fingers"]
    assert heights[0] == pytest.approx(100 * (t - f) / f)


def test_incomplete_log_is_marked_on_figures(truncated):
    assert "INCOMPLETE LOG" in plots.dpmi_figure(truncated).get_suptitle()


def test_missing_optional_keys_skip_figures(minimal, tmp_path):
    paths = plots.make_figures(minimal, tmp_path / "new" / "dir", dpi=40)
    assert set(paths) == {
        "dpmi",
        "apparent_mass",
        "transmissibility_linear",
        "transmissibility_log",
        "coherence",
        "vpa_distribution",
    }
    assert sorted(p.name for p in (tmp_path / "new" / "dir").iterdir()) == sorted(f"{n}.png" for n in paths)
    dpmi = plots.dpmi_figure(minimal)
    assert [line.get_label() for line in dpmi.axes[0].get_lines()] == ["total, estimated"]
    assert len(plots.transmissibility_figure(minimal).axes) == 1  # no y_h outputs
    time_bars, freq_bars = bar_containers(plots.vpa_bar_figure(minimal).axes[0])
    assert time_bars.errorbar is None  # no uncertainty: no error bars, still both domains
    with pytest.raises(HavSimError, match="vpa_spectra"):
        plots.vpa_spectra_figure(minimal)


def test_empty_result_gives_no_figures(tmp_path):
    assert plots.make_figures({"scenario": "x"}, tmp_path) == {}
    assert list(tmp_path.iterdir()) == []


def test_other_formats(minimal, tmp_path):
    paths = plots.make_figures({**minimal, "frf": None}, tmp_path, fmt="svg")
    assert set(paths) == {"vpa_distribution"} and paths["vpa_distribution"].suffix == ".svg"
    assert b"<svg" in paths["vpa_distribution"].read_bytes()[:500]


# --------------------------------------------------------------------------- report


def table_row(text: str, label: str) -> str:
    rows = [line for line in text.splitlines() if line.startswith(f"| {label} |")]
    assert len(rows) == 1, (label, rows)
    return rows[0]


def test_vpa_table_rows(full):
    table = report.vpa_table(full)
    lines = table.splitlines()
    assert lines[0] == "| substructure | time domain (mW) | frequency domain (mW) | difference (%) |"
    assert len(lines) == 2 + 7 + 2  # header, substructures, total, DPMI-based total
    t, s, f = (full[k]["fingers"] for k in ("vpa_time_mw", "vpa_time_uncertainty_mw", "vpa_frequency_mw"))
    d = 100 * (t - f) / f
    assert table_row(table, "fingers") == (
        f"| fingers | {t:.2f} ± {s:.2f} | {f:.2f} | {d:+.1f} |".replace("|-", "|−").replace(" -", " −")
    )
    for name in ("palm", "hand back", "wrist", "elbow", "shoulder", "trunk", "**total**"):
        assert " ± " in table_row(table, name)
    dpmi_row = table_row(table, "total from estimated DPMI (Eq. 1.3)")
    d = 100 * (full["vpa_dpmi_mw"] / full["vpa_frequency_mw"]["total"] - 1)  # against the frequency-domain total
    assert dpmi_row == (
        f"| total from estimated DPMI (Eq. 1.3) | {full['vpa_dpmi_mw']:.2f} | "
        f"{full['vpa_frequency_mw']['total']:.2f} | {d:+.1f} |"
    ).replace("-", "−")


def test_vpa_table_without_uncertainty_or_values(minimal):
    table = report.vpa_table(minimal)
    assert "±" not in table and "DPMI" not in table and "| fingers |" in table
    assert report.vpa_table({}) == "_No VPA values in this result._"


def test_report_and_summary(full, written, tmp_path):
    figures, figdir = written
    outdir = tmp_path / "report"
    path = report.write_report(full, outdir, figures)
    assert path == outdir / "report.md"
    text = path.read_text(encoding="utf-8")
    assert text.startswith(f"# hav-sim report: {SCENARIO}\n")
    for needle in (
        PARAMETERS,
        f"`{full['log']}`",
        "| log complete | yes |",
        "2.5–1000 Hz",
        "2–10 s",
        "| 1 Hz |",
        "5.25 m/s²",
        "A(8)",
        "above the action value",
        report.vpa_table(full),
    ):
        assert needle in text, needle
    assert "WARNING" not in text
    # every figure embedded once, relative to the report, and the link resolves
    links = re.findall(r"!\[[^\]]*\]\(([^)]+)\)", text)
    assert len(links) == len(figures)
    for link in links:
        assert not link.startswith("/") and (outdir / link).resolve().is_file(), link
    summary = json.loads((outdir / "summary.json").read_text(encoding="utf-8"))
    assert list(summary) == list(report.SUMMARY_KEYS)
    assert set(summary) == {
        "a_rms",
        "a_hw",
        "band_hz",
        "vpa_time_mw",
        "vpa_frequency_mw",
        "vpa_dpmi_mw",
        "frf",
        "warnings",
        "complete",
    }
    for key in report.SUMMARY_KEYS:
        assert summary[key] == full[key], key


def test_truncated_log_shows_warning(truncated, tmp_path):
    text = report.write_report(truncated, tmp_path).read_text(encoding="utf-8")
    warning = [line for line in text.splitlines() if "WARNING: incomplete log" in line]
    assert len(warning) == 1 and warning[0].startswith("> **⚠")
    assert text.index("WARNING") < text.index("## Run and analysis")  # visible before any number
    assert f"- ⚠ {truncated['warnings'][0]}" in text
    assert "| log complete | **no** |" in text
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["complete"] is False and summary["warnings"] == truncated["warnings"]


def test_minimal_result_report(tmp_path):
    r = {"scenario": "s|x", "a_rms": float("nan"), "vpa_time_mw": {"fingers": 1.0, "total": 1.0}}
    path = report.write_report(r, tmp_path / "a" / "b")
    text = path.read_text(encoding="utf-8")
    assert "| scenario | s\\|x |" in text and "## Figures" not in text
    assert "| a_rms (unweighted) | — m/s² |" in text
    raw = (tmp_path / "a" / "b" / "summary.json").read_text()

    def reject(token):
        raise AssertionError(f"non-standard JSON token {token}")

    summary = json.loads(raw, parse_constant=reject)  # NaN written as null, not as NaN
    assert list(summary) == list(report.SUMMARY_KEYS)
    assert summary["a_rms"] is None and summary["frf"] is None and summary["warnings"] == []


def test_figures_in_another_folder_link_relatively(written, tmp_path):
    figures, figdir = written
    path = report.write_report({"scenario": "s"}, tmp_path / "rep", {"dpmi": figures["dpmi"]})
    text = path.read_text(encoding="utf-8")
    link = re.search(r"!\[[^\]]*\]\(([^)]+)\)", text).group(1)
    assert link.startswith("../") and (path.parent / link).resolve() == figures["dpmi"].resolve()


def test_percent_difference():
    assert report.percent_difference(110.0, 100.0) == pytest.approx(10.0)
    assert report.percent_difference(None, 1.0) is None
    assert report.percent_difference(1.0, 0.0) is None
