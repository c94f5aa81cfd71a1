"""Figures of identified handle spectra (:mod:`hav_sim.fit.spectrum_id`): narrowband and one-third-octave
acceleration, and VPA per substructure against the published values.

Built with :func:`hav_sim.analysis.plots.new_figure`, the style of every figure (constrained layout,
no pyplot, no window); one-third-octave values are bars.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from hav_sim.io import outputs
from hav_sim.errors import HavSimError
from hav_sim.analysis.plots import FREQ_LABEL, new_figure
from hav_sim.analysis.report import substructure_label

FORMATS = ("png", "svg", "pdf")
DECADES_SHOWN = 6  # of the narrowband PSD below its peak (half as many for band rms)


def _decades(ax, peak: float, decades: float) -> None:
    """Log axis from ``decades`` below the peak to just above it (NNLS zeros would stretch it)."""
    ax.set_ylim(peak * 10.0**-decades, peak * 2.0)


def spectrum_figure(spectra: list, resolution_hz: float = 0.25) -> Figure:
    """Narrowband PSD (top) and one-third-octave rms (bottom) of identified spectra.

    Parameters
    ----------
    spectra : list of hav_sim.fit.spectrum_id.Identified
    resolution_hz : float
        Bin width of the narrowband view, Hz.

    Returns
    -------
    Figure
        The figure.

    Raises
    ------
    HavSimError
        If ``spectra`` is empty.
    """
    if not spectra:
        raise HavSimError("spectrum_figure: no spectra to plot")
    fig, (top, bottom) = new_figure(2, 1, (9.0, 7.5))
    width = 0.8 / len(spectra)
    for i, s in enumerate(spectra):
        f, g = s.narrowband(resolution_hz)
        label = f"{s.name} (a_rms {s.a_rms:.2f}, a_hw {s.a_hw:.2f} m/s²)"
        top.semilogy(f, np.where(g > 0, g, np.nan), lw=0.8, color=f"C{i}", label=label)
        bands = s.third_octave_rms()
        x = np.arange(bands["nominal_hz"].size) + (i - (len(spectra) - 1) / 2) * width
        bottom.bar(x, bands["rms_m_s2"], width=width, color=f"C{i}", label=s.name)
    top.set_xscale("log")
    top.set_xlim(spectra[0].band_hz)
    _decades(top, max(float(np.nanmax(s.narrowband(resolution_hz)[1])) for s in spectra), DECADES_SHOWN)
    top.set_xlabel(FREQ_LABEL)
    top.set_ylabel(f"PSD ((m/s²)²/Hz), {resolution_hz:g} Hz bins")
    top.set_title(
        "Identified handle acceleration (z_h): lines at multiples of f_b/2 and a one-third-octave floor", fontsize=10
    )
    top.grid(True, which="major", alpha=0.3)
    top.legend(fontsize=7)
    nominal = spectra[0].third_octave_rms()["nominal_hz"]
    bottom.set_xticks(np.arange(nominal.size), [f"{n:g}" for n in nominal], rotation=90, fontsize=7)
    bottom.set_yscale("log")
    _decades(bottom, max(float(s.third_octave_rms()["rms_m_s2"].max()) for s in spectra), DECADES_SHOWN / 2)
    bottom.set_xlabel("One-third-octave band, nominal centre (Hz)")
    bottom.set_ylabel("Band rms acceleration (m/s²)")
    bottom.grid(True, axis="y", which="major", alpha=0.3)
    bottom.legend(fontsize=7)
    return fig


def vpa_figure(rows: dict[str, dict[str, dict[str, float]]], reference_label: str = "Table 5.6") -> Figure:
    """VPA per substructure: reference against hav-sim, one panel per condition.

    Parameters
    ----------
    rows : dict
        Condition -> {``"reference"``: {substructure: mW}, label: {substructure: mW}, ...};
        every entry after the reference is drawn beside it.

    Returns
    -------
    Figure
        The figure.

    Raises
    ------
    HavSimError
        If ``rows`` is empty.
    """
    if not rows:
        raise HavSimError("vpa_figure: no conditions to plot")
    fig, axes = new_figure(2, (len(rows) + 1) // 2, (11.0, 7.0))
    for ax, (condition, series) in zip(axes, rows.items()):
        names = [k for k in series["reference"] if k != "total"]
        width = 0.8 / len(series)
        for i, (label, values) in enumerate(series.items()):
            x = np.arange(len(names)) + (i - (len(series) - 1) / 2) * width
            shown = reference_label if label == "reference" else label
            ax.bar(x, [max(values[n], 1e-3) for n in names], width=width, color=f"C{i}", label=shown)
        ax.set_xticks(np.arange(len(names)), [substructure_label(n) for n in names], rotation=45, fontsize=8)
        ax.set_yscale("log")
        ax.set_xlabel("Substructure")
        ax.set_ylabel("VPA (mW)")
        ax.set_title(condition, fontsize=10)
        ax.grid(True, axis="y", which="major", alpha=0.3)
        ax.legend(fontsize=7)
    for ax in axes[len(rows) :]:
        ax.set_visible(False)
    return fig


def save(fig: Figure, path: str | Path, force: bool, dpi: int = 130) -> Path:
    """Save a figure atomically; the format follows the suffix (png, svg or pdf).

    Parameters
    ----------
    fig : Figure
        The figure.
    path : str or Path
        The file; its suffix picks the format.
    force : bool
        Replace an existing file.
    dpi : int
        Resolution of a raster format.

    Returns
    -------
    Path
        The file written.

    Raises
    ------
    HavSimError
        For an unsupported suffix, or an existing file without ``force``.
    """
    fmt = Path(path).suffix.lower().lstrip(".")
    if fmt not in FORMATS:
        raise HavSimError(f"--plot: got {str(path)!r} (allowed: a file name ending in {', '.join(FORMATS)})")
    with outputs.atomic(path, force, "--plot") as tmp:
        fig.savefig(tmp, format=fmt, dpi=dpi)
    return Path(path)
