"""Figures of many runs and of identifications: a fit against its target, total VPA against
a_hw with the thesis's power laws, the ISO 10068 reference curves.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from matplotlib.figure import Figure

from hav_sim.analysis._figure_style import (
    _ESTIMATED,
    _ISO,
    _MODEL,
    FREQ_LABEL,
    _array,
    _label,
    _legend,
    _require,
    new_figure,
    unwrap_deg,
)

# Targets are points (they are data), the fitted model a line drawn over them.
_TARGET = {"linestyle": "none", "marker": "o", "markersize": 3, "alpha": 0.75, "zorder": 2}
_FITTED = {**_MODEL, "linestyle": "-", "color": "k"}
_ON_TOP = {**_ESTIMATED, "markersize": 4, "alpha": 1.0, "zorder": 6}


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

    Parameters
    ----------
    frequency_hz : array_like
        Frequencies, Hz.
    targets, fitted : dict
        Response name -> magnitude, target and fitted.
    title : str
        Figure title.
    target_phase, fitted_phase : dict, optional
        Response name -> phase (deg) of the responses whose phase was fitted.

    Returns
    -------
    Figure
        The figure.
    """
    keys = list(targets)
    target_phase, fitted_phase = target_phase or {}, fitted_phase or {}
    cols = 2 if target_phase else 1
    fig, flat = new_figure(len(keys), cols, (9 if cols == 1 else 13, 2.4 * len(keys)), title)
    axes = flat.reshape(len(keys), cols)
    for row, k in zip(axes, keys):
        ax = row[0]
        ax.loglog(frequency_hz, targets[k], label=f"{k}, target", **_TARGET)
        ax.loglog(frequency_hz, fitted[k], label=f"{k}, fitted model", **_FITTED)
        ax.set_ylabel("DPMI (N s/m)" if k == "dpmi" else "transmissibility (–)")
        if cols == 2:
            _phase_panel(row[1], frequency_hz, k, target_phase.get(k), fitted_phase.get(k))
        for a in (a for a in row if a.axison):
            a.set_xlabel("Frequency (Hz)")
            a.grid(True, which="both", alpha=0.3)
            a.legend(fontsize=8)
    return fig


def _phase_panel(ax, frequency_hz, key: str, target, fitted) -> None:
    if target is None:
        ax.set_axis_off()  # this response's phase was not a target
        return
    ax.semilogx(frequency_hz, unwrap_deg(target), label=f"{key}, target", **_TARGET)
    if fitted is not None:
        ax.semilogx(frequency_hz, unwrap_deg(fitted), label=f"{key}, fitted model", **_FITTED)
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

    Returns
    -------
    Figure
        The figure, with the thesis's laws (:data:`THESIS_VPA_LAWS`) for comparison.
    """
    x, y = _array(a_hw), _array(vpa_mw)
    fig, (ax,) = new_figure(1, 1, (6.0, 4.5))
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
    title = (
        f"{doc.get('model', '')} on the {doc.get('axis', '')}_h reference: {doc['bands_inside']}/{doc['bands']} "
        f"bands inside, RMS log error {doc['rms_log_error']:.3f}"
    )
    # sharex: the frequency axis is labelled once, under the phase panel
    fig, (mag_ax, phase_ax) = new_figure(2, 1, (8.0, 6.5), title, sharex=True)
    for ax, key, unit in ((mag_ax, "magnitude", "N s/m"), (phase_ax, "phase", "deg")):
        col = "" if key == "magnitude" else "_deg"
        lo, hi, mean, model = (
            np.array([b[f"{key}{part}{col}"] for b in bands]) for part in ("_lower", "_upper", "_mean", "")
        )
        # A passive DPMI's phase lies within ±90°: nothing to unwrap. The model is drawn over the range.
        ax.fill_between(f, lo, hi, color="0.8", label="ISO 10068:2012 range", zorder=1)
        ax.plot(f, mean, label="ISO 10068:2012 mean", **_ISO)
        ax.plot(f, model, **_ON_TOP, color="C0", label=doc.get("model", "model"))
        ax.set_xscale("log")
        _label(ax, FREQ_LABEL if ax is phase_ax else "", f"DPMI {key} ({unit})")
        _legend(ax)
    mag_ax.set_yscale("log")
    return fig
