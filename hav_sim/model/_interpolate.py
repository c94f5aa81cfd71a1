"""Parameter sets at any hand force (:func:`hav_sim.model.params.at_force`): a model's force
tables and the separable log-linear interpolation between and beyond them.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass
from pathlib import Path

from hav_sim import validate
from hav_sim.errors import HavSimError, HavSimWarning
from hav_sim.model._param_files import (
    REFERENCE_GRIP_N,
    REFERENCE_PUSH_N,
    ParameterSet,
    Quantity,
    _model_folder,
    _select,
    available,
    select,
    si_unit,
)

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

    Parameters
    ----------
    model : str or Path
        A shipped model name or an MJCF path with a ``params/`` folder.
    basis : str, optional
        Identification basis (default ``combined``).
    stage : str, optional
        Table 4.4's column (default ``after_sensitivity``).

    Returns
    -------
    ForceTable or None
        The reference set and the two lines through it; None if no set states hand forces.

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

    Parameters
    ----------
    table : ForceTable
        From :func:`force_table`.
    grip_n, push_n : float
        Hand forces, N.

    Returns
    -------
    ParameterSet
        A derived set (``source["derivation"]`` says how it was made).

    Raises
    ------
    HavSimError
        If a tabulated value is not positive, a line has one set only and the force is
        elsewhere, or a value leaves float's range.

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
