"""Figures of one analysed log: DPMI, transmissibility, coherence, VPA, excitation.

Every public ``*_figure`` function takes the analysis result dict of
:mod:`hav_sim.analysis` and returns a :class:`matplotlib.figure.Figure`. Figures are
built with ``Figure`` directly, never through ``pyplot``: no window opens, no
interactive backend is touched and no global figure registry holds them, so they are
freed as soon as the caller drops them (``savefig`` renders with Agg for raster
formats on its own).

A figure whose data the result lacks raises :class:`~hav_sim.errors.HavSimError`;
:func:`make_figures` draws only those whose data is present (:func:`available_figures`).
Estimated (time-domain) curves are solid lines with markers, model (frequency-domain)
curves are dashed in the same colour and drawn over them, and the ISO 10068 curve is black
dotted; phases are unwrapped and one-third-octave values are steps spanning their bands
(:mod:`hav_sim.analysis._figure_style`, :func:`new_figure`).
"""

from __future__ import annotations

from functools import partial
from pathlib import Path
from typing import Any
from collections.abc import Callable

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure

from hav_sim.errors import HavSimError
from hav_sim.progress import report as report_progress
from hav_sim.analysis._figure_style import (
    DIMENSIONLESS,
    FREQ_LABEL,
    _ESTIMATED,
    _ISO,
    _MODEL,
    _array,
    _figure,
    _finish_magnitude_phase,
    _get,
    _label,
    _legend,
    _log_safe,
    _magnitude_phase,
    _markevery,
    _require,
    band_edges,
    band_steps,
    new_figure,
    unwrap_deg,
)
from hav_sim.analysis._study_figures import (
    THESIS_VPA_LAWS,
    THESIS_VPA_LAWS_W,
    fit_figure,
    iso_reference_figure,
    vpa_vs_ahw_figure,
)
from hav_sim.analysis._vpa_figures import vpa_bar_figure, vpa_spectra_figure, vpa_third_octave_figure

__all__ = [
    "FREQ_LABEL",
    "DIMENSIONLESS",
    "dpmi_figure",
    "apparent_mass_figure",
    "transmissibility_figure",
    "coherence_figure",
    "vpa_spectra_figure",
    "vpa_third_octave_figure",
    "vpa_bar_figure",
    "excitation_psd_figure",
    "third_octave_acceleration_figure",
    "FIGURE_NAMES",
    "available_figures",
    "make_figures",
    "TRIAXIAL_AXIS_FIGURES",
    "fit_figure",
    "THESIS_VPA_LAWS_W",
    "THESIS_VPA_LAWS",
    "vpa_vs_ahw_figure",
    "iso_reference_figure",
    "new_figure",
    "band_edges",
    "band_steps",
    "unwrap_deg",
]

# Driving-point curves: result key -> legend name; fixed colours keep total/fingers/palm
# recognisable between the DPMI and apparent-mass figures.
_DRIVING_POINT = {"dpmi": "total", "dpmi_fingers": "fingers", "dpmi_palm": "palm"}
_DP_COLOURS = {"dpmi": "C0", "dpmi_fingers": "C1", "dpmi_palm": "C2", "apparent_mass": "C4"}


def dpmi_figure(result: dict[str, Any]) -> Figure:
    """DPMI magnitude (log-log) and phase (semilog-x): estimate, model and ISO 10068.

    Parameters
    ----------
    result : dict
        Needs ``frf.frequency_hz`` and ``frf.dpmi``; overlays ``frf.dpmi_fingers``,
        ``frf.dpmi_palm`` and the ``frf_model`` curves of the same names plus
        ``frf_model.iso10068_dpmi`` where present.

    Returns
    -------
    Figure
        Two stacked axes, magnitude in N s/m and phase in degrees.
    """
    f = _require(result, "frf", "frequency_hz")
    _require(result, "frf", "dpmi")
    fig, axes = _figure(result, "Driving-point mechanical impedance", 2, 1)
    model = result.get("frf_model") or {}
    for key, name in _DRIVING_POINT.items():
        colour = _DP_COLOURS[key]
        _magnitude_phase(axes, f, _get(result, "frf", key), f"{name}, estimated", {**_ESTIMATED, "color": colour})
        if model.get("frequency_hz") is not None:
            _magnitude_phase(axes, model["frequency_hz"], model.get(key), f"{name}, model", {**_MODEL, "color": colour})
    if model.get("frequency_hz") is not None:
        _magnitude_phase(axes, model["frequency_hz"], model.get("iso10068_dpmi"), "ISO 10068 model", _ISO)
    _finish_magnitude_phase(axes, "N s/m", "DPMI")
    return fig


def apparent_mass_figure(result: dict[str, Any]) -> Figure:
    """Apparent mass magnitude (log-log) and phase (semilog-x), estimate and model.

    Parameters
    ----------
    result : dict
        Needs ``frf.frequency_hz`` and ``frf.apparent_mass``; overlays
        ``frf_model.apparent_mass`` where present.

    Returns
    -------
    Figure
        Two stacked axes, magnitude in kg and phase in degrees.
    """
    f = _require(result, "frf", "frequency_hz")
    fig, axes = _figure(result, "Apparent mass", 2, 1)
    colour = _DP_COLOURS["apparent_mass"]
    _magnitude_phase(axes, f, _require(result, "frf", "apparent_mass"), "estimated", {**_ESTIMATED, "color": colour})
    model = result.get("frf_model") or {}
    if model.get("frequency_hz") is not None:
        _magnitude_phase(axes, model["frequency_hz"], model.get("apparent_mass"), "model", {**_MODEL, "color": colour})
    _finish_magnitude_phase(axes, "kg", "Apparent mass")
    return fig


def _site_axis(name: str) -> tuple[str, str]:
    """``"elbow1_z"`` -> ``("elbow1", "z")``; a name without an axis suffix counts as z."""
    site, _, axis = name.rpartition("_")
    return (site, axis) if site and axis in ("z", "y") else (name, "z")


def transmissibility_figure(result: dict[str, Any], scale: str = "linear") -> Figure:
    """Magnitude of every transmissibility, estimates solid and model curves dashed.

    Parameters
    ----------
    result : dict
        Needs ``frf.frequency_hz`` and ``frf.transmissibility``; overlays
        ``frf_model.transmissibility`` where present.
    scale : {"linear", "log"}
        Both axes linear, or both logarithmic. The thesis shows both: the linear plot
        reads the peaks, the log plot the low-frequency resonances and the high-frequency
        roll-off.

    Returns
    -------
    Figure
        One axes for the z_h outputs and, when any exist, one for the y_h outputs.

    Raises
    ------
    HavSimError
        For a scale other than ``linear`` or ``log``, or a result without transmissibilities.
    """
    if scale not in ("linear", "log"):
        raise HavSimError(f"transmissibility scale must be 'linear' or 'log', not {scale!r}")
    f = _require(result, "frf", "frequency_hz")
    curves = _require(result, "frf", "transmissibility")
    model = result.get("frf_model") or {}
    model_curves = model.get("transmissibility") or {}
    axes_of = sorted({_site_axis(n)[1] for n in curves}, key=lambda a: a != "z")
    sites = list(dict.fromkeys(_site_axis(n)[0] for n in curves))
    fig, axes = _figure(result, f"Transmissibility ({scale} scales)", len(axes_of), 1)
    for ax, axis in zip(axes, axes_of):
        for name, curve in curves.items():
            site, a = _site_axis(name)
            if a != axis:
                continue
            colour = f"C{sites.index(site) % 10}"
            _transmissibility_curve(ax, f, curve, f"{site} {a}, estimated", {**_ESTIMATED, "color": colour}, scale)
            if model.get("frequency_hz") is not None and name in model_curves:
                _transmissibility_curve(
                    ax,
                    model["frequency_hz"],
                    model_curves[name],
                    f"{site} {a}, model",
                    {**_MODEL, "color": colour},
                    scale,
                )
        _label(ax, FREQ_LABEL, f"Transmissibility along {axis}_h {DIMENSIONLESS}")
        _legend(ax, ncols=2)
    return fig


def _transmissibility_curve(
    ax: Axes, f: Any, curve: dict[str, Any], label: str, style: dict[str, Any], scale: str
) -> None:
    x, y = _array(f), _array(curve["magnitude"])
    if style.get("marker"):
        style = {**style, "markevery": _markevery(len(x))}
    if scale == "log":
        ax.loglog(*_log_safe(x, y), label=label, **style)
    else:
        ax.plot(x, y, label=label, **style)


def _coherence_curves(result: dict[str, Any]) -> dict[str, tuple[Any, str]]:
    """Every estimated FRF that carries a coherence: legend name -> (values, line style).

    Driving-point FRFs are solid, transmissibilities dashed, so that colours (assigned
    in order by the figure) need not carry the distinction alone.
    """
    frf = result.get("frf") or {}
    out: dict[str, tuple[Any, str]] = {}
    for key in (*_DRIVING_POINT, "apparent_mass"):
        if _get(frf, key, "coherence") is not None:
            out[key.replace("_", " ").replace("dpmi", "DPMI")] = (frf[key]["coherence"], "-")
    for name, curve in (frf.get("transmissibility") or {}).items():
        if isinstance(curve, dict) and curve.get("coherence") is not None:
            site, axis = _site_axis(name)
            out[f"transmissibility {site} {axis}"] = (curve["coherence"], "--")
    return out


def coherence_figure(result: dict[str, Any]) -> Figure:
    """Coherence of every estimated FRF on a semilog-x axis.

    Parameters
    ----------
    result : dict
        Needs ``frf.frequency_hz`` and at least one FRF with a ``coherence`` entry.

    Returns
    -------
    Figure
        One axes; coherence γ² is dimensionless, 0 to 1.

    Raises
    ------
    HavSimError
        If no FRF of ``result`` has a coherence.
    """
    f = _require(result, "frf", "frequency_hz")
    curves = _coherence_curves(result)
    if not curves:
        raise HavSimError("result has no FRF with a 'coherence': cannot draw this figure")
    fig, axes = _figure(result, "Coherence of the estimated FRFs")
    ax = axes[0]
    x = _array(f)
    for i, (name, (values, style)) in enumerate(curves.items()):
        ax.semilogx(np.where(x > 0, x, np.nan), _array(values), style, color=f"C{i % 10}", label=name, linewidth=1.2)
    ax.set_ylim(0.0, 1.05)
    _label(ax, FREQ_LABEL, f"Coherence γ² {DIMENSIONLESS}")
    _legend(ax, ncols=2, loc="lower left")
    return fig


# --------------------------------------------------------------------------- excitation figures


def _band_span(ax: Axes, result: dict[str, Any]) -> None:
    band = result.get("band_hz")
    if band and len(band) == 2:
        ax.axvspan(band[0], band[1], color="0.9", zorder=0, label=f"analysis band {band[0]:g}–{band[1]:g} Hz")


def excitation_psd_figure(result: dict[str, Any]) -> Figure:
    """Handle-acceleration PSD, unweighted and ISO 5349-1 W_h-weighted, log-log.

    Parameters
    ----------
    result : dict
        Needs ``excitation_psd.frequency_hz`` and ``excitation_psd.psd``; adds
        ``excitation_psd.psd_weighted`` where present.

    Returns
    -------
    Figure
        One axes in (m/s²)²/Hz, the analysis band shaded.
    """
    f = _array(_require(result, "excitation_psd", "frequency_hz"))
    fig, axes = _figure(result, "Handle-acceleration PSD")
    ax = axes[0]
    _band_span(ax, result)
    a_rms, a_hw = result.get("a_rms"), result.get("a_hw")
    ax.loglog(
        *_log_safe(f, _array(_require(result, "excitation_psd", "psd"))),
        color="C0",
        linewidth=1.0,
        label="unweighted" + (f", a_rms = {a_rms:.2f} m/s²" if a_rms is not None else ""),
    )
    weighted = _get(result, "excitation_psd", "psd_weighted")
    if weighted is not None:
        ax.loglog(
            *_log_safe(f, _array(weighted)),
            color="C3",
            linewidth=1.0,
            label="W_h-weighted" + (f", a_hw = {a_hw:.2f} m/s²" if a_hw is not None else ""),
        )
    _label(ax, FREQ_LABEL, "Acceleration PSD ((m/s²)²/Hz)")
    _legend(ax, loc="lower left")
    return fig


def third_octave_acceleration_figure(result: dict[str, Any]) -> Figure:
    """One-third-octave band rms handle acceleration, unweighted and W_h-weighted.

    Parameters
    ----------
    result : dict
        Needs ``third_octave_acceleration.center_hz`` and ``.rms``; adds ``.weighted_rms``.

    Returns
    -------
    Figure
        One log-log axes in m/s², each band's value a step across the band.
    """
    centres = _array(_require(result, "third_octave_acceleration", "center_hz"))
    fig, axes = _figure(result, "One-third-octave band handle acceleration")
    ax = axes[0]
    rms = _array(_require(result, "third_octave_acceleration", "rms"))
    band_steps(ax, centres, rms, color="C0", linewidth=1.4, label="unweighted")
    weighted = _get(result, "third_octave_acceleration", "weighted_rms")
    if weighted is not None:
        band_steps(ax, centres, _array(weighted), color="C3", linewidth=1.4, linestyle="--", label="W_h-weighted")
    ax.set_xscale("log")
    ax.set_yscale("log")
    _label(ax, "One-third-octave band centre frequency (Hz)", "Band rms acceleration (m/s²)")
    _legend(ax, loc="lower left")
    return fig


# --------------------------------------------------------------------------- all figures


def _has(result: dict[str, Any], *keys: str) -> bool:
    """Whether the nested entry exists and is not empty (mirrors :func:`_require`)."""
    value = _get(result, *keys)
    return value is not None and not (hasattr(value, "__len__") and len(value) == 0)


def _has_frf(result: dict[str, Any], key: str) -> bool:
    return _has(result, "frf", "frequency_hz") and _has(result, "frf", key)


# Figure name -> (builder, "is the data there"). The predicates ask for exactly what each
# builder requires, so make_figures skips absent data without catching exceptions, which
# would also hide genuine bugs.
_FIGURES: dict[str, tuple[Callable[[dict[str, Any]], Figure], Callable[[dict[str, Any]], bool]]] = {
    "dpmi": (dpmi_figure, lambda r: _has_frf(r, "dpmi")),
    "apparent_mass": (apparent_mass_figure, lambda r: _has_frf(r, "apparent_mass")),
    "transmissibility_linear": (
        partial(transmissibility_figure, scale="linear"),
        lambda r: _has_frf(r, "transmissibility"),
    ),
    "transmissibility_log": (partial(transmissibility_figure, scale="log"), lambda r: _has_frf(r, "transmissibility")),
    "coherence": (coherence_figure, lambda r: _has(r, "frf", "frequency_hz") and bool(_coherence_curves(r))),
    "vpa_spectra": (
        vpa_spectra_figure,
        lambda r: (
            _has(r, "vpa_spectra", "frequency_hz")
            and (_has(r, "vpa_spectra", "time_w_per_hz") or _has(r, "vpa_spectra", "frequency_w_per_hz"))
        ),
    ),
    "vpa_distribution": (vpa_bar_figure, lambda r: _has(r, "vpa_time_mw") or _has(r, "vpa_frequency_mw")),
    "vpa_third_octave": (
        vpa_third_octave_figure,
        lambda r: (
            _has(r, "vpa_third_octave", "center_hz")
            and (_has(r, "vpa_third_octave", "time_mw") or _has(r, "vpa_third_octave", "frequency_mw"))
        ),
    ),
    "excitation_psd": (
        excitation_psd_figure,
        lambda r: _has(r, "excitation_psd", "frequency_hz") and _has(r, "excitation_psd", "psd"),
    ),
    "acceleration_third_octave": (
        third_octave_acceleration_figure,
        lambda r: _has(r, "third_octave_acceleration", "center_hz") and _has(r, "third_octave_acceleration", "rms"),
    ),
}

#: Every figure name :func:`make_figures` knows, in the order it writes them.
FIGURE_NAMES = tuple(_FIGURES)


def available_figures(result: dict[str, Any]) -> list[str]:
    """Names of the figures whose data ``result`` holds, in :data:`FIGURE_NAMES` order.

    Parameters
    ----------
    result : dict
        An analysis result.

    Returns
    -------
    list of str
        Figure names.
    """
    return [name for name, (_, present) in _FIGURES.items() if present(result)]


def make_figures(result: dict[str, Any], outdir: Path, fmt: str = "png", dpi: int = 150) -> dict[str, Path]:
    """Draw and save every figure whose data is present.

    Parameters
    ----------
    result : dict
        Analysis result of :mod:`hav_sim.analysis`.
    outdir : Path
        Output folder, created if needed; files are ``<name>.<fmt>``.
    fmt : str
        Any format matplotlib writes without a GUI: ``png``, ``pdf``, ``svg``, ...
    dpi : int
        Resolution of raster formats.

    Returns
    -------
    dict of str to Path
        Figure name (e.g. ``"dpmi"``, ``"transmissibility_log"``) -> written file, in
        :data:`FIGURE_NAMES` order; each reported to :mod:`hav_sim.progress` once saved.
    """
    outdir = Path(outdir)
    outdir.mkdir(parents=True, exist_ok=True)
    views = [("", result)]
    if "axes" in result:  # a tri-axial log: the one-axis figures of each axis too, named x_dpmi, ...
        from hav_sim.analysis import axis_result

        views += [(f"{a}_", axis_result(result, a)) for a in result["axes"]]
    planned = [
        (prefix, view, name)
        for prefix, view in views
        for name in available_figures(view)
        if not prefix or name in TRIAXIAL_AXIS_FIGURES
    ]
    written = {}
    for prefix, view, name in planned:
        fig = _FIGURES[name][0](view)
        path = outdir / f"{prefix}{name}.{fmt}"
        fig.savefig(path, format=fmt, dpi=dpi)
        fig.clear()  # drop the artists now rather than at garbage collection (no pyplot to close)
        written[prefix + name] = path
        report_progress(len(written), len(planned), f"figure {prefix}{name}")
    return written


#: The figures drawn for each axis of a tri-axial log.
TRIAXIAL_AXIS_FIGURES = ("dpmi", "transmissibility_log", "vpa_distribution")
