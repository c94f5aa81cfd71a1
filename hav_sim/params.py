"""Parameter files: the numbers that turn an MJCF topology into a published model.

A parameter file is TOML (see README, "Parameter files")::

    [source]                      # where the numbers come from
    table = "Table 4.4"
    column = "DPMI & transmissibility, after sensitivity analysis"
    [selection]                   # how `--fit/--grip/--push` find it
    model = "bent_arm"
    basis = "combined"            # dpmi | transmissibility | combined
    grip_n = 30.0
    push_n = 50.0
    default = true
    inherits = "other.toml"       # optional: take unlisted parameters from there
    [parameters]
    m_f = "0.11 kg"
    k_1 = "94714 N/m"

Every value carries its unit; values are converted to SI here and nowhere else.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import mujoco

from hav_sim import handle, validate
from hav_sim.conventions import Annotations, Target
from hav_sim.errors import HavSimError
from hav_sim.files import read_toml

#: Accepted unit strings: unit -> (quantity, factor to SI).
UNITS: dict[str, tuple[str, float]] = {
    "kg": ("mass", 1.0),
    "g": ("mass", 1e-3),
    "N*s/m": ("damping", 1.0),
    "Ns/m": ("damping", 1.0),
    "N*m*s/rad": ("rotational damping", 1.0),
    "Nms/rad": ("rotational damping", 1.0),
    "N/m": ("stiffness", 1.0),
    "kN/m": ("stiffness", 1e3),
    "N*m/rad": ("rotational stiffness", 1.0),
    "Nm/rad": ("rotational stiffness", 1.0),
    "m": ("length", 1.0),
    "cm": ("length", 1e-2),
    "mm": ("length", 1e-3),
    "Hz": ("frequency", 1.0),
    "Pa": ("pressure", 1.0),
    "kPa": ("pressure", 1e3),
    "bar": ("pressure", 1e5),
    "m^2": ("area", 1.0),
    "cm^2": ("area", 1e-4),
    "mm^2": ("area", 1e-6),
    "1": ("dimensionless", 1.0),
}

BASES = ("dpmi", "transmissibility", "combined")
STAGES = ("before_sensitivity", "after_sensitivity")
_SELECTION_KEYS = {"model", "basis", "stage", "grip_n", "push_n", "default", "inherits"}
# Fixture files may give the handle's natural frequency and damping ratio in place of
# the link stiffness and damping; they are converted with the corrected Eq. 2.7.
_LINK_FROM_MODE = (("f_n", "zeta"), ("k_h", "c_h"))


@dataclass(frozen=True)
class Quantity:
    """A parameter value in SI, with the quantity its unit denotes."""

    value: float
    quantity: str
    text: str


@dataclass
class ParameterSet:
    """A parsed parameter file (after inheritance)."""

    path: Path
    model: str
    basis: str | None = None
    stage: str | None = None
    grip_n: float | None = None
    push_n: float | None = None
    default: bool = False
    source: dict = field(default_factory=dict)
    values: dict[str, Quantity] = field(default_factory=dict)

    @property
    def label(self) -> str:
        """Short description: file name, table and column."""
        src = self.source
        parts = [self.path.name]
        if src.get("table"):
            parts.append(f"{src['table']}: {src.get('column', '')}".rstrip(": "))
        return " — ".join(parts)

    def si(self) -> dict[str, float]:
        """Values in SI units, keyed by symbol."""
        return {k: q.value for k, q in self.values.items()}


def parse_quantity(where: str, text: object) -> Quantity:
    """Parse ``"<number> <unit>"`` into SI.

    Raises
    ------
    HavSimError
        If the value is not a string with a number and one of :data:`UNITS`.
    """
    allowed = ", ".join(UNITS)
    if not isinstance(text, str):
        raise HavSimError(f"{where}: expected a string '<number> <unit>' (units: {allowed}), got {text!r}")
    words = text.split()
    if len(words) != 2:
        raise HavSimError(f"{where}: expected '<number> <unit>' (units: {allowed}), got {text!r}")
    try:
        number = float(words[0])
    except ValueError:
        raise HavSimError(f"{where}: {words[0]!r} is not a number") from None
    if not math.isfinite(number):
        raise HavSimError(f"{where}: value must be finite, got {text!r}")
    if words[1] not in UNITS:
        raise HavSimError(f"{where}: unknown unit {words[1]!r}; allowed: {allowed}")
    quantity, factor = UNITS[words[1]]
    return Quantity(number * factor, quantity, text)


def _check_selection_words(path: Path, sel: dict, doc: dict) -> None:
    """The non-numeric selection keys and [source]: TOML types, not Python truthiness."""
    if "default" in sel and not isinstance(sel["default"], bool):
        raise validate.fail(f"{path.name}: selection.default", sel["default"], "true or false (a TOML boolean)")
    if "stage" in sel and sel["stage"] not in STAGES:
        raise validate.fail(f"{path.name}: selection.stage", sel["stage"], ", ".join(STAGES))
    if "inherits" in sel and not isinstance(sel["inherits"], str):
        raise validate.fail(f"{path.name}: selection.inherits", sel["inherits"], "a parameter file name")
    if not isinstance(doc.get("source", {}), dict):
        raise validate.fail(f"{path.name}: source", doc["source"], 'a table, e.g. [source] table = "Table 4.4"')


def load(path: str | Path, _chain: tuple[Path, ...] = ()) -> ParameterSet:
    """Read a parameter file, following ``inherits``.

    Raises
    ------
    HavSimError
        On unreadable TOML, unknown keys, bad values or an inheritance loop.
    """
    path = Path(path).resolve()
    if path in _chain:
        raise HavSimError(f"{path.name}: selection.inherits forms a loop")
    doc, _ = read_toml(path, "parameter file")
    unknown = set(doc) - {"source", "selection", "parameters"}
    if unknown:
        raise HavSimError(f"{path.name}: unknown section(s) {sorted(unknown)}; allowed: source, selection, parameters")
    sel = doc.get("selection", {})
    bad = set(sel) - _SELECTION_KEYS
    if bad:
        raise HavSimError(f"{path.name}: unknown selection key(s) {sorted(bad)}; allowed: {sorted(_SELECTION_KEYS)}")
    if "model" not in sel or not isinstance(sel["model"], str):
        raise HavSimError(f"{path.name}: selection.model is missing; it names the model the file is for")
    if sel.get("basis") is not None and sel["basis"] not in BASES:
        raise HavSimError(f"{path.name}: selection.basis must be one of {', '.join(BASES)}")
    for key in ("grip_n", "push_n"):
        if key in sel:
            validate.nonnegative(f"{path.name}: selection.{key}", sel[key], "N")
    _check_selection_words(path, sel, doc)
    raw = doc.get("parameters", {})
    if not isinstance(raw, dict):
        raise HavSimError(f"{path.name}: [parameters] must be a table")

    values: dict[str, Quantity] = {}
    if "inherits" in sel:
        base = load(path.parent / str(sel["inherits"]), _chain + (path,))
        if base.model != sel["model"]:
            raise HavSimError(f"{path.name}: selection.inherits names a file for model {base.model!r}")
        values.update(base.values)
    for symbol, text in raw.items():
        values[symbol] = parse_quantity(f"{path.name}: parameters.{symbol}", text)

    return ParameterSet(
        path=path,
        model=sel["model"],
        basis=sel.get("basis"),
        stage=sel.get("stage"),
        grip_n=float(sel["grip_n"]) if "grip_n" in sel else None,
        push_n=float(sel["push_n"]) if "push_n" in sel else None,
        default=bool(sel.get("default", False)),
        source=dict(doc.get("source", {})),
        values=values,
    )


def available(folder: Path) -> list[ParameterSet]:
    """All parameter files in a model's ``params/`` folder, sorted by name."""
    if not folder.is_dir():
        return []
    return [load(p) for p in sorted(folder.glob("*.toml"))]


def _describe(ps: ParameterSet) -> str:
    bits = [
        ps.basis or "",
        f"grip {ps.grip_n:g} N" if ps.grip_n is not None else "",
        f"push {ps.push_n:g} N" if ps.push_n is not None else "",
        ps.stage or "",
    ]
    return "/".join(b for b in bits if b) or ps.path.stem


def select(
    folder: Path,
    model: str,
    basis: str | None = None,
    grip_n: float | None = None,
    push_n: float | None = None,
    stage: str | None = None,
) -> ParameterSet | None:
    """Pick a model's parameter set by identification basis and hand forces.

    Unspecified choices fall back to the reference condition: the combined basis,
    30 N grip and 50 N push, and the file marked ``default`` among equal matches.
    Returns ``None`` if the model has no parameter files and nothing was asked for.

    Raises
    ------
    HavSimError
        If nothing matches; the message lists the valid combinations.
    """
    sets = [p for p in available(folder) if p.model == model]
    asked = any(v is not None for v in (basis, grip_n, push_n, stage))
    if not sets:
        if asked:
            raise HavSimError(f"model {model!r} has no parameter files in {folder}; --fit/--grip/--push do not apply")
        return None
    if basis is not None and basis not in BASES:
        raise HavSimError(f"--fit: unknown basis {basis!r}; allowed: {', '.join(BASES)}")
    if basis is None and any(p.basis for p in sets):
        basis = "combined"
    if grip_n is None and any(p.grip_n is not None for p in sets):
        grip_n = 30.0
    if push_n is None and any(p.push_n is not None for p in sets):
        push_n = 50.0

    def ok(p: ParameterSet) -> bool:
        return (
            (basis is None or p.basis == basis)
            and (grip_n is None or (p.grip_n is not None and abs(p.grip_n - grip_n) < 1e-9))
            and (push_n is None or (p.push_n is not None and abs(p.push_n - push_n) < 1e-9))
            and (stage is None or p.stage == stage)
        )

    hits = [p for p in sets if ok(p)]
    if len(hits) > 1:
        defaults = [p for p in hits if p.default]
        hits = defaults if len(defaults) == 1 else hits
    if len(hits) == 1:
        return hits[0]
    choices = "; ".join(sorted({_describe(p) for p in sets}))
    what = "ambiguous" if hits else "no parameter set"
    raise HavSimError(f"{what} for {model} with {_describe_request(basis, grip_n, push_n, stage)}; valid: {choices}")


def _describe_request(basis, grip_n, push_n, stage) -> str:
    bits = [
        f"basis {basis}" if basis else "",
        f"grip {grip_n:g} N" if grip_n is not None else "",
        f"push {push_n:g} N" if push_n is not None else "",
        f"stage {stage}" if stage else "",
    ]
    return ", ".join(b for b in bits if b) or "defaults"


def target_quantities(spec: mujoco.MjSpec, ann: Annotations) -> dict[Target, str]:
    """The quantity each parameter target takes: a tendon is rotational if it spans hinges only.

    Raises
    ------
    HavSimError
        If a target names an element the model lacks.
    """
    try:
        model = spec.compile()  # MjSpec does not list a tendon's joints in Python; the compiled model does.
    except ValueError as exc:
        raise HavSimError(f"model: MuJoCo rejected it: {' '.join(str(exc).split())}") from None
    hinge = int(mujoco.mjtJoint.mjJNT_HINGE)
    out: dict[Target, str] = {}
    for targets in ann.params.values():
        for t in targets:
            if t.kind == "numeric":
                nid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_NUMERIC, t.name)
                if nid < 0 or int(t.attribute) >= model.numeric_size[nid]:
                    raise HavSimError(f"model: hav:param target numeric {t.name!r} [{t.attribute}] does not exist")
                out[t] = t.quantity
                continue
            obj = mujoco.mjtObj.mjOBJ_BODY if t.kind == "body" else mujoco.mjtObj.mjOBJ_TENDON
            tid = mujoco.mj_name2id(model, obj, t.name)
            if tid < 0:
                raise HavSimError(f"model: hav:param target {t.kind} {t.name!r} does not exist")
            if t.kind == "body":
                out[t] = "mass"
                continue
            wraps = range(model.tendon_adr[tid], model.tendon_adr[tid] + model.tendon_num[tid])
            rotational = all(model.jnt_type[model.wrap_objid[w]] == hinge for w in wraps)
            out[t] = ("rotational " if rotational else "") + t.attribute
    return out


def resolve(ps: ParameterSet, ann: Annotations) -> dict[str, Quantity]:
    """Check a parameter set against a model and return one value per model symbol.

    Raises
    ------
    HavSimError
        If a symbol is missing or unknown, or a value is non-positive.
    """
    values = dict(ps.values)
    (mode_keys, link_keys) = _LINK_FROM_MODE
    if all(k in ann.params for k in link_keys) and all(k in values for k in mode_keys):
        for k in mode_keys:
            if values[k].value <= 0:
                raise HavSimError(f"{ps.path.name}: parameters.{k} must be positive, got {values[k].text!r}")
        m_u, m_L = values["m_u"].value, values["m_L"].value
        f_n, zeta = values.pop("f_n").value, values.pop("zeta").value
        values["k_h"] = Quantity(handle.link_stiffness(m_u, m_L, f_n), "stiffness", "from f_n (Eq. 2.7)")
        values["c_h"] = Quantity(handle.link_damping(m_u, m_L, f_n, zeta), "damping", "from f_n, zeta (Eq. 2.8)")
    unknown = sorted(set(values) - set(ann.params))
    if unknown:
        raise HavSimError(
            f"{ps.path.name}: parameters.{unknown[0]} is not a parameter of model {ps.model!r}; "
            f"known: {', '.join(ann.params)}"
        )
    missing = [k for k in ann.params if k not in values]
    if missing:
        raise HavSimError(
            f"{ps.path.name}: parameters.{missing[0]} is missing (model {ps.model!r} needs {', '.join(ann.params)})"
        )
    for symbol, q in values.items():
        if q.value <= 0:
            raise HavSimError(f"{ps.path.name}: parameters.{symbol} must be positive, got {q.text!r}")
    return values


def apply(spec: mujoco.MjSpec, ps: ParameterSet, ann: Annotations) -> dict[str, float]:
    """Write a parameter set into a model specification, in place.

    Masses rescale their body's inertia by the same factor: the geometry is fixed,
    so the radius of gyration is (J = m l^2 / 12 stays J = m l^2 / 12).

    Returns
    -------
    dict
        The SI value applied for each symbol.

    Raises
    ------
    HavSimError
        If the set does not fit the model (see :func:`resolve`) or a unit is of the
        wrong kind for its target.
    """
    values = resolve(ps, ann)
    quantities = target_quantities(spec, ann)
    for symbol, q in values.items():
        for target in ann.params[symbol]:
            want = quantities[target]
            if q.quantity != want and not q.text.startswith("from "):
                raise HavSimError(
                    f"{ps.path.name}: parameters.{symbol} = {q.text!r} is a {q.quantity}; "
                    f"{target.kind} {target.name} {target.attribute} needs a {want} "
                    f"(e.g. {', '.join(u for u, (k, _) in UNITS.items() if k == want)})"
                )
            if target.kind == "numeric":
                numeric = next(n for n in spec.numerics if n.name == target.name)
                data = list(numeric.data)
                data[int(target.attribute)] = q.value
                numeric.data = data
            elif target.kind == "body":
                body = spec.body(target.name)
                if body.mass <= 0:
                    raise HavSimError(f"model: body {target.name!r} needs a positive default mass to scale its inertia")
                body.inertia = body.inertia * (q.value / body.mass)
                body.mass = q.value
            else:
                tendon = spec.tendon(target.name)
                vec = getattr(tendon, target.attribute)
                vec[0] = q.value
                setattr(tendon, target.attribute, vec)
    return {k: q.value for k, q in values.items()}
