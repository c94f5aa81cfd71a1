"""The API's commands over models and many runs: exposure, ISO 10068 validation, identification,
sensitivity and sweeps, each a thin layer over what the ``hav-sim`` command of the same job calls.

Their names avoid the package's subpackages: ``hav_sim.validate`` (the validation layer) and
``hav_sim.fit`` (identification) are subpackages, and importing one sets the attribute of its
name on ``hav_sim``, which would replace a function of that name. Hence
:func:`validate_model` (``hav-sim validate``) and :func:`identify` (``hav-sim fit``).
"""

from __future__ import annotations

import csv
import os
from dataclasses import asdict
from pathlib import Path
from typing import Any

import numpy as np

from hav_sim import api, validate
from hav_sim import progress as progress_reports
from hav_sim.api._results import Result, caller_warnings, headline_of
from hav_sim.errors import HavSimError
from hav_sim.model import params, registry


def _tasks(tasks: Any) -> list[tuple[float, float]]:
    allowed = "a list of (a_hv_m_s2, hours) pairs, e.g. [(4.6, 2), (3.0, 4)]"
    try:
        pairs = [tuple(t) for t in tasks]
    except TypeError:
        raise validate.fail("tasks", tasks, allowed) from None
    if not pairs or any(len(p) != 2 or not all(validate.is_real(x) for x in p) for p in pairs):
        raise validate.fail("tasks", tasks, allowed)
    return [(float(a), float(h)) for a, h in pairs]


@caller_warnings
def exposure(tasks: Any) -> Result:
    """Daily vibration exposure A(8) (ISO 5349-1) and the EU 2002/44/EC verdict (``hav-sim exposure``).

    Parameters
    ----------
    tasks : list of (float, float)
        Per task: the vibration total value a_hv, m/s^2, and the daily exposure time, h.

    Returns
    -------
    Result
        ``tasks`` (each with its partial ``a8_m_s2``), ``a8_m_s2`` and ``verdict``, as
        ``hav-sim exposure --json`` prints them.

    Raises
    ------
    HavSimError
        If ``tasks`` is not a non-empty list of pairs of numbers, an a_hv is negative or too
        large, a time is not positive, or the times add up to more than a day.

    Examples
    --------
    ISO 5349-1: A(8) = sqrt(sum a_hv,i^2 T_i / 8 h); 4.6 m/s^2 for 2 h and 3 m/s^2 for 4 h:

    >>> import hav_sim as hs
    >>> e = hs.exposure([(4.6, 2), (3.0, 4)])
    >>> round(e["a8_m_s2"], 3), round(((4.6**2 * 2 + 3.0**2 * 4) / 8) ** 0.5, 3)
    (3.129, 3.129)
    >>> e["verdict"]
    'at or above the exposure action value (2.5 m/s^2), below the limit value'
    """
    from hav_sim.spectral import weighting

    pairs = _tasks(tasks)
    a8 = weighting.daily_exposure(pairs)
    doc = {
        "tasks": [{"a_hv_m_s2": a, "hours": h, "a8_m_s2": weighting.daily_exposure([(a, h)])} for a, h in pairs],
        "a8_m_s2": a8,
        "verdict": weighting.eu_verdict(a8),
    }
    return Result(doc, "daily exposure (ISO 5349-1)", [("A(8)", f"{a8:.3g} m/s^2"), ("verdict", doc["verdict"])])


def _model(model: Any, options: dict) -> api.Model:
    """``model`` as a :class:`~hav_sim.api.Model`: one given, or one loaded with ``options``."""
    if isinstance(model, api.Model):
        if any(v is not None for v in options.values()):
            raise HavSimError("model: give a loaded Model or the load_model options, not both")
        return model
    return api.load_model(model, **options)


@caller_warnings
def validate_model(
    model: Any = "bent_arm",
    axis: str | None = None,
    *,
    grip_n: float | None = None,
    push_n: float | None = None,
    fit: str | None = None,
    stage: str | None = None,
    parameters: str | os.PathLike | None = None,
) -> Result:
    """A model's driving-point impedance against the ISO 10068:2012 reference range (``hav-sim validate``).

    Named ``validate_model``, not ``validate``: :mod:`hav_sim.validate` is the package's
    validation layer, a subpackage whose import would replace a ``hav_sim.validate`` function.

    Parameters
    ----------
    model : str, path or Model
        A hand-arm model's name or MJCF file (loaded as :func:`hav_sim.load_model` does), or a
        :class:`Model` already loaded.
    axis : str, optional
        ``"x"``, ``"y"`` or ``"z"`` (default: the axis the model drives).
    grip_n, push_n, fit, stage, parameters
        The parameter set, as in :func:`hav_sim.load_model` (not with a loaded Model).

    Returns
    -------
    Result
        The ``hav-sim validate --json`` document: ``bands_inside`` of ``bands``,
        ``rms_log_error``, ``per_band`` (magnitude and phase against the range), ...

    Raises
    ------
    HavSimError
        As :func:`hav_sim.load_model`, or for an axis the model cannot be compared on.

    Examples
    --------
    >>> import hav_sim as hs
    >>> v = hs.validate_model("bent_arm")
    >>> v["bands_inside"], v["bands"], round(v["rms_log_error"], 3)
    (15, 18, 0.245)
    """
    from hav_sim.fit import iso10068

    options = {"grip_n": grip_n, "push_n": push_n, "fit": fit, "stage": stage, "parameters": parameters}
    doc = iso10068.compare(_model(model, options).assembly, axis).document()
    headline = [
        ("model", f"{doc['model']} ({doc['parameters']}), axis {doc['axis']}"),
        ("bands inside", f"{doc['bands_inside']} of {doc['bands']} (phase: {doc['phase_bands_inside']})"),
        ("rms log error", f"{doc['rms_log_error']:.3g}"),
    ]
    return Result(doc, "ISO 10068:2012 comparison", headline)


def _targets(targets: Any, model: str, axis: str | None):
    from hav_sim.fit import identify as identify_mod
    from hav_sim.fit import iso10068

    if isinstance(targets, identify_mod.Targets):
        return targets
    text = str(validate.path_argument("targets", targets))
    if text == iso10068.NAME:
        return iso10068.fit_targets(model, axis)
    if axis is not None:
        raise HavSimError(f"axis: only with the {iso10068.NAME} target (allowed: None with a targets file)")
    return identify_mod.read_targets(text)


@caller_warnings
def identify(
    targets: Any,
    model: str | os.PathLike = "bent_arm",
    *,
    start: str | os.PathLike | None = None,
    variant: str = "combined",
    axis: str | None = None,
    weights: dict[str, float] | None = None,
    fixed: tuple[str, ...] = (),
    characteristic_hz: tuple[float, ...] = (),
    eta: float = 0.6,
    starts: int = 3,
    seed: int = 0,
    output: str | os.PathLike | None = None,
    force: bool = False,
    progress: Any = None,
) -> Result:
    """Identify a model's parameters from measured DPMI and transmissibility (``hav-sim fit``).

    Named ``identify``, not ``fit``: :mod:`hav_sim.fit` is the identification subpackage,
    whose import would replace a ``hav_sim.fit`` function.

    Parameters
    ----------
    targets : path, str or hav_sim.fit.identify.Targets
        A CSV (the ``hav-sim frf --csv`` layout) or UFF58 file, ``"iso10068_2012"`` (the ISO
        mean impedance), or targets already read.
    model : str or path
        A hand-arm model's name or MJCF file.
    start : path, optional
        Start parameter file (default: the model's default set).
    variant : str
        ``"combined"``, ``"dpmi"`` or ``"transmissibility"`` (Eqs. 4.22-4.24).
    axis : str, optional
        With the ``iso10068_2012`` target: x, y or z.
    weights : dict, optional
        Weights per response, e.g. ``{"dpmi": 1, "wrist_z": 2, "dpmi:phase": 0.3}``.
    fixed : tuple of str
        Parameters held at their start values.
    characteristic_hz : tuple of float
        Measured characteristic (damped) frequencies, Hz.
    eta : float
        Anthropometric mass limit about Table 4.1 (Eq. 4.24), 0 < eta < 1.
    starts, seed : int
        Number of starts and the seed of the extra ones.
    output : path, optional
        Write the fitted parameter file here.
    force : bool
        Overwrite an existing ``output``.
    progress : bool or callable, optional
        ``True``: a progress bar; or a function ``progress(done, total, what)``, called
        after each residual evaluation, ``done`` counting the starts (``total`` is ``starts``).

    Returns
    -------
    Result
        The fields of :class:`hav_sim.fit.identify.FitResult` (``values``, ``cost``,
        ``rms_error``, ``usable``, ``at_bound``, ...) and ``model``.

    Raises
    ------
    HavSimError
        For an unreadable target, an unknown model, variant, weight or fixed name, or bad
        ``eta``, ``starts``, ``seed`` or ``progress``.
    """
    from hav_sim.fit import identify as identify_mod
    from hav_sim.io import outputs

    if output is not None:
        outputs.check_target(validate.path_argument("output", output), validate.flag("force", force), "output")
    text = str(validate.path_argument("model", model))
    path = registry.model_file(text)
    name = text if text in registry.HAND_ARM_MODELS else path.stem
    first = params.load(validate.path_argument("start", start)) if start is not None else None
    first = first or params.select(registry.params_dir(path), name)
    if first is None:
        raise HavSimError(f"start: model {text!r} has no default parameter file; give one")
    goal = _targets(targets, text, axis)
    with progress_reports.reporting(progress):
        result = identify_mod.fit(
            text, goal, first, variant, eta, starts, seed, weights, tuple(fixed), characteristic_hz=characteristic_hz
        )
    if output is not None:
        identify_mod.write_parameter_file(result, text, Path(output), goal, force)
    doc = {"model": name, **asdict(result)}
    headline = [
        ("model", f"{name}, variant {result.variant}"),
        ("cost", f"{result.cost:.6g}"),
        ("rms errors", ", ".join(f"{k} {100 * v:.2f} %" for k, v in result.rms_error.items())),
        ("usable", str(result.usable)),
    ]
    return Result(doc, "identification", headline)


@caller_warnings
def sensitivity(
    model: str | os.PathLike = "bent_arm",
    *,
    grip_n: float | None = None,
    push_n: float | None = None,
    fit: str | None = None,
    stage: str | None = None,
    parameters: str | os.PathLike | None = None,
    band_hz: tuple[float, float] = (2.5, 1000.0),
    step: float = 0.2,
    threshold: float = 0.11,
    progress: Any = None,
) -> Result:
    """Logarithmic sensitivity of the responses to each parameter, Eq. 4.25 (``hav-sim sensitivity``).

    Parameters
    ----------
    model : str or path
        A hand-arm model's name or MJCF file.
    grip_n, push_n, fit, stage, parameters
        The parameter set, as in :func:`hav_sim.load_model`.
    band_hz : (float, float)
        Band, Hz: 200 log-spaced frequencies across it.
    step : float
        Relative parameter change, 0 < step < 1 (0.2, as the thesis).
    threshold : float
        |S| at or below which a parameter is insensitive.
    progress : bool or callable, optional
        ``True``: a progress bar; or a function ``progress(done, total, what)``, called
        after each model evaluation (``total``: all of them, 3 + 10 per parameter).

    Returns
    -------
    Result
        The ``hav-sim sensitivity --json`` document: ``ranking``, ``insensitive``,
        ``significant``, ``max_abs``, ``eigen_sensitivity``, ``variation_effects``, ...

    Raises
    ------
    HavSimError
        As :func:`hav_sim.load_model`, for a step or threshold out of range, or a bad ``progress``.
    """
    from hav_sim.frequency import sensitivity as sens_mod

    if not validate.is_real(step) or not 0 < step < 1:
        raise validate.fail("step", step, "a number between 0 and 1, exclusive")
    if not validate.is_real(threshold) or not 0 <= threshold < 1e3:
        raise validate.fail("threshold", threshold, "a number from 0 to 1000")
    text, ps = api._parameter_set(model, grip_n, push_n, fit, stage, parameters)
    freqs = np.geomspace(*api._band(band_hz), 200)
    with progress_reports.reporting(progress):
        doc = sens_mod.study(text, ps, freqs, step, threshold)
    doc["model"] = text if text in registry.HAND_ARM_MODELS else registry.model_file(text).stem
    doc["parameters"] = ps.path.name
    rows = {
        "model": lambda d: f"{d['model']} ({d['parameters']})",
        "most sensitive": lambda d: ", ".join(f"{s} {v:.2f}" for s, v in reversed(d["ranking"][-4:])),
        "insensitive": lambda d: ", ".join(d["insensitive"]) or "none",
    }
    return Result(doc, f"sensitivity (Eq. 4.25), step {100 * step:g} %", headline_of(rows, doc))


def _number(text: str) -> Any:
    try:
        return float(text)
    except ValueError:
        return text


@caller_warnings
def sweep(
    sweep_file: str | os.PathLike,
    output: str | os.PathLike | None = None,
    *,
    workers: int = 1,
    executor: str = "processes",
    scheduler: str | None = None,
    force: bool = False,
    progress: Any = None,
) -> Result:
    """Run every case of a sweep file and tabulate the results (``hav-sim sweep``).

    Parameters
    ----------
    sweep_file : path
        Sweep file (TOML): a base ``scenario`` and a ``[grid]`` or ``[[cases]]``.
    output : path, optional
        Output folder (default ``logs/<sweep file name>``); finished cases there are kept.
    workers : int
        Worker processes.
    executor : {"processes", "dask"}
        A local process pool, or Dask distributed.
    scheduler : str, optional
        Address of a running Dask scheduler (implies ``dask``).
    force : bool
        Rerun the cases in ``output`` whose stored results belong to a different sweep.
    progress : bool or callable, optional
        ``True``: a progress bar; or a function ``progress(done, total, what)``: ``done``
        cases finished of ``total``, after each case (first with those already finished).

    Returns
    -------
    Result
        ``table`` (the ``results.csv`` path), ``cases`` (its rows, numbers as floats) and
        ``summary`` (``summary.json``: the VPA-a_hw power law).

    Raises
    ------
    HavSimError
        On an invalid sweep file or options (``progress`` included), or an unreachable scheduler.
    """
    import json

    from hav_sim.studies import sweep as sweep_mod

    path = validate.path_argument("sweep_file", sweep_file)
    out = validate.path_argument("output", output) if output is not None else Path("logs") / path.stem
    with progress_reports.reporting(progress):
        table = sweep_mod.run(path, out, workers, executor=executor, scheduler=scheduler, force=force)
    with open(table, newline="") as f:
        rows = [{k: _number(v) for k, v in r.items()} for r in csv.DictReader(f)]
    summary = json.loads((table.parent / "summary.json").read_text())
    law = summary.get("vpa_vs_ahw")
    headline = [
        ("cases", f"{len(rows)} in {table.parent}"),
        ("VPA law", f"{law['a']:.4g} a_hw^{law['b']:.3g} mW" if law else summary.get("vpa_vs_ahw_reason", "")),
    ]
    return Result({"table": table, "cases": rows, "summary": summary}, "sweep", headline)
