"""Analysis of a tri-axial log (docs/explanation/triaxial.md): per-axis levels, DPMI and VPA, and
the ISO 5349-1 vibration total value a_hv.
"""

from __future__ import annotations

import json

import numpy as np

from hav_sim.analysis._frf import _choose_estimator, _few_segments, _h1, _resolution, excitation_period
from hav_sim.analysis._log_meta import (
    RANDOM_KINDS,
    _by_substructure,
    _check_domains,
    _dampers,
    _exposure,
    _log_warnings,
    _meta_float,
    _meta_json,
    _model,
    _mw,
    _need,
    _run_header,
    _substructures,
    _uncertainty,
    _window,
)
from hav_sim.frequency import biodynamics, vpa
from hav_sim.frequency.biodynamics import mag_phase as _mag_phase
from hav_sim.io import mcap_log
from hav_sim.spectral import metrics, weighting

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

    For each basicentric axis a (docs/explanation/triaxial.md): a_rms and a_hw of the handle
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

    Parameters
    ----------
    log : Log
        The tri-axial log, read.
    path : str
        Its path, for the result and the messages.
    band : (float, float)
        Analysis band, Hz.
    resolution_hz : float, optional
        FRF resolution, Hz (default as :func:`analyze`).
    exposure_hours : float, optional
        Daily exposure time for A(8).
    model : bool
        Rebuild the model from the log for the frequency-domain results.
    estimator : {"auto", "periodic", "welch"}
        The FRF estimator, as in :func:`analyze`.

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
    warnings = _log_warnings(log)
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
