"""Percussive-tool elements that MJCF cannot state natively, and the forces they add.

A tool model (``models_mjcf/chipping_hammer``) declares them on fixed tendons:

``<numeric name="hav:gas:TENDON" data="AREA LENGTH0 P0 N CHARGE"/>``
    A sealed polytropic air cushion whose length change is the tendon's length: piston
    area (m^2), cushion length L0 at qpos = 0 (m), the ambient pressure ``P0`` (Pa),
    the polytropic exponent, and the air charge (m): the cushion length at which the
    enclosed air is at p0. The charge is set where the breather port closes, with the
    piston rearmost and the striker at the rear of its working travel, so a striker
    resting on the chisel is pulled back by a vacuum on the return stroke; a vent resets it.
``<numeric name="hav:crank:TENDON" data="R L K C"/>``
    A motor-driven slider-crank: the tendon (piston relative to housing) is pulled
    towards the crank's kinematic piston position s(theta) through the drive train,
    stiffness ``K`` (N/m) and damping ``C`` (N s/m); crank radius ``R`` and rod
    length ``L`` (m). The crank turns at a constant speed (a speed-controlled motor).
``<text name="hav:vent:TENDON" data="TRAVEL_TENDON OPEN_ABOVE"/>``
    The cushion's idle port: while ``TRAVEL_TENDON`` (the striker relative to the
    housing) is longer than ``OPEN_ABOVE`` (m), the port is uncovered, the cushion is
    at p0 and its air charge follows the volume; the energy it held is lost through the
    port. A hammer lifted off its work (chisel extended) so idles instead of pressing
    the housing back through a sealed cushion.
``<numeric name="hav:restitution:TENDON" data="E"/>``
    The coefficient of restitution of a one-sided contact (a dead-band tendon spring):
    a hysteretic damping force k d chi d'/v_in (:func:`hysteresis_factor`), acting only
    while the contact is closed and never pulling, where v_in is the closing speed at
    the onset of that contact.
``<numeric name="hav:friction:TENDON" data="F V_SLIP"/>``
    Dry (Coulomb) friction of a sliding seal or guide, along the tendon: a force
    -F tanh(v / V_SLIP) against its velocity v, F (N) the sliding force. The tanh
    regularizes the stick: below V_SLIP (m/s) the force falls smoothly to zero, which an
    explicit integrator needs (a true stick-slip switch is a discontinuity RK4 cannot
    step across to its order). F = 0 is no friction.

The compiled kernel (:mod:`hav_sim.engine._tool_kernel`, run by :mod:`hav_sim.engine.native`) adds
these forces inside MuJoCo's passive-force callback, so that they are evaluated at every
Runge-Kutta stage (stage-consistent, like MuJoCo's own springs); :func:`program` writes
the elements into the form it reads. The powers of every element are integrated by
MuJoCo's RK4 itself, as activations (:mod:`hav_sim.engine.coupled`), which makes the energy
ledger consistent with the integration to the integrator's order.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import mujoco
import numpy as np

from hav_sim.model import annotations
from hav_sim.errors import HavSimError

#: Physical range of the polytropic exponent: isothermal (1) to adiabatic monatomic (5/3).
GAS_EXPONENT_RANGE = (1.0, 5.0 / 3.0)
#: The cushion is taken as collapsed (the model no longer holds) below this volume ratio.
MIN_VOLUME_RATIO = 0.05
#: Closing speeds below this (m/s) are taken as this when scaling contact damping: a
#: contact that settles (a resting chisel) would otherwise get an unbounded damper.
MIN_CLOSING_SPEED = 0.5
#: Largest friction slip speed (m/s): a wider regularization is viscous damping, not dry friction.
MAX_SLIP_SPEED = 0.1


def crank_offset(theta, r: float, l: float):
    """Piston offset s (m) from its rearmost position, and ds/dtheta, of a slider-crank.

    theta = 0 is the piston's rearmost position (crank pin on the far side of the crank
    centre): s = r (1 - cos theta) + sqrt(l^2 - r^2 sin^2 theta) - l

    Parameters
    ----------
    theta : float or ndarray
        Crank angle, rad.
    r : float
        Crank radius, m.
    l : float
        Connecting-rod length, m (> r).

    Returns
    -------
    s : float or ndarray
        Piston offset, m.
    ds : float or ndarray
        ds/dtheta, m/rad.

    Examples
    --------
    >>> s, ds = crank_offset(np.pi, 0.01, 0.05)
    >>> round(float(s), 12), round(float(ds), 12)
    (0.02, 0.0)
    """
    sin, cos = np.sin(theta), np.cos(theta)
    root = np.sqrt(l * l - (r * sin) ** 2)
    return r * (1.0 - cos) + root - l, r * sin * (1.0 - r * cos / root)


def gas_force(dl, area: float, length0: float, p0: float, n: float, charge=None):
    """Force (N) of a polytropic cushion along its length change ``dl`` (m).

    F = A p0 [(l_c / (L0 + dl))^n - 1]: positive (pushing the ends apart) when compressed.
    ``charge`` l_c is the cushion length at which the enclosed air is at p0 (default L0);
    a vent resets it.

    Parameters
    ----------
    dl : float or ndarray
        Length change of the cushion, m (negative: compressed).
    area : float
        Piston area, m^2.
    length0 : float
        Cushion length L0, m.
    p0 : float
        Pressure at l_c, Pa.
    n : float
        Polytropic exponent.
    charge : float or ndarray, optional
        l_c, m (default ``length0``).

    Returns
    -------
    float or ndarray
        Force, N.

    Examples
    --------
    >>> float(gas_force(0.0, 1e-3, 0.02, 1e5, 1.4))
    0.0
    """
    charge = length0 if charge is None else charge
    return area * p0 * ((charge / (length0 + dl)) ** n - 1.0)


def gas_energy(dl, area: float, length0: float, p0: float, n: float, charge=None):
    """Energy (J) stored in the cushion: the work done against ``gas_force`` from l = l_c.

    E = A p0 [l_c ((l_c / l)^(n-1) - 1) / (n - 1) + l - l_c], l = L0 + dl

    Parameters
    ----------
    dl, area, length0, p0, n, charge
        As for :func:`gas_force`.

    Returns
    -------
    float or ndarray
        Stored energy, J.
    """
    charge = length0 if charge is None else charge
    length = length0 + dl
    ratio = charge / length
    return area * p0 * (charge * (ratio ** (n - 1.0) - 1.0) / (n - 1.0) + length - charge)


def _rebound_balance(e: float, chi: float) -> float:
    """G(e, chi) / chi^2, zero at the restitution e of hysteresis factor chi.

    G = ln(1 + chi) - ln(1 - chi e) - chi (1 + e) = sum_k>=2 chi^k (e^k - (-1)^k) / k; for
    chi < 0.5 the series divided by chi^2 stays well conditioned as chi -> 0, where the
    logarithms cancel to rounding. G rises monotonically in e, and in chi it falls from 0
    and then rises: each has one root.
    """
    if chi >= 0.5:
        return (math.log1p(chi) - math.log1p(-chi * e) - chi * (1.0 + e)) / (chi * chi)
    total, power = 0.0, 1.0
    for k in range(2, 80):
        total += power * (e**k - (-1.0) ** k) / k
        power *= chi
    return total


def _bisect(f, lo: float, hi: float) -> float:
    """The root of f between lo and hi, where f changes sign, to rounding.

    Bisection on closed forms is exact enough and fast here, and keeps scipy.optimize
    (a large share of a run's start-up) out of the run path.
    """
    f_lo = f(lo)
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        if mid in (lo, hi):
            break
        f_mid = f(mid)
        if (f_mid < 0.0) == (f_lo < 0.0):
            lo, f_lo = mid, f_mid
        else:
            hi = mid
    return 0.5 * (lo + hi)


def restitution(chi: float) -> float:
    """Restitution of the contact F = k d (1 + chi d' / v_in) (linear spring, never pulling).

    In units of the contact's own time sqrt(mu / k) and of v_in the impact is
    x'' = -x (1 + chi x'), x(0) = 0, x'(0) = 1, whatever k, mu and v_in: e depends on chi
    alone. Along the trajectory v dv/dx = -x (1 + chi v), which integrates in closed form
    to v / chi - ln(1 + chi v) / chi^2 + x^2 / 2 = const; the contact ends at x = 0 with
    v = -e, so e is the root in (0, min(1, 1/chi)) of
    ln((1 + chi) / (1 - chi e)) = chi (1 + e). (The force never vanishes before x = 0:
    v = -1/chi is a fixed point of the trajectory, approached but not crossed.)

    Parameters
    ----------
    chi : float
        Hysteresis factor, >= 0.

    Returns
    -------
    float
        Coefficient of restitution e, in (0, 1].

    Raises
    ------
    HavSimError
        If ``chi`` is negative.

    Examples
    --------
    >>> restitution(0.0)
    1.0
    >>> round(restitution(hysteresis_factor(0.6)), 9)
    0.6
    """
    if chi < 0.0:
        raise HavSimError(f"hysteresis factor must be >= 0, got {chi!r}")
    if chi == 0.0:
        return 1.0
    if chi < 0.5:
        return _bisect(lambda e: _rebound_balance(e, chi), 0.0, 1.0)
    # With u = 1 - chi e the balance reads u - ln u = 1 + chi - ln(1 + chi); solved for
    # ln u, which stays representable when e approaches 1 / chi (u -> exp(-chi)).
    c = 1.0 + chi - math.log1p(chi)
    w = _bisect(lambda w: math.exp(w) - w - c, -c - 1.0, 0.0)
    return -math.expm1(w) / chi


def hysteresis_factor(e: float) -> float:
    """chi that gives restitution ``e`` (inverts :func:`restitution`).

    The form is Hunt & Crossley's (1975), as used by Flores et al. (2011, Multibody
    Syst. Dyn. 25, 357), with chi solved exactly for a linear contact spring: the root in
    chi of the same closed-form balance. The dissipative term grows from zero with the
    depth, so the force is continuous at the onset, unlike a Kelvin-Voigt dashpot, whose
    jump c v_in costs an explicit integrator its accuracy.

    Parameters
    ----------
    e : float
        Coefficient of restitution, in [0.05, 1].

    Returns
    -------
    float
        The hysteresis factor chi, >= 0.

    Raises
    ------
    HavSimError
        If ``e`` is outside [0.05, 1].
    """
    if not 0.05 <= e <= 1.0:
        raise HavSimError(f"restitution coefficient must be in [0.05, 1], got {e!r}")
    if e == 1.0:
        return 0.0
    return _bisect(lambda chi: _rebound_balance(e, chi), 0.0, (1.0 - 1e-12) / e)


def contact_force(depth, rate, v_in, k: float, chi: float):
    """Force of a restitution contact, pushing its parts apart (N): the kernel's law in NumPy.

    F = k d max(1 + chi d' / v_in, 0) for depth d > 0 (0 when open), with d' = -``rate``:
    the spring k d and its hysteretic part, which never makes the contact pull.

    Parameters
    ----------
    depth : float or ndarray
        Penetration d, m (> 0 in contact).
    rate : float or ndarray
        Rate of the contact tendon's length, m/s (< 0 while closing).
    v_in : float or ndarray
        Closing speed at the onset, m/s (> 0).
    k : float
        Contact stiffness, N/m.
    chi : float
        Hysteresis factor (:func:`hysteresis_factor`).

    Returns
    -------
    float or ndarray
        The contact force, N, >= 0.

    Examples
    --------
    >>> float(contact_force(1e-4, -1.0, 2.0, 1e7, 0.5))  # closing: 1e3 N x (1 + 0.25)
    1250.0
    >>> float(contact_force(-1e-4, -1.0, 2.0, 1e7, 0.5))  # open
    0.0
    """
    return np.where(np.asarray(depth) > 0, k * depth * np.maximum(1.0 - chi * rate / v_in, 0.0), 0.0)


@dataclass
class Element:
    """One callback element bound to a tendon of the compiled model."""

    kind: str  # gas, crank, restitution, friction or vent
    tendon: str
    tid: int
    params: tuple
    dofs: np.ndarray = field(default_factory=lambda: np.zeros(0, int))
    coefs: np.ndarray = field(default_factory=lambda: np.zeros(0))


def _tendon_terms(model: mujoco.MjModel, tid: int) -> tuple[np.ndarray, np.ndarray]:
    """The dofs a fixed tendon spans and its coefficient on each."""
    adr, num = model.tendon_adr[tid], model.tendon_num[tid]
    dofs = np.array([model.jnt_dofadr[model.wrap_objid[w]] for w in range(adr, adr + num)], int)
    return dofs, np.array(model.wrap_prm[adr : adr + num], float)


def elements(model: mujoco.MjModel) -> list[Element]:
    """The ``hav:gas``, ``hav:crank``, ``hav:restitution``, ``hav:friction`` and ``hav:vent`` elements of a model.

    Parameters
    ----------
    model : mujoco.MjModel
        A compiled tool model.

    Returns
    -------
    list of Element
        Every element, its values checked (a contact's completed).

    Raises
    ------
    HavSimError
        On an element that names a missing tendon or has non-physical values.
    """
    out = []
    for kind, count in (("gas", 5), ("crank", 4), ("restitution", 1), ("friction", 2)):
        for tendon, vals in annotations.model_numerics(model, kind).items():
            name = f"hav:{kind}:{tendon}"
            tid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_TENDON, tendon)
            if tid < 0:
                raise HavSimError(f"model numeric {name!r}: tendon {tendon!r} does not exist")
            if len(vals) != count:
                raise HavSimError(f"model numeric {name!r}: expected {count} values, got {len(vals)}")
            dofs, coefs = _tendon_terms(model, tid)
            out.append(Element(kind, tendon, tid, _checked(model, kind, name, tid, vals), dofs, coefs))
    for tendon, data in annotations.model_texts(model, "vent").items():
        gas = next((e for e in out if e.kind == "gas" and e.tendon == tendon), None)
        words = data.split()
        travel = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_TENDON, words[0]) if words else -1
        if gas is None or len(words) != 2 or travel < 0:
            raise HavSimError(
                f"model text 'hav:vent:{tendon}': needs a hav:gas element of that tendon and "
                "data 'TRAVEL_TENDON OPEN_ABOVE'"
            )
        out.append(Element("vent", gas.tendon, travel, (float(words[1]), gas.tid)))
    return out


def friction_acts(e: Element) -> bool:
    """Whether a friction element exerts a force: one of 0 N is left out of the kernel and the ledger.

    Parameters
    ----------
    e : Element
        A tool element.

    Returns
    -------
    bool
        True for a friction element with a force above 0 N.
    """
    return e.kind == "friction" and e.params[0] > 0.0


def _checked(model: mujoco.MjModel, kind: str, name: str, tid: int, vals: tuple) -> tuple:
    """An element's values, checked for what its compiled force needs; a contact's completed."""
    if kind == "gas":
        area, length0, p0, n, charge0 = vals
        lo, hi = GAS_EXPONENT_RANGE
        if not lo <= n <= hi:
            raise HavSimError(
                f"n_gas (polytropic exponent of {name.split(':')[2]}): {n:g} is not physical; "
                f"allowed {lo:g} (isothermal) to {hi:.3g} (adiabatic, monatomic)"
            )
        if min(area, length0, p0, charge0) <= 0:
            raise HavSimError(f"model numeric {name!r}: area, lengths and pressure must be positive")
        return vals
    if kind == "crank":
        r, l, k, c = vals
        if not 0 < r < l or k <= 0 or c < 0:
            raise HavSimError(
                f"model numeric {name!r}: need 0 < crank radius < rod length, drive stiffness > 0 and damping >= 0"
            )
        return vals
    if kind == "friction":
        force, slip = vals
        if not (math.isfinite(force) and force >= 0.0 and 0.0 < slip <= MAX_SLIP_SPEED):
            raise HavSimError(
                f"model numeric {name!r}: need a sliding force >= 0 N and a slip speed in "
                f"(0, {MAX_SLIP_SPEED:g}] m/s, got {force:g} N, {slip:g} m/s"
            )
        return vals
    k = float(np.ravel(model.tendon_stiffness[tid])[0])
    lo_band, hi_band = model.tendon_lengthspring[tid]
    if not hi_band > lo_band:
        raise HavSimError(
            f'model numeric {name!r}: tendon {name.split(":")[2]!r} must be one-sided (springlength="-gap 1e9")'
        )
    return (vals[0], k, hysteresis_factor(vals[0]), float(lo_band))


#: Layout constants shared with the compiled kernel (:mod:`hav_sim.engine._tool_kernel`).
KERNEL_MAGIC = 4.74711e7  # marks a numeric block as a tool program
#: The model's custom numeric that holds the program (not ``hav:``: no element annotation).
KERNEL_NUMERIC = "hav_sim:tool_program"
KERNEL_HEADER = 12
#: Scratch slots of the header (``mjData.userdata``, zero at the start of every rollout): the
#: RK4 stage counter, 1 once the kernel has accepted the program and loaded its state, and
#: how often and first when (s) the cushion collapsed in that rollout.
KERNEL_STAGE, KERNEL_LOADED, KERNEL_COLLAPSED_COUNT, KERNEL_COLLAPSED_TIME = 8, 9, 10, 11
KERNEL_GAS, KERNEL_CRANK, KERNEL_CONTACT, KERNEL_DAMPER, KERNEL_FRICTION = 1, 2, 3, 4, 5


def _terms(e: Element) -> list[float]:
    out = [float(len(e.dofs))]
    for dof, coef in zip(e.dofs, e.coefs):
        out += [float(dof), float(coef)]
    return out


def program(
    model: mujoco.MjModel, els: list[Element], omega: float, act: dict[str, int], first_actuator: int
) -> np.ndarray:
    """The kernel's program for a tool model: header, one record per element, rate slots.

    Parameters
    ----------
    model : mujoco.MjModel
        The stepped model (tendon ids, dampers).
    els : list of Element
        Its elements (:func:`elements`).
    omega : float
        Crank speed, rad/s.
    act : dict
        Accumulator name -> index in ``mjData.act``; its order is that of the accumulator
        actuators, the first of which is actuator ``first_actuator``.
    first_actuator : int
        The id of the first accumulator actuator.

    Returns
    -------
    ndarray
        The program (:func:`write_program` puts it into the model; see the kernel's record
        layouts). Its scratch slots are zero: the kernel keeps them in ``mjData.userdata``.
    """
    slot = {name: i for i, name in enumerate(act)}
    vents = {e.params[1]: e for e in els if e.kind == "vent"}
    records = []
    for e in els:
        rec = _record(e, act, slot, vents)
        if rec is not None:
            rec[1] = len(rec)
            records.append(rec)
    for i in range(model.ntendon):
        c = float(np.ravel(model.tendon_damping[i])[0])
        if c > 0:
            name = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_TENDON, i)
            records.append([KERNEL_DAMPER, 5, i, c, slot[f"loss:{name}"]])
    body = [x for rec in records for x in rec]
    rates = KERNEL_HEADER + len(body)
    size = rates + len(act)
    header = [KERNEL_MAGIC, size, omega, len(records), rates, first_actuator, MIN_VOLUME_RATIO, MIN_CLOSING_SPEED]
    header += [0.0] * (KERNEL_HEADER - len(header))
    return np.array(header + body + [0.0] * len(act), dtype=float)


def _record(e: Element, act: dict[str, int], slot: dict[str, int], vents: dict) -> list | None:
    """One element's kernel record, its length field still 0 (None: the element has no record)."""
    if e.kind == "gas":
        v = vents.get(e.tid)
        return [
            KERNEL_GAS,
            0,
            e.tid,
            *e.params[:4],
            v.tid if v else -1,
            v.params[0] if v else 0.0,
            act[f"charge:{e.tendon}"],
            act.get(f"loss:{e.tendon}_vent", 0),
            act.get(f"port:{e.tendon}", -1),
            0.0,
            *_terms(e),
        ]
    if e.kind == "crank":
        return [KERNEL_CRANK, 0, e.tid, *e.params, slot["motor_work"], slot[f"loss:{e.tendon}"], *_terms(e)]
    if e.kind == "restitution":
        return [
            KERNEL_CONTACT,
            0,
            e.tid,
            *e.params[1:],
            0.0,
            act[f"v_in:{e.tendon}"],
            slot[f"loss:{e.tendon}"],
            *_terms(e),
        ]
    if friction_acts(e):
        return [KERNEL_FRICTION, 0, e.tid, *e.params, slot[f"loss:{e.tendon}"], *_terms(e)]
    return None


def write_program(model: mujoco.MjModel, program: np.ndarray) -> None:
    """Put the kernel's program into the model's numeric :data:`KERNEL_NUMERIC`.

    Parameters
    ----------
    model : mujoco.MjModel
        A stepped tool model, with the program's space (``coupled.add_accumulators``).
    program : ndarray
        From :func:`program`.

    Raises
    ------
    HavSimError
        If the model has no space of the program's size, or too little ``mjData.userdata``
        for the kernel's scratch.
    """
    i = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_NUMERIC, KERNEL_NUMERIC)
    size = int(model.numeric_size[i]) if i >= 0 else 0
    if size != program.size or model.nuserdata < program.size:
        raise HavSimError(
            f"model: the tool kernel needs numeric {KERNEL_NUMERIC!r} and nuserdata of {program.size} "
            f"(coupled.add_accumulators), got {size} and {model.nuserdata}"
        )
    adr = int(model.numeric_adr[i])
    model.numeric_data[adr : adr + size] = program
