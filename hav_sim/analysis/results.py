"""Analysis of a virtual shaker log: FRFs, VPA in both domains, ISO 5349-1 values.

:func:`analyze` turns an MCAP log into the numbers a vibration lab publishes (README,
"Analysis"):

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

import json
import math
from pathlib import Path

import numpy as np

from hav_sim import validate
from hav_sim.frequency import biodynamics, vpa
from hav_sim.io import mcap_log
from hav_sim.spectral import metrics, weighting
from hav_sim.frequency.biodynamics import mag_phase as _mag_phase
from hav_sim.errors import HavSimError

SUBSTRUCTURE_ORDER = ("fingers", "palm", "hand_back", "wrist", "elbow", "shoulder", "trunk")
RANDOM_KINDS = ("random", "psd_table")


def _need(log: mcap_log.Log, names, what: str) -> None:
    missing = [n for n in names if n not in log.channels]
    if missing:
        raise HavSimError(f"log: channel {missing[0]!r} is missing; {what} needs it")


def _window(log: mcap_log.Log, settle_s: float) -> np.ndarray:
    t = log.time_s["drive_acc_z"]
    sel = t >= settle_s - 0.5 / log.sample_rate_hz
    if sel.sum() < 64:
        raise HavSimError(
            f"log: only {int(sel.sum())} samples after the settle time {settle_s:g} s; nothing to analyse"
        )
    return sel


def _model(run: dict, warnings: list[str], attachments: dict[str, bytes] | None = None):
    """The assembly the log was made with, rebuilt from its own scenario text.

    The metadata is only a description of the run; the attached ``model.xml`` is the
    model that made the data. If the two do not linearize alike, the frequency-domain
    results would describe another model, so they are left out, with a warning.
    """
    from hav_sim import scenario  # the simulation stack, only when a model is needed
    from hav_sim.runner import pipeline

    path = Path(run["scenario_path"]) if run.get("scenario_path") else None
    try:
        scn = scenario.parse(run["scenario_toml"], path if path and path.exists() else None)
        asm = pipeline.analysis_assembly(scn)
    except (HavSimError, KeyError) as exc:
        warnings.append(f"the model could not be rebuilt from the log ({exc}); model results are left out")
        return None
    mismatch = _attached_model_mismatch(asm, (attachments or {}).get("model.xml"), scn.model.drive)
    if mismatch:
        warnings.append(
            f"the log's metadata does not describe the model that made its data ({mismatch}); "
            "model results are left out"
        )
        return None
    return asm


def _attached_model_mismatch(asm, xml: bytes | None, drive: str) -> str:
    """Why the attached model.xml and the rebuilt assembly differ ('' if they agree or cannot be compared)."""
    import mujoco

    from hav_sim.model import linear

    if xml is None or drive == "tool":  # a tool log attaches the coupled model, not the hand-arm alone
        return ""
    try:
        attached = mujoco.MjModel.from_xml_string(xml.decode())
        a, b = linear.linearize(attached, asm.driven), linear.linearize(asm.model, asm.driven)
    except (ValueError, HavSimError, UnicodeDecodeError) as exc:
        return f"the attached model.xml does not compile: {' '.join(str(exc).split())[:80]}"
    for name, x, y in (("M", a.M, b.M), ("C", a.C, b.C), ("K", a.K, b.K)):
        # model.xml is written with 6 significant digits
        if x.shape != y.shape or np.max(np.abs(x - y)) > 1e-4 * max(np.max(np.abs(y)), 1e-300):
            return f"its {name} matrix differs from the attached model.xml's"
    return ""


def _meta_json(table: dict, key: str, default: str):
    """A JSON value of the log's metadata; a damaged one is bad input, not a crash."""
    try:
        return json.loads(table.get(key, default))
    except (json.JSONDecodeError, TypeError):
        raise HavSimError(
            f"log metadata: {key}: got {validate.show(table.get(key))} "
            "(allowed: the JSON that hav-sim run wrote; the log was edited or damaged)"
        ) from None


def _meta_float(table: dict, key: str, default: str) -> float:
    """A number of the log's metadata, finite."""
    try:
        value = float(table.get(key, default))
    except (TypeError, ValueError):
        value = table.get(key)
    return validate.finite(f"log metadata: {key}", value, "a finite number, as hav-sim run wrote it")


DEFAULT_RESOLUTION_HZ = 1.0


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


def _resolution(given: float | None, n: int, fs: float, warnings: list[str]) -> float:
    """The given resolution, or 1 Hz, coarsened (with a warning) when the window is shorter than 1 s."""
    if given is not None:
        metrics.segment_length(fs, given, n)  # the window must hold it, whichever FRF estimator runs
        return given
    finest = fs / n
    if finest <= DEFAULT_RESOLUTION_HZ:
        return DEFAULT_RESOLUTION_HZ
    coarse = float(np.ceil(finest))
    warnings.append(
        f"the analysed window is {n / fs:g} s, shorter than 1 / {DEFAULT_RESOLUTION_HZ:g} Hz; "
        f"FRFs and spectra use a resolution of {coarse:g} Hz"
    )
    return coarse


def _finite_samples(log, path) -> None:
    """Refuse a log with NaN or infinite samples: every metric of it would be NaN."""
    for name, x in log.channels.items():
        bad = ~np.isfinite(x)
        if bad.any():
            t = log.time_s[name][int(np.argmax(bad))]
            raise HavSimError(
                f"log {path}: channel {name} has {int(bad.sum())} NaN or infinite samples (first "
                f"at t = {t:g} s) (allowed: finite samples only; the log was damaged or edited)"
            )


def _substructures(run: dict) -> dict[str, list[str]]:
    subs = _meta_json(run, "substructures", "{}")
    lists = isinstance(subs, dict) and all(isinstance(v, list) for v in subs.values())
    if not lists or not all(isinstance(t, str) for v in subs.values() for t in v):
        raise validate.fail(
            "log metadata: substructures",
            run.get("substructures"),
            "a JSON object of tendon-name lists, as hav-sim run wrote it; the log was edited or damaged",
        )
    ordered = {k: subs[k] for k in SUBSTRUCTURE_ORDER if k in subs}
    ordered.update({k: v for k, v in subs.items() if k not in ordered})
    return ordered


def _by_substructure(values: dict[str, np.ndarray], subs: dict[str, list[str]]) -> dict[str, np.ndarray]:
    out = {name: sum(values[t] for t in tendons) for name, tendons in subs.items()}
    out["total"] = sum(out.values())
    return out


def _mw(d: dict) -> dict[str, float]:
    return {k: 1e3 * float(v) for k, v in d.items()}


ESTIMATORS = ("auto", "periodic", "welch")
#: The window counts as a whole number of excitation periods within this (relative).
PERIOD_RTOL = 1e-6


def excitation_period(run: dict, n: int, fs: float) -> tuple[int, int] | None:
    """Samples per period and whole periods in an ``n``-sample window, if the excitation repeats over it.

    The log's excitation record (``hav_sim.run`` metadata, ``excitation.period_s``) states
    the period: every line of the excitation is a multiple of 1 / period_s. In periodic
    steady state the window then holds whole periods exactly when its length is a whole
    multiple of the period, on the sample grid. A free-running tool, a sine dwell and a
    truncated window have none.

    Examples
    --------
    >>> from hav_sim import analysis
    >>> analysis.excitation_period({"excitation": '{"period_s": 0.4}'}, 8000, 10000.0)
    (4000, 2)
    >>> analysis.excitation_period({"excitation": '{"period_s": 0.4}'}, 7000, 10000.0) is None
    True
    """
    period = _meta_json(run, "excitation", "{}").get("period_s")
    if not validate.is_real(period) or not period > 0:
        return None
    p = round(period * fs)
    periods = n / p if p >= 2 else 0.0
    if p < 2 or abs(p - period * fs) > PERIOD_RTOL * period * fs or n % p or periods < 1:
        return None
    return p, n // p


def _choose_estimator(requested: str, period: tuple[int, int] | None) -> tuple[int, int] | None:
    """The period to estimate from, or None for Welch; ``requested`` is one of ``ESTIMATORS``."""
    if requested == "periodic" and period is None:
        raise HavSimError(
            "--estimator periodic: the log does not record an excitation that repeats over the analysis "
            "window (allowed: auto or welch for this log)"
        )
    return period if requested != "welch" else None


def _h1(ref: np.ndarray, outs: np.ndarray, fs: float, resolution_hz: float, period: tuple[int, int] | None):
    """FRFs of every output column against ``ref``: frequencies, H, coherence (or None), and how."""
    if period is not None:
        f, H, coh = metrics.periodic_h1(ref, outs, fs, period[0])
        how = {
            "method": "periodic",
            "description": "whole-period DFTs at the excitation lines (no window, no leakage)",
            "period_s": period[0] / fs,
            "periods": period[1],
        }
        return f, H, coh, how
    f, gxx, gxy, gyy = metrics.cross_spectra(ref, outs, fs, resolution_hz)
    H, coh = metrics.h1(gxx, gxy, gyy)
    segments = metrics.welch_segments(ref.shape[0], fs, resolution_hz)
    how = {
        "method": "welch",
        "description": f"H1 with coherence, Welch: Hann segments of {1 / resolution_hz:g} s, 50 % overlap",
        "resolution_hz": resolution_hz,
        "segments": segments,
    }
    # One segment's coherence is identically 1: it estimates nothing, so none is stated.
    return f, H, coh if segments > 1 else None, how


def _few_segments(how: dict, n: int, fs: float, warnings: list[str], where: str = "") -> None:
    """Warn when the coherence rests on fewer than ``validate.MIN_SEGMENTS`` Welch segments or periods."""
    k = how.get("segments", how.get("periods", 0))
    if k >= validate.MIN_SEGMENTS or (how["method"] == "periodic" and k < 2):
        return  # one period states no coherence: nothing rests on it
    if how["method"] == "welch":
        coarser = 4.5 * fs / n  # 8 half-overlapping segments span 4.5 segment lengths (n >= 64: never < 8 samples)
        while metrics.welch_segments(n, fs, coarser) < validate.MIN_SEGMENTS:
            coarser *= 1.01
        what = f"{k} Welch segment{'s' if k > 1 else ''}"
        advice = (
            f"--resolution {metrics.round3(coarser, up=True):g} Hz or coarser gives {validate.MIN_SEGMENTS} "
            "segments, a longer window more"
        )
    else:
        what, advice = f"{k} excitation periods", "a longer run (more periods after the settle time) gives more"
    state = (
        "it is not estimated (one segment's is identically 1) and the FRFs' scatter is unknown"
        if k < 2
        else "it is biased towards 1 and says little about the FRFs' scatter"
    )
    few = f"fewer than {validate.MIN_SEGMENTS}"
    warnings.append(f"{where}the FRFs' coherence rests on {what} ({few}): {state}; {advice}")


def _check_cancellation(run: dict, fixture: bool, cancel_mass_kg, bare_path) -> None:
    """Refuse handle-inertia cancellation where there is no handle mass to cancel, or two ways at once.

    Eq. 2.9 removes the mass of the handle between a fixture's force sensor and the hand.
    A handle-driven (or free-running tool) log has its force measured at the hand itself:
    subtracting a mass there would silently change the hand's own DPMI.
    """
    if cancel_mass_kg is not None and bare_path is not None:
        raise HavSimError("--cancel-mass, --bare: conflicting options (allowed: one of them)")
    given = "--cancel-mass" if cancel_mass_kg is not None else "--bare" if bare_path is not None else None
    if given and not fixture:
        drive = run.get("drive", "")
        kind = "a free-running tool's log" if drive == "tool" else "handle-driven"
        raise HavSimError(
            f"{given}: this log is {kind} (drive = {validate.show(drive)}): its force is measured at the hand, "
            "with no handle mass to cancel (allowed: only with a fixture-driven log)"
        )


def _cancelled(am, f, cancel_mass_kg, bare, band, resolution_hz, location, period) -> np.ndarray:
    """The apparent mass with the handle's inertia cancelled (Eq. 2.9): a stated mass or a bare-handle log."""
    if cancel_mass_kg is not None:
        return am - cancel_mass_kg
    if bare is None:
        return am
    run = bare.metadata["hav_sim.run"]
    bsel = _window(bare, _meta_float(run, "settle_s", "0"))
    bare_period = None if period is None else excitation_period(run, int(bsel.sum()), bare.sample_rate_hz)
    bare_frf = frf_estimates(bare, bsel, band, resolution_hz, location, period=bare_period)
    if len(bare_frf["frequency_hz"]) != f.size or not np.allclose(bare_frf["frequency_hz"], f):
        raise HavSimError(
            "--bare: the bare-handle log must have the same sample rate, window length and excitation lines"
        )
    return am - bare_frf["_apparent_mass"]


def frf_estimates(
    log: mcap_log.Log,
    sel: np.ndarray,
    band,
    resolution_hz: float,
    location: str,
    cancel_mass_kg: float | None = None,
    bare: mcap_log.Log | None = None,
    period: tuple[int, int] | None = None,
) -> dict:
    """FRFs of a log (see module docstring): periodic over ``period`` (samples, periods), else Welch H1."""
    fixture = log.metadata["hav_sim.run"].get("drive") == "fixture_z"
    ref = ("grip_acc_z" if location == "h" else "drive_acc_z") if fixture else "drive_acc_z"
    force = "support_force_z" if fixture else "driving_point_force_z"
    _need(log, [ref, force], "the DPMI")
    contacts = [c for c in _meta_json(log.metadata["hav_sim.run"], "contacts", "{}")]
    forces = [force] + ([f"{c}_force_z" for c in contacts] if not fixture and len(contacts) > 1 else [])
    if fixture:
        forces.append("driving_point_force_z")
    motions = [
        n
        for n in log.channels
        if (n.endswith("_acc_z") or n.endswith("_acc_y")) and n not in ("grip_acc_z", "drive_acc_z", "fixture_acc_z")
    ]
    cols = [n for n in forces + motions if n in log.channels]
    outs = np.column_stack([log.channels[n][sel] for n in cols])
    f, H, coh, how = _h1(log.channels[ref][sel], outs, log.sample_rate_hz, resolution_hz, period)
    keep = (f >= band[0]) & (f <= band[1])
    f, H = f[keep], H[keep]
    coh = None if coh is None else coh[keep]

    def column(j: int):
        return None if coh is None else coh[:, j]

    jw = 2j * np.pi * f
    am = _cancelled(H[:, 0], f, cancel_mass_kg, bare, band, resolution_hz, location, period)
    out = {
        "frequency_hz": f.tolist(),
        "estimator": how,
        "dpmi": _mag_phase(am * jw, column(0)),
        "apparent_mass": _mag_phase(am, column(0)),
        "_apparent_mass": am,
        "reference": ref,
        "force": force,
    }
    for j, name in enumerate(cols[1:], start=1):
        if name.endswith("_force_z"):
            key = "dpmi_interface" if name == "driving_point_force_z" else "dpmi_" + name[: -len("_force_z")]
            out[key] = _mag_phase(H[:, j] * jw, column(j))
    out["transmissibility"] = {
        n.replace("_acc_", "_"): _mag_phase(H[:, j], column(j)) for j, n in enumerate(cols) if n in motions
    }
    return out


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
    """Analyse a virtual shaker log; returns the JSON-serializable result (README, "Analysis").

    ``estimator`` picks the FRF estimator: ``auto`` (periodic when the log records an
    excitation that repeats over the analysis window, else Welch), ``periodic`` or ``welch``;
    ``result["frf"]["estimator"]`` says which was used, and for Welch how many
    ``segments`` it averaged: with one there is no coherence (one segment's is identically
    1), and with fewer than ``validate.MIN_SEGMENTS`` a warning says so.
    ``vpa_time_uncertainty_mw`` holds None (JSON null) where the uncertainty cannot be
    estimated (a deterministic excitation), never 0.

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
    if "axes" in run:
        if location is not None or cancel_mass_kg is not None or bare_path is not None:
            raise HavSimError("--location, --cancel-mass, --bare: a tri-axial log is handle-driven (allowed: none)")
        return analyze_triaxial(log, str(path), (f_lo, f_hi), resolution_hz, exposure_hours, model, estimator)
    fixture = run.get("drive") == "fixture_z"
    if location not in (None, "b", "h"):
        raise HavSimError("--location: must be 'b' (fixture) or 'h' (handle)")
    if location == "b" and not fixture:
        raise HavSimError("--location b needs a fixture-driven log; this log drives the handle directly")
    _check_cancellation(run, fixture, cancel_mass_kg, bare_path)
    location = location or "h"
    warnings = list(log.warnings)
    if not log.complete:
        warnings.append("the log is incomplete (interrupted or truncated); analysed up to its last complete chunk")
    settle = _meta_float(run, "settle_s", "0")
    sel = _window(log, settle)
    resolution_hz = _resolution(resolution_hz, int(sel.sum()), fs, warnings)
    tool = log.metadata.get("hav_sim.tool")
    t = log.time_s["drive_acc_z"][sel]
    bare = mcap_log.read_log(bare_path) if bare_path else None

    period = _choose_estimator(estimator, excitation_period(run, int(sel.sum()), fs))
    frf = frf_estimates(log, sel, (f_lo, f_hi), resolution_hz, location, cancel_mass_kg, bare, period)
    frf.pop("_apparent_mass")
    _few_segments(frf["estimator"], int(sel.sum()), fs, warnings)

    # Levels of the handle acceleration actually applied (the gripped surface).
    grip = log.channels["grip_acc_z"][sel]
    fl, A = metrics.line_spectrum(grip, fs)
    a_rms, a_hw = weighting.a_hw_of_lines(fl, A)
    ms = np.abs(A) ** 2 / 2.0
    wms = np.abs(weighting.w_h(fl)) ** 2 * ms
    # Narrow-band spectra are the window's lines summed in bins of the FRF resolution.
    f_p, g_grip = metrics.bin_lines(fl, ms, resolution_hz, f_lo, f_hi)
    _, g_grip_w = metrics.bin_lines(fl, wms, resolution_hz, f_lo, f_hi)
    centers = metrics.third_octave_centers(max(f_lo, fl[0]), f_hi)
    lo, hi = metrics.third_octave_edges(centers)
    band_ms = metrics.band_sums(fl, ms, lo, hi)
    band_wms = metrics.band_sums(fl, wms, lo, hi)

    result = {
        **_run_header(str(path), run, log, warnings),
        "band_hz": [f_lo, f_hi],
        "window_s": [float(t[0]), float(t[-1] + 1 / fs)],
        "resolution_hz": resolution_hz,
        "location": location if fixture else "handle",
        "a_rms": a_rms,
        "a_hw": a_hw,
        "frf": frf,
        "excitation_psd": {"frequency_hz": f_p.tolist(), "psd": g_grip.tolist(), "psd_weighted": g_grip_w.tolist()},
        "third_octave_acceleration": {
            "center_hz": centers.tolist(),
            "rms": np.sqrt(band_ms).tolist(),
            "weighted_rms": np.sqrt(band_wms).tolist(),
        },
    }
    if tool is not None:
        # A free-running tool: what the run found out about its own operation.
        result["tool"] = {
            "blow_statistics": _meta_json(tool, "blow_statistics", "{}"),
            "energy_ledger_j": _meta_json(tool, "energy_ledger_j", "{}"),
        }
        warnings.extend(_meta_json(tool, "warnings", "[]"))
    if exposure_hours is not None:
        result["exposure"] = _exposure(
            a_hw, exposure_hours, "a_hv from the z_h axis alone (the simulated excitation axis)"
        )

    # VPA from the DPMI (Eq. 1.3), estimated line by line over the window: with the
    # interface force F_k and the handle velocity V_k = A_k / (j w_k), DPMI_k = F_k / V_k
    # and P = sum Re[DPMI_k] |V_k|^2 / 2. A Welch DPMI would carry the Welch PSD's
    # scatter (few segments) into this low-frequency-weighted sum.
    if "driving_point_force_z" in log.channels:
        _, F = metrics.line_spectrum(log.channels["driving_point_force_z"][sel], fs)
        V = A / (2j * np.pi * fl)
        in_band = (fl >= f_lo) & (fl <= f_hi)
        F, V = F[in_band], V[in_band]  # above the band a float64 log may hold exact zeros
        result["vpa_dpmi_mw"] = 1e3 * float(np.sum(np.real(F / V) * np.abs(V) ** 2 / 2.0))
    _vpa(result, log, run, sel, fl, A, (f_lo, f_hi), centers, resolution_hz, model, warnings)
    return result


def _run_header(path: str, run: dict, log: mcap_log.Log, warnings: list[str]) -> dict:
    """What every analysis result starts with: the log, its scenario and parameter sets, warnings."""
    return {
        "log": path,
        "scenario": run.get("scenario_name", ""),
        "complete": log.complete,
        "warnings": warnings,
        "parameters": "; ".join(
            f"{role}: {Path(v['file']).name} ({v['source'].get('table', '')})"
            for role, v in _meta_json(run, "parameters", "{}").items()
        ),
    }


def _exposure(a_hv: float, hours: float, note: str) -> dict:
    """Daily exposure A(8) of one task (ISO 5349-1) and the 2002/44/EC verdict."""
    a8 = weighting.daily_exposure([(a_hv, hours)])
    return {"hours": hours, "a_hv_m_s2": a_hv, "a8_m_s2": a8, "verdict": weighting.eu_verdict(a8), "note": note}


#: Time- and frequency-domain VPA of one log differ by more than this (%) only when the run
#: is not the steady, linear response of the logged model to its logged handle motion: in a
#: settled run they agree to 1e-5 (periodic excitation) or about 1 % (tools, records).
DOMAIN_TOLERANCE_PCT = 5.0


def _check_domains(total_pct: float, warnings: list[str]) -> None:
    if abs(total_pct) > DOMAIN_TOLERANCE_PCT:
        warnings.append(
            f"time- and frequency-domain VPA differ by {total_pct:+.1f} % (more than {DOMAIN_TOLERANCE_PCT:g} %): "
            "the run is not the steady response of its model (not settled, diverging, or a timestep too "
            "coarse for it); do not trust its VPA"
        )


def _dampers(run: dict, tendons: list[str]) -> dict[str, float]:
    """The damping coefficient of every tendon a VPA sums: finite and >= 0 (an edited log may hold NaN)."""
    dampers = _meta_json(run, "dampers", "{}")
    out = {}
    for t in tendons:
        c = dampers.get(t) if isinstance(dampers, dict) else None
        if not validate.is_real(c) or not math.isfinite(c) or c < 0:
            raise validate.fail(
                f"log metadata: dampers: {t}",
                c,
                "a finite damping coefficient >= 0 for every tendon of the substructures, as hav-sim run wrote it; "
                "the log was edited or damaged",
            )
        out[t] = float(c)
    return out


def _dampers_vs_model(xml: bytes | None, dampers: dict[str, float], warnings: list[str]) -> None:
    """Warn when the dampers metadata is not the attached model.xml's tendon damping.

    The time-domain VPA weighs the logged velocities by the metadata's coefficients; the
    model that made the data holds its own. An edited value would move the VPA unnamed.
    """
    import mujoco

    try:
        attached = mujoco.MjModel.from_xml_string(xml.decode()) if xml is not None else None
    except (ValueError, UnicodeDecodeError):
        return  # _model says that the attached model does not compile
    for t, c in dampers.items() if attached is not None else ():
        i = mujoco.mj_name2id(attached, mujoco.mjtObj.mjOBJ_TENDON, t)
        own = float(attached.tendon_damping[i]) if i >= 0 else c
        if not abs(own - c) <= 1e-4 * abs(own):  # model.xml is written with 6 significant digits
            warnings.append(
                f"the log's dampers metadata gives {t} c = {c:g}, its attached model.xml {own:g}: the time-domain "
                "VPA uses the metadata's (the log was edited or damaged)"
            )
            return


def _uncertainty(per_sub: dict[str, np.ndarray], in_band: np.ndarray, random: bool) -> dict:
    """The 1-sigma of each band sum (mW); None (JSON null) where it cannot be estimated.

    Each line of a Gaussian random signal carries an exponentially distributed power
    (std = mean), so the ensemble standard deviation of a band sum is sqrt(sum p_k^2). A
    deterministic excitation (sine, multisine, a tool) has no ensemble to scatter over:
    its uncertainty is not estimated by this, and 0 would claim an exactness nobody checked.
    """
    if not random:
        return dict.fromkeys(per_sub)
    return _mw({k: np.sqrt((v[in_band] ** 2).sum()) for k, v in per_sub.items()})


def _vpa(result, log, run, sel, fl, A, band, centers, resolution_hz, model, warnings) -> None:
    subs = _substructures(run)
    if not subs or not _meta_json(run, "dampers", "{}"):
        warnings.append("the log declares no substructures or dampers; VPA is left out")
        return
    names = [t for tendons in subs.values() for t in tendons]
    dampers = _dampers(run, names)
    if model:  # MuJoCo is loaded for the model results anyway
        _dampers_vs_model(log.attachments.get("model.xml"), dampers, warnings)
    _need(log, [f"{t}_rel_vel" for t in names], "the VPA")
    fs = log.sample_rate_hz
    in_band = (fl >= band[0]) & (fl <= band[1])
    lo, hi = metrics.third_octave_edges(centers)

    rel = np.vstack([log.channels[f"{t}_rel_vel"][sel] for t in names])  # channels as rows
    _, V = metrics.line_spectrum(rel, fs)
    line_power = {t: dampers[t] * np.abs(V[i]) ** 2 / 2.0 for i, t in enumerate(names)}
    per_sub = _by_substructure(line_power, subs)
    result["vpa_time_mw"] = _mw({k: v[in_band].sum() for k, v in per_sub.items()})
    random = _meta_json(run, "excitation", "{}").get("kind") in RANDOM_KINDS
    result["vpa_time_uncertainty_mw"] = _uncertainty(per_sub, in_band, random)
    result["vpa_time_broadband_mw"] = _mw(
        _by_substructure({t: np.mean(dampers[t] * log.channels[f"{t}_rel_vel"][sel] ** 2) for t in names}, subs)
    )
    if "driving_point_force_z" in log.channels and "grip_vel_z" in log.channels:
        p = log.channels["driving_point_force_z"][sel] * log.channels["grip_vel_z"][sel]
        mean, err = metrics.mean_power(p)
        result["vpa_driving_point_mw"] = {"mean": 1e3 * mean, "stderr": 1e3 * err}

    def binned(per_line: dict) -> tuple[np.ndarray, dict]:
        out = {k: metrics.bin_lines(fl, v, resolution_hz, *band) for k, v in per_line.items() if k != "total"}
        centres = next(iter(out.values()))[0]
        return centres, {k: v[1].tolist() for k, v in out.items()}

    f_bins, dens_time = binned(per_sub)
    spectra = {"frequency_hz": f_bins.tolist(), "time_w_per_hz": dens_time}
    octave = {
        "center_hz": centers.tolist(),
        "time_mw": {k: (1e3 * metrics.band_sums(fl, v, lo, hi)).tolist() for k, v in per_sub.items() if k != "total"},
    }

    asm = _model(run, warnings, log.attachments) if model else None
    if asm is not None:
        lines = fl[in_band]
        model_lines = vpa.power_density(asm, lines, 1.0)
        grip_ms = np.abs(A[in_band]) ** 2 / 2.0
        fd = _by_substructure({t: model_lines[t] * grip_ms for t in names}, subs)
        result["vpa_frequency_mw"] = _mw({k: v.sum() for k, v in fd.items()})
        result["difference_pct"] = {
            k: 100.0 * (result["vpa_time_mw"][k] / v - 1.0) if v else 0.0 for k, v in result["vpa_frequency_mw"].items()
        }
        _check_domains(result["difference_pct"].get("total", 0.0), warnings)
        fd_lines = {k: np.zeros(fl.size) for k in fd}
        for k, v in fd.items():
            fd_lines[k][in_band] = v
        spectra["frequency_w_per_hz"] = binned(fd_lines)[1]
        octave["frequency_mw"] = {
            k: (1e3 * metrics.band_sums(lines, v, lo, hi)).tolist() for k, v in fd.items() if k != "total"
        }
        result["frf_model"] = _model_frf(asm, np.asarray(result["frf"]["frequency_hz"]), run)
    result["vpa_spectra"] = spectra
    result["vpa_third_octave"] = octave


def _model_frf(asm, f: np.ndarray, run: dict) -> dict:
    """The model's frequency-domain curves on the estimate's frequencies, and ISO 10068's."""
    from hav_sim.model import assembly

    r = biodynamics.respond(asm, f)
    out = {"frequency_hz": f.tolist()}
    if asm.annotations.contacts:
        out["dpmi"] = _mag_phase(biodynamics.dpmi(asm, r))
        if len(asm.annotations.contacts) > 1:
            for c in asm.annotations.contacts:
                out[f"dpmi_{c}"] = _mag_phase(biodynamics.dpmi(asm, r, c))
    out["transmissibility"] = {k: _mag_phase(v) for k, v in biodynamics.transmissibility(asm, r).items()}
    iso = assembly.handle_driven("iso10068")
    out["iso10068_dpmi"] = _mag_phase(biodynamics.dpmi(iso, biodynamics.respond(iso, f)))
    return out


# ---------------------------------------------------------------- tri-axial logs


def analyze_triaxial(
    log: mcap_log.Log,
    path: str,
    band: tuple[float, float],
    resolution_hz: float | None = None,
    exposure_hours: float | None = None,
    model: bool = True,
    estimator: str = "auto",
) -> dict:
    """Per-axis results of a tri-axial log, and the ISO 5349-1 vibration total value.

    For each basicentric axis a (README, "Tri-axial runs"): a_rms and a_hw of the handle
    acceleration along a; its DPMI F_a / v_a, as H1 (``estimator`` as in :func:`analyze`,
    from the axis's own excitation period) and, line by line over
    the window, from the line spectra (exact for a periodic steady state); the VPA of the
    axis model's substructures in the time domain and, from the model rebuilt from the
    log, in the frequency domain (Eq. 5.1 line by line for the logged handle acceleration
    along a); and the VPA from the line DPMI (Eq. 1.3). The axes are independent (each
    axis model loads only its own handle slide), so each axis's estimates see its own
    excitation alone; the others' is uncorrelated with it. Then
    a_hv = sqrt(a_hwx^2 + a_hwy^2 + a_hwz^2) (ISO 5349-1), the total VPA as the sum of the
    axes', and A(8) from a_hv for ``exposure_hours``.

    Returns
    -------
    dict
        ``axes`` (axis -> ``model``, ``a_rms``, ``a_hw``, ``frf``, ``dpmi_lines``,
        ``vpa_time_mw``, ``vpa_time_uncertainty_mw``, ``vpa_frequency_mw``,
        ``vpa_dpmi_mw``), ``a_hw`` (axis -> m/s^2), ``a_hv``, ``a_rms`` (vector sum),
        ``vpa_time_mw`` and ``vpa_frequency_mw`` (axis -> mW, and ``total``),
        ``exposure`` when ``exposure_hours`` is given, and the common keys of
        :func:`analyze` (log, scenario, complete, warnings, band_hz, window_s, ...).
    """
    run = log.metadata["hav_sim.run"]
    axes = _meta_json(run, "axes", "{}")
    fs = log.sample_rate_hz
    warnings = list(log.warnings)
    if not log.complete:
        warnings.append("the log is incomplete (interrupted or truncated); analysed up to its last complete chunk")
    sel = _window(log, _meta_float(run, "settle_s", "0"))
    resolution_hz = _resolution(resolution_hz, int(sel.sum()), fs, warnings)
    asm = _model(run, warnings, log.attachments) if model else None
    options = (band, resolution_hz, asm, estimator, warnings)
    per_axis = {a: _triaxial_axis(log, run, sel, a, info, *options) for a, info in axes.items()}
    a_hw = {a: r["a_hw"] for a, r in per_axis.items()}
    t = log.time_s["drive_acc_z"][sel]
    result = {
        **_run_header(path, run, log, warnings),
        "band_hz": list(band),
        "window_s": [float(t[0]), float(t[-1] + 1 / fs)],
        "resolution_hz": resolution_hz,
        "axes": per_axis,
        "a_hw": a_hw,
        "a_hv": weighting.vibration_total_value(*(a_hw[a] for a in ("x", "y", "z"))),
        "a_rms": float(np.sqrt(sum(r["a_rms"] ** 2 for r in per_axis.values()))),
    }
    _triaxial_totals(result, per_axis)
    if exposure_hours is not None:
        note = "a_hv = sqrt(a_hwx^2 + a_hwy^2 + a_hwz^2) of the three logged axes (ISO 5349-1)"
        result["exposure"] = _exposure(result["a_hv"], exposure_hours, note)
    return result


def _triaxial_totals(result: dict, per_axis: dict) -> None:
    """Each axis's VPA total, and the sum of the axes' (the axes' 1-sigma combined as independent)."""
    for key in ("vpa_time_mw", "vpa_frequency_mw", "vpa_time_uncertainty_mw"):
        if all(key in r for r in per_axis.values()):
            result[key] = {a: r[key]["total"] for a, r in per_axis.items()}
            values = list(result[key].values())
            independent = key == "vpa_time_uncertainty_mw"
            if None in values:  # an axis whose uncertainty is not estimated leaves the total's unknown
                result[key]["total"] = None
            else:
                result[key]["total"] = float(np.sqrt(sum(v * v for v in values))) if independent else sum(values)
    if "vpa_frequency_mw" in result:
        result["difference_pct"] = {
            k: 100.0 * (result["vpa_time_mw"][k] / v - 1.0) if v else 0.0 for k, v in result["vpa_frequency_mw"].items()
        }
    result["vpa_dpmi_mw"] = sum(r["vpa_dpmi_mw"] for r in per_axis.values())


def _triaxial_axis(log, run, sel, a, info, band, resolution_hz, asm, estimator, warnings) -> dict:
    """One axis of a tri-axial log: levels, DPMI (H1 and line by line) and VPA of its model."""
    fs, prefix = log.sample_rate_hz, info["prefix"]
    names = [f"drive_acc_{a}", f"grip_acc_{a}", f"grip_vel_{a}", f"driving_point_force_{a}"]
    _need(log, names, f"the {a} axis")
    fl, A = metrics.line_spectrum(log.channels[f"grip_acc_{a}"][sel], fs)
    a_rms, a_hw = weighting.a_hw_of_lines(fl, A)
    in_band = (fl >= band[0]) & (fl <= band[1])
    _, F = metrics.line_spectrum(log.channels[f"driving_point_force_{a}"][sel], fs)
    V = A / (2j * np.pi * fl)
    # The lines this axis is excited on: a multisine leaves the others empty (F / V is 0 / 0 there).
    lines = in_band & (np.abs(A) > 1e-9 * np.abs(A[in_band]).max())
    dpmi_k = F[lines] / V[lines]
    out = {
        "model": info.get("model", ""),
        "driven": info.get("driven", ""),
        "a_rms": a_rms,
        "a_hw": a_hw,
        "frf": _triaxial_frf(log, run, sel, a, info, band, resolution_hz, estimator),
        "dpmi_lines": {"frequency_hz": fl[lines].tolist(), **_mag_phase(dpmi_k)},
        "vpa_dpmi_mw": 1e3 * float(np.sum(np.real(dpmi_k) * np.abs(V[lines]) ** 2 / 2.0)),
    }
    _few_segments(out["frf"]["estimator"], int(sel.sum()), fs, warnings, f"axis {a}: ")
    subs = {k: v for k, v in _substructures(run).items() if k in info.get("substructures", [])}
    if not subs:
        warnings.append(f"axis {a}: the log declares no substructures; its VPA is left out")
        return out
    tendons = [t for ts in subs.values() for t in ts]
    dampers = _dampers(run, tendons)
    _need(log, [f"{t}_rel_vel" for t in tendons], f"the {a} axis VPA")
    _, rel = metrics.line_spectrum(np.vstack([log.channels[f"{t}_rel_vel"][sel] for t in tendons]), fs)
    per_sub = _by_substructure({t: dampers[t] * np.abs(rel[i]) ** 2 / 2.0 for i, t in enumerate(tendons)}, subs)
    random = _meta_json(run, "excitation", "{}").get("axes", {}).get(a, {}).get("kind") in RANDOM_KINDS
    out["vpa_time_mw"] = _mw({_unprefixed(k, prefix): v[in_band].sum() for k, v in per_sub.items()})
    sigma = _uncertainty(per_sub, in_band, random)
    out["vpa_time_uncertainty_mw"] = {_unprefixed(k, prefix): v for k, v in sigma.items()}
    if asm is not None:
        model_lines = vpa.power_density(asm, fl[in_band], 1.0, drive=info["driven"])
        ms = np.abs(A[in_band]) ** 2 / 2.0
        fd = _by_substructure({t: model_lines[t] * ms for t in tendons}, subs)
        out["vpa_frequency_mw"] = _mw({_unprefixed(k, prefix): v.sum() for k, v in fd.items()})
        total_pct = 100.0 * (out["vpa_time_mw"]["total"] / out["vpa_frequency_mw"]["total"] - 1.0)
        _check_domains(total_pct, warnings)
        r = biodynamics.respond(asm, fl[lines], drive=info["driven"])
        out["dpmi_model"] = {"frequency_hz": fl[lines].tolist(), **_mag_phase(biodynamics.dpmi(asm, r))}
    return out


def _unprefixed(name: str, prefix: str) -> str:
    return name[len(prefix) :] if name.startswith(prefix) else name


def _triaxial_frf(log, run, sel, a, info, band, resolution_hz, estimator) -> dict:
    """H1 of one axis: DPMI (total, per driving point), apparent mass, the axis model's transmissibilities."""
    prefix, fs = info["prefix"], log.sample_rate_hz
    forces = [f"driving_point_force_{a}"] + [f"{c}_force_{a}" for c in info.get("contacts", [])]
    motions = [n for n in log.channels if n.startswith(prefix) and "_acc_" in n]
    cols = [n for n in forces + motions if n in log.channels]
    own = _meta_json(run, "excitation", "{}").get("axes", {}).get(a, {})  # this axis's excitation
    period = _choose_estimator(estimator, excitation_period({"excitation": json.dumps(own)}, int(sel.sum()), fs))
    outs = np.column_stack([log.channels[n][sel] for n in cols])
    f, H, coh, how = _h1(log.channels[f"drive_acc_{a}"][sel], outs, fs, resolution_hz, period)
    keep = (f >= band[0]) & (f <= band[1])
    f, H = f[keep], H[keep]
    coh = None if coh is None else coh[keep]

    def curve(values: np.ndarray, j: int) -> dict:
        return _mag_phase(values, None if coh is None else coh[:, j])

    jw = 2j * np.pi * f
    out = {"frequency_hz": f.tolist(), "estimator": how, "dpmi": curve(H[:, 0] * jw, 0)}
    out["apparent_mass"] = curve(H[:, 0], 0)
    for j, name in enumerate(cols[1:], start=1):
        if name in forces and len(forces) > 2:
            out["dpmi_" + _unprefixed(name[: -len(f"_force_{a}")], prefix)] = curve(H[:, j] * jw, j)
    out["transmissibility"] = {
        _unprefixed(n, prefix).replace("_acc_", "_"): curve(H[:, j], j) for j, n in enumerate(cols) if n in motions
    }
    return out


def axis_result(result: dict, axis: str) -> dict:
    """One axis of a tri-axial result (:func:`analyze_triaxial`) in the layout of a one-axis result.

    What the report and the figures of a one-axis log show (levels, FRFs, VPA) can so be
    drawn for each axis; the model's DPMI, on the excited lines, is its ``frf_model``.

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
