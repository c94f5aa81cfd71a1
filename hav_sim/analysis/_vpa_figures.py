"""The VPA figures of one analysed log: narrow-band and one-third-octave distributions per
substructure in both domains, and the bars of the totals and their difference.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import StepPatch

from hav_sim.analysis._figure_style import (
    _ESTIMATED,
    _MODEL,
    FREQ_LABEL,
    _array,
    _figure,
    _label,
    _legend,
    _log_safe,
    _markevery,
    _require,
    band_steps,
)
from hav_sim.analysis.report import SUBSTRUCTURES, percent_difference, substructure_label, substructure_order
from hav_sim.errors import HavSimError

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
    drawn = [np.asarray(line.get_ydata(), float) for line in ax.get_lines()]
    drawn += [np.asarray(p.get_data().values, float) for p in ax.patches if isinstance(p, StepPatch)]
    values = np.concatenate(drawn or [np.empty(0)])
    values = values[np.isfinite(values) & (values > 0)]
    if values.size:
        top = 2.0 * values.max()  # half a decade of headroom for the legends
        ax.set_ylim(max(values.min() / 2.0, top / 10**decades), top)


def _vpa_lines(ax: Axes, x: Any, time: dict[str, Any], freq: dict[str, Any], steps: bool = False) -> None:
    """Per substructure (and total), log-log: time domain solid with markers, frequency domain dashed
    (over it); with ``steps``, ``x`` are one-third-octave centres and each value a step across its band."""
    order = substructure_order(time, freq)
    names = order + (["total"] if "total" in time or "total" in freq else [])
    x = _array(x)
    for name in names:
        colour = _substructure_colour(name, order)
        label = substructure_label(name)
        for table, style in ((time, _ESTIMATED), (freq, _MODEL)):
            if table.get(name) is None:
                continue
            if steps:
                band_steps(ax, x, _array(table[name]), color=colour, label=label, **style)
                ax.set_xscale("log")
                ax.set_yscale("log")
            else:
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

    Raises
    ------
    HavSimError
        If ``result`` holds no VPA spectra.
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
        Each band's value a step across the band: time domain solid, frequency domain dashed.

    Raises
    ------
    HavSimError
        If ``result`` holds no one-third-octave VPA.
    """
    bands = _require(result, "vpa_third_octave")
    centres = _require(result, "vpa_third_octave", "center_hz")
    time, freq = bands.get("time_mw") or {}, bands.get("frequency_mw") or {}
    if not time and not freq:
        raise HavSimError("result has no 'vpa_third_octave' values: cannot draw this figure")
    fig, axes = _figure(result, "VPA per one-third-octave band")
    _vpa_lines(axes[0], centres, time, freq, steps=True)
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

    Raises
    ------
    HavSimError
        If ``result`` holds no time- or frequency-domain VPA.
    """
    time, freq = result.get("vpa_time_mw") or {}, result.get("vpa_frequency_mw") or {}
    if not time and not freq:
        raise HavSimError("result has no 'vpa_time_mw' or 'vpa_frequency_mw': cannot draw this figure")
    names = substructure_order(time, freq)
    fig, axes = _figure(result, "VPA distribution, time vs frequency domain", 2, 1, size=(9.0, 7.5))
    _vpa_bars(axes[0], result, names)
    _difference_bars(axes[1], result, names)
    return fig
