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

import csv
import dataclasses
import io
import math
import warnings
from dataclasses import dataclass, field
from pathlib import Path

import mujoco
import numpy as np
from scipy.optimize import least_squares

from hav_sim import validate
from hav_sim.frequency import biodynamics
from hav_sim.io import outputs
from hav_sim.model import annotations, assembly, linear, modal, params, registry
from hav_sim.errors import HavSimError, HavSimWarning

VARIANTS = ("combined", "dpmi", "transmissibility")


@dataclass
class Targets:
    """Target responses at N frequencies: magnitude and optional phase (deg) per response."""

    frequency_hz: np.ndarray
    magnitude: dict[str, np.ndarray]
    phase_deg: dict[str, np.ndarray] = field(default_factory=dict)
    source: str = ""


def _check(t: Targets, where: str) -> Targets:
    f = t.frequency_hz
    if f.size > validate.MAX_TARGET_ROWS:
        raise validate.fail(f"{where}: frequencies", f"{f.size} rows", f"at most {validate.MAX_TARGET_ROWS}")
    if f.size < 3 or not np.all(np.isfinite(f)) or np.any(np.diff(f) <= 0) or f[0] <= 0:
        raise HavSimError(f"{where}: frequencies must be positive, finite and strictly increasing")
    for kind, table in (("magnitude", t.magnitude), ("phase", t.phase_deg)):
        for k, v in table.items():
            if v.shape != f.shape or not np.all(np.isfinite(v)):
                raise HavSimError(f"{where}: {k} {kind} has NaN, infinite or missing values")
    for k, v in t.magnitude.items():
        if np.any(v <= 0):
            # the fit compares log magnitudes: zero or negative would be log of nothing
            raise HavSimError(f"{where}: {k}_magnitude has a value {float(v[v <= 0][0]):g} (allowed: magnitudes > 0)")
    if "dpmi" not in t.magnitude and not any(k != "dpmi" for k in t.magnitude):
        raise HavSimError(f"{where}: no target responses (columns like dpmi_magnitude, wrist_z_magnitude)")
    return t


MAX_TARGET_BYTES = 64 * 2**20


def _check_columns(header: list[str], where: str) -> None:
    """Each column once, and every phase column with its magnitude (neither is dropped silently)."""
    twice = sorted({h for h in header if header.count(h) > 1})
    if twice:
        raise HavSimError(f"{where}: column {twice[0]!r} appears {header.count(twice[0])} times (allowed: once)")
    for h in header:
        if h.endswith("_phase_deg") and h[: -len("_phase_deg")] + "_magnitude" not in header:
            raise HavSimError(
                f"{where}: column {h!r} has no {h[: -len('_phase_deg')]}_magnitude column "
                "(allowed: a phase only with its magnitude)"
            )


def _check_weights(weights: dict[str, float], keys: list[str]) -> dict[str, float]:
    """Weights name a target response (or its phase, ``KEY:phase``) and are finite, >= 0."""
    allowed = [*keys, *(f"{k}:phase" for k in keys)]
    for key, w in weights.items():
        if key not in allowed:
            raise HavSimError(f"--weights: {key!r} is not a response of the targets (allowed: {', '.join(allowed)})")
        validate.nonnegative(f"--weights: {key}", w)
    return weights


def read_targets(path: str | Path) -> Targets:
    """Read targets from CSV (the ``hav-sim frf --csv`` layout) or UFF58 (pyuff).

    CSV: a ``frequency_hz`` column and ``<response>_magnitude`` columns, optionally
    ``<response>_phase_deg``; responses are ``dpmi`` and transmissibilities such as
    ``wrist_z``. UFF: type-58 function records whose ``id1`` names the response; the
    complex data gives magnitude and phase.

    Raises
    ------
    HavSimError
        On a missing file, missing columns, NaN values, non-increasing frequencies or a
        UFF file without type-58 records.
    """
    path = Path(path)
    if not path.is_file():
        raise HavSimError(f"targets: {path} does not exist")
    if path.suffix.lower() == ".csv":
        text = validate.read_text(path, "targets", MAX_TARGET_BYTES)
        # count before parsing: 64 MiB of short rows would be millions of Python floats
        lines = text.count("\n")
        if lines > validate.MAX_TARGET_ROWS + 1:
            raise validate.fail(f"targets {path.name}", f"{lines} lines", f"at most {validate.MAX_TARGET_ROWS} rows")
        rows = list(csv.reader(io.StringIO(text, newline="")))
        if len(rows) < 2 or "frequency_hz" not in rows[0]:
            raise HavSimError(f"targets {path.name}: missing column frequency_hz (and <response>_magnitude columns)")
        header = rows[0]
        _check_columns(header, f"targets {path.name}")
        try:
            data = np.array([[float(x) for x in r] for r in rows[1:] if r], dtype=float)
        except ValueError:
            raise HavSimError(f"targets {path.name}: non-numeric value in the table") from None
        if data.shape[1] != len(header):
            raise HavSimError(f"targets {path.name}: rows and header have different numbers of columns")
        col = {h: data[:, i] for i, h in enumerate(header)}
        mags = {h[: -len("_magnitude")]: v for h, v in col.items() if h.endswith("_magnitude")}
        phases = {h[: -len("_phase_deg")]: v for h, v in col.items() if h.endswith("_phase_deg")}
        keep = {k: v for k, v in mags.items() if k == "dpmi" or k.endswith(("_z", "_y"))}
        return _check(
            Targets(col["frequency_hz"], keep, {k: v for k, v in phases.items() if k in keep}, str(path)),
            f"targets {path.name}",
        )
    if path.suffix.lower() in (".uff", ".unv"):
        import pyuff

        try:
            sets = pyuff.UFF(str(path)).read_sets()
        except Exception as exc:  # pyuff raises many types on a bad file
            raise HavSimError(f"targets {path.name}: cannot read UFF ({type(exc).__name__})") from None
        sets = [sets] if isinstance(sets, dict) else sets
        frf = [s for s in sets if s.get("type") == 58]
        if not frf:
            raise HavSimError(
                f"targets {path.name}: no type-58 (function) records; found types "
                f"{sorted({s.get('type') for s in sets})}"
            )
        f = np.asarray(frf[0]["x"], dtype=float)
        mags, phases = {}, {}
        for s in frf:
            if np.asarray(s["x"]).shape != f.shape or not np.allclose(s["x"], f):
                raise HavSimError(f"targets {path.name}: records have different frequency axes")
            name = str(s.get("id1", "")).strip()
            z = np.asarray(s["data"], dtype=complex)
            mags[name], phases[name] = np.abs(z), np.degrees(np.angle(z))
        return _check(Targets(f, mags, phases, str(path)), f"targets {path.name}")
    raise HavSimError(f"targets: unknown file type {path.suffix!r}; allowed: .csv, .uff, .unv")


class _Evaluator:
    """Writes parameter values into one compiled model, in place, and returns its responses.

    The model is compiled once. Each trial writes the values into its fields (masses with
    their inertias, tendon stiffness and damping), lets MuJoCo recompute its derived
    constants and reads M, C and K back with ``mjd_inverseFD``, so the MJCF and the
    parameter files stay the only source of the physics. What the parameters cannot
    change (fixed geometry: the output sites' Jacobians) is read once.
    """

    def __init__(
        self, asm: assembly.Assembly, ann: annotations.Annotations, targets: Targets, keys: set[str] | None = None
    ):
        m = linear.derivative_copy(asm.model)
        self.asm, self.targets, self.keys = dataclasses.replace(asm, model=m), targets, keys
        self._data = mujoco.MjData(m)
        # field -> (indices into it, the symbol written there)
        self._writes: dict[str, tuple[list[int], list[str]]] = {
            "body": ([], []),
            "stiffness": ([], []),
            "damping": ([], []),
        }
        for s in ann.params:
            for t in ann.params[s]:
                obj = mujoco.mjtObj.mjOBJ_BODY if t.kind == "body" else mujoco.mjtObj.mjOBJ_TENDON
                idx, syms = self._writes["body" if t.kind == "body" else t.attribute]
                idx.append(mujoco.mj_name2id(m, obj, t.name)), syms.append(s)
        bodies = self._writes["body"][0]
        self._shape = m.body_inertia[bodies] / m.body_mass[bodies, None]
        lin = linear.linearize(m, asm.driven)
        self._layout = (lin.dof_names, lin.driven, lin.free)
        axes = asm.annotations.axes
        self._rows = {
            name: linear.site_jacobian(m, site, axes[axis])
            for name, (site, axis) in asm.annotations.outputs.items()
            if axis in axes
        }
        self.lin = lin
        self._reaction_is_dpmi = self._reaction_matches()

    def _reaction_matches(self) -> bool:
        # The drive's reaction equals the contacts' force (one solve instead of a sum over
        # tendons) when the handle itself carries no mass; check it on this model.
        if not self.asm.annotations.contacts:
            return False
        f = self.targets.frequency_hz
        r = biodynamics.Response(f, linear.base_motion_response(self.lin, f), self.lin)
        v = 1j * r.omega * biodynamics.grip_motion(self.asm, r)
        return bool(np.allclose(linear.driven_force(self.lin, f, r.q) / v, biodynamics.dpmi(self.asm, r), rtol=1e-9))

    def set(self, values: dict[str, float]) -> None:
        m = self.asm.model
        (bodies, masses), (ks, k_syms), (cs, c_syms) = self._writes.values()
        mass = np.array([values[s] for s in masses])
        m.body_mass[bodies] = mass
        m.body_inertia[bodies] = self._shape * mass[:, None]  # fixed geometry: inertia scales with mass
        m.tendon_stiffness[ks] = [values[s] for s in k_syms]
        m.tendon_damping[cs] = [values[s] for s in c_syms]
        # MuJoCo caches mass-dependent constants (e.g. the diagonal inertia of simple
        # bodies); recompute them, or a mass written here would not reach M.
        mujoco.mj_setConst(m, self._data)
        self.lin = linear.LinearModel(*linear.matrices_in_place(m, self._data), *self._layout)

    def responses(self, values: dict[str, float]) -> dict[str, np.ndarray]:
        """DPMI and transmissibilities (those in ``keys``, or all) for ``values``."""
        self.set(values)
        f = self.targets.frequency_hz
        r = biodynamics.Response(f, linear.base_motion_response(self.lin, f), self.lin)
        self.last = r
        want = self.keys
        out = {}
        g = biodynamics.grip_motion(self.asm, r)
        if self.asm.annotations.contacts and (want is None or "dpmi" in want):
            out["dpmi"] = (
                linear.driven_force(self.lin, f, r.q) / (1j * r.omega * g)
                if self._reaction_is_dpmi
                else biodynamics.dpmi(self.asm, r)
            )
        out.update({k: (r.q @ row) / g for k, row in self._rows.items() if want is None or k in want})
        return out

    @property
    def analytic(self) -> bool:
        """Whether :meth:`derivatives` applies: the handle is the driven coordinate (its
        motion is the unit reference) and the drive's reaction is the DPMI."""
        return self._reaction_is_dpmi and self.asm.driven == self.asm.annotations.grip_joint

    def sensitivities(self, values: dict[str, float], symbols: list[str]) -> np.ndarray:
        """dM, dC, dK per unit of each symbol, shape (3, n_symbols, nv, nv).

        Masses (with their inertias), stiffnesses and dampings enter M, C and K linearly, so
        a difference over any step is exact; the compiled model computes it.
        """
        self.set(values)
        ref = np.stack([self.lin.M, self.lin.C, self.lin.K])
        out = np.empty((3, len(symbols)) + ref.shape[1:])
        for j, s in enumerate(symbols):
            self.set(dict(values, **{s: 2.0 * values[s]}))
            out[:, j] = (np.stack([self.lin.M, self.lin.C, self.lin.K]) - ref) / values[s]
        self.set(values)
        return out

    def derivatives(self, dmck: np.ndarray) -> dict[str, np.ndarray]:
        """d(response)/d(parameter) at the last :meth:`responses` call, shape (n_freq, n_symbols).

        From D(w) q = 0 on the free rows with the handle's q fixed at 1:
        dq_f = -D_ff^-1 (dD q)_f, and the outputs are linear in q.
        """
        r, lin = self.last, self.lin
        w = r.omega[:, None, None, None]
        dD = dmck[2][None] - w**2 * dmck[0][None] + 1j * w * dmck[1][None]  # (nf, P, nv, nv)
        dDq = np.einsum("kpij,kj->kip", dD, r.q)  # (nf, nv, P)
        f, b = lin.free, lin.driven
        D = lin.K[None] - r.omega[:, None, None] ** 2 * lin.M[None] + 1j * r.omega[:, None, None] * lin.C[None]
        dq = np.zeros_like(dDq)
        dq[:, f] = np.linalg.solve(D[:, f][:, :, f], -dDq[:, f])
        out = {}
        if "dpmi" in (self.keys or ("dpmi",)) and self.asm.annotations.contacts:
            dF = dDq[:, b] + np.einsum("kj,kjp->kp", D[:, b], dq)
            out["dpmi"] = dF / (1j * r.omega[:, None])
        for k, row in self._rows.items():
            if self.keys is None or k in self.keys:
                out[k] = np.einsum("j,kjp->kp", row, dq)
        return out


@dataclass
class FitResult:
    """The best of the starts: values, cost, errors and how the optimizer ended.

    Attributes
    ----------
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
    """``starts`` in 1..:data:`validate.MAX_FIT_STARTS` and ``seed`` >= 0, before anything runs."""
    validate.count("--starts", starts, 1, validate.MAX_FIT_STARTS)
    validate.count("--seed", seed, 0)


def characteristic_option(text: str | None) -> tuple[float, ...]:
    """``--characteristic HZ,...``: distinct positive frequencies (see :func:`validate.frequencies`)."""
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
    """
    if variant not in VARIANTS:
        raise HavSimError(f"--variant: {variant!r} is not allowed; choose one of {', '.join(VARIANTS)}")
    if not validate.is_real(eta) or not 0 < eta < 1:
        raise validate.fail("--eta", eta, "a number between 0 and 1, exclusive")
    check_options(starts, seed)
    characteristic_hz = validate.frequencies(
        "--characteristic", characteristic_hz, validate.MAX_CHARACTERISTIC_HZ, validate.MAX_CHARACTERISTIC
    )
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
    x_start = np.log([base[s] for s in symbols])
    start_outside = _bound_report(symbols, x_start, lo, hi, inside=False)
    best = _best_start(problem, x_start, lo, hi, starts, seed, max_nfev)
    at_bound = _bound_report(symbols, best.x, lo, hi, inside=True)
    _warn_bounds(at_bound, start_outside, eta)
    values = problem.unpack(best.x)
    ev.keys = set(keys)
    resp = ev.responses(values)
    rms = {k: float(np.sqrt(np.mean((np.abs(resp[k]) / targets.magnitude[k] - 1.0) ** 2))) for k in keys}
    penalty = float(0.5 * np.sum(_penalty(values, limits, eta) ** 2))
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


def _best_start(residual, x_start, lo, hi, starts: int, seed: int, max_nfev: int):
    """``least_squares`` from the start and ``starts - 1`` seeded perturbations of it; the best result."""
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
            residual,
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
    return best


def write_parameter_file(result: FitResult, model: str, path: Path, targets: Targets, force: bool = False) -> Path:
    """Write the fitted set as a parameter file every other command can use."""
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
    """The model's DPMI and transmissibilities at the targets' frequencies for given values."""
    return _with_values(model, start, values, targets).responses(values)


def fitted_modes(model: str, start: params.ParameterSet, values: dict[str, float]) -> list:
    """Modes of the model with fitted values (handle clamped), for the report."""
    asm = _with_values(model, start, values, Targets(np.array([1.0]), {})).asm
    return modal.modes(linear.linearize(asm.model, asm.driven))
