"""The common look of every figure the project makes (:mod:`hav_sim.analysis.plots`, the
tools' figures): data access with one-line errors, one figure constructor, labels with units,
legends, third-octave values as steps, unwrapped phase, and the line styles of estimated,
model and ISO 10068 curves (the model drawn over the estimate).
"""

from __future__ import annotations

import textwrap
from typing import Any

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from matplotlib.ticker import MultipleLocator

from hav_sim.errors import HavSimError

FREQ_LABEL = "Frequency (Hz)"
DIMENSIONLESS = "(–)"

# The model is dashed, wider and drawn above the estimate (zorder): a dense, noisy estimate
# drawn later in the same colour would otherwise hide it wherever the two agree.
_ESTIMATED = {"linestyle": "-", "linewidth": 1.0, "marker": "o", "markersize": 2.5, "alpha": 0.75, "zorder": 2}
_MODEL = {"linestyle": "--", "linewidth": 1.8, "zorder": 4}
_ISO = {"linestyle": ":", "linewidth": 2.0, "color": "k", "zorder": 5}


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


def new_figure(
    nrows: int = 1, ncols: int = 1, size: tuple[float, float] = (9.0, 6.5), title: str = "", **subplots: Any
) -> tuple[Figure, np.ndarray]:
    """The one constructor of every figure: constrained layout, an optional title, flat axes.

    Constrained layout makes room for titles, labels, tick labels and legends outside the
    axes, so no text overlaps another or leaves the canvas; ``Figure`` (not pyplot) opens no
    window and leaves no figure in a global registry.

    Parameters
    ----------
    nrows, ncols : int
        The grid of axes.
    size : (float, float)
        Width and height, inches.
    title : str
        Figure title (``suptitle``); none when empty.
    **subplots
        Passed to :meth:`matplotlib.figure.Figure.subplots` (``sharex``, ``gridspec_kw``, ...).

    Returns
    -------
    (Figure, ndarray of Axes)
        The figure and its axes, row by row.
    """
    fig = Figure(figsize=size, layout="constrained")
    axes = np.atleast_1d(fig.subplots(nrows, ncols, squeeze=False, **subplots).ravel())
    if title:
        fig.suptitle(title, fontsize=10)
    return fig, axes


def _figure(
    result: dict[str, Any], what: str, nrows: int = 1, ncols: int = 1, size: tuple[float, float] = (9.0, 6.5)
) -> tuple[Figure, np.ndarray]:
    """A figure of one analysis result: :func:`new_figure` titled from the result."""
    return new_figure(nrows, ncols, size, _title(result, what))


def band_edges(centres: Any) -> np.ndarray:
    """Edges of contiguous one-third-octave bands: geometric midpoints, the outer ones 2^(±1/6) off.

    Parameters
    ----------
    centres : array_like
        Band centre frequencies, Hz, increasing.

    Returns
    -------
    ndarray
        ``len(centres) + 1`` edges, Hz.
    """
    c = np.asarray(centres, dtype=float)
    inner = np.sqrt(c[1:] * c[:-1])
    return np.concatenate([[c[0] * 2 ** (-1 / 6)], inner, [c[-1] * 2 ** (1 / 6)]])


def band_steps(ax: Axes, centres: Any, values: Any, **style: Any) -> Any:
    """One-third-octave values as steps, each level spanning its band (a value per band, not a curve).

    Parameters
    ----------
    ax : Axes
        Target axes.
    centres, values : array_like
        Band centres (Hz) and one value per band; non-positive values and NaN leave gaps.
    **style
        Line properties (``color``, ``label``, ``linestyle``, ``linewidth``, ``zorder``).

    Returns
    -------
    StepPatch
        The steps.
    """
    values = np.asarray(values, dtype=float)
    values = np.where(values > 0, values, np.nan)  # log axes: gaps, not steps down to zero
    style = {k: v for k, v in style.items() if k not in ("marker", "markersize", "markevery")}
    return ax.stairs(values, band_edges(centres), baseline=None, fill=False, **style)


def unwrap_deg(phase_deg: Any) -> np.ndarray:
    """Phase in degrees unwrapped along frequency, NaN gaps kept (jumps of 360° removed).

    Parameters
    ----------
    phase_deg : array_like
        Phase, deg, wrapped to (-180, 180].

    Returns
    -------
    ndarray
        Continuous phase, deg.
    """
    p = np.asarray(phase_deg, dtype=float).copy()
    ok = np.isfinite(p)
    p[ok] = np.degrees(np.unwrap(np.radians(p[ok])))  # NaN would make every later value NaN
    return p


def _label(ax: Axes, xlabel: str, ylabel: str) -> None:
    """Both axis labels (each with its unit) and the grid."""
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
        axes[1].semilogx(x, unwrap_deg(_array(curve["phase_deg"])), label=label, **style)


def _finish_magnitude_phase(axes: np.ndarray, unit: str, quantity: str) -> None:
    _label(axes[0], FREQ_LABEL, f"{quantity} magnitude ({unit})")
    _label(axes[1], FREQ_LABEL, "Phase (deg)")
    axes[1].yaxis.set_major_locator(MultipleLocator(_phase_step(axes[1])))  # unwrapped: any multiple of 45°
    for ax in axes:
        _legend(ax)


def _phase_step(ax: Axes) -> float:
    """Tick step of a phase axis: 45, 90, 180, ... degrees, about six ticks whatever the span."""
    lo, hi = ax.get_ylim()
    step = 45.0
    while (hi - lo) / step > 8:
        step *= 2
    return step
