"""The calibration spec of :mod:`hav_sim.studies.tool_fit`: what a fit adjusts, to what, within
which bounds, at what cost (docs/explanation/percussion-calibration.md).
"""

from __future__ import annotations

import datetime as _dt
import hashlib
from dataclasses import dataclass, field
from pathlib import Path

import mujoco
import tomli_w

from hav_sim import validate
from hav_sim.errors import HavSimError
from hav_sim.io import files, outputs
from hav_sim.model import annotations, params, registry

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
    #: The options that replaced the spec's own choices (``--params``, ``--start``, ``--bound``,
    #: ``--max-evaluations``): a frozen spec refuses them (:func:`check_frozen`).
    overrides: tuple[str, ...] = ()
    #: The spec's freeze (:func:`freeze_spec`), read when the spec was loaded; None if not frozen.
    freeze: Freeze | None = None

    @property
    def start_values(self) -> dict[str, float]:
        """The start point in SI."""
        return {n: q.value for n, q in self.start_point.items()}


def spec_file(model: str = "chipping_hammer") -> Path:
    """The shipped calibration spec of a tool model.

    Parameters
    ----------
    model : str
        A shipped tool model.

    Returns
    -------
    Path
        Its ``fit_tool.toml``.

    Raises
    ------
    HavSimError
        For an unknown model.
    """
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

    Parameters
    ----------
    name : str
        The parameter's symbol.
    lower, upper : str
        Bounds with units, e.g. ``"24 mm"``.
    start : Quantity
        The start value, which must lie inside.
    why : str
        The physical reason for the bounds.
    where : str
        Prefix of the error messages.

    Returns
    -------
    Bound
        The bounds in SI, with their texts.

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
    """The parameter symbols a tool model declares (``hav:param``).

    Parameters
    ----------
    model : str
        A shipped tool model or an MJCF path.

    Returns
    -------
    tuple of str
        The symbols, in the model's order.
    """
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

    Returns
    -------
    FitSpec
        The checked spec.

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
    doc, where = _spec_doc(path), path.name
    sel, run, opt = _table(doc, "selection", where), _table(doc, "run", where), _table(doc, "optimizer", where)
    model = sel.get("model", "chipping_hammer")
    if model not in registry.TOOL_MODELS:
        raise validate.fail(f"{where}: selection.model", model, ", ".join(registry.TOOL_MODELS))
    start_path = Path(start) if start is not None else path.parent / str(sel.get("start", "params/sds_max.toml"))
    start_ps = params.load(start_path)
    # A start point given in the spec belongs to its own subset; another subset starts from the file.
    own = subset is None and start is None
    chosen, begin, table = _search(doc, opt, model, start_ps, subset, bounds, own, where)
    targets = _targets(doc, where)
    given = {"--params": subset, "--start": start, "--max-evaluations": max_evaluations, "--bound": bounds}
    return FitSpec(
        overrides=tuple(k for k, v in given.items() if v is not None),
        freeze=read_freeze(path),
        path=path,
        model=model,
        start=start_ps,
        **targets,
        subset=chosen,
        bounds=_bounds(table, chosen, begin, "bounds"),
        **_run_settings(doc, run, opt, max_evaluations, where),
        start_point=begin,
    )


def _spec_doc(path: Path) -> dict:
    """The spec's TOML, its sections checked."""
    doc, _ = files.read_toml(path, "calibration spec")
    unknown = set(doc) - _SPEC_KEYS
    if unknown:
        raise HavSimError(
            f"{path.name}: unknown section(s) {sorted(unknown)}; allowed: {', '.join(sorted(_SPEC_KEYS))}"
        )
    return doc


def _search(doc: dict, opt: dict, model: str, start: params.ParameterSet, subset, bounds, own: bool, where: str):
    """The fitted subset, where its search starts, and the bounds table (``bounds`` replacing the spec's).

    The search starts from the start file's values, with the spec's
    ``[optimizer.start_values]`` replacing some when ``own`` (its own subset and start file).
    """
    ann = _annotations(model)  # one parse of the model gives its symbols and the start's values
    resolved = params.resolve(start, ann)
    table = dict(_table(doc, "bounds", where))
    for name, (lo, hi) in (bounds or {}).items():
        table[name] = {**table.get(name, {}), "lower": lo, "upper": hi}
    chosen = _subset(subset if subset is not None else opt.get("subset"), tuple(ann.params), table, "--params")
    begin = _start_point(
        _table(opt, "start_values", f"{where}: optimizer") if own else {},
        chosen,
        resolved,
        f"{where}: optimizer.start_values",
    )
    return chosen, begin, table


def _targets(doc: dict, where: str) -> dict:
    """The conditions and which of them are fitted and predicted (``FitSpec`` fields)."""
    conditions = _conditions(doc, where)
    targets = _table(doc, "targets", where)
    return {
        "hand_arm": str(targets.get("hand_arm", "bent_arm")),
        "conditions": conditions,
        "calibrate": _names(targets.get("calibrate"), f"{where}: targets.calibrate", list(conditions)),
        "predict": _names(targets.get("predict", list(conditions)), f"{where}: targets.predict", list(conditions)),
    }


def _run_settings(doc: dict, run: dict, opt: dict, max_evaluations: int | None, where: str) -> dict:
    """The weights, the compared band, the run length and the optimizer's settings (``FitSpec`` fields)."""
    band = _table(doc, "targets", where).get("spectrum_band_hz", [20.0, 1000.0])
    budget = max_evaluations if max_evaluations is not None else opt.get("max_evaluations", 40)
    return {
        "weights": _weights(_table(doc, "weights", where), where),
        "spectrum_band_hz": _band(band, where),
        "settle_s": validate.positive(f"{where}: run.settle_s", run.get("settle_s", 0.5), "s"),
        "duration_s": validate.positive(f"{where}: run.duration_s", run.get("duration_s", 1.5), "s"),
        "max_evaluations": validate.count("--max-evaluations", budget, 1),
        "diff_step": validate.positive(f"{where}: optimizer.diff_step", opt.get("diff_step", 0.03), maximum=0.5),
        "source": _table(doc, "source", where),
    }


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


# ------------------------------------------------------------------ the freeze

#: A spec's freeze sits beside it: ``fit_tool.toml`` -> ``fit_tool.freeze.toml``.
FREEZE_SUFFIX = ".freeze.toml"


@dataclass(frozen=True)
class Freeze:
    """A calibration spec frozen before its held-out conditions are run (:func:`freeze_spec`).

    Attributes
    ----------
    path : Path
        The freeze file.
    spec_sha256, start_sha256, model_sha256 : str
        SHA-256 of the spec's bytes, of its start parameter file and of the tool model's MJCF
        (the structure) when frozen.
    frozen_utc : str
        When, ISO 8601 UTC.
    selection_history : tuple of str
        What was chosen before the freeze and why (free text, oldest first).
    """

    path: Path
    spec_sha256: str
    start_sha256: str
    model_sha256: str
    frozen_utc: str
    selection_history: tuple[str, ...] = ()

    def provenance(self) -> dict:
        """The freeze as recorded in a calibrated set's ``[source.calibration.spec_freeze]``."""
        return {
            "frozen": True,
            "spec_sha256": self.spec_sha256,
            "start_sha256": self.start_sha256,
            "model_sha256": self.model_sha256,
            "frozen_utc": self.frozen_utc,
            "freeze_file": self.path.name,
            "selection_history": list(self.selection_history),
        }


def freeze_file(spec_path: str | Path) -> Path:
    """Where the freeze of a spec is kept: beside it, ``<stem>.freeze.toml``.

    Parameters
    ----------
    spec_path : str or Path
        The calibration spec.

    Returns
    -------
    Path
        The freeze file (it may not exist).
    """
    spec_path = Path(spec_path)
    return spec_path.with_name(spec_path.stem + FREEZE_SUFFIX)


def sha256_of(path: str | Path) -> str:
    """SHA-256 (hex) of a file's bytes.

    Parameters
    ----------
    path : str or Path
        The file.

    Returns
    -------
    str
        The hex digest.

    Raises
    ------
    HavSimError
        If the file cannot be read.
    """
    try:
        return hashlib.sha256(Path(path).read_bytes()).hexdigest()
    except OSError as exc:
        raise HavSimError(f"{Path(path).name}: cannot be read to hash it ({exc.strerror})") from None


def read_freeze(spec_path: str | Path) -> Freeze | None:
    """The freeze of a spec, or None when it has none.

    Parameters
    ----------
    spec_path : str or Path
        The calibration spec.

    Returns
    -------
    Freeze or None
        Its freeze.

    Raises
    ------
    HavSimError
        On a freeze file that lacks a field or is not valid TOML.
    """
    path = freeze_file(spec_path)
    if not path.exists():
        return None
    doc, _ = files.read_toml(path, "spec freeze")
    keys = ("spec_sha256", "start_sha256", "model_sha256", "frozen_utc")
    missing = [k for k in keys if not isinstance(doc.get(k), str)]
    history = doc.get("selection_history", [])
    if missing or not isinstance(history, list) or not all(isinstance(h, str) for h in history):
        raise HavSimError(f"{path.name}: needs {', '.join(keys)} (strings) and selection_history (a list of strings)")
    return Freeze(path, *(doc[k] for k in keys), tuple(history))


def check_held_out(spec: FitSpec) -> None:
    """Refuse a spec whose held-out conditions share a push force with a calibration condition.

    The held-out conditions are the predicted ones not calibrated. A push the calibration
    sees is not held out, whatever the speed.

    Parameters
    ----------
    spec : FitSpec
        The spec.

    Raises
    ------
    HavSimError
        One line naming both conditions and the push.
    """
    held = [c for c in spec.predict if c not in spec.calibrate]
    for c in spec.calibrate:
        for p in held:
            if spec.conditions[c].push_n == spec.conditions[p].push_n:
                raise HavSimError(
                    f"{spec.path.name}: targets: calibration condition {c!r} and held-out condition {p!r} share the "
                    f"push {spec.conditions[c].push_n:g} N (allowed: held-out conditions at pushes never calibrated)"
                )


def _hashes(spec: FitSpec) -> dict[str, str]:
    return {
        "spec_sha256": sha256_of(spec.path),
        "start_sha256": sha256_of(spec.start.path),
        "model_sha256": sha256_of(registry.model_file(spec.model)),
    }


def check_frozen(spec: FitSpec) -> None:
    """The check fit-tool makes before a calibration: held-out pushes apart, a frozen spec unchanged.

    Parameters
    ----------
    spec : FitSpec
        From :func:`load_spec` (its ``freeze`` read then).

    Raises
    ------
    HavSimError
        One line: a shared push (:func:`check_held_out`); for a frozen spec, a spec, start file
        or model changed since the freeze, or its choices overridden on the command line.
    """
    check_held_out(spec)
    freeze = spec.freeze
    if freeze is None:
        return
    what = {"spec_sha256": "spec", "start_sha256": "start file", "model_sha256": "tool model (structure)"}
    now = _hashes(spec)
    for key, name in what.items():
        if now[key] != getattr(freeze, key):
            raise HavSimError(
                f"{spec.path.name}: {name} changed after the freeze on {freeze.frozen_utc} ({freeze.path.name}); "
                "held-out conditions are no longer held out"
            )
    if spec.overrides:
        raise HavSimError(
            f"{spec.path.name}: frozen on {freeze.frozen_utc}: {', '.join(spec.overrides)} would change its choices "
            "(allowed: the frozen spec as it is)"
        )


def freeze_spec(
    path: str | Path, history: list[str] | tuple[str, ...] = (), force: bool = False, now: str | None = None
) -> Path:
    """Freeze a calibration spec: write ``<stem>.freeze.toml`` with its hashes, the time and the history.

    Freezing a frozen spec that has not changed adds ``history`` to its selection history.
    A changed spec is frozen anew only with ``force``, and the history then records the freeze
    it replaces.

    Parameters
    ----------
    path : str or Path
        The calibration spec (checked by :func:`load_spec` and :func:`check_held_out`).
    history : sequence of str
        Selection-history entries to add (what was chosen and why).
    force : bool
        Replace the freeze of a changed spec.
    now : str, optional
        The UTC time recorded (default: now), ISO 8601.

    Returns
    -------
    Path
        The freeze file.

    Raises
    ------
    HavSimError
        On a spec that does not load, held-out conditions that share a push with calibrated
        ones, a history entry that is not text, or a changed frozen spec without ``force``.
    """
    spec = load_spec(path)
    check_held_out(spec)
    entries = list(history)
    if not all(isinstance(h, str) and h.strip() for h in entries):
        raise validate.fail("--history", entries, "non-empty text entries")
    hashes, old = _hashes(spec), spec.freeze
    stamp = now or _dt.datetime.now(_dt.UTC).strftime("%Y-%m-%dT%H:%M:%SZ")
    if old is not None:
        same = all(hashes[k] == getattr(old, k) for k in hashes)
        if not same and not force:
            raise HavSimError(
                f"{spec.path.name}: changed after the freeze on {old.frozen_utc}; freezing it again "
                "records that its held-out conditions may have steered it (allowed: --force)"
            )
        if not same:
            entries.insert(0, f"{stamp}: re-frozen; replaces the freeze of {old.frozen_utc} (spec {old.spec_sha256})")
        else:
            stamp = old.frozen_utc
        entries = list(old.selection_history) + entries
    doc = {"spec": spec.path.name, **hashes, "frozen_utc": stamp, "selection_history": entries}
    target = freeze_file(spec.path)
    header = "# Freeze of a calibration spec (hav-sim fit-tool --freeze): its held-out conditions stay held out.\n"
    outputs.write_text(target, header + tomli_w.dumps(doc), True, "spec freeze")
    return target


def spec_provenance(spec: FitSpec) -> dict:
    """What a calibrated set records of its spec: the freeze's hashes, time and history, or the spec's hash.

    Parameters
    ----------
    spec : FitSpec
        The fitted spec.

    Returns
    -------
    dict
        ``[source.calibration.spec_freeze]``: the freeze (:meth:`Freeze.provenance`), or
        ``frozen = false`` with the spec's SHA-256 when it was not frozen.

    Raises
    ------
    HavSimError
        If the frozen spec changed since the freeze (:func:`check_frozen`).
    """
    if spec.freeze is None:
        return {"frozen": False, "spec_sha256": sha256_of(spec.path)}
    check_frozen(spec)  # again at writing: the spec must not have changed during the fit
    return spec.freeze.provenance()
