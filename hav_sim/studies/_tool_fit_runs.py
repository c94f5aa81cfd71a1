"""One coupled run of :mod:`hav_sim.studies.tool_fit` and how it is judged: the scenario of a
condition, the handle's levels and bands, the measured targets, the residuals and penalties.
"""

from __future__ import annotations

import json
import math
import tempfile
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import tomli_w

from hav_sim.errors import HavSimError
from hav_sim.io import mcap_log
from hav_sim.model import params
from hav_sim.spectral import metrics, weighting
from hav_sim.studies._tool_fit_spec import Condition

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


# ------------------------------------------------------------------ one coupled run


def value_texts(start: params.ParameterSet, values: dict[str, float]) -> dict[str, str]:
    """SI values as parameter-file texts, each in the unit its value has in ``start``.

    Parameters
    ----------
    start : ParameterSet
        The start set, whose texts give the units.
    values : dict
        Symbol -> SI value.

    Returns
    -------
    dict
        Symbol -> text such as ``"27.3 mm"`` (8 significant digits).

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
        """The JSON-able figures of the run.

        Returns
        -------
        dict
            Condition, a_rms (measured band and all lines), a_hw, blow energy, impact speed,
            blows per turn, buffer-open fraction, warnings and why it failed.
        """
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

    Parameters
    ----------
    cond : Condition
        Crank speed and push.
    tool_params : Path, optional
        The tool's parameter file.
    replaced : dict, optional
        ``[tool]`` keys replacing some of its values (texts with units).
    hand_arm : str
        The hand-arm model holding the tool.
    settle_s, duration_s : float
        Settle time and analysed time, s.

    Returns
    -------
    str
        The scenario's TOML text.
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

    Parameters
    ----------
    n : int
        Samples available.
    fs : float
        Sample rate, Hz.
    f_crank : float
        Crank frequency, Hz.

    Returns
    -------
    int
        The window's length in samples (``n`` when it holds less than one turn).

    Examples
    --------
    >>> whole_turns(6000, 10_000.0, 30.5), whole_turns(6000, 10_000.0, 2600 / 60)
    (5902, 6000)
    """
    turns = math.floor(n * f_crank / fs)
    return min(n, int(round(turns * fs / f_crank))) if turns > 0 else n


def handle_bands(acc: np.ndarray, fs: float, centres_hz: np.ndarray) -> tuple[float, float, float, np.ndarray]:
    """a_rms over :data:`A_RMS_BAND_HZ`, a_rms over all lines, a_hw and the band rms at ``centres_hz``.

    Parameters
    ----------
    acc : ndarray
        Handle acceleration over whole crank turns, m/s^2.
    fs : float
        Sample rate, Hz.
    centres_hz : ndarray
        One-third-octave band centres, Hz.

    Returns
    -------
    tuple
        ``(a_rms, a_rms_full, a_hw, band_rms)``, m/s^2.
    """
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

    Parameters
    ----------
    cond : Condition
        Crank speed and push.
    tool_params : Path, optional
        The tool's parameter file (default: the model's default).
    replaced : dict, optional
        Values replacing some of its parameters (``[tool]`` keys, texts with units).
    hand_arm : str
        The hand-arm model holding the tool.
    settle_s, duration_s : float
        Settle time and analysed time, s.
    centres_hz : array_like, optional
        One-third-octave centres to report (default 10-1000 Hz).
    log_path : Path, optional
        Where to keep the MCAP log (overwritten; default: a temporary file).

    Returns
    -------
    ConditionRun
        The handle's levels and bands and the blow statistics, or ``failed`` set.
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
    """The measured values of a condition (Table 5.1) with its identified one-third-octave spectrum.

    Parameters
    ----------
    condition : str
        A condition of the identified spectra, e.g. ``"low_speed_78N"``.

    Returns
    -------
    Target
        a_rms, a_hw and the band rms levels.

    Raises
    ------
    HavSimError
        For a condition without an identified spectrum.
    """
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
    """The physical operating window as residuals: blow energy, impact speed, one blow per turn.

    Parameters
    ----------
    run : ConditionRun
        One run.

    Returns
    -------
    ndarray
        Three residuals, 0 inside the window, :data:`PENALTY_WEIGHT` per unit log ratio outside.
    """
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

    Parameters
    ----------
    start : ParameterSet
        The start set.
    values : dict
        Fitted symbol -> SI value.

    Returns
    -------
    float
        The mass, kg.

    Examples
    --------
    >>> estimate = params.default_set("chipping_hammer")
    >>> round(tool_mass_kg(estimate, {}), 3), round(tool_mass_kg(estimate, {"m_handle": 1.0}), 3)
    (5.955, 6.605)
    """
    return float(sum(values.get(n, start.values[n].value) for n in TOOL_MASSES))


def mass_penalty(start: params.ParameterSet, values: dict[str, float]) -> float:
    """The tool-mass window (:data:`TOOL_MASS_RANGE_KG`) as a residual, weighted as the other penalties.

    Parameters
    ----------
    start : ParameterSet
        The start set.
    values : dict
        Fitted symbol -> SI value.

    Returns
    -------
    float
        0 inside the window.
    """
    return PENALTY_WEIGHT * _window(tool_mass_kg(start, values), *TOOL_MASS_RANGE_KG)


def spectrum_mask(t: Target, band_hz: tuple[float, float]) -> np.ndarray:
    """The target's bands whose centres lie within ``band_hz``.

    Parameters
    ----------
    t : Target
        The target.
    band_hz : (float, float)
        Compared band, Hz.

    Returns
    -------
    ndarray of bool
        One entry per band of ``t``.
    """
    return (t.centres_hz >= band_hz[0]) & (t.centres_hz <= band_hz[1])


def _band_ratios(run: ConditionRun, t: Target, band_hz: tuple[float, float]) -> np.ndarray:
    """(model + e) / (target + e) of each band within ``band_hz``, e = :data:`SPECTRUM_FLOOR` x a_rms."""
    mask, floor = spectrum_mask(t, band_hz), SPECTRUM_FLOOR * t.a_rms
    return (run.band_rms[mask] + floor) / (t.band_rms[mask] + floor)


def residuals(run: ConditionRun, t: Target, weights: dict[str, float], band_hz: tuple[float, float]) -> np.ndarray:
    """Weighted log-ratio residuals of one condition: a_rms, a_hw, band levels, then the penalties.

    The band levels share the weight ``spectrum`` (each band ``sqrt(spectrum / n)``), so the
    spectrum as a whole counts like one overall value however many bands it has.

    Parameters
    ----------
    run : ConditionRun
        The model's run.
    t : Target
        The condition's target.
    weights : dict
        ``a_rms``, ``a_hw`` and ``spectrum`` weights.
    band_hz : (float, float)
        Compared band, Hz.

    Returns
    -------
    ndarray
        2 + bands + 3 residuals; all :data:`FAILED_RESIDUAL` for a failed run.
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
    """Relative errors of a_rms and a_hw, and the rms band-level error (dB) within ``band_hz``.

    Parameters
    ----------
    run : ConditionRun
        The model's run.
    t : Target
        The condition's target.
    band_hz : (float, float)
        Compared band, Hz.

    Returns
    -------
    dict
        ``a_rms``, ``a_hw`` (relative) and ``spectrum_db``; NaN for a failed run.
    """
    if run.failed:
        return {"a_rms": math.nan, "a_hw": math.nan, "spectrum_db": math.nan}
    db = 20.0 * np.log10(_band_ratios(run, t, band_hz))
    return {
        "a_rms": run.a_rms / t.a_rms - 1.0,
        "a_hw": run.a_hw / t.a_hw - 1.0,
        "spectrum_db": float(np.sqrt(np.mean(db**2))),
    }


def in_window(run: ConditionRun) -> bool:
    """Whether a run is inside the physical window (no penalty) and ran.

    Parameters
    ----------
    run : ConditionRun
        One run.

    Returns
    -------
    bool
        True when it ran and no penalty applies.
    """
    return not run.failed and not np.any(penalties(run) > 0)
