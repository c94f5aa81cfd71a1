"""FRF estimates of a log (:func:`hav_sim.analysis.results.analyze`): the resolution, the
estimator (whole-period DFTs when the excitation repeats over the window, else Welch H1 with
coherence) and the handle-inertia cancellation (Eq. 2.9).
"""

from __future__ import annotations

import numpy as np

from hav_sim import validate
from hav_sim.analysis._log_meta import _meta_float, _meta_json, _need, _window
from hav_sim.errors import HavSimError
from hav_sim.frequency.biodynamics import mag_phase as _mag_phase
from hav_sim.io import mcap_log
from hav_sim.spectral import metrics

DEFAULT_RESOLUTION_HZ = 1.0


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

    Parameters
    ----------
    run : dict
        The log's ``hav_sim.run`` metadata.
    n : int
        Samples in the analysis window.
    fs : float
        Sample rate, Hz.

    Returns
    -------
    (int, int) or None
        Samples per period and periods in the window, or None.

    Raises
    ------
    HavSimError
        If the excitation record is not the JSON that hav-sim run wrote.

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
    """FRFs of a log (see module docstring): periodic over ``period`` (samples, periods), else Welch H1.

    Parameters
    ----------
    log : Log
        The log.
    sel : ndarray of bool
        The analysis window's samples.
    band : (float, float)
        Band kept, Hz.
    resolution_hz : float
        Welch resolution, Hz.
    location : {"h", "b"}
        Reference of a fixture-driven log: the handle or the fixture.
    cancel_mass_kg : float, optional
        Handle mass cancelled (Eq. 2.9).
    bare : Log, optional
        A bare-handle log whose apparent mass is cancelled.
    period : (int, int), optional
        Samples per period and periods: periodic estimates; None: Welch.

    Returns
    -------
    dict
        ``frequency_hz``, ``estimator``, ``dpmi``, ``apparent_mass`` (and the private
        ``_apparent_mass`` array), ``reference``, ``force``, the per-contact DPMIs and
        ``transmissibility``.

    Raises
    ------
    HavSimError
        If the log lacks the reference or force channel, or a bare-handle log does not match it.
    """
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
