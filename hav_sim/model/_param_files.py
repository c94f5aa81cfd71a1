"""Parameter files read and chosen (:mod:`hav_sim.model.params`): values with units converted to
SI, inheritance, the selection keys, the choice of a set by basis and hand forces, and the
checks every value passes where it enters.
"""

from __future__ import annotations

import copy
import functools
import math
from dataclasses import dataclass, field
from pathlib import Path

from hav_sim import validate
from hav_sim.errors import HavSimError
from hav_sim.io.files import parse_toml
from hav_sim.model import registry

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
        """Values in SI units, keyed by symbol.

        Returns
        -------
        dict
            Symbol -> SI value.
        """
        return {k: q.value for k, q in self.values.items()}

    @property
    def derived(self) -> bool:
        """Made in memory (interpolated, extrapolated, overridden), not read as it stands from a file.

        Its ``source["derivation"]`` says how; :func:`to_toml` gives its file text.
        """
        return "derivation" in self.source


def parse_quantity(where: str, text: object) -> Quantity:
    """Parse ``"<number> <unit>"`` into SI.

    Parameters
    ----------
    where : str
        The field, for the messages (``"file.toml: parameters.k_1"``).
    text : object
        The value as the file gives it, e.g. ``"94714 N/m"``.

    Returns
    -------
    Quantity
        The SI value, its quantity and the original text.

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

    Parameters
    ----------
    path : str or Path
        The parameter file.

    Returns
    -------
    ParameterSet
        The set, the inherited values included.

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
    """All parameter files in a model's ``params/`` folder, sorted by name.

    Parameters
    ----------
    folder : Path
        A ``params/`` folder.

    Returns
    -------
    list of ParameterSet
        Empty if the folder does not exist.

    Raises
    ------
    HavSimError
        If a file in it cannot be read (see :func:`load`).
    """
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

    Parameters
    ----------
    folder : Path
        The model's ``params/`` folder.
    model : str
        The model name the files must carry (``selection.model``).
    basis : str, optional
        ``dpmi``, ``transmissibility`` or ``combined``.
    grip_n, push_n : float, optional
        Hand forces, N.
    stage : str, optional
        ``before_sensitivity`` or ``after_sensitivity``.

    Returns
    -------
    ParameterSet or None
        The one matching set.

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


def si_unit(quantity: str) -> str:
    """The SI unit of a quantity, as :data:`UNITS` spells it (the unit with factor 1).

    Parameters
    ----------
    quantity : str
        A quantity of :data:`UNITS` (``"stiffness"``).

    Returns
    -------
    str
        Its SI unit.

    Examples
    --------
    >>> si_unit("rotational stiffness"), si_unit("area")
    ('N*m/rad', 'm^2')
    """
    return next(u for u, (q, factor) in UNITS.items() if q == quantity and factor == 1.0)


def _model_folder(model: str | Path) -> tuple[Path, str]:
    """A model's ``params/`` folder and the model name its parameter files carry."""
    path = registry.model_file(model)
    return registry.params_dir(path), path.stem
