"""Calibration of a free-running tool to measured handle vibration (``hav-sim fit-tool``).

The coupled chipping hammer (:mod:`hav_sim.engine.coupled`) is adjusted, over a declared subset
of its parameter file's values and within physical bounds, until its handle vibration
matches the BOSCH 11313 EVS of Adewusi (2009, Ch. 5) at the calibration conditions:
a_rms (2.5-1000 Hz, the band of Table 5.6), a_hw (ISO 5349-1) and the one-third-octave
band levels of the spectra identified from Tables 5.1 and 5.6
(:func:`hav_sim.fit.spectrum_id.load_identified`). Only the 78 N conditions are fitted; the
118 N ones are predictions, evaluated after the fit and never seen by the optimizer.

What a fit runs and how it is judged comes from a calibration spec (TOML, shipped as
``models_mjcf/chipping_hammer/fit_tool.toml``, README "Percussion tools: calibration"):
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

import datetime as _dt
import json
import math
import contextlib
import tempfile
from concurrent.futures import Executor, ProcessPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path

import mujoco
import numpy as np
import tomli_w

from hav_sim import __version__, validate
from hav_sim.io import files, mcap_log, outputs
from hav_sim.model import annotations, params, registry
from hav_sim.spectral import metrics, weighting
from hav_sim.errors import HavSimError

#: Band of the unweighted a_rms compared with the measurement (Table 5.6: 2.5-1000 Hz).
A_RMS_BAND_HZ = (2.5, 1000.0)
#: A fit is usable when a_rms and a_hw are within this relative error at every condition.
USABLE_ERROR = 0.10
#: Physical operating window of the tool, enforced as penalties during the fit: blow
#: energy (J) of the SDS-max class, impact speed (m/s), blows per crank turn.
ENERGY_RANGE_J = (3.0, 12.0)
IMPACT_SPEED_RANGE_M_S = (6.0, 13.0)
BLOWS_PER_TURN_TOLERANCE = 0.01
#: The tool's mass (its bodies, the workpiece's anvil not counted), kg: the SDS-max class.
TOOL_MASS_RANGE_KG = (5.5, 7.1)
TOOL_MASSES = ("m_housing", "m_handle", "m_piston", "m_striker", "m_chisel")
#: The penalty windows of blow energy and impact speed are this fraction inside the ranges
#: above, so that a fitted point stays inside them with runs of other lengths (0.7 % apart).
WINDOW_MARGIN = 0.01
#: Weight of a physical-window violation (per unit log ratio outside the window).
PENALTY_WEIGHT = 10.0
#: Residual of each entry of a trial whose run failed (the cushion collapsed, it diverged).
FAILED_RESIDUAL = 3.0
#: Band levels are compared as log((model + e) / (target + e)), e this fraction of the
#: target a_rms: a nearly empty band of an identified spectrum carries no weight.
SPECTRUM_FLOOR = 0.05
SPEC_FILE = "fit_tool.toml"
_SPEC_KEYS = {"source", "selection", "conditions", "targets", "weights", "run", "optimizer", "bounds"}


@dataclass(frozen=True)
class Condition:
    """One operating condition: crank speed (blows/min) and feed force (N)."""

    name: str
    blows_per_min: float
    push_n: float


@dataclass(frozen=True)
class Bound:
    """Physical bounds of one fitted parameter, in SI, with their text and reason."""

    lower: float
    upper: float
    text: tuple[str, str]
    why: str = ""


@dataclass
class FitSpec:
    """A calibration: what is fitted, to what, within which bounds, at what cost."""

    path: Path
    model: str
    start: params.ParameterSet
    hand_arm: str
    conditions: dict[str, Condition]
    calibrate: tuple[str, ...]
    predict: tuple[str, ...]
    subset: tuple[str, ...]
    bounds: dict[str, Bound]
    weights: dict[str, float]
    spectrum_band_hz: tuple[float, float]
    settle_s: float
    duration_s: float
    max_evaluations: int
    diff_step: float
    source: dict = field(default_factory=dict)
    #: Where the search starts: subset symbol -> value (the start file's, or the spec's
    #: ``[optimizer.start_values]``).
    start_point: dict[str, params.Quantity] = field(default_factory=dict)

    @property
    def start_values(self) -> dict[str, float]:
        """The start point in SI."""
        return {n: q.value for n, q in self.start_point.items()}


def spec_file(model: str = "chipping_hammer") -> Path:
    """The shipped calibration spec of a tool model."""
    return registry.model_file(model).parent / SPEC_FILE


def _table(doc: dict, key: str, where: str) -> dict:
    value = doc.get(key, {})
    if not isinstance(value, dict):
        raise validate.fail(f"{where}: {key}", value, "a table")
    return value


def _names(value, where: str, allowed) -> tuple[str, ...]:
    if not isinstance(value, (list, tuple)) or not value or not all(isinstance(v, str) for v in value):
        raise validate.fail(where, value, "a non-empty list of names")
    unknown = [v for v in value if v not in allowed]
    if unknown:
        raise HavSimError(f"{where}: {unknown[0]!r} is not allowed (allowed: {', '.join(allowed)})")
    return tuple(value)


def _conditions(doc: dict, where: str) -> dict[str, Condition]:
    out = {}
    for name, t in _table(doc, "conditions", where).items():
        w = f"{where}: conditions.{name}"
        if not isinstance(t, dict):
            raise validate.fail(w, t, "a table with blows_per_min and push_n")
        out[name] = Condition(
            name,
            validate.positive(f"{w}.blows_per_min", t.get("blows_per_min"), "blows/min"),
            validate.positive(f"{w}.push_n", t.get("push_n"), "N"),
        )
    if not out:
        raise HavSimError(f"{where}: [conditions] is empty (each needs blows_per_min and push_n)")
    return out


def _quantity(where: str, text, want: str) -> params.Quantity:
    q = params.parse_quantity(where, text)
    if q.quantity != want:
        units = ", ".join(u for u, (k, _) in params.UNITS.items() if k == want)
        raise HavSimError(f"{where}: {text!r} is a {q.quantity}; the parameter is a {want} (units: {units})")
    return q


def parse_bound(name: str, lower, upper, start: params.Quantity, why: str = "", where: str = "bounds") -> Bound:
    """Bounds of one parameter, checked: finite, lower < upper, both positive, the start inside.

    Raises
    ------
    HavSimError
        One line naming the parameter and what is allowed.

    Examples
    --------
    >>> start = params.parse_quantity("L_charge", "29 mm")
    >>> b = parse_bound("L_charge", "24 mm", "34 mm", start)
    >>> round(b.lower, 6), round(b.upper, 6)
    (0.024, 0.034)
    >>> parse_bound("L_charge", "30 mm", "34 mm", start)
    Traceback (most recent call last):
    ...
    hav_sim.errors.HavSimError: bounds.L_charge: the start value 29 mm lies outside [30 mm, 34 mm] (allowed: ...)
    """
    w = f"{where}.{name}"
    lo = _quantity(f"{w}.lower", lower, start.quantity)
    hi = _quantity(f"{w}.upper", upper, start.quantity)
    if not lo.value > 0:
        raise validate.fail(f"{w}.lower", lower, "a positive value (the fit works in logarithms)")
    if not lo.value < hi.value:
        raise HavSimError(f"{w}: lower {lower} must be below upper {upper}")
    if not lo.value <= start.value <= hi.value:
        raise HavSimError(
            f"{w}: the start value {start.text} lies outside [{lower}, {upper}] "
            "(allowed: bounds that contain the start, or another start file)"
        )
    return Bound(lo.value, hi.value, (str(lower), str(upper)), str(why))


def _annotations(model: str) -> annotations.Annotations:
    return annotations.parse(mujoco.MjSpec.from_file(str(registry.model_file(model))))


def tool_symbols(model: str = "chipping_hammer") -> tuple[str, ...]:
    """The parameter symbols a tool model declares (``hav:param``)."""
    return tuple(_annotations(model).params)


def _subset(names, symbols: tuple[str, ...], bounds_table: dict, where: str) -> tuple[str, ...]:
    if isinstance(names, str):
        names = [n.strip() for n in names.split(",") if n.strip()]
    if not isinstance(names, (list, tuple)) or not names:
        raise validate.fail(f"{where}", names, "a non-empty list of tool parameter names")
    for n in names:
        if n not in symbols:
            raise HavSimError(f"{where}: {n!r} is not a parameter of the tool model (allowed: {', '.join(symbols)})")
        if n not in bounds_table:
            raise HavSimError(f"{where}: {n!r} has no bounds; add [bounds.{n}] lower/upper to the calibration spec")
    if len(set(names)) != len(names):
        raise HavSimError(f"{where}: a parameter is named twice in {list(names)}")
    return tuple(names)


def _start_point(
    table: dict, subset: tuple[str, ...], resolved: dict[str, params.Quantity], where: str
) -> dict[str, params.Quantity]:
    """The start of the search: the start file's values, those in ``table`` replaced (each of the subset)."""
    out = {n: resolved[n] for n in subset}
    for name, text in table.items():
        if name not in subset:
            raise HavSimError(f"{where}.{name}: not a fitted parameter (allowed: {', '.join(subset)})")
        # parse_quantity rejects non-finite values; the bounds check rejects any outside them
        out[name] = _quantity(f"{where}.{name}", text, resolved[name].quantity)
    return out


def _bounds(table: dict, subset: tuple[str, ...], start: dict[str, params.Quantity], where: str):
    out = {}
    for name in subset:
        t = table[name]
        if not isinstance(t, dict) or "lower" not in t or "upper" not in t:
            raise validate.fail(f"{where}.{name}", t, 'a table with lower and upper, e.g. lower = "24 mm"')
        out[name] = parse_bound(name, t["lower"], t["upper"], start[name], t.get("why", ""), where)
    return out


def load_spec(
    path: str | Path | None = None,
    subset: str | list[str] | None = None,
    start: str | Path | None = None,
    max_evaluations: int | None = None,
    bounds: dict[str, tuple[str, str]] | None = None,
) -> FitSpec:
    """Read and check a calibration spec; the arguments override its choices.

    Parameters
    ----------
    path : str or Path, optional
        The spec (default: the chipping hammer's shipped ``fit_tool.toml``).
    subset : str or list of str, optional
        Parameters to fit (comma-separated or a list), each with bounds in the spec or in
        ``bounds``; default: the spec's ``optimizer.subset``.
    start : str or Path, optional
        Start parameter file (default: the spec's ``selection.start``).
    max_evaluations : int, optional
        Trial budget (each trial runs every calibration condition).
    bounds : dict, optional
        ``{name: (lower, upper)}`` with units, replacing the spec's bounds of those parameters.

    Raises
    ------
    HavSimError
        On a parameter the model lacks, bounds that are non-finite, reversed or exclude
        the start, unknown conditions, or malformed values (one line each).

    Examples
    --------
    >>> spec = load_spec(subset="L_charge,k_buffer")
    >>> spec.subset, spec.calibrate
    (('L_charge', 'k_buffer'), ('low_speed_78N', 'high_speed_78N'))
    >>> load_spec(subset="k_spring")
    Traceback (most recent call last):
    ...
    hav_sim.errors.HavSimError: --params: 'k_spring' is not a parameter of the tool model (allowed: m_housing, ...)
    """
    path = Path(path) if path is not None else spec_file()
    doc, _ = files.read_toml(path, "calibration spec")
    where = path.name
    unknown = set(doc) - _SPEC_KEYS
    if unknown:
        raise HavSimError(f"{where}: unknown section(s) {sorted(unknown)}; allowed: {', '.join(sorted(_SPEC_KEYS))}")
    sel, run, opt = _table(doc, "selection", where), _table(doc, "run", where), _table(doc, "optimizer", where)
    model = sel.get("model", "chipping_hammer")
    if model not in registry.TOOL_MODELS:
        raise validate.fail(f"{where}: selection.model", model, ", ".join(registry.TOOL_MODELS))
    start_path = Path(start) if start is not None else path.parent / str(sel.get("start", "params/sds_max.toml"))
    start_ps = params.load(start_path)
    ann = _annotations(model)  # one parse of the model gives its symbols and the start's values
    symbols = tuple(ann.params)
    resolved = params.resolve(start_ps, ann)
    table = dict(_table(doc, "bounds", where))
    for name, (lo, hi) in (bounds or {}).items():
        table[name] = {**table.get(name, {}), "lower": lo, "upper": hi}
    chosen = _subset(subset if subset is not None else opt.get("subset"), symbols, table, "--params")
    # A start point given in the spec belongs to its own subset; another subset starts from the file.
    own = subset is None and start is None
    begin = _start_point(
        _table(opt, "start_values", f"{where}: optimizer") if own else {},
        chosen,
        resolved,
        f"{where}: optimizer.start_values",
    )
    conditions = _conditions(doc, where)
    targets = _table(doc, "targets", where)
    return FitSpec(
        path=path,
        model=model,
        start=start_ps,
        hand_arm=str(targets.get("hand_arm", "bent_arm")),
        conditions=conditions,
        calibrate=_names(targets.get("calibrate"), f"{where}: targets.calibrate", list(conditions)),
        predict=_names(targets.get("predict", list(conditions)), f"{where}: targets.predict", list(conditions)),
        subset=chosen,
        bounds=_bounds(table, chosen, begin, "bounds"),
        weights=_weights(_table(doc, "weights", where), where),
        spectrum_band_hz=_band(targets.get("spectrum_band_hz", [20.0, 1000.0]), where),
        settle_s=validate.positive(f"{where}: run.settle_s", run.get("settle_s", 0.5), "s"),
        duration_s=validate.positive(f"{where}: run.duration_s", run.get("duration_s", 1.5), "s"),
        max_evaluations=validate.count(
            "--max-evaluations", max_evaluations if max_evaluations is not None else opt.get("max_evaluations", 40), 1
        ),
        diff_step=validate.positive(f"{where}: optimizer.diff_step", opt.get("diff_step", 0.03), maximum=0.5),
        source=_table(doc, "source", where),
        start_point=begin,
    )


def _weights(t: dict, where: str) -> dict[str, float]:
    out = {"a_rms": 1.0, "a_hw": 1.0, "spectrum": 0.25}
    for k, v in t.items():
        if k not in out:
            raise HavSimError(f"{where}: weights.{k} is not a weight (allowed: {', '.join(out)})")
        out[k] = validate.nonnegative(f"{where}: weights.{k}", v)
    return out


def _band(value, where: str) -> tuple[float, float]:
    ok = isinstance(value, (list, tuple)) and len(value) == 2 and all(validate.is_real(v) for v in value)
    if not ok or not 0 < value[0] < value[1]:
        raise validate.fail(f"{where}: targets.spectrum_band_hz", value, "[f_lo, f_hi] with 0 < f_lo < f_hi, Hz")
    return float(value[0]), float(value[1])


# ------------------------------------------------------------------ one coupled run


def value_texts(start: params.ParameterSet, values: dict[str, float]) -> dict[str, str]:
    """SI values as parameter-file texts, each in the unit its value has in ``start``.

    Examples
    --------
    >>> value_texts(params.default_set("chipping_hammer"), {"L_charge": 0.0273, "k_buffer": 12000.0})
    {'L_charge': '27.3 mm', 'k_buffer': '12000 N/m'}
    """
    out = {}
    for name, value in values.items():
        unit = start.values[name].text.split()[1]
        out[name] = f"{value / params.UNITS[unit][1]:.8g} {unit}"
    return out


@dataclass
class ConditionRun:
    """The handle vibration and blows of one coupled run (after its settle time).

    Attributes
    ----------
    a_rms : float
        Unweighted rms acceleration over :data:`A_RMS_BAND_HZ`, m/s^2 (the measured band).
    a_rms_full, a_hw : float
        Unweighted rms over all lines (as ``hav-sim analyze``) and ISO 5349-1 a_hw, m/s^2.
    centres_hz, band_rms : ndarray
        One-third-octave band centres and band rms accelerations, m/s^2.
    stats : dict
        Blow statistics (:func:`hav_sim.runner.pipeline.blow_statistics`).
    failed : str
        Why the run failed (empty when it ran): the cushion collapsed, it diverged.
    """

    condition: Condition
    a_rms: float = math.nan
    a_rms_full: float = math.nan
    a_hw: float = math.nan
    centres_hz: np.ndarray = field(default_factory=lambda: np.zeros(0))
    band_rms: np.ndarray = field(default_factory=lambda: np.zeros(0))
    stats: dict = field(default_factory=dict)
    warnings: list = field(default_factory=list)
    buffer_open_fraction: float = math.nan
    failed: str = ""

    def summary(self) -> dict:
        """The JSON-able figures of the run."""
        s = self.stats
        return {
            "blows_per_min": self.condition.blows_per_min,
            "push_n": self.condition.push_n,
            "a_rms_m_s2": self.a_rms,
            "a_rms_full_band_m_s2": self.a_rms_full,
            "a_hw_m_s2": self.a_hw,
            "blow_energy_j": s.get("energy_j_mean", math.nan),
            "impact_velocity_m_s": s.get("impact_velocity_m_s_mean", math.nan),
            "blows_per_revolution": s.get("blows_per_revolution", math.nan),
            "buffer_open_fraction": self.buffer_open_fraction,
            "warnings": list(self.warnings),
            "failed": self.failed,
        }


def scenario_text(
    cond: Condition,
    tool_params: Path | None = None,
    replaced: dict[str, str] | None = None,
    hand_arm: str = "bent_arm",
    settle_s: float = 0.5,
    duration_s: float = 1.5,
) -> str:
    """The scenario of one coupled run (TOML), the hand-arm in its state at the tool's push.

    ``tool_params`` is the tool's parameter file (default: the model's default) and
    ``replaced`` the values that replace some of its parameters (``[tool]`` keys).
    """
    tool = {"model": "chipping_hammer", "blows_per_min": cond.blows_per_min, "push_n": cond.push_n}
    if tool_params is not None:
        tool["params"] = str(Path(tool_params).resolve())
    doc = {
        "name": f"fit_tool_{cond.name}",
        "description": f"hav-sim fit-tool: {cond.name}",
        "model": {"hand_arm": hand_arm, "drive": "tool"},
        "tool": {**tool, **(replaced or {})},
        "simulation": {"duration_s": settle_s + duration_s, "settle_s": settle_s},
        "log": {"pose_rate_hz": 10.0},
    }
    return tomli_w.dumps(doc)


def whole_turns(n: int, fs: float, f_crank: float) -> int:
    """The longest window of at most ``n`` samples that holds (to half a sample) whole crank turns.

    A line spectrum of a periodic signal is exact over whole periods; over 30.5 turns the
    blow-rate line leaks into its neighbours and a short window's a_hw is off by percents.

    Examples
    --------
    >>> whole_turns(6000, 10_000.0, 30.5), whole_turns(6000, 10_000.0, 2600 / 60)
    (5902, 6000)
    """
    turns = math.floor(n * f_crank / fs)
    return min(n, int(round(turns * fs / f_crank))) if turns > 0 else n


def handle_bands(acc: np.ndarray, fs: float, centres_hz: np.ndarray) -> tuple[float, float, float, np.ndarray]:
    """a_rms over :data:`A_RMS_BAND_HZ`, a_rms over all lines, a_hw and the band rms at ``centres_hz``."""
    f, X = metrics.line_spectrum(acc, fs)
    ms = np.abs(X) ** 2 / 2.0
    a_rms_full, a_hw = weighting.a_hw_of_lines(f, X)
    band = float(np.sqrt(metrics.band_sum(f, ms, *A_RMS_BAND_HZ)))
    lo, hi = metrics.third_octave_edges(np.asarray(centres_hz, float))
    return band, a_rms_full, a_hw, np.sqrt(metrics.band_sums(f, ms, lo, hi))


def run_condition(
    cond: Condition,
    tool_params: Path | None = None,
    replaced: dict[str, str] | None = None,
    hand_arm: str = "bent_arm",
    settle_s: float = 0.5,
    duration_s: float = 1.5,
    centres_hz=None,
    log_path: Path | None = None,
) -> ConditionRun:
    """Run the coupled tool at one condition through the pipeline and measure its handle.

    The arguments are those of :func:`scenario_text`; ``centres_hz`` the one-third-octave
    centres to report (default 10-1000 Hz) and ``log_path`` where to keep the MCAP log
    (overwritten; default: a temporary file). The handle is analysed over the whole crank
    turns after ``settle_s`` (:func:`whole_turns`). A run that fails (the cushion
    collapses, the integration diverges) returns with ``failed`` set rather than raising: a
    trial of a fit may leave the model's validity.
    """
    import warnings

    from hav_sim import scenario
    from hav_sim.runner import pipeline

    centres = metrics.third_octave_centers(10.0, 1000.0) if centres_hz is None else np.asarray(centres_hz, float)
    scn = scenario.parse(scenario_text(cond, tool_params, replaced, hand_arm, settle_s, duration_s))
    with tempfile.TemporaryDirectory() as folder, warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        out = Path(log_path) if log_path is not None else Path(folder) / "run.mcap"
        try:
            pipeline.run_scenario(scn, out, force=True)
        except HavSimError as exc:
            return ConditionRun(cond, failed=str(exc).split("; the log")[0])
        log = mcap_log.read_log(out, channels=lambda n: n == "drive_acc_z")
    meta = log.metadata["hav_sim.tool"]
    fs = log.sample_rate_hz
    acc = log.channels["drive_acc_z"][int(round(settle_s * fs)) :]
    acc = acc[: whole_turns(acc.size, fs, cond.blows_per_min / 60.0)]
    a_rms, a_rms_full, a_hw, bands = handle_bands(acc, fs, centres)
    notes = sorted({" ".join(str(w.message).split()) for w in caught})
    return ConditionRun(
        cond,
        a_rms,
        a_rms_full,
        a_hw,
        centres,
        bands,
        json.loads(meta["blow_statistics"]),
        json.loads(meta["warnings"]) + notes,
        float(meta["buffer_open_fraction"]),
    )


def _run_task(args) -> ConditionRun:
    return run_condition(*args)


# ------------------------------------------------------------------ targets and residuals


@dataclass(frozen=True)
class Target:
    """What one condition is fitted to: Table 5.1's a_rms and a_hw and the identified band levels."""

    condition: str
    a_rms: float
    a_hw: float
    centres_hz: np.ndarray
    band_rms: np.ndarray


def target(condition: str) -> Target:
    """The measured values of a condition (Table 5.1) with its identified one-third-octave spectrum."""
    from hav_sim.fit import spectrum_id

    s = spectrum_id.load_identified(condition)
    bands = s.third_octave_rms()
    return Target(
        condition, float(s.a_rms), float(s.a_hw), np.asarray(bands["centre_hz"]), np.asarray(bands["rms_m_s2"])
    )


def _window(value: float, lo: float, hi: float) -> float:
    """How far (log ratio) ``value`` lies outside [lo, hi]; 0 inside."""
    if not value > 0 or not math.isfinite(value):
        return 1.0
    return max(0.0, math.log(lo / value), math.log(value / hi))


def penalties(run: ConditionRun) -> np.ndarray:
    """The physical operating window as residuals: blow energy, impact speed, one blow per turn."""
    s = run.stats
    bpr = s.get("blows_per_revolution", 0.0)
    return PENALTY_WEIGHT * np.array(
        [
            _window(s.get("energy_j_mean", 0.0), *_inside(ENERGY_RANGE_J)),
            _window(s.get("impact_velocity_m_s_mean", 0.0), *_inside(IMPACT_SPEED_RANGE_M_S)),
            _window(bpr, 1.0 - BLOWS_PER_TURN_TOLERANCE, 1.0 + BLOWS_PER_TURN_TOLERANCE),
        ]
    )


def _inside(window: tuple[float, float]) -> tuple[float, float]:
    return window[0] * (1.0 + WINDOW_MARGIN), window[1] * (1.0 - WINDOW_MARGIN)


def tool_mass_kg(start: params.ParameterSet, values: dict[str, float]) -> float:
    """The tool's mass (:data:`TOOL_MASSES`), kg: ``values`` (SI) replacing the start file's.

    Examples
    --------
    >>> estimate = params.default_set("chipping_hammer")
    >>> round(tool_mass_kg(estimate, {}), 3), round(tool_mass_kg(estimate, {"m_handle": 1.0}), 3)
    (5.955, 6.605)
    """
    return float(sum(values.get(n, start.values[n].value) for n in TOOL_MASSES))


def mass_penalty(start: params.ParameterSet, values: dict[str, float]) -> float:
    """The tool-mass window (:data:`TOOL_MASS_RANGE_KG`) as a residual, weighted as the other penalties."""
    return PENALTY_WEIGHT * _window(tool_mass_kg(start, values), *TOOL_MASS_RANGE_KG)


def spectrum_mask(t: Target, band_hz: tuple[float, float]) -> np.ndarray:
    """The target's bands whose centres lie within ``band_hz``."""
    return (t.centres_hz >= band_hz[0]) & (t.centres_hz <= band_hz[1])


def _band_ratios(run: ConditionRun, t: Target, band_hz: tuple[float, float]) -> np.ndarray:
    """(model + e) / (target + e) of each band within ``band_hz``, e = :data:`SPECTRUM_FLOOR` x a_rms."""
    mask, floor = spectrum_mask(t, band_hz), SPECTRUM_FLOOR * t.a_rms
    return (run.band_rms[mask] + floor) / (t.band_rms[mask] + floor)


def residuals(run: ConditionRun, t: Target, weights: dict[str, float], band_hz: tuple[float, float]) -> np.ndarray:
    """Weighted log-ratio residuals of one condition: a_rms, a_hw, band levels, then the penalties.

    The band levels share the weight ``spectrum`` (each band ``sqrt(spectrum / n)``), so the
    spectrum as a whole counts like one overall value however many bands it has.
    """
    n = int(spectrum_mask(t, band_hz).sum())
    if run.failed:
        return np.full(2 + n + 3, FAILED_RESIDUAL)
    bands = np.log(_band_ratios(run, t, band_hz))
    return np.concatenate(
        [
            [weights["a_rms"] * math.log(run.a_rms / t.a_rms), weights["a_hw"] * math.log(run.a_hw / t.a_hw)],
            math.sqrt(weights["spectrum"] / max(n, 1)) * bands,
            penalties(run),
        ]
    )


def errors(run: ConditionRun, t: Target, band_hz: tuple[float, float]) -> dict[str, float]:
    """Relative errors of a_rms and a_hw, and the rms band-level error (dB) within ``band_hz``."""
    if run.failed:
        return {"a_rms": math.nan, "a_hw": math.nan, "spectrum_db": math.nan}
    db = 20.0 * np.log10(_band_ratios(run, t, band_hz))
    return {
        "a_rms": run.a_rms / t.a_rms - 1.0,
        "a_hw": run.a_hw / t.a_hw - 1.0,
        "spectrum_db": float(np.sqrt(np.mean(db**2))),
    }


def in_window(run: ConditionRun) -> bool:
    """Whether a run is inside the physical window (no penalty) and ran."""
    return not run.failed and not np.any(penalties(run) > 0)


# ------------------------------------------------------------------ the fit


@dataclass
class Trial:
    """One evaluated parameter point: its fitted values (SI), cost and runs."""

    values: dict[str, float]
    cost: float
    runs: dict[str, ConditionRun]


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
        ``progress(trial_number, trial)`` after each trial.
    """
    from scipy.optimize import least_squares

    workers = validate.workers("--workers", workers)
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
    """Run the calibrated set at the spec's prediction conditions (those it was not fitted to)."""
    spec = result.spec
    names = tuple(c for c in spec.predict if c not in spec.calibrate)
    with _pool(min(workers, len(names))) as pool:
        result.predictions = _Problem(spec, pool).run_at(result.values, names)
    result.targets.update({c: target(c) for c in names})
    return result.predictions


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
    """The result as JSON-able data: what was fitted, how the optimizer ended, the residuals."""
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
    """The calibrated parameter file (TOML): every value, and its provenance in ``[source]``."""
    spec, ps = result.spec, result.parameter_set
    doc = summary(result)
    doc.update(
        {
            "command": command,
            "date": date or _dt.date.today().isoformat(),
            "hav_sim": __version__,
            "targets": "Adewusi 2009 Table 5.1 (a_rms, a_hw) and the spectra identified from Tables 5.1 and 5.6 "
            "(models_mjcf/chipping_hammer/spectra), at " + ", ".join(spec.calibrate),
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
    """Write the calibrated parameter file atomically (an existing file only with ``force``)."""
    path = outputs.check_target(path, force, "--output")
    outputs.write_text(path, calibrated_text(result, command, default), force, "--output")
    return path


def parse_bound_option(text: str) -> tuple[str, tuple[str, str]]:
    """``--bound "NAME=LOWER,UPPER"`` (values with units) as ``(name, (lower, upper))``.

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
    """A plain-text report of a fit: values, how the optimizer stopped, residuals, predictions."""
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
