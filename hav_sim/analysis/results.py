"""Analysis of a virtual shaker log: FRFs, VPA in both domains, ISO 5349-1 values.

:func:`analyze` turns an MCAP log into the numbers a vibration lab publishes
(docs/explanation/analysis.md):

* FRFs: DPMI (total and per driving point), apparent mass and every transmissibility,
  referred to the handle ('h', the cap accelerometer) or the fixture ('b') for a
  fixture-driven log, with optional handle-inertia cancellation (Eq. 2.9) by a stated
  mass or a bare-handle log. When the log records that its excitation repeats with a
  period that divides the analysis window (:func:`excitation_period`), from whole-period
  DFTs at the excitation lines (no window, no leakage; :func:`hav_sim.spectral.metrics.periodic_h1`);
  otherwise H1 with coherence (Welch, Hann, 50 % overlap, resolution ``resolution_hz``).
* VPA per damper and substructure, time domain: from the logged relative velocities
  of the analysis window (after the settle time), c |dv_k|^2 / 2 summed over the lines
  in the band; broadband, the steady-state mean of c dv^2 and of F v at the driving point.
* VPA, frequency domain: from the DPMI estimated line by line, sum of Re[DPMI] |V|^2 / 2
  (Eq. 1.3);
  and from the model rebuilt from the log's own scenario, for the handle acceleration
  actually logged (Eqs. 5.1-5.6), line by line.
* ISO 5349-1: a_rms, a_hw (W_h applied exactly in the frequency domain), one-third
  octave band values, A(8) and the 2002/44/EC verdict for a given exposure time.

The analysis window is ``[settle_s, end]``; scenarios make it one whole period of the
excitation in periodic steady state, so line spectra are leakage-free and the time and
frequency domains can be compared line by line.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from hav_sim import validate
from hav_sim.io import mcap_log
from hav_sim.progress import report as report_progress
from hav_sim.spectral import metrics, weighting
from hav_sim.errors import HavSimError
from hav_sim.analysis._frf import (
    DEFAULT_RESOLUTION_HZ,
    ESTIMATORS,
    PERIOD_RTOL,
    _check_cancellation,
    _choose_estimator,
    _few_segments,
    _resolution,
    excitation_period,
    frf_estimates,
)
from hav_sim.analysis._log_meta import (
    DOMAIN_TOLERANCE_PCT,
    RANDOM_KINDS,
    SUBSTRUCTURE_ORDER,
    _exposure,
    _finite_samples,
    _log_warnings,
    _meta_float,
    _meta_json,
    _run_header,
    _window,
)
from hav_sim.analysis._triaxial import analyze_triaxial
from hav_sim.analysis._vpa_one_axis import _vpa

__all__ = [
    "SUBSTRUCTURE_ORDER",
    "RANDOM_KINDS",
    "DEFAULT_RESOLUTION_HZ",
    "ESTIMATORS",
    "PERIOD_RTOL",
    "excitation_period",
    "frf_estimates",
    "analyze",
    "DOMAIN_TOLERANCE_PCT",
    "analyze_triaxial",
    "axis_result",
]


def _check_options(band_hz, resolution_hz, exposure_hours, cancel_mass_kg) -> tuple[float, float]:
    """The options that need no log, checked before it is read; returns the band."""
    f_lo, f_hi = (validate.finite("--band", float(b), "finite frequencies in Hz") for b in band_hz)
    if not 0 < f_lo < f_hi:
        raise HavSimError(f"--band: got {f_lo:g} {f_hi:g} (allowed: 0 < F1 < F2, in Hz)")
    if resolution_hz is not None:
        validate.positive("--resolution", resolution_hz, "Hz")
    if exposure_hours is not None:
        validate.positive("--exposure-hours", exposure_hours, "h", validate.MAX_EXPOSURE_HOURS)
    if cancel_mass_kg is not None:
        validate.positive("--cancel-mass", cancel_mass_kg, "kg")
    return f_lo, f_hi


def analyze(
    path: str | Path,
    band_hz=(2.5, 1000.0),
    resolution_hz: float | None = None,
    location: str | None = None,
    cancel_mass_kg: float | None = None,
    bare_path: str | Path | None = None,
    exposure_hours: float | None = None,
    model: bool = True,
    estimator: str = "auto",
) -> dict:
    """Analyse a virtual shaker log; returns the JSON-serializable result (docs/explanation/analysis.md).

    Parameters
    ----------
    path : str or Path
        The MCAP log of ``hav-sim run``.
    band_hz : (float, float)
        Analysis band, Hz: 0 < F1 < F2 <= half the log's sample rate.
    resolution_hz : float, optional
        FRF and spectrum resolution, Hz (default 1 Hz, coarsened with a warning for a
        window shorter than 1 s).
    location : {"h", "b"}, optional
        FRF reference of a fixture-driven log: the handle (default) or the fixture.
    cancel_mass_kg : float, optional
        Handle mass to cancel (Eq. 2.9), fixture-driven logs only.
    bare_path : str or Path, optional
        A bare-handle log whose apparent mass is cancelled instead (fixture-driven logs only).
    exposure_hours : float, optional
        Daily exposure time for A(8) and the 2002/44/EC verdict.
    model : bool
        Rebuild the model from the log for the frequency-domain results.
    estimator : {"auto", "periodic", "welch"}
        The FRF estimator: ``auto`` (periodic when the log records an excitation that
        repeats over the analysis window, else Welch), ``periodic`` or ``welch``.

    Returns
    -------
    dict
        The result. ``result["frf"]["estimator"]`` says which estimator was used, and for
        Welch how many ``segments`` it averaged: with one there is no coherence (one
        segment's is identically 1), and with fewer than ``validate.MIN_SEGMENTS`` a
        warning says so. ``vpa_time_uncertainty_mw`` holds None (JSON null) where the
        uncertainty cannot be estimated (a deterministic excitation), never 0. A tri-axial
        log gives :func:`analyze_triaxial`'s result. Progress: 3 steps, to :mod:`hav_sim.progress`.

    Raises
    ------
    HavSimError
        On a file that is not a hav-sim log or contradicts itself (see
        :func:`hav_sim.io.mcap_log.read_log`), a log without the channels a metric needs,
        metadata that is not what hav-sim run wrote (a NaN damping coefficient), a band
        outside the logged range, a resolution outside the range the window allows, or
        handle-inertia cancellation on a log that is not fixture-driven.
    """
    f_lo, f_hi = _check_options(band_hz, resolution_hz, exposure_hours, cancel_mass_kg)
    if estimator not in ESTIMATORS:
        raise validate.fail("--estimator", estimator, ", ".join(ESTIMATORS))
    log, run = _read(path, f_lo, f_hi)
    report_progress(1, 3, "analysis: FRFs")
    if "axes" in run:
        if location is not None or cancel_mass_kg is not None or bare_path is not None:
            raise HavSimError("--location, --cancel-mass, --bare: a tri-axial log is handle-driven (allowed: none)")
        result = analyze_triaxial(log, str(path), (f_lo, f_hi), resolution_hz, exposure_hours, model, estimator)
        report_progress(3, 3, "analysis")
        return result
    fixture, location = _location(run, location, cancel_mass_kg, bare_path)
    warnings = _log_warnings(log)
    fs = log.sample_rate_hz
    sel = _window(log, _meta_float(run, "settle_s", "0"))
    resolution_hz = _resolution(resolution_hz, int(sel.sum()), fs, warnings)
    t = log.time_s["drive_acc_z"][sel]
    bare = mcap_log.read_log(bare_path) if bare_path else None
    period = _choose_estimator(estimator, excitation_period(run, int(sel.sum()), fs))
    frf = frf_estimates(log, sel, (f_lo, f_hi), resolution_hz, location, cancel_mass_kg, bare, period)
    frf.pop("_apparent_mass")
    _few_segments(frf["estimator"], int(sel.sum()), fs, warnings)
    report_progress(2, 3, "analysis: VPA")
    # Levels of the handle acceleration actually applied (the gripped surface).
    fl, A = metrics.line_spectrum(log.channels["grip_acc_z"][sel], fs)
    a_rms, a_hw = weighting.a_hw_of_lines(fl, A)
    spectra, centers = _spectra(fl, A, resolution_hz, f_lo, f_hi)
    result = {
        **_run_header(str(path), run, log, warnings),
        "band_hz": [f_lo, f_hi],
        "window_s": [float(t[0]), float(t[-1] + 1 / fs)],
        "resolution_hz": resolution_hz,
        "location": location if fixture else "handle",
        "a_rms": a_rms,
        "a_hw": a_hw,
        "frf": frf,
        **spectra,
    }
    _tool_and_exposure(result, log.metadata.get("hav_sim.tool"), exposure_hours, warnings)
    if "driving_point_force_z" in log.channels:
        result["vpa_dpmi_mw"] = _vpa_dpmi(log.channels["driving_point_force_z"][sel], fs, fl, A, f_lo, f_hi)
    _vpa(result, log, run, sel, fl, A, (f_lo, f_hi), centers, resolution_hz, model, warnings)
    report_progress(3, 3, "analysis")
    return result


def _read(path, f_lo: float, f_hi: float) -> tuple[mcap_log.Log, dict]:
    """The log and its run metadata: a hav-sim run log, finite, sampled fast enough for the band."""
    # The per-damper power and the energy ledger are not needed here (the power follows
    # from the relative velocities and the damping values in the metadata).
    log = mcap_log.read_log(path, channels=lambda name: not name.endswith(("_power", "_j", "_w")))
    run = log.metadata.get("hav_sim.run")
    if not run or "drive_acc_z" not in log.channels:
        raise HavSimError(f"log {path}: not a hav-sim run log (no hav_sim.run metadata or drive channels)")
    _finite_samples(log, path)
    fs = log.sample_rate_hz
    if not f_hi <= fs / 2:
        raise HavSimError(f"--band: {f_lo:g}-{f_hi:g} Hz is outside the logged range 0 < f <= {fs / 2:g} Hz")
    return log, run


def _location(run: dict, location: str | None, cancel_mass_kg, bare_path) -> tuple[bool, str]:
    """Whether the log is fixture-driven, and the FRF reference (``h`` unless given), checked."""
    fixture = run.get("drive") == "fixture_z"
    if location not in (None, "b", "h"):
        raise HavSimError("--location: must be 'b' (fixture) or 'h' (handle)")
    if location == "b" and not fixture:
        raise HavSimError("--location b needs a fixture-driven log; this log drives the handle directly")
    _check_cancellation(run, fixture, cancel_mass_kg, bare_path)
    return fixture, location or "h"


def _spectra(fl: np.ndarray, A: np.ndarray, resolution_hz: float, f_lo: float, f_hi: float) -> tuple[dict, np.ndarray]:
    """The handle acceleration's narrow-band and one-third-octave spectra, and the band centres."""
    ms = np.abs(A) ** 2 / 2.0
    wms = np.abs(weighting.w_h(fl)) ** 2 * ms
    # Narrow-band spectra are the window's lines summed in bins of the FRF resolution.
    f_p, g_grip = metrics.bin_lines(fl, ms, resolution_hz, f_lo, f_hi)
    _, g_grip_w = metrics.bin_lines(fl, wms, resolution_hz, f_lo, f_hi)
    centers = metrics.third_octave_centers(max(f_lo, fl[0]), f_hi)
    lo, hi = metrics.third_octave_edges(centers)
    band_ms = metrics.band_sums(fl, ms, lo, hi)
    band_wms = metrics.band_sums(fl, wms, lo, hi)
    spectra = {
        "excitation_psd": {"frequency_hz": f_p.tolist(), "psd": g_grip.tolist(), "psd_weighted": g_grip_w.tolist()},
        "third_octave_acceleration": {
            "center_hz": centers.tolist(),
            "rms": np.sqrt(band_ms).tolist(),
            "weighted_rms": np.sqrt(band_wms).tolist(),
        },
    }
    return spectra, centers


def _tool_and_exposure(result: dict, tool: dict | None, exposure_hours: float | None, warnings: list[str]) -> None:
    """A free-running tool's own figures (what the run found out about its operation), and A(8)."""
    if tool is not None:
        result["tool"] = {
            "blow_statistics": _meta_json(tool, "blow_statistics", "{}"),
            "energy_ledger_j": _meta_json(tool, "energy_ledger_j", "{}"),
            "invariants": _meta_json(tool, "invariants", "{}"),
        }
        warnings.extend(_meta_json(tool, "warnings", "[]"))
    if exposure_hours is not None:
        result["exposure"] = _exposure(
            result["a_hw"], exposure_hours, "a_hv from the z_h axis alone (the simulated excitation axis)"
        )


def _vpa_dpmi(force: np.ndarray, fs: float, fl: np.ndarray, A: np.ndarray, f_lo: float, f_hi: float) -> float:
    """VPA from the DPMI (Eq. 1.3), estimated line by line over the window, mW.

    With the interface force F_k and the handle velocity V_k = A_k / (j w_k),
    DPMI_k = F_k / V_k and P = sum Re[DPMI_k] |V_k|^2 / 2. A Welch DPMI would carry the
    Welch PSD's scatter (few segments) into this low-frequency-weighted sum.
    """
    _, F = metrics.line_spectrum(force, fs)
    V = A / (2j * np.pi * fl)
    in_band = (fl >= f_lo) & (fl <= f_hi)
    F, V = F[in_band], V[in_band]  # above the band a float64 log may hold exact zeros
    return 1e3 * float(np.sum(np.real(F / V) * np.abs(V) ** 2 / 2.0))


def axis_result(result: dict, axis: str) -> dict:
    """One axis of a tri-axial result (:func:`analyze_triaxial`) in the layout of a one-axis result.

    What the report and the figures of a one-axis log show (levels, FRFs, VPA) can so be
    drawn for each axis; the model's DPMI, on the excited lines, is its ``frf_model``.

    Parameters
    ----------
    result : dict
        A tri-axial result.
    axis : {"x", "y", "z"}
        The axis.

    Returns
    -------
    dict
        The one-axis layout: log, scenario (with the axis), levels, FRFs, VPA, ``frf_model``.

    Examples
    --------
    >>> one = axis_result({"scenario": "s", "axes": {"x": {"model": "iso10068", "a_hw": 2.0}}}, "x")
    >>> one["scenario"], one["a_hw"]
    ('s, x_h axis (iso10068)', 2.0)
    """
    r = result["axes"][axis]
    out = {
        k: result[k] for k in ("log", "complete", "parameters", "band_hz", "window_s", "resolution_hz") if k in result
    }
    out["scenario"] = f"{result.get('scenario', '')}, {axis}_h axis ({r.get('model', '')})"
    keys = ("a_rms", "a_hw", "frf", "vpa_time_mw", "vpa_time_uncertainty_mw", "vpa_frequency_mw", "vpa_dpmi_mw")
    out.update({k: r[k] for k in keys if k in r})
    if "dpmi_model" in r:
        curve = {k: v for k, v in r["dpmi_model"].items() if k != "frequency_hz"}
        out["frf_model"] = {"frequency_hz": r["dpmi_model"]["frequency_hz"], "dpmi": curve}
    return out
