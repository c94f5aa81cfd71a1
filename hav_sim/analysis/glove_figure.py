"""The figure of a virtual ISO 10819 glove test: TR per band with the criteria; the VPA with and without the glove."""

from __future__ import annotations

from typing import Any

import numpy as np
from matplotlib.figure import Figure

from hav_sim.analysis._figure_style import (
    DIMENSIONLESS,
    FREQ_LABEL,
    _array,
    _label,
    _legend,
    _require,
    band_steps,
    new_figure,
)

__all__ = ["glove_figure"]

_M_SPAN = (25.0, 200.0)
_H_SPAN = (200.0, 1250.0)
_LOW_SPAN = (22.39, 56.23)  # the 25-50 Hz bands' outer edges


def glove_figure(results: list[dict[str, Any]]) -> Figure:
    """TR per one-third-octave band of one or more gloves, and the VPA per substructure.

    Parameters
    ----------
    results : list of dict
        Glove-test results as :meth:`hav_sim.frequency.glove.GloveTest.to_dict` gives them
        (``bands_hz``, ``tr``, ``tr_m``, ``tr_h``, ``criteria``, ``vpa_w``, ``glove``, ``model``).

    Returns
    -------
    Figure
        Left: TR per band as steps, TR_M and TR_H as levels over their bands, the criteria
        dotted. Right: VPA per substructure, bare and with each glove, W.

    Raises
    ------
    HavSimError
        If a result lacks an entry the figure needs.
    """
    models = sorted({str(r.get("model")) for r in results})
    fig, axes = new_figure(1, 2, (11.0, 4.8), f"Virtual ISO 10819 glove test — model {', '.join(models)}")
    ax = axes[0]
    for i, r in enumerate(results):
        bands, tr = _array(_require(r, "bands_hz")), _array(_require(r, "tr"))
        colour = f"C{i}"
        band_steps(ax, bands, tr, color=colour, linewidth=1.6, label=f"{r.get('glove')}: TR per band")
        for span, key in ((_M_SPAN, "tr_m"), (_H_SPAN, "tr_h")):
            ax.hlines(float(_require(r, key)), *span, colors=colour, linestyles="--", linewidth=1.0)
    criteria = _require(results[0], "criteria")
    ax.hlines(criteria["tr_m"], *_M_SPAN, colors="k", linestyles=":", linewidth=2.0, label="criteria (TR_M, TR_H)")
    ax.hlines(criteria["tr_h"], *_H_SPAN, colors="k", linestyles=":", linewidth=2.0)
    ax.axhline(1.0, color="0.6", linewidth=0.8)
    # the published finding: gloves change the hand's vibration by a few percent below 63-100 Hz
    ax.fill_between(_LOW_SPAN, 0.9, 1.1, color="0.88", zorder=0, label="1 ± 0.1 (below 63 Hz)")
    ax.set_xscale("log")
    ax.set_xlim(20.0, 1500.0)
    _label(ax, FREQ_LABEL, f"Glove transmissibility TR {DIMENSIONLESS}")
    ax.set_title("TR per band (dashed: TR_M, TR_H)", fontsize=9)
    _legend(ax, loc="lower left")
    _vpa_bars(axes[1], results)
    return fig


def _vpa_bars(ax, results: list[dict[str, Any]]) -> None:
    """Grouped bars: VPA per substructure, bare hand first, then each glove."""
    bare = _require(results[0], "vpa_w", "bare")
    names = [k for k in bare if k != "total"]
    if any("glove" in _require(r, "vpa_w", "gloved") for r in results):
        names.append("glove")
    runs = [("bare hand", bare)] + [(str(r.get("glove")), r["vpa_w"]["gloved"]) for r in results]
    width = 0.8 / len(runs)
    x = np.arange(len(names))
    for j, (label, values) in enumerate(runs):
        heights = [1e3 * float(values.get(n, 0.0)) for n in names]
        ax.bar(
            x + (j - (len(runs) - 1) / 2) * width,
            heights,
            width,
            label=label,
            color=f"C{j + 5}" if j == 0 else f"C{j - 1}",
        )
    ax.set_xticks(x, names, rotation=30, ha="right", fontsize=8)
    _label(ax, "Substructure", "VPA (mW)")
    ax.set_title("Vibration power absorbed, test spectrum", fontsize=9)
    _legend(ax)
