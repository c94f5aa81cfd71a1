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
curves are dashed in the same colour, and the ISO 10068 curve is black dotted.
"""

from __future__ import annotations

import textwrap
from functools import partial
from pathlib import Path
from typing import Any
from collections.abc import Callable

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from matplotlib.lines import Line2D

from hav_sim.errors import HavSimError
from hav_sim.analysis.report import SUBSTRUCTURES, percent_difference, substructure_label, substructure_order

FREQ_LABEL = "Frequency (Hz)"
DIMENSIONLESS = "(–)"

_ESTIMATED = {"linestyle": "-", "linewidth": 1.0, "marker": "o", "markersize": 2.5}
_MODEL = {"linestyle": "--", "linewidth": 1.6}
_ISO = {"linestyle": ":", "linewidth": 2.0, "color": "k"}

# Driving-point curves: result key -> legend name; fixed colours keep total/fingers/palm
# recognisable between the DPMI and apparent-mass figures.
_DRIVING_POINT = {"dpmi": "total", "dpmi_fingers": "fingers", "dpmi_palm": "palm"}
_DP_COLOURS = {"dpmi": "C0", "dpmi_fingers": "C1", "dpmi_palm": "C2", "apparent_mass": "C4"}


# --------------------------------------------------------------------------- data access


def _get(result: dict[str, Any], *keys: str) -> Any:
    """Nested value ``result[k0][k1]...``, or ``None`` when any level is absent."""
    node: Any = result
    for key in keys:
        if not isinstance(node, dict) or node.get(key) is None:
            return None
        node = node[key]
    return node


def _require(result: dict[str, Any], *keys: str) -> Any:
    """Nested value, or a one-line error naming the missing entry."""
    value = _get(result, *keys)
    if value is None or (hasattr(value, "__len__") and len(value) == 0):
        raise HavSimError(f"result has no '{'.'.join(keys)}': cannot draw this figure")
    return value


def _array(values: Any) -> np.ndarray:
    """Float array; ``None`` entries (JSON nulls) become NaN, which matplotlib leaves as gaps."""
    return np.array([np.nan if v is None else v for v in values], dtype=float)


def _log_safe(x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Mask non-positive values (as NaN) so log axes neither warn nor drop whole curves."""
    x = np.where(x > 0, x, np.nan)
    y = np.where(y > 0, y, np.nan)
    return x, y


def _markevery(n: int) -> int:
    """About 40 markers per curve: dense estimates otherwise become a solid smear."""
    return max(1, n // 40)


# --------------------------------------------------------------------------- figure scaffolding


def _title(result: dict[str, Any], what: str) -> str:
    """Figure title: what, scenario, parameter set; a truncated log is marked on the figure."""
    scenario = result.get("scenario") or "unnamed scenario"
    params = result.get("parameters") or "parameter set not stated"
    head = f"{what} — {scenario}"
    if result.get("complete") is False:
        head += " (INCOMPLETE LOG)"
    location = result.get("location")
    if location:
        head += f", location {location}"
    return head + "\n" + textwrap.fill(str(params), 110)


def _figure(
    result: dict[str, Any], what: str, nrows: int = 1, ncols: int = 1, size: tuple[float, float] = (9.0, 6.5)
) -> tuple[Figure, np.ndarray]:
    """A constrained-layout figure with its title and a flat array of axes."""
    fig = Figure(figsize=size, layout="constrained")
    axes = np.atleast_1d(fig.subplots(nrows, ncols, squeeze=False).ravel())
    fig.suptitle(_title(result, what), fontsize=10)
    return fig, axes


def _label(ax: Axes, xlabel: str, ylabel: str) -> None:
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.grid(True, which="both", alpha=0.3)


def _legend(ax: Axes, **kwargs: Any) -> None:
    """Legend only where something is labelled (an empty legend warns)."""
    if ax.get_legend_handles_labels()[0]:
        ax.legend(fontsize=8, **kwargs)


# --------------------------------------------------------------------------- FRF figures


def _magnitude_phase(axes: np.ndarray, f: Any, curve: dict[str, Any] | None, label: str, style: dict[str, Any]) -> None:
    """One FRF on a log-log magnitude axis and a semilog-x phase axis."""
    if not curve or curve.get("magnitude") is None:
        return
    f = _array(f)
    x, mag = _log_safe(f, _array(curve["magnitude"]))
    if style.get("marker"):
        style = {**style, "markevery": _markevery(len(x))}
    axes[0].loglog(x, mag, label=label, **style)
    if curve.get("phase_deg") is not None:
        axes[1].semilogx(x, _array(curve["phase_deg"]), label=label, **style)


def _finish_magnitude_phase(axes: np.ndarray, unit: str, quantity: str) -> None:
    _label(axes[0], FREQ_LABEL, f"{quantity} magnitude ({unit})")
    _label(axes[1], FREQ_LABEL, "Phase (deg)")
    axes[1].set_yticks(np.arange(-180, 181, 90))  # phases are wrapped to (-180, 180]
    for ax in axes:
        _legend(ax)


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


# --------------------------------------------------------------------------- VPA figures


def _substructure_colour(name: str, order: list[str]) -> str:
    """Black for the total; otherwise a colour fixed by the substructure's position."""
    if name == "total":
        return "k"
    index = SUBSTRUCTURES.index(name) if name in SUBSTRUCTURES else len(SUBSTRUCTURES) + order.index(name)
    return f"C{index % 10}"


def _style_legend(ax: Axes, solid: str, dashed: str) -> None:
    """Colour legend for the substructures plus a second one for the line styles."""
    _legend(ax, ncols=2, loc="lower left")
    colour_legend = ax.get_legend()
    handles = [Line2D([], [], color="0.3", **_ESTIMATED), Line2D([], [], color="0.3", **_MODEL)]
    ax.legend(handles, [solid, dashed], fontsize=8, loc="upper right")
    if colour_legend is not None:
        ax.add_artist(colour_legend)  # a second ax.legend() call replaces the first otherwise


def _limit_decades(ax: Axes, decades: float) -> None:
    """Show a log y axis from the largest value down ``decades``: far-off substructures
    (the trunk at 1 kHz) would otherwise squeeze the ones that matter into a sliver."""
    values = np.concatenate([np.asarray(line.get_ydata(), float) for line in ax.get_lines()] or [np.empty(0)])
    values = values[np.isfinite(values) & (values > 0)]
    if values.size:
        top = 2.0 * values.max()  # half a decade of headroom for the legends
        ax.set_ylim(max(values.min() / 2.0, top / 10**decades), top)


def _vpa_lines(ax: Axes, x: Any, time: dict[str, Any], freq: dict[str, Any]) -> None:
    """Per substructure (and total), log-log: time domain solid with markers, frequency domain dashed."""
    order = substructure_order(time, freq)
    names = order + (["total"] if "total" in time or "total" in freq else [])
    x = _array(x)
    for name in names:
        colour = _substructure_colour(name, order)
        label = substructure_label(name)
        for table, style in ((time, _ESTIMATED), (freq, _MODEL)):
            if table.get(name) is None:
                continue
            xs, ys = _log_safe(x, _array(table[name]))
            extra = {"markevery": _markevery(len(xs))} if style.get("marker") else {}
            ax.loglog(xs, ys, color=colour, label=label, **style, **extra)
            label = None  # one legend entry per substructure; the style legend tells the domains apart


def vpa_spectra_figure(result: dict[str, Any]) -> Figure:
    """VPA spectral density per substructure, log-log, W/Hz.

    Parameters
    ----------
    result : dict
        Needs ``vpa_spectra.frequency_hz`` and at least one of
        ``vpa_spectra.time_w_per_hz`` / ``vpa_spectra.frequency_w_per_hz``.

    Returns
    -------
    Figure
        Time domain solid, frequency domain dashed, one colour per substructure.
    """
    spectra = _require(result, "vpa_spectra")
    f = _require(result, "vpa_spectra", "frequency_hz")
    time, freq = spectra.get("time_w_per_hz") or {}, spectra.get("frequency_w_per_hz") or {}
    if not time and not freq:
        raise HavSimError("result has no 'vpa_spectra' densities: cannot draw this figure")
    fig, axes = _figure(result, "VPA spectral density per substructure")
    _vpa_lines(axes[0], f, time, freq)
    _limit_decades(axes[0], 8)
    _label(axes[0], FREQ_LABEL, "VPA spectral density (W/Hz)")
    _style_legend(axes[0], "time domain (log)", "frequency domain (model)")
    return fig


def vpa_third_octave_figure(result: dict[str, Any]) -> Figure:
    """VPA per one-third-octave band and substructure, log-log, mW.

    Parameters
    ----------
    result : dict
        Needs ``vpa_third_octave.center_hz`` and at least one of
        ``vpa_third_octave.time_mw`` / ``vpa_third_octave.frequency_mw``.

    Returns
    -------
    Figure
        Time domain solid with markers, frequency domain dashed.
    """
    bands = _require(result, "vpa_third_octave")
    centres = _require(result, "vpa_third_octave", "center_hz")
    time, freq = bands.get("time_mw") or {}, bands.get("frequency_mw") or {}
    if not time and not freq:
        raise HavSimError("result has no 'vpa_third_octave' values: cannot draw this figure")
    fig, axes = _figure(result, "VPA per one-third-octave band")
    _vpa_lines(axes[0], centres, time, freq)
    _limit_decades(axes[0], 6)
    _label(axes[0], "One-third-octave band centre frequency (Hz)", "VPA in band (mW)")
    _style_legend(axes[0], "time domain (log)", "frequency domain (model)")
    return fig


def _vpa_bars(ax: Axes, result: dict[str, Any], names: list[str]) -> None:
    """Grouped bars: time domain with 1σ error bars beside the frequency domain."""
    time = result.get("vpa_time_mw") or {}
    sigma = result.get("vpa_time_uncertainty_mw") or {}
    freq = result.get("vpa_frequency_mw") or {}
    x, width = np.arange(len(names)), 0.38

    def values(table: dict[str, Any]) -> np.ndarray:
        return _array([table.get(n) for n in names])

    if time:
        err = values(sigma) if sigma else None
        ax.bar(
            x - width / 2,
            values(time),
            width,
            yerr=err,
            capsize=3,
            color="C0",
            label=f"time domain, ±1σ (total {_total(time)} mW)",
        )
    if freq:
        ax.bar(x + width / 2, values(freq), width, color="C1", label=f"frequency domain (total {_total(freq)} mW)")
    if result.get("vpa_dpmi_mw") is not None:
        # The DPMI total is one number, not a distribution: stated in the legend only.
        ax.plot([], [], " ", label=f"total from estimated DPMI (Eq. 1.3): {result['vpa_dpmi_mw']:.1f} mW")
    ax.set_xticks(x, [substructure_label(n) for n in names])
    _label(ax, "Substructure", "Absorbed power (mW)")
    ax.grid(False, axis="x")
    _legend(ax)


def _total(table: dict[str, Any]) -> str:
    value = table.get("total")
    return "—" if value is None else f"{value:.1f}"


def _difference_bars(ax: Axes, result: dict[str, Any], names: list[str]) -> None:
    """% difference per substructure, the total, and the DPMI-based total."""
    time = result.get("vpa_time_mw") or {}
    freq = result.get("vpa_frequency_mw") or {}
    rows = [(substructure_label(n), time.get(n), freq.get(n)) for n in names]
    if "total" in time or "total" in freq:
        rows.append(("total", time.get("total"), freq.get("total")))
    if result.get("vpa_dpmi_mw") is not None:
        rows.append(("total (DPMI)", result["vpa_dpmi_mw"], freq.get("total")))
    diffs = [percent_difference(t, f) for _, t, f in rows]
    heights = _array(diffs)
    x = np.arange(len(rows))
    bars = ax.bar(
        x,
        np.nan_to_num(heights),
        0.6,
        color=["C2" if i < len(names) else "C3" for i in x],
        label="(time − frequency) / frequency",
    )
    ax.bar_label(bars, ["—" if d is None else f"{d:+.1f}" for d in diffs], fontsize=7, padding=2)
    ax.axhline(0.0, color="k", linewidth=0.8)
    ax.set_xticks(x, [r[0] for r in rows])
    _label(ax, "Substructure", "Difference (%)")
    ax.grid(False, axis="x")
    _legend(ax)


def vpa_bar_figure(result: dict[str, Any]) -> Figure:
    """Time- vs frequency-domain VPA: distribution per substructure and % difference.

    Parameters
    ----------
    result : dict
        Needs at least one of ``vpa_time_mw`` / ``vpa_frequency_mw``; uses
        ``vpa_time_uncertainty_mw`` for error bars and ``vpa_dpmi_mw`` where present.

    Returns
    -------
    Figure
        Top: grouped bars in mW (time domain with 1σ error bars, frequency domain).
        Bottom: ``100 (time − frequency) / frequency`` per substructure and for the totals.
    """
    time, freq = result.get("vpa_time_mw") or {}, result.get("vpa_frequency_mw") or {}
    if not time and not freq:
        raise HavSimError("result has no 'vpa_time_mw' or 'vpa_frequency_mw': cannot draw this figure")
    names = substructure_order(time, freq)
    fig, axes = _figure(result, "VPA distribution, time vs frequency domain", 2, 1, size=(9.0, 7.5))
    _vpa_bars(axes[0], result, names)
    _difference_bars(axes[1], result, names)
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
        One log-log axes in m/s².
    """
    centres = _array(_require(result, "third_octave_acceleration", "center_hz"))
    fig, axes = _figure(result, "One-third-octave band handle acceleration")
    ax = axes[0]
    rms = _array(_require(result, "third_octave_acceleration", "rms"))
    ax.loglog(*_log_safe(centres, rms), "o-", color="C0", markersize=3, linewidth=1.0, label="unweighted")
    weighted = _get(result, "third_octave_acceleration", "weighted_rms")
    if weighted is not None:
        ax.loglog(
            *_log_safe(centres, _array(weighted)), "s-", color="C3", markersize=3, linewidth=1.0, label="W_h-weighted"
        )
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
    """Names of the figures whose data ``result`` holds, in :data:`FIGURE_NAMES` order."""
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
        :data:`FIGURE_NAMES` order.
    """
    outdir = Path(outdir)
    outdir.mkdir(parents=True, exist_ok=True)
    views = [("", result)]
    if "axes" in result:  # a tri-axial log: the one-axis figures of each axis too, named x_dpmi, ...
        from hav_sim.analysis import axis_result

        views += [(f"{a}_", axis_result(result, a)) for a in result["axes"]]
    written = {}
    for prefix, view in views:
        for name in available_figures(view):
            if prefix and name not in TRIAXIAL_AXIS_FIGURES:
                continue
            fig = _FIGURES[name][0](view)
            path = outdir / f"{prefix}{name}.{fmt}"
            fig.savefig(path, format=fmt, dpi=dpi)
            fig.clear()  # drop the artists now rather than at garbage collection (no pyplot to close)
            written[prefix + name] = path
    return written


#: The figures drawn for each axis of a tri-axial log.
TRIAXIAL_AXIS_FIGURES = ("dpmi", "transmissibility_log", "vpa_distribution")


def fit_figure(
    frequency_hz,
    targets: dict,
    fitted: dict,
    title: str,
    target_phase: dict | None = None,
    fitted_phase: dict | None = None,
) -> Figure:
    """Target vs fitted responses (hav-sim fit): magnitude, and phase where the target has one.

    One row per response; a second column shows the phase (deg) of the responses whose
    phase was fitted, as ``target_phase`` and ``fitted_phase`` give it.
    """
    keys = list(targets)
    target_phase, fitted_phase = target_phase or {}, fitted_phase or {}
    cols = 2 if target_phase else 1
    fig = Figure(figsize=(9 if cols == 1 else 13, 2.4 * len(keys)), constrained_layout=True)
    axes = fig.subplots(len(keys), cols, squeeze=False)
    for row, k in zip(axes, keys):
        ax = row[0]
        ax.loglog(frequency_hz, targets[k], "o", ms=3, label=f"{k}, target")
        ax.loglog(frequency_hz, fitted[k], "-", label=f"{k}, fitted model")
        ax.set_ylabel("DPMI (N s/m)" if k == "dpmi" else "transmissibility (-)")
        if cols == 2:
            _phase_panel(row[1], frequency_hz, k, target_phase.get(k), fitted_phase.get(k))
        for a in (a for a in row if a.axison):
            a.set_xlabel("Frequency (Hz)")
            a.grid(True, which="both", alpha=0.3)
            a.legend(fontsize=8)
    fig.suptitle(title)
    return fig


def _phase_panel(ax, frequency_hz, key: str, target, fitted) -> None:
    if target is None:
        ax.set_axis_off()  # this response's phase was not a target
        return
    ax.semilogx(frequency_hz, target, "o", ms=3, label=f"{key}, target")
    if fitted is not None:
        ax.semilogx(frequency_hz, fitted, "-", label=f"{key}, fitted model")
    ax.set_ylabel("phase (deg)")


# Adewusi (2009) Sec. 5.4, Fig. 5.17: total VPA against a_hw (m/s^2). The thesis gives the
# laws in WATTS (0.0144 a_hw^2.12 W is 0.359 W at a_hw 4.56, against Table 5.6's 341.6 mW);
# the coefficients here are in mW, the unit of every VPA in hav-sim and of the axis.
THESIS_VPA_LAWS_W = {"chipping hammer (thesis)": (0.0144, 2.12), "across tools (thesis)": (0.057, 1.50)}
THESIS_VPA_LAWS = {name: (1e3 * a, b) for name, (a, b) in THESIS_VPA_LAWS_W.items()}  # mW


def vpa_vs_ahw_figure(a_hw, vpa_mw, fit: tuple[float, float, float] | None, title: str = "") -> Figure:
    """Total VPA against a_hw on log-log axes with the fitted power law (cf. Fig. 5.17).

    Parameters
    ----------
    a_hw, vpa_mw : array_like
        One point per sweep case: frequency-weighted acceleration (m/s^2) and total VPA (mW).
    fit : (a, b, r2) or None
        The power law VPA = a a_hw^b (:func:`hav_sim.spectral.metrics.power_law_fit`); None when
        the sweep does not vary a_hw enough to fit one (points only).
    title : str, optional
    """
    x, y = _array(a_hw), _array(vpa_mw)
    fig = Figure(figsize=(6.0, 4.5), layout="constrained")
    ax = fig.add_subplot()
    ax.loglog(x, y, "o", color="C0", label="sweep cases")
    lo, hi = float(x.min()) / 1.5, float(x.max()) * 1.5
    grid = np.geomspace(lo, hi, 50)
    if fit is not None:
        a, b, r2 = fit
        ax.loglog(
            grid, a * grid**b, "-", color="C0", label=f"fit: VPA = {a:.4g} $a_{{hw}}^{{{b:.3g}}}$, $R^2$ = {r2:.3f}"
        )
    for (name, (a, b)), colour in zip(THESIS_VPA_LAWS.items(), ("C1", "C2")):
        ax.loglog(grid, a * grid**b, "--", color=colour, label=f"{name}: {a:g} $a_{{hw}}^{{{b:g}}}$ mW")
    _label(ax, "$a_{hw}$ (m/s²)", "total VPA (mW)")
    ax.set_title(title or "VPA vs frequency-weighted acceleration")
    _legend(ax)
    return fig


def iso_reference_figure(doc: dict[str, Any]) -> Figure:
    """A model's DPMI against the ISO 10068:2012 reference range (``hav-sim validate --plot``).

    Parameters
    ----------
    doc : dict
        :meth:`hav_sim.fit.iso10068.Comparison.document`.

    Returns
    -------
    Figure
        Magnitude (log-log) and phase: the reference range shaded, its mean black dotted,
        the model solid with markers.
    """
    bands = _require(doc, "per_band")
    f = np.array([b["frequency_hz"] for b in bands])
    fig = Figure(figsize=(8.0, 6.5), layout="constrained")
    mag_ax, phase_ax = fig.subplots(2, 1, sharex=True)
    for ax, key, unit in ((mag_ax, "magnitude", "N s/m"), (phase_ax, "phase", "deg")):
        col = "" if key == "magnitude" else "_deg"
        lo, hi, mean, model = (
            np.array([b[f"{key}{part}{col}"] for b in bands]) for part in ("_lower", "_upper", "_mean", "")
        )
        ax.fill_between(f, lo, hi, color="0.8", label="ISO 10068:2012 range")
        ax.plot(f, mean, label="ISO 10068:2012 mean", **_ISO)
        ax.plot(f, model, "o-", ms=4, color="C0", label=doc.get("model", "model"))
        ax.set_xscale("log")
        _label(ax, FREQ_LABEL if ax is phase_ax else "", f"DPMI {key} ({unit})")
        _legend(ax)
    mag_ax.set_yscale("log")
    fig.suptitle(
        f"{doc.get('model', '')} on the {doc.get('axis', '')}_h reference: {doc['bands_inside']}/{doc['bands']} "
        f"bands inside, RMS log error {doc['rms_log_error']:.3f}",
        fontsize=10,
    )
    return fig
