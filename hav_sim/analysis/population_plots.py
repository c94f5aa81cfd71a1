"""The figure of a population (``hav-sim population --plot``): its DPMI percentile bands over the
ISO 10068:2012 range, the share of the population inside the range per band, and the VPA per
substructure.

Drawn from the JSON report (:func:`hav_sim.studies.population.document`), in the style of every
figure (:func:`hav_sim.analysis.plots.new_figure`).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from matplotlib.figure import Figure

from hav_sim.analysis._figure_style import _ISO, FREQ_LABEL, _label, _legend, _require, new_figure
from hav_sim.analysis.report import substructure_label

__all__ = ["population_figure"]


def _bands(ax, f: np.ndarray, pct: dict[str, Any], color: str, label: str) -> None:
    """5-95 % and 25-75 % shaded, the median drawn over them."""
    ax.fill_between(f, pct["p5"], pct["p95"], color=color, alpha=0.18, lw=0, label=f"{label} 5-95 %", zorder=2)
    ax.fill_between(f, pct["p25"], pct["p75"], color=color, alpha=0.4, lw=0, label=f"{label} 25-75 %", zorder=3)
    ax.plot(f, pct["p50"], color=color, lw=1.8, label=f"{label} median", zorder=4)


def population_figure(doc: dict[str, Any]) -> Figure:
    """|DPMI| percentile bands over the ISO range, the share inside it per band, VPA per substructure.

    Parameters
    ----------
    doc : dict
        A population report (:func:`hav_sim.studies.population.document`).

    Returns
    -------
    Figure
        Top: |DPMI| (log-log) of the population on its lines, the ISO 10068:2012 range shaded
        and its mean dotted (when the model has a driving point on an ISO axis). Bottom left: the
        share of the population inside the range per band, %. Bottom right: VPA per substructure,
        median with the 5-95 % range, mW.

    Raises
    ------
    HavSimError
        If the report lacks its frequencies or percentiles.
    """
    f = np.asarray(_require(doc, "frequency_hz"), dtype=float)
    pct = _require(doc, "percentiles")
    n_acc = doc.get("accepted", doc.get("n"))
    title = f"{doc.get('model', '')}: population of {n_acc} variants ({doc.get('rejected', 0)} rejected)"
    fig, axes = new_figure(2, 2, (9.0, 7.0), title, gridspec_kw={"height_ratios": [1.6, 1.0]})
    top = fig.add_subplot(axes[0].get_subplotspec().get_gridspec()[0, :])
    axes[0].remove()
    axes[1].remove()
    iso = doc.get("iso10068")
    if iso:
        fb = np.asarray(iso["frequency_hz"])
        top.fill_between(
            fb, iso["lower_n_s_m"], iso["upper_n_s_m"], color="0.82", label="ISO 10068:2012 range", zorder=1
        )
        top.plot(fb, iso["mean_n_s_m"], label="ISO 10068:2012 mean", **_ISO)
    _bands(top, f, pct["dpmi_n_s_m"], "C0", "population")
    top.set_xscale("log")
    top.set_yscale("log")
    _label(top, FREQ_LABEL, "|DPMI| (N s/m)")
    _legend(top, ncols=2)
    share_ax, vpa_ax = axes[2], axes[3]
    if iso:
        fb = np.asarray(iso["frequency_hz"])
        share_ax.bar(np.arange(fb.size), 100.0 * np.asarray(iso["share_inside"]), color="C2")
        share_ax.set_xticks(np.arange(fb.size)[::3], [f"{x:g}" for x in fb[::3]])
        share_ax.set_ylim(0, 105)
        _label(share_ax, "ISO band centre (Hz)", f"inside the {iso['axis']}_h range (%)")
    else:
        share_ax.text(0.5, 0.5, "no ISO 10068 axis", ha="center", va="center", transform=share_ax.transAxes)
        _label(share_ax, "ISO band centre (Hz)", "inside the range (%)")
    vpa = pct.get("vpa_mw", {})
    names = [k for k in vpa if k != "total"]
    x = np.arange(len(names))
    med = np.array([vpa[k]["p50"] for k in names])
    lo = med - np.array([vpa[k]["p5"] for k in names])
    hi = np.array([vpa[k]["p95"] for k in names]) - med
    vpa_ax.barh(x, med, xerr=[lo, hi], color="C1", capsize=3)
    vpa_ax.set_yticks(x, [substructure_label(k) for k in names])
    vpa_ax.invert_yaxis()  # hand first, as the model lists its substructures
    _label(vpa_ax, "VPA, median and 5-95 % (mW)", "substructure")
    return fig
