"""Model identification from measured biodynamic responses (Adewusi 2009, Sec. 4.4).

Minimizes the composite error of Eq. 4.22a/b between target and model DPMI and
transmissibility (magnitude and, where given, phase) over the model's parameters:

* variants: ``dpmi`` (alpha_1 = 0), ``transmissibility`` (alpha_2 = 0), ``combined``;
* magnitudes are compared as log ratios (relative errors, so a transmissibility of 0.01
  counts as much as one of 1) and phases in radians, so the weights (beta, gamma) are
  dimensionless;
* positivity (Eq. 4.23) by fitting the logarithms of the parameters; the anthropometric
  mass limits (Eq. 4.24) with ``eta`` about Table 4.1, as bounds for the segment masses
  and as penalties for the hand and hand-arm mass sums;
* multiple starts (seeded, log-normal +-40 %), ``scipy.optimize.least_squares`` (trust
  region reflective) from each, the best kept.

The model is evaluated as compiled: each trial writes the parameters into the MjModel
(masses with their inertias, tendon stiffness and damping) and the responses come from
its linearization, as everywhere else.
"""

from __future__ import annotations

import csv
import io
import math
from dataclasses import dataclass, field
from pathlib import Path

import mujoco
import numpy as np
from scipy.optimize import least_squares

from hav_sim import assembly, biodynamics, conventions, linear, modal, models, outputs, params, validate
from hav_sim.errors import HavSimError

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
    if f.size < 3 or not np.all(np.isfinite(f)) or np.any(np.diff(f) <= 0) or f[0] <= 0:
        raise HavSimError(f"{where}: frequencies must be positive, finite and strictly increasing")
    for kind, table in (("magnitude", t.magnitude), ("phase", t.phase_deg)):
        for k, v in table.items():
            if v.shape != f.shape or not np.all(np.isfinite(v)):
                raise HavSimError(f"{where}: {k} {kind} has NaN, infinite or missing values")
    for k, v in t.magnitude.items():
        if np.any(v <= 0):
            # the fit compares log magnitudes: zero or negative would be log of nothing
            raise HavSimError(f"{where}: {k}_magnitude has a value {float(v[v <= 0][0]):g} "
                              "(allowed: magnitudes > 0)")
    if "dpmi" not in t.magnitude and not any(k != "dpmi" for k in t.magnitude):
        raise HavSimError(f"{where}: no target responses (columns like dpmi_magnitude, wrist_z_magnitude)")
    return t


MAX_TARGET_BYTES = 64 * 2**20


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
        rows = list(csv.reader(io.StringIO(validate.read_text(path, "targets", MAX_TARGET_BYTES), newline="")))
        if len(rows) < 2 or "frequency_hz" not in rows[0]:
            raise HavSimError(f"targets {path.name}: missing column frequency_hz (and <response>_magnitude columns)")
        header = rows[0]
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
        return _check(Targets(col["frequency_hz"], keep, {k: v for k, v in phases.items() if k in keep}, str(path)),
                      f"targets {path.name}")
    if path.suffix.lower() in (".uff", ".unv"):
        import pyuff

        try:
            sets = pyuff.UFF(str(path)).read_sets()
        except Exception as exc:  # pyuff raises many types on a bad file
            raise HavSimError(f"targets {path.name}: cannot read UFF ({type(exc).__name__})") from None
        sets = [sets] if isinstance(sets, dict) else sets
        frf = [s for s in sets if s.get("type") == 58]
        if not frf:
            raise HavSimError(f"targets {path.name}: no type-58 (function) records; found types "
                              f"{sorted({s.get('type') for s in sets})}")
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
    """Writes parameter vectors into a compiled assembly and returns its responses."""

    def __init__(self, asm: assembly.Assembly, ann: conventions.Annotations, targets: Targets):
        self.asm, self.targets = asm, targets
        m = asm.model
        self._data = mujoco.MjData(m)
        self.writes = []
        for s in ann.params:
            for t in ann.params[s]:
                obj = mujoco.mjtObj.mjOBJ_BODY if t.kind == "body" else mujoco.mjtObj.mjOBJ_TENDON
                i = mujoco.mj_name2id(m, obj, t.name)
                shape = (m.body_inertia[i] / m.body_mass[i]).copy() if t.kind == "body" else None
                self.writes.append((len(self.writes), s, t.kind, t.attribute, i, shape))

    def set(self, values: dict[str, float]) -> None:
        m = self.asm.model
        for _, s, kind, attr, i, shape in self.writes:
            v = values[s]
            if kind == "body":
                m.body_mass[i] = v
                m.body_inertia[i] = shape * v  # fixed geometry: inertia scales with mass
            elif attr == "stiffness":
                m.tendon_stiffness[i] = v
            else:
                m.tendon_damping[i] = v
        # MuJoCo caches mass-dependent constants (e.g. the diagonal inertia of simple
        # bodies); recompute them, or a mass written here would not reach M.
        mujoco.mj_setConst(m, self._data)

    def responses(self, values: dict[str, float]) -> dict[str, np.ndarray]:
        self.set(values)
        r = biodynamics.respond(self.asm, self.targets.frequency_hz)
        out = {"dpmi": biodynamics.dpmi(self.asm, r)} if self.asm.annotations.contacts else {}
        out.update(biodynamics.transmissibility(self.asm, r))
        return out


@dataclass
class FitResult:
    values: dict[str, float]
    cost: float
    rms_error: dict[str, float]
    variant: str
    starts: int
    success: bool


def _mass_limits(eta: float) -> dict[str, tuple[float, float]]:
    a = params.load(models.anthropometry_file()).si()
    return {"m_fa": a["M_fa"], "m_ua": a["M_ua"], "m_b": a["M_b"], "hand": a["M_h"], "hand_arm": a["M_ha"]}


def fit(model: str, targets: Targets, start: params.ParameterSet, variant: str = "combined",
        eta: float = 0.2, starts: int = 3, seed: int = 0, weights: dict[str, float] | None = None,
        fixed: tuple[str, ...] = (), max_nfev: int = 600,
        characteristic_hz: tuple[float, ...] = ()) -> FitResult:
    """Identify a model's parameters from targets (see module docstring).

    Parameters
    ----------
    weights : dict, optional
        ``beta`` (magnitudes, default 1) and ``gamma`` (phases, default 0.3) per response
        name, e.g. ``{"dpmi": 1.0, "dpmi:phase": 0.3}``.
    fixed : tuple of str
        Parameters held at their start values (the thesis fixed insensitive ones).
    characteristic_hz : tuple of float, optional
        Measured characteristic (damped) frequencies, e.g. Table 3.8's; each adds the
        log ratio to the nearest damped frequency of the model to the error.
    """
    if variant not in VARIANTS:
        raise HavSimError(f"--variant: {variant!r} is not allowed; choose one of {', '.join(VARIANTS)}")
    if not 0 < eta < 1:
        raise HavSimError(f"--eta: must lie between 0 and 1, got {eta:g}")
    asm = assembly.handle_driven(model, start)
    ann = conventions.parse(mujoco.MjSpec.from_file(str(models.model_file(model))))
    values0 = params.resolve(start, ann)
    unknown = [s for s in fixed if s not in ann.params]
    if unknown:
        raise HavSimError(f"--fixed: {unknown[0]!r} is not a parameter of model {model!r} "
                          f"(allowed: {', '.join(ann.params)})")
    symbols = [s for s in ann.params if s not in fixed]
    ev = _Evaluator(asm, ann, targets)
    model_keys = set(ev.responses({k: q.value for k, q in values0.items()}))
    keys = [k for k in targets.magnitude if k in model_keys]
    use = {k for k in keys if (k == "dpmi" and variant != "transmissibility")
           or (k != "dpmi" and variant != "dpmi")}
    if not use:
        raise HavSimError(f"targets: none of the responses {sorted(targets.magnitude)} is used by variant {variant!r}")
    weights = _check_weights(weights or {}, keys)
    limits = _mass_limits(eta)
    base = {k: q.value for k, q in values0.items()}

    lo, hi = [], []
    for s in symbols:
        if s in ("m_fa", "m_ua", "m_b"):
            lo.append(math.log((1 - eta) * limits[s])), hi.append(math.log((1 + eta) * limits[s]))
        else:
            lo.append(math.log(base[s] / 1e3)), hi.append(math.log(base[s] * 1e3))
    lo, hi = np.array(lo), np.array(hi)

    def unpack(x):
        v = dict(base)
        v.update({s: math.exp(xi) for s, xi in zip(symbols, x)})
        return v

    def residual(x):
        v = unpack(x)
        resp = ev.responses(v)
        parts = []
        for k in keys:
            if k not in use:
                continue
            parts.append(math.sqrt(weights.get(k, 1.0)) * np.log(np.abs(resp[k]) / targets.magnitude[k]))
            if k in targets.phase_deg:
                dphi = np.angle(resp[k] * np.exp(-1j * np.radians(targets.phase_deg[k])))
                parts.append(math.sqrt(weights.get(f"{k}:phase", 0.3)) * dphi)
        if characteristic_hz:
            lin = linear.linearize(asm.model, asm.driven)
            damped = np.array([m.damped_hz for m in modal.modes(lin) if m.damped_hz])
            for fc in characteristic_hz:
                parts.append(np.array([np.min(np.abs(np.log(damped / fc)))]) if damped.size else np.array([1.0]))
        hand = sum(v[s] for s in ("m_f", "m_tf", "m_p", "m_tp") if s in v)
        arm = hand + sum(v[s] for s in ("m_fa", "m_ua") if s in v)
        pen = []
        for total, key in ((hand, "hand"), (arm, "hand_arm")):
            excess = max(0.0, abs(total / limits[key] - 1.0) - eta)
            pen.append(100.0 * excess)
        return np.concatenate(parts + [np.array(pen)])

    rng = np.random.default_rng(seed)
    x_start = np.clip(np.log([base[s] for s in symbols]), lo + 1e-9, hi - 1e-9)
    best = None
    for i in range(starts):
        x0 = x_start if i == 0 else np.clip(x_start + rng.normal(scale=math.log(1.4), size=x_start.size),
                                            lo + 1e-9, hi - 1e-9)
        res = least_squares(residual, x0, bounds=(lo, hi), method="trf", x_scale="jac", max_nfev=max_nfev,
                            ftol=1e-12, xtol=1e-12, gtol=1e-12, diff_step=1e-6)
        if best is None or res.cost < best.cost:
            best = res
    values = unpack(best.x)
    resp = ev.responses(values)
    rms = {k: float(np.sqrt(np.mean((np.abs(resp[k]) / targets.magnitude[k] - 1.0) ** 2))) for k in keys}
    return FitResult(values, float(best.cost), rms, variant, starts, bool(best.success))


def write_parameter_file(result: FitResult, model: str, path: Path, targets: Targets, force: bool = False) -> Path:
    """Write the fitted set as a parameter file every other command can use."""
    outputs.check_target(path, force)
    spec = mujoco.MjSpec.from_file(str(models.model_file(model)))
    ann = conventions.parse(spec)
    kinds = params.target_quantities(spec, ann)
    unit = {"mass": "kg", "damping": "N*s/m", "rotational damping": "N*m*s/rad",
            "stiffness": "N/m", "rotational stiffness": "N*m/rad"}
    name = spec.modelname or model
    lines = ["# Parameters identified by hav-sim fit (Eqs. 4.22-4.24)", "[source]",
             f'document = "hav-sim fit of {Path(targets.source).name}"',
             f'column = "variant {result.variant}, {result.starts} starts, cost {result.cost:.6g}"', "",
             "[selection]", f'model = "{name}"', f'basis = "{result.variant}"', "", "[parameters]"]
    for s, v in result.values.items():
        lines.append(f'{s} = "{v:.10g} {unit[kinds[ann.params[s][0]]]}"')
    outputs.write_text(path, "\n".join(lines) + "\n", force)
    return path


def _with_values(model: str, start: params.ParameterSet, values: dict[str, float], targets: Targets) -> _Evaluator:
    ann = conventions.parse(mujoco.MjSpec.from_file(str(models.model_file(model))))
    ev = _Evaluator(assembly.handle_driven(model, start), ann, targets)
    ev.set(values)
    return ev


def fitted_responses(model: str, start: params.ParameterSet, values: dict[str, float],
                     targets: Targets) -> dict[str, np.ndarray]:
    """The model's DPMI and transmissibilities at the targets' frequencies for given values."""
    return _with_values(model, start, values, targets).responses(values)


def fitted_modes(model: str, start: params.ParameterSet, values: dict[str, float]) -> list:
    """Modes of the model with fitted values (handle clamped), for the report."""
    asm = _with_values(model, start, values, Targets(np.array([1.0]), {})).asm
    return modal.modes(linear.linearize(asm.model, asm.driven))
