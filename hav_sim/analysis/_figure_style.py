"""The common look of the figures (:mod:`hav_sim.analysis.plots`): data access with one-line
errors, axes, labels, legends, and the line styles of estimated, model and ISO 10068 curves.
"""

from __future__ import annotations

import textwrap
from typing import Any

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure

from hav_sim.errors import HavSimError

FREQ_LABEL = "Frequency (Hz)"
DIMENSIONLESS = "(–)"

_ESTIMATED = {"linestyle": "-", "linewidth": 1.0, "marker": "o", "markersize": 2.5}
_MODEL = {"linestyle": "--", "linewidth": 1.6}
_ISO = {"linestyle": ":", "linewidth": 2.0, "color": "k"}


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
