"""Model identification from measured biodynamic responses (Adewusi 2009, Sec. 4.4).

Minimizes the composite error of Eq. 4.22a/b between target and model DPMI and
transmissibility (magnitude and, where given, phase) over the model's parameters:

* variants: ``dpmi`` (alpha_1 = 0), ``transmissibility`` (alpha_2 = 0), ``combined``;
* magnitudes are compared as log ratios (relative errors, so a transmissibility of 0.01
  counts as much as one of 1) and phases in radians, so the weights (beta, gamma) are
  dimensionless;
* positivity (Eq. 4.23) by fitting the logarithms of the parameters; the anthropometric
  mass limits (Eq. 4.24) with ``eta`` about Table 4.1, as bounds for the segment masses
  and as penalties for the hand and hand-arm mass sums, for models that have those
  masses (not ISO 10068);
* multiple starts (seeded, log-normal +-40 %), ``scipy.optimize.least_squares`` (trust
  region reflective) from each, the best kept.

The model is evaluated as compiled, and compiled once: each trial writes the parameters
into the MjModel's fields (masses with their inertias, tendon stiffness and damping) and
the responses come from its linearization, as everywhere else. The result says why the
optimizer stopped and whether the fit is usable (:class:`FitResult`).
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass, field
from pathlib import Path

import mujoco
import numpy as np
from scipy.optimize import least_squares

from hav_sim import progress, validate
from hav_sim.io import outputs
from hav_sim.model import annotations, assembly, linear, modal, params, registry
from hav_sim.errors import HavSimError, HavSimWarning
from hav_sim.fit._evaluator import _Evaluator
from hav_sim.fit._response_targets import MAX_TARGET_BYTES, Targets, read_targets

__all__ = [
    "VARIANTS",
    "Targets",
    "MAX_TARGET_BYTES",
    "read_targets",
    "FitResult",
    "USABLE_RMS",
    "DEFAULT_ETA",
    "AT_BOUND_RTOL",
    "default_bounds",
    "check_options",
    "characteristic_option",
    "fit",
    "write_parameter_file",
    "fitted_responses",
    "fitted_modes",
]

VARIANTS = ("combined", "dpmi", "transmissibility")


def _check_weights(weights: dict[str, float], keys: list[str]) -> dict[str, float]:
    """Weights name a target response (or its phase, ``KEY:phase``) and are finite, >= 0."""
    allowed = [*keys, *(f"{k}:phase" for k in keys)]
    for key, w in weights.items():
        if key not in allowed:
            raise HavSimError(f"--weights: {key!r} is not a response of the targets (allowed: {', '.join(allowed)})")
        validate.nonnegative(f"--weights: {key}", w)
    return weights


@dataclass
class FitResult:
    """The best of the starts: values, cost, errors and how the optimizer ended.

    Attributes
    ----------
    values : dict
        Symbol -> fitted value, SI (the fixed ones at their start values).
    cost : float
        Half the sum of squared residuals (``least_squares``'s cost).
    rms_error : dict
        Target response -> rms relative magnitude error.
    variant : str
        The fitted variant.
    starts : int
        Number of starts.
    success : bool
        ``least_squares``'s success flag for the best start.
    status, message : int, str
        scipy's ``least_squares`` status (0: evaluation cap reached; 1-4: a tolerance met)
        and its reason, for the best start.
    evaluations : int
        Residual evaluations of the best start (the finite-difference Jacobian's excluded).
    usable : bool
        Every fitted response within :data:`USABLE_RMS` rms relative error of its target:
        a good fit is usable even where the optimizer stopped at its cap.
    penalty : float
        The anthropometric-mass part of ``cost`` (0 for a model without those masses).
    at_bound : list of dict
        Parameters that ended within :data:`AT_BOUND_RTOL` of a bound: ``parameter``,
        ``bound`` ("lower" or "upper"), ``value`` and ``limit`` (SI). The optimum may lie
        beyond it: widen ``eta`` (segment masses) or check the targets.
    start_outside : list of dict
        Start values outside the bounds (the fit starts at the bound instead), same keys.
    """

    values: dict[str, float]
    cost: float
    rms_error: dict[str, float]
    variant: str
    starts: int
    success: bool
    status: int = 0
    message: str = ""
    evaluations: int = 0
    usable: bool = False
    penalty: float = 0.0
    at_bound: list[dict] = field(default_factory=list)
    start_outside: list[dict] = field(default_factory=list)


#: A fit is usable when each fitted response is within this rms relative error.
USABLE_RMS = 0.10
#: Default eta of Eq. 4.24. The shipped identified sets (Tables 4.4, 4.7, 4.10-4.13) lie
#: up to 52 % below (m_ua, Table 4.4 transmissibility) and 34 % above (the hand sum,
#: Table 4.4 combined after) Table 4.1's anthropometric values; 0.2 excluded most of them,
#: so a fit of a model's own FRF from its own default set stopped at a bound with 4.8 %
#: error (0.3: 1 %; 0.6: 0.00 %). 0.6 is the smallest round value admitting every one.
DEFAULT_ETA = 0.6
#: A parameter within this relative distance of a bound is reported as ending at it.
AT_BOUND_RTOL = 1e-3
#: Table 4.1 segment masses the anthropometric limits (Eq. 4.24) bound, and the mass sums
#: they limit; a model without any of these symbols has no such limits.
_SEGMENT_MASSES = ("m_fa", "m_ua", "m_b")
_HAND_MASSES = ("m_f", "m_tf", "m_p", "m_tp")


def _mass_limits(eta: float) -> dict[str, tuple[float, float]]:
    a = params.load(registry.anthropometry_file()).si()
    return {"m_fa": a["M_fa"], "m_ua": a["M_ua"], "m_b": a["M_b"], "hand": a["M_h"], "hand_arm": a["M_ha"]}


def _bounds(symbols: list[str], base: dict[str, float], limits: dict, eta: float) -> tuple[np.ndarray, np.ndarray]:
    """Log-parameter bounds: Eq. 4.24 for the segment masses, three decades for the rest."""
    lo, hi = [], []
    for s in symbols:
        if s in _SEGMENT_MASSES and limits:
            lo.append(math.log((1 - eta) * limits[s])), hi.append(math.log((1 + eta) * limits[s]))
        else:
            lo.append(math.log(base[s] / 1e3)), hi.append(math.log(base[s] * 1e3))
    return np.array(lo), np.array(hi)


def default_bounds(model: str, start: params.ParameterSet | None = None, eta: float = DEFAULT_ETA) -> dict:
    """The bounds :func:`fit` uses, SI: symbol -> (lower, upper).

    Segment masses: Eq. 4.24, (1 -+ eta) x Table 4.1; every other parameter: three
    decades either side of the start (default: the model's default parameter set).

    Parameters
    ----------
    model : str
        A hand-arm model of the registry.
    start : hav_sim.model.params.ParameterSet, optional
        The start values; default the model's default set.
    eta : float
        Eq. 4.24's relative mass limit.

    Returns
    -------
    dict
        Symbol -> (lower, upper), SI.
    """
    path = registry.model_file(model)
    ann = annotations.parse(mujoco.MjSpec.from_file(str(path)))
    start = start or params.select(registry.params_dir(path), path.stem)
    base = {k: q.value for k, q in params.resolve(start, ann).items()}
    anthropometric = any(s in ann.params for s in _SEGMENT_MASSES + _HAND_MASSES)
    lo, hi = _bounds(list(ann.params), base, _mass_limits(eta) if anthropometric else {}, eta)
    return {s: (math.exp(a), math.exp(b)) for s, a, b in zip(ann.params, lo, hi)}


def _bound_report(symbols: list[str], x: np.ndarray, lo: np.ndarray, hi: np.ndarray, inside: bool) -> list[dict]:
    """Parameters at (``inside``) or beyond (not ``inside``) a log bound, as documented in FitResult."""
    tol = math.log1p(AT_BOUND_RTOL) if inside else 0.0
    out = []
    for s, xi, a, b in zip(symbols, x, lo, hi):
        for side, limit, gap in (("lower", a, xi - a), ("upper", b, b - xi)):
            if (gap <= tol) if inside else (gap < -1e-12):
                out.append({"parameter": s, "bound": side, "value": math.exp(xi), "limit": math.exp(limit)})
    return out


def _warn_bounds(at_bound: list[dict], start_outside: list[dict], eta: float) -> None:
    for r in start_outside:
        warnings.warn(
            f"fit: the start's {r['parameter']} = {r['value']:.4g} lies beyond its {r['bound']} bound "
            f"{r['limit']:.4g} (SI; eta {eta:g}); the fit starts at the bound",
            HavSimWarning,
            stacklevel=3,
        )
    for r in at_bound:
        warnings.warn(
            f"fit: {r['parameter']} ended at its {r['bound']} bound {r['limit']:.4g} (SI; eta {eta:g} for the "
            "segment masses, three decades of the start otherwise); the optimum may lie beyond it",
            HavSimWarning,
            stacklevel=3,
        )


def check_options(starts: int, seed: int) -> None:
    """``starts`` in 1..:data:`validate.MAX_FIT_STARTS` and ``seed`` >= 0, before anything runs.

    Parameters
    ----------
    starts : int
        Number of starts.
    seed : int
        Seed of the perturbed starts.

    Raises
    ------
    HavSimError
        ``--starts: ...`` or ``--seed: ...`` for a value out of range.
    """
    validate.count("--starts", starts, 1, validate.MAX_FIT_STARTS)
    validate.count("--seed", seed, 0)


def characteristic_option(text: str | None) -> tuple[float, ...]:
    """``--characteristic HZ,...``: distinct positive frequencies (see :func:`validate.frequencies`).

    Parameters
    ----------
    text : str or None
        Comma-separated frequencies in Hz; None or empty: none.

    Returns
    -------
    tuple of float
        The frequencies, Hz.

    Raises
    ------
    HavSimError
        For text that is not a list of numbers, or frequencies out of range, repeated
        or too many.

    Examples
    --------
    >>> characteristic_option("4.5, 30")
    (4.5, 30.0)
    """
    items = [x.strip() for x in (text or "").split(",") if x.strip()]
    try:
        values = [float(x) for x in items]
    except ValueError:
        raise HavSimError(f"--characteristic: {text!r} is not a list of frequencies in Hz") from None
    return validate.frequencies("--characteristic", values, validate.MAX_CHARACTERISTIC_HZ, validate.MAX_CHARACTERISTIC)


def _penalty(v: dict[str, float], limits: dict, eta: float) -> np.ndarray:
    """Eq. 4.24 for the hand and hand-arm mass sums, as residuals (none without limits)."""
    if not limits:
        return np.zeros(0)
    hand = sum(v[s] for s in _HAND_MASSES if s in v)
    arm = hand + sum(v[s] for s in ("m_fa", "m_ua") if s in v)
    return np.array(
        [100.0 * max(0.0, abs(total / limits[key] - 1.0) - eta) for total, key in ((hand, "hand"), (arm, "hand_arm"))]
    )


def fit(
    model: str,
    targets: Targets,
    start: params.ParameterSet,
    variant: str = "combined",
    eta: float = DEFAULT_ETA,
    starts: int = 3,
    seed: int = 0,
    weights: dict[str, float] | None = None,
    fixed: tuple[str, ...] = (),
    max_nfev: int = 600,
    characteristic_hz: tuple[float, ...] = (),
) -> FitResult:
    """Identify a model's parameters from targets (see module docstring).

    Parameters
    ----------
    model : str
        A hand-arm model of the registry.
    targets : Targets
        Measured responses (:func:`read_targets`).
    start : hav_sim.model.params.ParameterSet
        Start values of every parameter.
    variant : str
        ``"combined"``, ``"dpmi"`` (DPMI only) or ``"transmissibility"`` (:data:`VARIANTS`).
    eta : float
        Eq. 4.24's relative mass limit about Table 4.1 (default :data:`DEFAULT_ETA`).
    starts, seed : int
        Starts (1 to :data:`hav_sim.validate.MAX_FIT_STARTS`) and the seed (>= 0) of the
        perturbed ones.
    weights : dict, optional
        ``beta`` (magnitudes, default 1) and ``gamma`` (phases, default 0.3) per response
        name, e.g. ``{"dpmi": 1.0, "dpmi:phase": 0.3}``.
    fixed : tuple of str
        Parameters held at their start values (the thesis fixed insensitive ones).
    max_nfev : int
        Cap on residual evaluations per start.
    characteristic_hz : tuple of float, optional
        Measured characteristic (damped) frequencies, e.g. Table 3.8's; each adds the
        log ratio to the nearest damped frequency of the model to the error.

    Returns
    -------
    FitResult
        The best start's values, cost, errors, and how and where it ended.

    Raises
    ------
    HavSimError
        An unknown variant, ``eta`` outside (0, 1), bad starts, seed or characteristic
        frequencies, a fixed name that is not a parameter, a fit too large for memory,
        no target response the variant uses, or weights naming no target response.
    """
    if variant not in VARIANTS:
        raise HavSimError(f"--variant: {variant!r} is not allowed; choose one of {', '.join(VARIANTS)}")
    if not validate.is_real(eta) or not 0 < eta < 1:
        raise validate.fail("--eta", eta, "a number between 0 and 1, exclusive")
    check_options(starts, seed)
    characteristic_hz = validate.frequencies(
        "--characteristic", characteristic_hz, validate.MAX_CHARACTERISTIC_HZ, validate.MAX_CHARACTERISTIC
    )
    problem, keys, use, lo, hi = _problem(model, targets, start, variant, eta, weights, fixed, characteristic_hz)
    symbols = problem.symbols
    x_start = np.log([problem.base[s] for s in symbols])
    start_outside = _bound_report(symbols, x_start, lo, hi, inside=False)
    best = _best_start(problem, x_start, lo, hi, starts, seed, max_nfev)
    at_bound = _bound_report(symbols, best.x, lo, hi, inside=True)
    _warn_bounds(at_bound, start_outside, eta)
    return _fit_result(problem, best, keys, use, variant, starts, at_bound, start_outside)


def _problem(model, targets, start, variant, eta, weights, fixed, characteristic_hz):
    """The residual of a fit, the responses the targets give (``keys``) and use, and the log bounds."""
    asm = assembly.handle_driven(model, start)
    ann = annotations.parse(mujoco.MjSpec.from_file(str(registry.model_file(model))))
    base = {k: q.value for k, q in params.resolve(start, ann).items()}
    unknown = [s for s in fixed if s not in ann.params]
    if unknown:
        raise HavSimError(
            f"--fixed: {unknown[0]!r} is not a parameter of model {model!r} (allowed: {', '.join(ann.params)})"
        )
    symbols = [s for s in ann.params if s not in fixed]
    validate.fit_memory(targets.frequency_hz.size, len(symbols), asm.model.nv)
    ev = _Evaluator(asm, ann, targets)
    keys = [k for k in targets.magnitude if k in ev.responses(base)]
    use = {k for k in keys if (k == "dpmi" and variant != "transmissibility") or (k != "dpmi" and variant != "dpmi")}
    if not use:
        raise HavSimError(f"targets: none of the responses {sorted(targets.magnitude)} is used by variant {variant!r}")
    weights = _check_weights(weights or {}, keys)
    ev.keys = use
    anthropometric = any(s in ann.params for s in _SEGMENT_MASSES + _HAND_MASSES)
    limits = _mass_limits(eta) if anthropometric else {}
    lo, hi = _bounds(symbols, base, limits, eta)
    problem = _Residual(
        ev, targets, [k for k in keys if k in use], weights, characteristic_hz, limits, eta, base, symbols
    )
    return problem, keys, use, lo, hi


def _fit_result(problem, best, keys, use, variant, starts, at_bound, start_outside) -> FitResult:
    """The :class:`FitResult` of the best start: every target response's rms error, the penalty, usability."""
    values = problem.unpack(best.x)
    ev, targets = problem.ev, problem.targets
    ev.keys = set(keys)
    resp = ev.responses(values)
    rms = {k: float(np.sqrt(np.mean((np.abs(resp[k]) / targets.magnitude[k] - 1.0) ** 2))) for k in keys}
    penalty = float(0.5 * np.sum(_penalty(values, problem.limits, problem.eta) ** 2))
    usable = all(rms[k] <= USABLE_RMS for k in use)
    return FitResult(
        values,
        float(best.cost),
        rms,
        variant,
        starts,
        bool(best.success),
        int(best.status),
        str(best.message),
        int(best.nfev),
        usable,
        penalty,
        at_bound,
        start_outside,
    )


class _Residual:
    """The weighted residual vector of Eqs. 4.22-4.24 as a function of the log-parameters."""

    def __init__(self, ev, targets, keys, weights, characteristic_hz, limits, eta, base, symbols):
        self.ev, self.targets, self.keys, self.weights = ev, targets, keys, weights
        self.characteristic_hz, self.limits, self.eta = characteristic_hz, limits, eta
        self.base, self.symbols = base, symbols
        self._dmck = None
        # modes (characteristic frequencies) have no closed-form derivative here
        self.jac = self.jacobian if ev.analytic and not characteristic_hz else "2-point"

    def unpack(self, x: np.ndarray) -> dict[str, float]:
        v = dict(self.base)
        v.update({s: math.exp(xi) for s, xi in zip(self.symbols, x)})
        return v

    def jacobian(self, x: np.ndarray) -> np.ndarray:
        """The residual's Jacobian in the log-parameters, from the model's own sensitivities.

        d log|H| = Re(dH / H) and d angle(H) = Im(dH / H); with x = log p, dH/dx = p dH/dp.
        One linear solve per frequency replaces a finite-difference evaluation per parameter.
        """
        v = self.unpack(x)
        if self._dmck is None:
            self._dmck = self.ev.sensitivities(v, self.symbols)
        resp, t, w = self.ev.responses(v), self.targets, self.weights
        p = np.array([v[s] for s in self.symbols])
        ders = self.ev.derivatives(self._dmck)
        rows = []
        for k in self.keys:
            rel = ders[k] * p[None] / resp[k][:, None]
            rows.append(math.sqrt(w.get(k, 1.0)) * rel.real)
            if k in t.phase_deg:
                rows.append(math.sqrt(w.get(f"{k}:phase", 0.3)) * rel.imag)
        return np.vstack(rows + [self._penalty_jacobian(v, p)])

    def _penalty_jacobian(self, v: dict[str, float], p: np.ndarray) -> np.ndarray:
        if not self.limits:
            return np.zeros((0, p.size))
        hand = [s for s in _HAND_MASSES if s in v]
        arm = hand + [s for s in ("m_fa", "m_ua") if s in v]
        out = np.zeros((2, p.size))
        for i, (members, key) in enumerate(((hand, "hand"), (arm, "hand_arm"))):
            ratio = sum(v[s] for s in members) / self.limits[key]
            if abs(ratio - 1.0) > self.eta:
                for j, s in enumerate(self.symbols):
                    if s in members:
                        out[i, j] = 100.0 * math.copysign(1.0, ratio - 1.0) * p[j] / self.limits[key]
        return out

    def __call__(self, x: np.ndarray) -> np.ndarray:
        v = self.unpack(x)
        resp, t, w = self.ev.responses(v), self.targets, self.weights
        parts = []
        for k in self.keys:
            parts.append(math.sqrt(w.get(k, 1.0)) * np.log(np.abs(resp[k]) / t.magnitude[k]))
            if k in t.phase_deg:
                dphi = np.angle(resp[k] * np.exp(-1j * np.radians(t.phase_deg[k])))
                parts.append(math.sqrt(w.get(f"{k}:phase", 0.3)) * dphi)
        if self.characteristic_hz:
            damped = np.array([m.damped_hz for m in modal.modes(self.ev.lin) if m.damped_hz])
            for fc in self.characteristic_hz:
                parts.append(np.array([np.min(np.abs(np.log(damped / fc)))]) if damped.size else np.array([1.0]))
        return np.concatenate(parts + [_penalty(v, self.limits, self.eta)])


def _counted(residual, start: int, starts: int, max_nfev: int):
    """The residual, reporting each evaluation as a fraction of a start's budget (:mod:`hav_sim.progress`)."""
    if not progress.active():
        return residual
    calls = [0]

    def counted(x: np.ndarray) -> np.ndarray:
        calls[0] += 1
        progress.report(start + min(calls[0] / max_nfev, 1.0), starts, f"fit, start {start + 1} of {starts}")
        return residual(x)

    return counted


def _best_start(residual, x_start, lo, hi, starts: int, seed: int, max_nfev: int):
    """``least_squares`` from the start and ``starts - 1`` seeded perturbations of it; the best result.

    Progress: ``starts`` in all; a start ends at its whole number, however few of its
    ``max_nfev`` evaluations it took.
    """
    rng = np.random.default_rng(seed)
    x_start = np.clip(x_start, lo + 1e-9, hi - 1e-9)
    best = None
    for i in range(starts):
        x0 = (
            x_start
            if i == 0
            else np.clip(x_start + rng.normal(scale=math.log(1.4), size=x_start.size), lo + 1e-9, hi - 1e-9)
        )
        # tolerances at 1e-8 of the cost and step: well below the noise of any measured
        # target, and reached in a fraction of the evaluations 1e-12 would take
        res = least_squares(
            _counted(residual, i, starts, max_nfev),
            x0,
            jac=residual.jac,
            bounds=(lo, hi),
            method="trf",
            x_scale="jac",
            max_nfev=max_nfev,
            ftol=1e-8,
            xtol=1e-8,
            gtol=1e-8,
            diff_step=1e-6,
        )
        if best is None or res.cost < best.cost:
            best = res
        progress.report(i + 1, starts, f"fit, start {i + 1} of {starts}")
    return best


def write_parameter_file(result: FitResult, model: str, path: Path, targets: Targets, force: bool = False) -> Path:
    """Write the fitted set as a parameter file every other command can use.

    Parameters
    ----------
    result : FitResult
        The fit.
    model : str
        The model it was fitted on.
    path : Path
        The TOML file to write.
    targets : Targets
        The fitted targets (their source is recorded).
    force : bool
        Replace an existing file.

    Returns
    -------
    Path
        ``path``.

    Raises
    ------
    HavSimError
        An existing file without ``force``, or a path that cannot be written.
    """
    outputs.check_target(path, force)
    spec = mujoco.MjSpec.from_file(str(registry.model_file(model)))
    ann = annotations.parse(spec)
    kinds = params.target_quantities(spec, ann)
    unit = {
        "mass": "kg",
        "damping": "N*s/m",
        "rotational damping": "N*m*s/rad",
        "stiffness": "N/m",
        "rotational stiffness": "N*m/rad",
    }
    name = spec.modelname or model
    lines = [
        "# Parameters identified by hav-sim fit (Eqs. 4.22-4.24)",
        "[source]",
        f'document = "hav-sim fit of {Path(targets.source).name}"',
        f'column = "variant {result.variant}, {result.starts} starts, cost {result.cost:.6g}"',
        "",
        "[selection]",
        f'model = "{name}"',
        f'basis = "{result.variant}"',
        "",
        "[parameters]",
    ]
    for s, v in result.values.items():
        lines.append(f'{s} = "{v:.10g} {unit[kinds[ann.params[s][0]]]}"')
    outputs.write_text(path, "\n".join(lines) + "\n", force)
    return path


def _with_values(model: str, start: params.ParameterSet, values: dict[str, float], targets: Targets) -> _Evaluator:
    ann = annotations.parse(mujoco.MjSpec.from_file(str(registry.model_file(model))))
    ev = _Evaluator(assembly.handle_driven(model, start), ann, targets)
    ev.set(values)
    return ev


def fitted_responses(
    model: str, start: params.ParameterSet, values: dict[str, float], targets: Targets
) -> dict[str, np.ndarray]:
    """The model's DPMI and transmissibilities at the targets' frequencies for given values.

    Parameters
    ----------
    model : str
        A hand-arm model of the registry.
    start : hav_sim.model.params.ParameterSet
        The parameter set the model is assembled with.
    values : dict
        Symbol -> value (SI) written into the compiled model.
    targets : Targets
        Their frequencies are used.

    Returns
    -------
    dict of str to ndarray
        Response -> complex response at each frequency.
    """
    return _with_values(model, start, values, targets).responses(values)


def fitted_modes(model: str, start: params.ParameterSet, values: dict[str, float]) -> list:
    """Modes of the model with fitted values (handle clamped), for the report.

    Parameters
    ----------
    model : str
        A hand-arm model of the registry.
    start : hav_sim.model.params.ParameterSet
        The parameter set the model is assembled with.
    values : dict
        Symbol -> value (SI) written into the compiled model.

    Returns
    -------
    list of hav_sim.model.modal.Mode
        The modes of the linearized model.
    """
    asm = _with_values(model, start, values, Targets(np.array([1.0]), {})).asm
    return modal.modes(linear.linearize(asm.model, asm.driven))
