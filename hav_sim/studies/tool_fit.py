"""Calibration of a free-running tool to measured handle vibration (``hav-sim fit-tool``).

The coupled chipping hammer (:mod:`hav_sim.engine.coupled`) is adjusted, over a declared subset
of its parameter file's values and within physical bounds, until its handle vibration
matches the BOSCH 11313 EVS of Adewusi (2009, Ch. 5) at the calibration conditions:
a_rms (2.5-1000 Hz, the band of Table 5.6), a_hw (ISO 5349-1) and the one-third-octave
band levels of the spectra identified from Tables 5.1 and 5.6
(:func:`hav_sim.fit.spectrum_id.load_identified`). Only the 78 N conditions are fitted; the
118 N ones are predictions, evaluated after the fit and never seen by the optimizer.

What a fit runs and how it is judged comes from a calibration spec (TOML, shipped as
``models_mjcf/chipping_hammer/fit_tool.toml``, docs/explanation/percussion-calibration.md):
the start parameter file, the conditions (crank speed and push), the run length, the
weights, the evaluation budget and, per parameter, its bounds with their physical reason.

Every trial is a full coupled run through the pipeline (scenario -> MCAP -> the
same a_rms, a_hw and blow statistics as ``hav-sim analyze``), so the fit needs no model
of its own. The optimizer is scipy's ``least_squares`` (trust-region reflective, as
:mod:`hav_sim.fit.identify`) on the parameters mapped log-uniformly onto [0, 1] between
their bounds, with a forward-difference Jacobian; every trial counts against the budget
and the best trial seen is kept. The result says why the optimizer stopped and whether
the fit is usable (:class:`ToolFitResult`).
"""

from __future__ import annotations

import contextlib
import math
from concurrent.futures import Executor, ProcessPoolExecutor
from dataclasses import dataclass

import numpy as np

from hav_sim import progress as progress_reports
from hav_sim import validate
from hav_sim.io import files  # noqa: F401 (reached as tool_fit.files by tests and tools)
from hav_sim.model import params
from hav_sim.studies._tool_fit_report import (
    ToolFitResult,
    calibrated_text,
    parse_bound_option,
    summary,
    text,
    write_calibrated,
)
from hav_sim.studies._tool_fit_runs import (
    A_RMS_BAND_HZ,
    BLOWS_PER_TURN_TOLERANCE,
    ENERGY_RANGE_J,
    FAILED_RESIDUAL,
    IMPACT_SPEED_RANGE_M_S,
    PENALTY_WEIGHT,
    SPECTRUM_FLOOR,
    TOOL_MASS_RANGE_KG,
    TOOL_MASSES,
    USABLE_ERROR,
    WINDOW_MARGIN,
    ConditionRun,
    Target,
    _run_task,
    errors,
    handle_bands,
    in_window,
    mass_penalty,
    penalties,
    residuals,
    run_condition,
    scenario_text,
    spectrum_mask,
    target,
    tool_mass_kg,
    value_texts,
    whole_turns,
)
from hav_sim.studies._tool_fit_spec import (
    FREEZE_SUFFIX,
    SPEC_FILE,
    Bound,
    Condition,
    FitSpec,
    Freeze,
    check_frozen,
    check_held_out,
    freeze_file,
    freeze_spec,
    load_spec,
    parse_bound,
    read_freeze,
    sha256_of,
    spec_file,
    spec_provenance,
    tool_symbols,
)

__all__ = [
    "A_RMS_BAND_HZ",
    "USABLE_ERROR",
    "ENERGY_RANGE_J",
    "IMPACT_SPEED_RANGE_M_S",
    "BLOWS_PER_TURN_TOLERANCE",
    "TOOL_MASS_RANGE_KG",
    "TOOL_MASSES",
    "WINDOW_MARGIN",
    "PENALTY_WEIGHT",
    "FAILED_RESIDUAL",
    "SPECTRUM_FLOOR",
    "SPEC_FILE",
    "Condition",
    "Bound",
    "FitSpec",
    "spec_file",
    "parse_bound",
    "tool_symbols",
    "load_spec",
    "FREEZE_SUFFIX",
    "Freeze",
    "freeze_file",
    "freeze_spec",
    "read_freeze",
    "sha256_of",
    "check_held_out",
    "check_frozen",
    "spec_provenance",
    "value_texts",
    "ConditionRun",
    "scenario_text",
    "whole_turns",
    "handle_bands",
    "run_condition",
    "Target",
    "target",
    "penalties",
    "tool_mass_kg",
    "mass_penalty",
    "spectrum_mask",
    "residuals",
    "errors",
    "in_window",
    "Trial",
    "ToolFitResult",
    "fit_tool",
    "predict",
    "summary",
    "calibrated_text",
    "write_calibrated",
    "parse_bound_option",
    "text",
]


#: The examples of the functions re-exported here run as this module's too (doctest's
#: ``__test__``): the module is where they are documented and its tests count them.
__test__ = {f.__name__: f for f in (parse_bound, load_spec, value_texts, whole_turns, tool_mass_kg, parse_bound_option)}


# ------------------------------------------------------------------ the fit


@dataclass
class Trial:
    """One evaluated parameter point: its fitted values (SI), cost and runs."""

    values: dict[str, float]
    cost: float
    runs: dict[str, ConditionRun]


class _Budget(Exception):
    """The trial budget is spent."""


class _Problem:
    """Residuals of the calibration conditions as a function of u in [0, 1]^n (log-uniform in the bounds)."""

    def __init__(self, spec: FitSpec, pool: Executor | None, progress=None):
        self.spec, self.pool, self.progress = spec, pool, progress
        self.targets = {c: target(c) for c in spec.calibrate}
        self.centres = next(iter(self.targets.values())).centres_hz
        self.trials: list[Trial] = []
        self._cache: dict[tuple, np.ndarray] = {}
        self.lo = np.log([spec.bounds[n].lower for n in spec.subset])
        self.span = np.log([spec.bounds[n].upper for n in spec.subset]) - self.lo

    def values(self, u: np.ndarray) -> dict[str, float]:
        return {n: float(math.exp(lo + s * x)) for n, lo, s, x in zip(self.spec.subset, self.lo, self.span, u)}

    def u_of(self, values: dict[str, float]) -> np.ndarray:
        return np.array([(math.log(values[n]) - lo) / s for n, lo, s in zip(self.spec.subset, self.lo, self.span)])

    def run_at(self, values: dict[str, float], names) -> dict[str, ConditionRun]:
        """Run ``values`` at the conditions ``names`` (in parallel when there is a pool)."""
        spec = self.spec
        texts = value_texts(spec.start, values)
        tasks = [
            (spec.conditions[c], spec.start.path, texts, spec.hand_arm, spec.settle_s, spec.duration_s, self.centres)
            for c in names
        ]
        with progress_reports.quiet():  # a run's simulated seconds are not the fit's count of trials
            done = self.pool.map(_run_task, tasks) if self.pool is not None else map(_run_task, tasks)
            return dict(zip(names, done))

    def __call__(self, u: np.ndarray) -> np.ndarray:
        key = tuple(np.round(u, 12))
        if key in self._cache:
            return self._cache[key]
        if len(self.trials) >= self.spec.max_evaluations:
            raise _Budget
        values = self.values(u)
        runs = self.run_at(values, self.spec.calibrate)
        spec = self.spec
        r = np.concatenate(
            [residuals(runs[c], self.targets[c], spec.weights, spec.spectrum_band_hz) for c in spec.calibrate]
            + [[mass_penalty(spec.start, values)]]
        )
        trial = Trial(values, float(0.5 * r @ r), runs)
        self.trials.append(trial)
        self._cache[key] = r
        if self.progress is not None:
            self.progress(len(self.trials), trial)
        n = len(self.trials)
        progress_reports.report(n, spec.max_evaluations, f"trial {n}: cost {trial.cost:.4g}")
        return r

    def best(self) -> Trial:
        return min(self.trials, key=lambda t: t.cost)


def _usable(runs: dict[str, ConditionRun], targets: dict[str, Target], band_hz, mass_kg: float) -> bool:
    if not TOOL_MASS_RANGE_KG[0] <= mass_kg <= TOOL_MASS_RANGE_KG[1]:
        return False
    for c, run in runs.items():
        e = errors(run, targets[c], band_hz)
        if not in_window(run) or not abs(e["a_rms"]) <= USABLE_ERROR or not abs(e["a_hw"]) <= USABLE_ERROR:
            return False
    return True


def fit_tool(spec: FitSpec, workers: int = 2, progress=None) -> ToolFitResult:
    """Calibrate the tool's ``spec.subset`` to the calibration conditions (see module docstring).

    Parameters
    ----------
    spec : FitSpec
        From :func:`load_spec`.
    workers : int
        Worker processes for the runs of one trial (1: in this process).
    progress : callable, optional
        ``progress(trial_number, trial)`` after each trial. Each trial is also reported to
        :mod:`hav_sim.progress`, of ``spec.max_evaluations``, and the end as all of them.

    Returns
    -------
    ToolFitResult
        The best trial, how the optimizer stopped and whether the fit is usable.

    Raises
    ------
    HavSimError
        For a number of workers outside :func:`hav_sim.validate.max_workers`.
    """
    from scipy.optimize import least_squares

    workers = validate.workers("--workers", workers)
    check_frozen(spec)  # a frozen spec unchanged, held-out pushes never calibrated
    with _pool(workers) as pool:
        problem = _Problem(spec, pool, progress)
        start = dict(spec.start_values)
        u0 = problem.u_of(start)
        problem(u0)
        status, message = -1, f"trial budget of {spec.max_evaluations} reached"
        try:
            res = least_squares(
                problem, u0, bounds=(0.0, 1.0), method="trf", diff_step=spec.diff_step, x_scale=1.0, max_nfev=10**6
            )
            status, message = int(res.status), str(res.message)
        except _Budget:
            pass
        progress_reports.report(spec.max_evaluations, spec.max_evaluations, "trials")
        return _result(spec, problem, start, status, message)


@contextlib.contextmanager
def _pool(workers: int):
    """Worker processes for the runs, or None for one; stopped at once if the fit is interrupted."""
    if workers <= 1:
        yield None
        return
    pool = ProcessPoolExecutor(workers)
    try:
        yield pool
    except BaseException:
        # Ctrl-C or a kill: do not wait for the trials in flight (a minute each).
        for proc in list(getattr(pool, "_processes", {}).values()):
            proc.terminate()
        pool.shutdown(wait=False, cancel_futures=True)
        raise
    pool.shutdown()


def _result(spec: FitSpec, problem: _Problem, start: dict, status: int, message: str) -> ToolFitResult:
    best = problem.best()
    return ToolFitResult(
        spec=spec,
        values=best.values,
        start=start,
        parameter_set=params.with_values(spec.start, value_texts(spec.start, best.values), "fit-tool"),
        cost=best.cost,
        start_cost=problem.trials[0].cost,
        status=status,
        message=message,
        evaluations=len(problem.trials),
        failures=sum(any(r.failed for r in t.runs.values()) for t in problem.trials),
        usable=_usable(best.runs, problem.targets, spec.spectrum_band_hz, tool_mass_kg(spec.start, best.values)),
        runs=best.runs,
        targets=problem.targets,
        history=[(t.values, t.cost) for t in problem.trials],
    )


def predict(result: ToolFitResult, workers: int = 2) -> dict[str, ConditionRun]:
    """Run the calibrated set at the spec's prediction conditions (those it was not fitted to).

    Parameters
    ----------
    result : ToolFitResult
        The fit; its ``predictions`` and ``targets`` are filled in.
    workers : int
        Worker processes for the runs.

    Returns
    -------
    dict
        Condition -> :class:`ConditionRun`.
    """
    spec = result.spec
    names = tuple(c for c in spec.predict if c not in spec.calibrate)
    with _pool(min(workers, len(names))) as pool:
        result.predictions = _Problem(spec, pool).run_at(result.values, names)
    result.targets.update({c: target(c) for c in names})
    return result.predictions
