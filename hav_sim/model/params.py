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

Hand forces between and beyond the tables (:func:`at_force`): a model whose parameter
sets were identified at several grip and push forces (Adewusi 2009, Tables 4.10-4.13)
gets a set at any force, interpolated log-linearly per parameter along the tabulated
lines through the reference 30 N grip / 50 N push, and extrapolated beyond them with a
:class:`~hav_sim.errors.HavSimWarning`.
"""

from __future__ import annotations

import copy
import functools
import math
import warnings
from dataclasses import dataclass, field
from pathlib import Path

import mujoco
import tomli_w

from hav_sim import validate
from hav_sim.model import handle, registry
from hav_sim.model.annotations import Annotations, Target
from hav_sim.errors import HavSimError, HavSimWarning
from hav_sim.io.files import parse_toml

#: Accepted unit strings: unit -> (quantity, factor to SI).
UNITS: dict[str, tuple[str, float]] = {
    "kg": ("mass", 1.0),
    "g": ("mass", 1e-3),
    "N": ("force", 1.0),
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

#: Quantities that may be zero: a dry-friction force of 0 N is a contact without friction.
#: Every other parameter (a mass, a stiffness, a damping, ...) must be positive.
MAY_BE_ZERO = frozenset({"force"})

BASES = ("dpmi", "transmissibility", "combined")
#: The hand forces of the thesis's reference identifications (Tables 4.4 and 4.7), N.
REFERENCE_GRIP_N = 30.0
REFERENCE_PUSH_N = 50.0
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

    @property
    def derived(self) -> bool:
        """Made in memory (interpolated, extrapolated, overridden), not read as it stands from a file.

        Its ``source["derivation"]`` says how; :func:`to_toml` gives its file text.
        """
        return "derivation" in self.source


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


def _parsed(path: Path) -> dict:
    """A parameter file's TOML, parsed once per text.

    Force tables and sweeps read the same few files for every case; reading is cheap,
    parsing is not, so the parse is kept per (name, text).
    """
    return _parse_text(validate.read_text(path, "parameter file"), path.name)


@functools.lru_cache(maxsize=256)
def _parse_text(text: str, where: str) -> dict:
    return parse_toml(text, where)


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
    doc = _parsed(path)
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
            validate.hand_force(f"{path.name}: selection.{key}", sel[key], key)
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
        _in_range(f"{path.name}: parameters.{symbol}", symbol, values[symbol])

    return ParameterSet(
        path=path,
        model=sel["model"],
        basis=sel.get("basis"),
        stage=sel.get("stage"),
        grip_n=float(sel["grip_n"]) if "grip_n" in sel else None,
        push_n=float(sel["push_n"]) if "push_n" in sel else None,
        default=bool(sel.get("default", False)),
        source=copy.deepcopy(doc.get("source", {})),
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
    return _select([p for p in available(folder) if p.model == model], folder, model, basis, grip_n, push_n, stage)


def _select(sets, folder, model, basis, grip_n, push_n, stage) -> ParameterSet | None:
    """:func:`select` among sets already read."""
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
        grip_n = REFERENCE_GRIP_N
    if push_n is None and any(p.push_n is not None for p in sets):
        push_n = REFERENCE_PUSH_N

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
        if not _admissible(q):
            raise HavSimError(f"{ps.path.name}: parameters.{symbol} must be {_sign(q.quantity)}, got {q.text!r}")
        _in_range(f"{ps.path.name}: parameters.{symbol}", symbol, q)
    return values


def _admissible(q: Quantity) -> bool:
    return q.value > 0 or (q.value == 0 and q.quantity in MAY_BE_ZERO)


def _in_range(field_name: str, symbol: str, q: Quantity) -> None:
    """A tool parameter inside its physical range (:data:`hav_sim.validate.TOOL_RANGES`).

    Checked where a value enters (a file read, a replacement, a set applied), so that a
    sweep refuses it before any case runs and no auto timestep is sized from it.
    """
    validate.tool_parameter(field_name, symbol, q.value, "" if q.quantity == "dimensionless" else si_unit(q.quantity))


def _sign(quantity: str) -> str:
    """What a value of ``quantity`` must be, in words (:data:`MAY_BE_ZERO`)."""
    return "non-negative" if quantity in MAY_BE_ZERO else "positive"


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


def si_unit(quantity: str) -> str:
    """The SI unit of a quantity, as :data:`UNITS` spells it (the unit with factor 1).

    Examples
    --------
    >>> si_unit("rotational stiffness"), si_unit("area")
    ('N*m/rad', 'm^2')
    """
    return next(u for u, (q, factor) in UNITS.items() if q == quantity and factor == 1.0)


def to_toml(ps: ParameterSet) -> str:
    """A parameter set as parameter-file text, which :func:`load` reads back to the same SI values.

    Values made in memory are written in SI with every digit (``repr``), so the round
    trip is exact; values read from a file keep their text. The text is complete (no
    ``inherits``) and never the default of its folder.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> ps = at_force("bent_arm", 40.0, 50.0)
    >>> path = pathlib.Path(tempfile.mkdtemp()) / "g40.toml"
    >>> _ = path.write_text(to_toml(ps))
    >>> load(path).si() == ps.si()
    True
    """
    selection: dict = {"model": ps.model}
    for key in ("basis", "stage", "grip_n", "push_n"):
        if getattr(ps, key) is not None:
            selection[key] = getattr(ps, key)
    selection["default"] = False
    doc = {"source": ps.source, "selection": selection, "parameters": {k: q.text for k, q in ps.values.items()}}
    return tomli_w.dumps(doc)


#: How :func:`at_force` makes a set between and beyond the tabulated hand forces (recorded with the set).
FORCE_METHOD = (
    "separable log-linear: ln p(g, f) = ln p(30 N, 50 N) + D_grip(g) + D_push(f) per parameter, "
    "D piecewise linear in force between the sets tabulated along each line through the reference "
    "(grip at 50 N push, push at 30 N grip); beyond a line's span, continued from its end point with "
    "the slope between its two end points"
)


@dataclass(frozen=True)
class ForceTable:
    """A model's parameter sets over hand force for one basis: the reference and two lines through it.

    ``grip`` holds (grip force, set) at the reference push, ``push`` (push force, set) at
    the reference grip, each sorted by force and holding the reference itself.
    """

    model: str
    folder: Path
    reference: ParameterSet
    grip: tuple[tuple[float, ParameterSet], ...]
    push: tuple[tuple[float, ParameterSet], ...]


def _model_folder(model: str | Path) -> tuple[Path, str]:
    """A model's ``params/`` folder and the model name its parameter files carry."""
    path = registry.model_file(model)
    return registry.params_dir(path), path.stem


def default_set(model: str | Path) -> ParameterSet | None:
    """A model's default parameter set (None if it has no parameter files).

    Examples
    --------
    >>> default_set("chipping_hammer").path.name
    'sds_max.toml'
    """
    folder, name = _model_folder(model)
    return select(folder, name)


def with_values(ps: ParameterSet, texts: dict[str, str], where: str) -> ParameterSet:
    """``ps`` with some values replaced, each given as a parameter file gives it (``"3e4 N/m"``).

    Each replacement must name a parameter of ``ps`` and keep its kind of quantity
    (a stiffness stays a stiffness) and be positive. The result is a derived set
    (:attr:`ParameterSet.derived`) whose ``source["derivation"]`` lists the replacements.

    Raises
    ------
    HavSimError
        One line naming ``where.<symbol>``: an unknown symbol (with the known ones), a
        value without a unit, of another kind, or not positive.

    Examples
    --------
    >>> soft = with_values(default_set("chipping_hammer"), {"c_absorber": "500 N*s/m"}, "tool")
    >>> soft.si()["c_absorber"], soft.path.name, soft.source["derivation"]["values"]
    (500.0, 'sds_max+c_absorber.toml', {'c_absorber': '500 N*s/m'})
    >>> with_values(soft, {"c_absorber": "500 N/m"}, "tool")
    Traceback (most recent call last):
    ...
    hav_sim.errors.HavSimError: tool.c_absorber: got '500 N/m' (allowed: a positive damping with its unit, \
e.g. '500 N*s/m' (units: N*s/m, Ns/m))
    """
    values = dict(ps.values)
    for symbol, text in texts.items():
        field_name = f"{where}.{symbol}"
        if symbol not in values:
            raise validate.fail(field_name, symbol, f"a parameter of {ps.model}: {', '.join(values)}")
        old = ps.values[symbol]
        units = ", ".join(u for u, (q, _) in UNITS.items() if q == old.quantity)
        allowed = f"a {_sign(old.quantity)} {old.quantity} with its unit, e.g. {old.text!r} (units: {units})"
        words = text.split() if isinstance(text, str) else []
        new = parse_quantity(field_name, text) if len(words) == 2 and words[1] in UNITS else None
        if new is None or new.quantity != old.quantity or not _admissible(new):
            raise validate.fail(field_name, text, allowed)
        _in_range(field_name, symbol, new)
        values[symbol] = new
    source = {**ps.source, "derivation": {"kind": "overridden", "base": ps.path.name, "values": dict(texts)}}
    name = f"{ps.path.stem}+{'+'.join(texts)}.toml"
    return ParameterSet(
        ps.path.with_name(name), ps.model, ps.basis, ps.stage, ps.grip_n, ps.push_n, False, source, values
    )


def _line(ref: ParameterSet, peers: list[ParameterSet], axis: str, other: str, other_ref: float, ref_force: float):
    """The sets along one force axis at the reference value of the other one, sorted, reference included."""
    points = {ref_force: ref}
    for p in peers:
        x, y = getattr(p, axis), getattr(p, other)
        if x is None or y is None or abs(y - other_ref) > 1e-9 or abs(x - ref_force) < 1e-9:
            continue
        if x in points:
            raise HavSimError(
                f"{p.path.name}: selection.{axis} = {x:g} N: {points[x].path.name} has the same "
                f"{axis.removesuffix('_n')} force for basis {ref.basis}; keep one"
            )
        points[x] = p
    return tuple(sorted(points.items()))


def force_table(model: str | Path, basis: str | None = None, stage: str | None = None) -> ForceTable | None:
    """The parameter sets of ``model`` tabulated over grip and push force, or None if it has none.

    The lines run through the reference set (the one :func:`select` picks at 30 N grip,
    50 N push). A ``stage`` whose reference is not that default set (Table 4.4's
    ``before_sensitivity`` column) has no force tables about it: its lines hold the
    reference alone.

    Raises
    ------
    HavSimError
        For an unknown model or basis, or a basis without a set at the reference forces.

    Examples
    --------
    >>> t = force_table("bent_arm")
    >>> [g for g, _ in t.grip], [f for f, _ in t.push], t.reference.path.name
    ([10.0, 30.0, 50.0], [25.0, 50.0, 75.0], 'table_4_4_combined_after.toml')
    >>> force_table("iso10068") is None
    True
    """
    folder, name = _model_folder(model)
    sets = [p for p in available(folder) if p.model == name]
    if not any(p.grip_n is not None and p.push_n is not None for p in sets):
        return None
    ref = _select(sets, folder, name, basis, REFERENCE_GRIP_N, REFERENCE_PUSH_N, stage)
    about_default = stage is None or _select(sets, folder, name, basis, None, None, None).path == ref.path
    peers = [p for p in sets if about_default and p.basis == ref.basis and p.stage in (None, ref.stage)]
    peers = [p for p in peers if p.path != ref.path]
    return ForceTable(
        name,
        folder,
        ref,
        _line(ref, peers, "grip_n", "push_n", REFERENCE_PUSH_N, REFERENCE_GRIP_N),
        _line(ref, peers, "push_n", "grip_n", REFERENCE_GRIP_N, REFERENCE_PUSH_N),
    )


def _line_offset(forces: list[float], offsets: list[float], x: float) -> float:
    """ln p(x) - ln p_ref along one line: piecewise linear inside it, the end-to-end slope beyond it."""
    if x < forces[0] or x > forces[-1]:
        slope = (offsets[-1] - offsets[0]) / (forces[-1] - forces[0])
        end = 0 if x < forces[0] else -1
        return offsets[end] + slope * (x - forces[end])
    i = max(j for j in range(len(forces) - 1) if forces[j] <= x)
    t = (x - forces[i]) / (forces[i + 1] - forces[i])
    return (1.0 - t) * offsets[i] + t * offsets[i + 1]


def _axis(table: ForceTable, axis: str, x: float) -> dict:
    """How the set at force ``x`` follows from one line: its span, files and whether it extrapolates."""
    line = table.grip if axis == "grip_n" else table.push
    forces = [f for f, _ in line]
    if len(forces) == 1 and abs(x - forces[0]) > 1e-9:
        raise validate.fail(
            axis,
            x,
            f"{forces[0]:g} N: {table.model} ({table.reference.basis}, {table.reference.path.name}) has no "
            f"parameter sets at other {axis.removesuffix('_n')} forces to interpolate between",
        )
    return {
        "force_n": x,
        "span_n": [forces[0], forces[-1]],
        "tabulated_n": forces,
        "files": [p.path.name for _, p in line],
        "extrapolated": bool(x < forces[0] or x > forces[-1]),
    }


#: |ln p| beyond which exp(ln p) leaves float's normal range (1e-300 to 1e300).
_MAX_LN = 690.0


def _log_values(ps: ParameterSet, symbols) -> list[float]:
    out = []
    for k in symbols:
        if k not in ps.values or ps.values[k].value <= 0:
            raise HavSimError(
                f"{ps.path.name}: parameters.{k} must be a positive value for interpolation over hand force "
                f"(it is {'missing' if k not in ps.values else repr(ps.values[k].text)})"
            )
        out.append(math.log(ps.values[k].value))
    return out


def interpolate(table: ForceTable, grip_n: float, push_n: float) -> ParameterSet:
    """The parameter set at any grip and push force, by :data:`FORCE_METHOD` (no warning, no shortcut).

    Every parameter is interpolated (masses too: the force tables hold them at the
    reference, so they stay there). At a tabulated point the result equals the table to
    rounding (1e-15 relative); :func:`at_force` returns the tabulated set itself there.

    Examples
    --------
    >>> t = force_table("bent_arm")
    >>> k_w = interpolate(t, 40.0, 50.0).si()["k_w"]
    >>> sorted([k_w, t.grip[1][1].si()["k_w"], t.grip[2][1].si()["k_w"]])[1] == k_w
    True
    """
    ref = table.reference
    symbols = list(ref.values)
    base = _log_values(ref, symbols)
    how = {"grip_n": _axis(table, "grip_n", grip_n), "push_n": _axis(table, "push_n", push_n)}
    total = list(base)
    for axis, x in (("grip_n", grip_n), ("push_n", push_n)):
        line = table.grip if axis == "grip_n" else table.push
        forces = [f for f, _ in line]
        logs = [_log_values(p, symbols) for _, p in line]
        for j in range(len(symbols)):
            total[j] += _line_offset(forces, [lv[j] - base[j] for lv in logs], x)
    values = {}
    for k, ln_p in zip(symbols, total):
        value = math.exp(ln_p) if abs(ln_p) < _MAX_LN else math.inf
        if not 0.0 < value < math.inf:  # beyond float's range: the slope has run away
            raise HavSimError(
                f"grip_n, push_n: {grip_n:g} N, {push_n:g} N give {table.model} ({ref.basis}) parameters.{k} "
                f"= exp({ln_p:.4g}) {si_unit(ref.values[k].quantity)}, not a finite positive value "
                "(allowed: forces nearer the tabulated ones)"
            )
        values[k] = Quantity(value, ref.values[k].quantity, f"{value!r} {si_unit(ref.values[k].quantity)}")
    used = [p for _, p in table.grip + table.push]
    tables = sorted({str(p.source["table"]) for p in used if p.source.get("table")})
    kind = "extrapolated" if how["grip_n"]["extrapolated"] or how["push_n"]["extrapolated"] else "interpolated"
    source = {
        "document": ref.source.get("document", ""),
        "table": ", ".join(tables),
        "column": f"grip {grip_n:g} N, push {push_n:g} N ({kind} over hand force)",
        "derivation": {"method": FORCE_METHOD, "kind": kind, "reference": ref.path.name, **how},
    }
    return ParameterSet(
        path=table.folder / f"{table.model}_{ref.basis}_g{grip_n:g}_p{push_n:g}.toml",
        model=table.model,
        basis=ref.basis,
        stage=ref.stage,
        grip_n=float(grip_n),
        push_n=float(push_n),
        source=source,
        values=values,
    )


def _warn_beyond(ps: ParameterSet) -> None:
    """One line per force outside its tabulated span: which force, the span, the method."""
    how = ps.source["derivation"]
    for axis in ("grip_n", "push_n"):
        a = how[axis]
        if a["extrapolated"]:
            lo, hi = a["span_n"]
            warnings.warn(
                f"{axis} {a['force_n']:g} N is outside the tabulated span {lo:g}-{hi:g} N of {ps.model} "
                f"({ps.basis}, {ps.source['table']}): its parameters are extrapolated log-linearly with "
                "the slope between the span's end points",
                HavSimWarning,
                stacklevel=3,
            )


def at_force(
    model: str | Path,
    grip_n: float | None = None,
    push_n: float | None = None,
    *,
    basis: str | None = None,
    stage: str | None = None,
) -> ParameterSet | None:
    """A hand-arm model's parameter set at any grip and push force.

    At a tabulated force pair this is the tabulated set itself (what :func:`select`
    returns). Elsewhere it is :func:`interpolate`'s set, by :data:`FORCE_METHOD`: the
    tables sample grip along one line (10, 30, 50 N at 50 N push) and push along another
    (25, 50, 75 N at 30 N grip), so the effects of the two forces are taken as separable
    (they multiply), each log-linear between neighbouring tabulated forces. Logarithms
    because the parameters are positive and vary by factors (up to 10 between columns):
    a log-linear set stays positive at any force, and an equal ratio counts alike up and
    down. Beyond a line's span the set is extrapolated with the slope between the line's
    end points rather than its last segment: many tabulated values sit at the
    identification's search bounds about the reference (marked ^L/^U in the tables), and
    a last segment's slope would continue that jump (a 27-fold K_e at 118 N push).
    An extrapolated set comes with a :class:`~hav_sim.errors.HavSimWarning` naming the
    force, the span and the method; ``source["derivation"]`` records how the set was made.

    Parameters
    ----------
    model : str or path
        A shipped model name or the path of an MJCF file with a ``params/`` folder.
    grip_n, push_n : float, optional
        Hand forces, N (default: the reference 30 N grip, 50 N push).
    basis : str, optional
        ``"combined"`` (default), ``"dpmi"`` or ``"transmissibility"``.
    stage : str, optional
        Table 4.4's combined columns; only the default (``after_sensitivity``) has force tables.

    Returns
    -------
    ParameterSet or None
        None if the model has no parameter files and nothing was asked for.

    Raises
    ------
    HavSimError
        For a negative or non-finite force, an unknown model or basis, or a force the
        model has no tables over (e.g. ISO 10068, which has one set).

    Examples
    --------
    >>> at_force("bent_arm", 50.0, 50.0).path.name
    'table_4_12_g50_p50.toml'
    >>> ps = at_force("bent_arm", 40.0, 62.5, basis="dpmi")
    >>> ps.path.name, ps.source["derivation"]["kind"]
    ('bent_arm_dpmi_g40_p62.5.toml', 'interpolated')
    >>> import warnings
    >>> with warnings.catch_warnings(record=True) as seen:
    ...     warnings.simplefilter("always")
    ...     _ = at_force("bent_arm", 30.0, 118.0)
    >>> print(seen[0].message)  # doctest: +NORMALIZE_WHITESPACE
    push_n 118 N is outside the tabulated span 25-75 N of bent_arm (combined, Table 4.12, Table 4.4): its
    parameters are extrapolated log-linearly with the slope between the span's end points
    """
    for key, value in (("grip_n", grip_n), ("push_n", push_n)):
        if value is not None:
            validate.hand_force(key, value, key)
    folder, name = _model_folder(model)
    table = force_table(model, basis, stage)
    if table is None:
        return select(folder, name, basis, grip_n, push_n, stage)
    g = REFERENCE_GRIP_N if grip_n is None else float(grip_n)
    f = REFERENCE_PUSH_N if push_n is None else float(push_n)
    for line, x, y in ((table.grip, g, f), (table.push, f, g)):
        other = REFERENCE_PUSH_N if line is table.grip else REFERENCE_GRIP_N
        for force, ps in line:
            if abs(force - x) < 1e-9 and abs(y - other) < 1e-9:
                return ps
    ps = interpolate(table, g, f)
    _warn_beyond(ps)
    return ps
