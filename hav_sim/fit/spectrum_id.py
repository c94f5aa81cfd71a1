"""Handle-acceleration spectra identified from published overall values (chipping hammer, Ch. 5).

Adewusi (2009) measured the BOSCH 11313 EVS chipping hammer's handle acceleration (z_h)
under four conditions and published, per condition, only overall values: a_rms and
a_hw (Table 5.1) and the VPA per substructure that the measured spectra produce in the
bent-arm model (Table 5.6, Table 4.4's 30 N / 50 N set after sensitivity analysis, over
2.5-1000 Hz). The spectra themselves are printed only as a figure. Each of those nine
numbers is linear in the handle PSD G(f):

    VPA_s = integral D_s(f) G(f) df,   a_rms^2 = integral G df,   a_hw^2 = integral |W_h|^2 G df,

where D_s is the power substructure s absorbs per unit mean-square handle acceleration
(:func:`hav_sim.frequency.vpa.power_density` on the compiled model). :func:`identify` finds a
non-negative spectrum that reproduces them: lines at every multiple of half the blow
rate (the blow harmonics and the sub-harmonics of alternating blows) plus a broadband
floor, flat within each one-third-octave band, fitted by non-negative least squares.

This module loads the model layers (MuJoCo, SciPy) only inside the functions that fit or
evaluate VPA, so that :mod:`hav_sim.excitation.percussion` can read the shipped spectra cheaply.

The rows of the least-squares system are relative residuals (each equation divided by
its target, a zero target by 1e-5 of the summed VPA targets), weighted 1 for each VPA
and 10 for a_rms and a_hw: the overall accelerations are the measurement itself, the
VPA values a model's reading of it (the thesis's own implementation of the same model
gives other numbers under the flat PSD of Table 5.4), so the fit meets a_rms and a_hw
to a few tenths of a percent and spreads what cannot be met over the VPA shares.

Nine equations leave most of the spectrum undetermined; plain NNLS then returns a
vertex solution of a few lines. With a ``prior`` line spectrum (the command line and
:func:`hav_sim.excitation.percussion.identify_hammer` use the parametric pulse train at the same
levels), rows sqrt(lambda) (x_j - p_j) / s_j are added, which pick, among the spectra that
fit nearly as well, one close to the prior's shape: blow-rate line, harmonics, floor.
lambda = 1e-6 moves the residuals by less than 5 percentage points (tested; 3.9 at most,
the wrist at high speed, 78 N).

:data:`TARGETS` holds the four published conditions (the one copy of Tables 5.1 and 5.6 in
hav-sim; :data:`hav_sim.excitation.percussion.CHIPPING_HAMMER_PRESETS` takes its levels
from it); :func:`load_identified` reads the
identified spectra shipped in ``models_mjcf/chipping_hammer/spectra/<condition>.toml``.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from hav_sim import validate
from hav_sim.errors import HavSimError
from hav_sim.fit._identified import NARROWBAND_HZ, Identified, nominal_hz
from hav_sim.fit._spectrum_basis import (
    BAND_HZ,
    QUADRATURE_POINTS,
    Basis,
    _level_rows,
    _vpa_rows,
    basis,
    design_matrix,
    project,
    split_lines,
)
from hav_sim.fit._spectrum_files import (
    SOURCE,
    SPECTRA_FOLDER,
    TOOL,
    document,
    from_document,
    load,
    load_identified,
    spectra_dir,
    write,
)
from hav_sim.fit._spectrum_targets import (
    CONDITIONS,
    TABLE_5_6_TOTAL_MW,
    TARGETS,
    Targets,
    check_targets,
    load_targets,
    target,
    targets_from_table,
)

if TYPE_CHECKING:
    from hav_sim.model.assembly import Assembly

__all__ = [
    "SOURCE",
    "TOOL",
    "BAND_HZ",
    "DEFAULT_WEIGHTS",
    "DEFAULT_REGULARIZATION",
    "ZERO_TARGET_FRACTION",
    "PRIOR_FLOOR",
    "QUADRATURE_POINTS",
    "NARROWBAND_HZ",
    "CONDITIONS",
    "SPECTRA_FOLDER",
    "Targets",
    "TARGETS",
    "TABLE_5_6_TOTAL_MW",
    "Basis",
    "basis",
    "design_matrix",
    "split_lines",
    "project",
    "check_targets",
    "target",
    "targets_from_table",
    "load_targets",
    "Identified",
    "nominal_hz",
    "identify",
    "document",
    "from_document",
    "load",
    "spectra_dir",
    "load_identified",
    "write",
    "summary",
    "text",
]

DEFAULT_WEIGHTS = {"a_rms": 10.0, "a_hw": 10.0}  # every VPA row: 1
DEFAULT_REGULARIZATION = 1e-6
ZERO_TARGET_FRACTION = 1e-5  # a zero target's row is scaled by this fraction of the summed VPA targets
PRIOR_FLOOR = 1e-6  # prior scale floor, as a fraction of the target a_rms^2


# --------------------------------------------------------------------------- the fit


def _weights(weights: dict | None, names: list[str]) -> np.ndarray:
    """Row weights: VPA rows (``names``) then a_rms, a_hw; defaults 1 and :data:`DEFAULT_WEIGHTS`."""
    given = dict(weights or {})
    allowed = [*names, "a_rms", "a_hw"]
    for key, value in given.items():
        if key not in allowed:
            raise HavSimError(f"weights.{key}: not a fitted quantity (allowed: {', '.join(allowed)})")
        validate.positive(f"weights.{key}", value)
    merged = {**{n: 1.0 for n in names}, **DEFAULT_WEIGHTS, **given}
    return np.array([float(merged[k]) for k in allowed])


def _regularized(
    b: Basis, a: np.ndarray, rhs: np.ndarray, rms_row: np.ndarray, prior: np.ndarray, lam: float, a_rms2: float
) -> tuple[np.ndarray, np.ndarray]:
    """Append rows sqrt(lam) (x_j - p_j) / s_j: each unknown's relative departure from the prior,
    with s_j its prior mean square (floored at PRIOR_FLOOR a_rms^2) in the unknown's units."""
    s = np.maximum(prior * rms_row, PRIOR_FLOOR * a_rms2) / rms_row
    r = math.sqrt(lam)
    return np.vstack([a, r * np.diag(1.0 / s)]), np.concatenate([rhs, r * prior / s])


def _method(b: Basis, weights: dict[str, float]) -> dict:
    """The fit's record: solver, unknowns, row scaling, weights, where the VPA comes from."""
    return {
        "solver": "scipy.optimize.nnls",
        "unknowns": f"{b.line_hz.size} line mean squares at m x f_b/2 and {b.band_lo_hz.size} flat "
        "one-third-octave floor levels, all >= 0",
        "rows": "relative residuals: each equation divided by its target (a zero VPA target by "
        f"{ZERO_TARGET_FRACTION:g} x the summed VPA targets)",
        "weights": weights,
        "vpa": "hav_sim.frequency.vpa.power_density on the compiled model, Gauss-Legendre "
        f"({QUADRATURE_POINTS} points) over each floor band",
    }


def identify(
    targets: Targets,
    asm: Assembly,
    *,
    weights: dict | None = None,
    prior: tuple[np.ndarray, np.ndarray] | None = None,
    prior_label: str = "none",
    regularization: float = DEFAULT_REGULARIZATION,
) -> Identified:
    """The non-negative handle spectrum that best reproduces a set of overall values.

    Parameters
    ----------
    targets : Targets
        Blow rate, a_rms, a_hw and VPA per substructure (any subset of the model's).
    asm : Assembly
        The handle-driven hand-arm model the VPA values refer to
        (:func:`hav_sim.model.assembly.handle_driven`).
    weights : dict, optional
        Row weights by name (substructures, ``a_rms``, ``a_hw``); default 1 for each
        VPA and 10 for a_rms and a_hw (module docstring).
    prior : (freqs_hz, mean_squares), optional
        A line spectrum whose shape the fit keeps where the targets leave it free;
        None: plain NNLS.
    prior_label : str
        What the prior is, for the record.
    regularization : float
        lambda of the prior rows (ignored without a prior).

    Returns
    -------
    Identified
        The spectrum, its VPA in ``asm`` and the fit's record (``method``, ``model``).

    Raises
    ------
    HavSimError
        Bad targets, weights or regularization, a target substructure the model lacks,
        or an NNLS solver that stops at its iteration limit.

    Examples
    --------
    >>> from hav_sim.model import assembly
    >>> arm = assembly.handle_driven("bent_arm")
    >>> s = identify(TARGETS["low_speed_78N"], arm)
    >>> abs(s.a_rms / 23.49 - 1) < 0.003, abs(s.a_hw / 4.55 - 1) < 0.003
    (True, True)
    """
    from scipy.optimize import nnls

    from hav_sim.model.assembly import parameter_sources

    all_names = list(asm.annotations.substructures)
    t = check_targets(targets, all_names, asm.name)
    lam = validate.nonnegative("regularization", regularization)
    names = list(t.vpa_mw)
    b = basis(t.blow_rate_hz, t.band_hz)
    a_vpa = design_matrix(b, _vpa_rows(asm, all_names))
    a_w, rhs, rms_row = _weighted_rows(t, b, a_vpa[[all_names.index(n) for n in names]], weights)
    regularized = prior is not None and lam > 0
    if regularized:
        a_w, rhs = _regularized(b, a_w, rhs, rms_row, project(b, *prior), lam, t.a_rms**2)
    try:
        x, _ = nnls(a_w, rhs, maxiter=100 * b.size)
    except RuntimeError as exc:  # scipy: iteration limit reached
        raise HavSimError(f"identify: the NNLS solver stopped ({exc}); check the targets and weights") from None
    per_sub = a_vpa @ x
    vpa_mw = dict(zip(all_names, per_sub.tolist()))
    vpa_mw["total"] = float(per_sub.sum())
    method = _method(b, dict(zip([*names, "a_rms", "a_hw"], _weights(weights, names).tolist())))
    method.update(prior=prior_label if regularized else "none", regularization=lam if regularized else 0.0)
    model = {"hand_arm": asm.name, "parameters": parameter_sources(asm)}
    return _solution(t, b, x, vpa_mw, model, method)


def _weighted_rows(
    t: Targets, b: Basis, a_vpa: np.ndarray, weights: dict | None
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The weighted NNLS system (rows: the target VPA, a_rms^2, a_hw^2, each relative) and the a_rms^2 row."""
    names = list(t.vpa_mw)
    a_lvl = design_matrix(b, _level_rows)
    a = np.vstack([a_vpa, a_lvl])
    want = np.array([*(t.vpa_mw[n] for n in names), t.a_rms**2, t.a_hw**2])
    scale = np.concatenate([np.maximum(want[:-2], ZERO_TARGET_FRACTION * float(sum(t.vpa_mw.values()))), want[-2:]])
    w = _weights(weights, names) / scale
    return a * w[:, None], want * w, a_lvl[0]


def _solution(t: Targets, b: Basis, x: np.ndarray, vpa_mw: dict, model: dict, method: dict) -> Identified:
    """The :class:`Identified` of a solution ``x`` (line mean squares, then band levels)."""
    n_lines = b.line_hz.size
    return Identified(
        name=t.name,
        blow_rate_hz=t.blow_rate_hz,
        band_hz=tuple(t.band_hz),
        line_hz=b.line_hz,
        line_ms=x[:n_lines],
        band_lo_hz=b.band_lo_hz,
        band_hi_hz=b.band_hi_hz,
        band_centre_hz=b.band_centre_hz,
        floor_psd=x[n_lines:],
        targets=t,
        vpa_mw=vpa_mw,
        model=model,
        method=method,
    )


# --------------------------------------------------------------------------- reporting


def summary(s: Identified) -> dict:
    """JSON-serializable result: targets, residuals, the spectrum (lines, floor, bands) and the record.

    Parameters
    ----------
    s : Identified
        The spectrum.

    Returns
    -------
    dict
        Condition, blow rate, band, a_rms, a_hw, VPA, residuals, model, method, lines,
        floor and one-third-octave rms.
    """
    bands = s.third_octave_rms()
    return {
        "condition": s.name,
        "blow_rate_hz": s.blow_rate_hz,
        "band_hz": list(s.band_hz),
        "a_rms_m_s2": s.a_rms,
        "a_hw_m_s2": s.a_hw,
        "vpa_mw": dict(s.vpa_mw),
        "residuals": s.residuals(),
        "model": s.model,
        "method": s.method,
        "lines": {"frequency_hz": s.line_hz.tolist(), "rms_m_s2": np.sqrt(s.line_ms).tolist()},
        "floor": {"centre_hz": s.band_centre_hz.tolist(), "psd_m2_s4_hz": s.floor_psd.tolist()},
        "third_octave": {"nominal_hz": bands["nominal_hz"].tolist(), "rms_m_s2": bands["rms_m_s2"].tolist()},
    }


def text(s: Identified) -> str:
    """A plain-text report: residual table (small shares flagged), then the strongest lines and bands.

    Parameters
    ----------
    s : Identified
        The spectrum.

    Returns
    -------
    str
        The report, one line per quantity, then the six strongest lines and the bands.
    """
    model = s.model.get("hand_arm", "?")
    files_ = ", ".join(p.get("file", "?") for p in s.model.get("parameters", {}).values()) or "MJCF defaults"
    out = [
        f"{s.name}: blow rate {s.blow_rate_hz:g} Hz, {s.band_hz[0]:g}-{s.band_hz[1]:g} Hz, {model} ({files_}), "
        f"prior {s.method.get('prior', 'none')}",
        f"{'quantity':<10} {'target':>10} {'identified':>11} {'residual':>9} {'share':>7}",
    ]
    for name, r in s.residuals().items():
        share = "" if r["share"] is None else f"{100 * r['share']:6.1f}%"
        small = "  (share < 5 %)" if r["share"] is not None and r["share"] < 0.05 else ""
        out.append(
            f"{name:<10} {r['target']:10.4g} {r['identified']:11.4g} {100 * r['residual']:+8.2f}% {share:>7}{small}"
        )
    strongest = np.argsort(s.line_ms)[::-1][:6]
    out.append("strongest lines (Hz: rms m/s^2): " + ", ".join(
        f"{s.line_hz[i]:g}: {math.sqrt(s.line_ms[i]):.3g}" for i in strongest if s.line_ms[i] > 0
    ))  # fmt: skip
    bands = s.third_octave_rms()
    out.append("one-third-octave rms (nominal Hz: m/s^2): " + ", ".join(
        f"{n:g}: {r:.3g}" for n, r in zip(bands["nominal_hz"], bands["rms_m_s2"]) if r > 0
    ))  # fmt: skip
    return "\n".join(out)
