"""VPA of a one-axis log (:func:`hav_sim.analysis.results.analyze`): per damper and
substructure from the logged relative velocities (time domain) and from the model rebuilt from
the log for the logged handle acceleration (frequency domain), with their spectra.
"""

from __future__ import annotations

import numpy as np

from hav_sim.analysis._log_meta import (
    RANDOM_KINDS,
    _by_substructure,
    _check_domains,
    _dampers,
    _dampers_vs_model,
    _meta_json,
    _model,
    _mw,
    _need,
    _substructures,
    _uncertainty,
)
from hav_sim.frequency import biodynamics, vpa
from hav_sim.frequency.biodynamics import mag_phase as _mag_phase
from hav_sim.spectral import metrics


def _vpa(result, log, run, sel, fl, A, band, centers, resolution_hz, model, warnings) -> None:
    """VPA per substructure in both domains into ``result``, with its narrow-band and one-third-octave spectra."""
    subs = _substructures(run)
    if not subs or not _meta_json(run, "dampers", "{}"):
        warnings.append("the log declares no substructures or dampers; VPA is left out")
        return
    names = [t for tendons in subs.values() for t in tendons]
    dampers = _dampers(run, names)
    if model:  # MuJoCo is loaded for the model results anyway
        _dampers_vs_model(log.attachments.get("model.xml"), dampers, warnings)
    _need(log, [f"{t}_rel_vel" for t in names], "the VPA")
    in_band = (fl >= band[0]) & (fl <= band[1])
    lo, hi = metrics.third_octave_edges(centers)
    per_sub = _time_domain(result, log, run, sel, names, dampers, subs, in_band)
    f_bins, dens_time = _binned(fl, per_sub, resolution_hz, band)
    spectra = {"frequency_hz": f_bins.tolist(), "time_w_per_hz": dens_time}
    octave = {
        "center_hz": centers.tolist(),
        "time_mw": {k: (1e3 * metrics.band_sums(fl, v, lo, hi)).tolist() for k, v in per_sub.items() if k != "total"},
    }
    asm = _model(run, warnings, log.attachments) if model else None
    if asm is not None:
        lines = fl[in_band]
        fd = _frequency_domain(result, asm, lines, A[in_band], subs, warnings)
        fd_lines = {k: np.zeros(fl.size) for k in fd}
        for k, v in fd.items():
            fd_lines[k][in_band] = v
        spectra["frequency_w_per_hz"] = _binned(fl, fd_lines, resolution_hz, band)[1]
        octave["frequency_mw"] = {
            k: (1e3 * metrics.band_sums(lines, v, lo, hi)).tolist() for k, v in fd.items() if k != "total"
        }
        result["frf_model"] = _model_frf(asm, np.asarray(result["frf"]["frequency_hz"]), run)
    result["vpa_spectra"] = spectra
    result["vpa_third_octave"] = octave


def _time_domain(result, log, run, sel, names, dampers: dict[str, float], subs: dict, in_band) -> dict:
    """The time-domain VPA into ``result`` (line sums, their 1-sigma, broadband, driving point).

    Returns the power per line of each substructure.
    """
    rel = np.vstack([log.channels[f"{t}_rel_vel"][sel] for t in names])  # channels as rows
    _, V = metrics.line_spectrum(rel, log.sample_rate_hz)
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
    return per_sub


def _frequency_domain(result, asm, lines: np.ndarray, A: np.ndarray, subs: dict, warnings: list[str]) -> dict:
    """The model's VPA for the logged handle acceleration ``A`` on ``lines`` (Eqs. 5.1-5.6) into ``result``.

    Returns the power per line of each substructure; the difference from the time domain
    is checked (:func:`_check_domains`).
    """
    model_lines = vpa.power_density(asm, lines, 1.0)
    grip_ms = np.abs(A) ** 2 / 2.0
    fd = _by_substructure({t: model_lines[t] * grip_ms for tendons in subs.values() for t in tendons}, subs)
    result["vpa_frequency_mw"] = _mw({k: v.sum() for k, v in fd.items()})
    result["difference_pct"] = {
        k: 100.0 * (result["vpa_time_mw"][k] / v - 1.0) if v else 0.0 for k, v in result["vpa_frequency_mw"].items()
    }
    _check_domains(result["difference_pct"].get("total", 0.0), warnings)
    return fd


def _binned(fl: np.ndarray, per_line: dict, resolution_hz: float, band) -> tuple[np.ndarray, dict]:
    """Power per line summed in bins of the FRF resolution: the bin centres and each substructure's density."""
    out = {k: metrics.bin_lines(fl, v, resolution_hz, *band) for k, v in per_line.items() if k != "total"}
    centres = next(iter(out.values()))[0]
    return centres, {k: v[1].tolist() for k, v in out.items()}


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
