"""The result of :func:`hav_sim.studies.tool_fit.fit_tool` and what is made of it: its JSON
summary, the calibrated parameter file, the plain-text report.
"""

from __future__ import annotations

import datetime as _dt
import math
from dataclasses import dataclass, field
from pathlib import Path

import tomli_w

from hav_sim import __version__, validate
from hav_sim.io import outputs
from hav_sim.model import params
from hav_sim.studies._tool_fit_runs import (
    TOOL_MASS_RANGE_KG,
    USABLE_ERROR,
    ConditionRun,
    Target,
    errors,
    tool_mass_kg,
    value_texts,
)
from hav_sim.studies._tool_fit_spec import FitSpec, spec_file, spec_provenance


@dataclass
class ToolFitResult:
    """The best trial of a calibration and how the optimizer got there.

    Attributes
    ----------
    values : dict
        Fitted parameters (SI), the best trial's.
    parameter_set : params.ParameterSet
        The complete calibrated set (the start with ``values`` replaced).
    status, message : int, str
        scipy's ``least_squares`` status (1-4: a tolerance met; 0: its own cap) and
        reason, or -1 and the reason when the trial budget ended the search.
    evaluations, failures : int
        Trials run (each runs every calibration condition) and trials whose run failed.
    usable : bool
        a_rms and a_hw within :data:`USABLE_ERROR` of the targets at every calibration
        condition, inside the physical window (blow energy, impact speed, one blow per turn).
    runs, predictions : dict
        Condition -> :class:`ConditionRun` of the best trial at the calibration
        conditions, and at the prediction conditions (:func:`predict`; empty until then).
    """

    spec: FitSpec
    values: dict[str, float]
    start: dict[str, float]
    parameter_set: params.ParameterSet
    cost: float
    start_cost: float
    status: int
    message: str
    evaluations: int
    failures: int
    usable: bool
    runs: dict[str, ConditionRun]
    targets: dict[str, Target]
    predictions: dict[str, ConditionRun] = field(default_factory=dict)
    history: list = field(default_factory=list)


# ------------------------------------------------------------------ the calibrated file


def _condition_figures(run: ConditionRun, t: Target | None, band_hz) -> dict:
    out = {k: v for k, v in run.summary().items() if not (isinstance(v, float) and math.isnan(v))}
    if t is not None:
        out.update({"a_rms_target_m_s2": t.a_rms, "a_hw_target_m_s2": t.a_hw})
        err = errors(run, t, band_hz)
        out.update({f"{k}_error": v for k, v in err.items() if k != "spectrum_db" and math.isfinite(v)})
        if math.isfinite(err["spectrum_db"]):
            out["spectrum_rms_error_db"] = err["spectrum_db"]
    return out


def summary(result: ToolFitResult) -> dict:
    """The result as JSON-able data: what was fitted, how the optimizer ended, the residuals.

    Parameters
    ----------
    result : ToolFitResult
        From :func:`hav_sim.studies.tool_fit.fit_tool` (and :func:`~hav_sim.studies.tool_fit.predict`).

    Returns
    -------
    dict
        ``spec``, ``start``, ``subset``, ``bounds``, ``start_values``, ``fitted_values``,
        ``tool_mass_kg``, ``optimizer`` and the figures of each ``calibration`` and
        ``predictions`` condition (NaN figures of a failed run left out).
    """
    spec, band = result.spec, result.spec.spectrum_band_hz
    texts = value_texts(spec.start, result.values)
    return {
        "spec": spec.path.name if spec.path == spec_file(spec.model) else str(spec.path),
        "start": spec.start.path.name,
        "hand_arm": spec.hand_arm,
        "subset": list(spec.subset),
        "bounds": {n: {"lower": b.text[0], "upper": b.text[1], "why": b.why} for n, b in spec.bounds.items()},
        "start_values": {n: q.text for n, q in spec.start_point.items()},
        "fitted_values": texts,
        "tool_mass_kg": {
            "start": tool_mass_kg(spec.start, spec.start_values),
            "fitted": tool_mass_kg(spec.start, result.values),
        },
        "optimizer": {
            "method": "scipy.optimize.least_squares (trf), u in [0, 1] log-uniform in the bounds, forward differences",
            "diff_step": spec.diff_step,
            "status": result.status,
            "message": result.message,
            "evaluations": result.evaluations,
            "max_evaluations": spec.max_evaluations,
            "failed_trials": result.failures,
            "cost": result.cost,
            "start_cost": result.start_cost,
            "usable": result.usable,
            "weights": dict(spec.weights),
            "run": {"settle_s": spec.settle_s, "duration_s": spec.duration_s},
        },
        "calibration": {c: _condition_figures(r, result.targets.get(c), band) for c, r in result.runs.items()},
        "predictions": {c: _condition_figures(r, result.targets.get(c), band) for c, r in result.predictions.items()},
    }


def calibrated_text(result: ToolFitResult, command: str, default: bool = False, date: str | None = None) -> str:
    """The calibrated parameter file (TOML): every value, and its provenance in ``[source]``.

    Parameters
    ----------
    result : ToolFitResult
        The fit.
    command : str
        The command line that made it, recorded for regeneration.
    default : bool
        Mark the file as its folder's default set.
    date : str, optional
        ISO date recorded (default: today).

    Returns
    -------
    str
        The TOML text.

    Raises
    ------
    HavSimError
        If the frozen spec changed since its freeze (:func:`spec_provenance`).
    """
    spec, ps = result.spec, result.parameter_set
    doc = summary(result)
    doc.update(
        {
            "command": command,
            "date": date or _dt.date.today().isoformat(),
            "hav_sim": __version__,
            "targets": "Adewusi 2009 Table 5.1 (a_rms, a_hw) and the spectra identified from Tables 5.1 and 5.6 "
            "(models_mjcf/chipping_hammer/spectra), at " + ", ".join(spec.calibrate),
            # the held-out conditions stay held out only if the spec is the frozen one
            "spec_freeze": spec_provenance(spec),
        }
    )
    source = {
        "document": f"hav-sim fit-tool calibration of {spec.start.path.name} to the BOSCH 11313 EVS of Adewusi (2009)",
        "note": f"{spec.start.path.name} with {', '.join(spec.subset)} fitted ({spec.path.name}); "
        "the other values are the start file's",
        "calibration": doc,
    }
    body = {
        "source": source,
        "selection": {"model": spec.model, "default": bool(default)},
        "parameters": {k: q.text for k, q in ps.values.items()},
    }
    header = "# Calibrated by hav-sim fit-tool; regenerate with the command in [source.calibration].\n"
    return header + tomli_w.dumps(_finite(body))


def _finite(obj):
    """TOML has no null: drop what is not a finite number (a failed run's figures)."""
    if isinstance(obj, dict):
        return {k: _finite(v) for k, v in obj.items() if not (isinstance(v, float) and not math.isfinite(v))}
    if isinstance(obj, list):
        return [_finite(v) for v in obj]
    return obj


def write_calibrated(
    result: ToolFitResult, path: str | Path, command: str, default: bool = False, force: bool = False
) -> Path:
    """Write the calibrated parameter file atomically (an existing file only with ``force``).

    Parameters
    ----------
    result : ToolFitResult
        The fit.
    path : str or Path
        The file to write (``--output``).
    command : str
        The command line that made it.
    default : bool
        Mark the file as its folder's default set.
    force : bool
        Replace an existing file.

    Returns
    -------
    Path
        The file written.

    Raises
    ------
    HavSimError
        If the file exists and ``force`` is not given, cannot be written, or the frozen spec
        changed since its freeze.
    """
    path = outputs.check_target(path, force, "--output")
    outputs.write_text(path, calibrated_text(result, command, default), force, "--output")
    return path


def parse_bound_option(text: str) -> tuple[str, tuple[str, str]]:
    """``--bound "NAME=LOWER,UPPER"`` (values with units) as ``(name, (lower, upper))``.

    Parameters
    ----------
    text : str
        The option's value.

    Returns
    -------
    tuple
        ``(name, (lower, upper))``, the bounds as texts with units.

    Raises
    ------
    HavSimError
        If it is not ``NAME=LOWER,UPPER``.

    Examples
    --------
    >>> parse_bound_option("L_charge=24 mm,34 mm")
    ('L_charge', ('24 mm', '34 mm'))
    """
    name, _, rest = str(text).partition("=")
    parts = [p.strip() for p in rest.split(",")]
    if not name.strip() or len(parts) != 2 or not all(parts):
        raise validate.fail("--bound", text, 'NAME=LOWER,UPPER with units, e.g. "L_charge=24 mm,34 mm"')
    return name.strip(), (parts[0], parts[1])


def _row(name: str, f: dict) -> str:
    def get(key: str, fmt: str) -> str:
        v = f.get(key)
        return format(v, fmt) if isinstance(v, (int, float)) else "-"

    err = f"{get('a_rms_error', '+.1%')} / {get('a_hw_error', '+.1%')}"
    return (
        f"  {name:16s} a_rms {get('a_rms_m_s2', '6.2f')} (target {get('a_rms_target_m_s2', '.2f')})  "
        f"a_hw {get('a_hw_m_s2', '5.2f')} (target {get('a_hw_target_m_s2', '.2f')})  error {err}  "
        f"blow {get('blow_energy_j', '.2f')} J at {get('impact_velocity_m_s', '.2f')} m/s, "
        f"{get('blows_per_revolution', '.3f')} per turn" + (f"  FAILED: {f['failed']}" if f.get("failed") else "")
    )


def text(result: ToolFitResult) -> str:
    """A plain-text report of a fit: values, how the optimizer stopped, residuals, predictions.

    Parameters
    ----------
    result : ToolFitResult
        The fit.

    Returns
    -------
    str
        The report, one line per value and condition.
    """
    doc = summary(result)
    opt = doc["optimizer"]
    lines = [
        f"fit-tool: {', '.join(doc['subset'])} of {doc['start']} ({doc['hand_arm']} at each push)",
        f"optimizer: {opt['message']} (status {opt['status']}); {opt['evaluations']} trials of at most "
        f"{opt['max_evaluations']}, {opt['failed_trials']} failed; "
        f"cost {opt['cost']:.4g} (start {opt['start_cost']:.4g})",
        f"usable: {'yes' if opt['usable'] else 'no'} (a_rms and a_hw within {USABLE_ERROR:.0%} at every "
        "calibration condition, inside the physical window and the tool-mass window)",
        "values:",
    ]
    lines += [f"  {n:10s} {doc['start_values'][n]:>14s} -> {v}" for n, v in doc["fitted_values"].items()]
    m = doc["tool_mass_kg"]
    lo, hi = TOOL_MASS_RANGE_KG
    lines.append(f"tool mass: {m['start']:.3f} -> {m['fitted']:.3f} kg (window {lo:g}-{hi:g} kg)")
    lines.append("calibration conditions:")
    lines += [_row(c, f) for c, f in doc["calibration"].items()]
    if doc["predictions"]:
        lines.append("predictions (not fitted):")
        lines += [_row(c, f) for c, f in doc["predictions"].items()]
    return "\n".join(lines)
