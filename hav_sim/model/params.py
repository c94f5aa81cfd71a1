"""Parameter files: the numbers that turn an MJCF topology into a published model.

A parameter file is TOML (see docs/explanation/models.md)::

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

from pathlib import Path

import mujoco
import tomli_w

from hav_sim import validate
from hav_sim.model import handle
from hav_sim.model.annotations import Annotations, Target
from hav_sim.errors import HavSimError
from hav_sim.model._interpolate import FORCE_METHOD, ForceTable, at_force, force_table, interpolate
from hav_sim.model._param_files import (
    BASES,
    MAY_BE_ZERO,
    REFERENCE_GRIP_N,
    REFERENCE_PUSH_N,
    STAGES,
    UNITS,
    ParameterSet,
    Quantity,
    _admissible,
    _in_range,
    _model_folder,
    _sign,
    available,
    load,
    parse_quantity,
    select,
    si_unit,
)

__all__ = [
    "UNITS",
    "MAY_BE_ZERO",
    "BASES",
    "REFERENCE_GRIP_N",
    "REFERENCE_PUSH_N",
    "STAGES",
    "Quantity",
    "ParameterSet",
    "parse_quantity",
    "load",
    "available",
    "select",
    "target_quantities",
    "resolve",
    "apply",
    "si_unit",
    "to_toml",
    "FORCE_METHOD",
    "ForceTable",
    "default_set",
    "with_values",
    "force_table",
    "interpolate",
    "at_force",
]

#: The examples of the functions re-exported here run as this module's too (doctest's
#: ``__test__``): the module is where they are documented and its tests count them.
__test__ = {f.__name__: f for f in (si_unit, force_table, interpolate, at_force)}

# Fixture files may give the handle's natural frequency and damping ratio in place of
# the link stiffness and damping; they are converted with the corrected Eq. 2.7.
_LINK_FROM_MODE = (("f_n", "zeta"), ("k_h", "c_h"))


def target_quantities(spec: mujoco.MjSpec, ann: Annotations) -> dict[Target, str]:
    """The quantity each parameter target takes: a tendon is rotational if it spans hinges only.

    Parameters
    ----------
    spec : mujoco.MjSpec
        The model specification (compiled here to read its tendons).
    ann : Annotations
        Its annotations.

    Returns
    -------
    dict
        Target -> quantity (``"mass"``, ``"stiffness"``, ``"rotational damping"``, ...).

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

    Parameters
    ----------
    ps : ParameterSet
        The set.
    ann : Annotations
        The model's annotations (its ``hav:param`` map).

    Returns
    -------
    dict
        Symbol -> Quantity, a fixture's f_n and zeta converted to k_h and c_h.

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


def apply(spec: mujoco.MjSpec, ps: ParameterSet, ann: Annotations) -> dict[str, float]:
    """Write a parameter set into a model specification, in place.

    Masses rescale their body's inertia by the same factor: the geometry is fixed,
    so the radius of gyration is (J = m l^2 / 12 stays J = m l^2 / 12).

    Parameters
    ----------
    spec : mujoco.MjSpec
        The model specification, changed in place.
    ps : ParameterSet
        The set.
    ann : Annotations
        The model's annotations.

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


def to_toml(ps: ParameterSet) -> str:
    """A parameter set as parameter-file text, which :func:`load` reads back to the same SI values.

    Values made in memory are written in SI with every digit (``repr``), so the round
    trip is exact; values read from a file keep their text. The text is complete (no
    ``inherits``) and never the default of its folder.

    Parameters
    ----------
    ps : ParameterSet
        The set.

    Returns
    -------
    str
        The TOML text.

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


def default_set(model: str | Path) -> ParameterSet | None:
    """A model's default parameter set (None if it has no parameter files).

    Parameters
    ----------
    model : str or Path
        A shipped model name or an MJCF path.

    Returns
    -------
    ParameterSet or None
        The set :func:`select` picks with no choices given.

    Raises
    ------
    HavSimError
        For an unknown model or an unreadable parameter file.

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

    Parameters
    ----------
    ps : ParameterSet
        The set.
    texts : dict
        Symbol -> value with its unit.
    where : str
        Prefix of the field names in messages (``"tool"``).

    Returns
    -------
    ParameterSet
        The derived set.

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
