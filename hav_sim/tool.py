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

:class:`ToolForces` adds these forces inside MuJoCo's passive-force callback, so that
they are evaluated at every Runge-Kutta stage (stage-consistent, like MuJoCo's own
springs), and integrates the power of every element with the same RK4 weights, which
makes the energy ledger consistent with the integration to the integrator's order.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import mujoco
import numpy as np
from scipy import integrate, optimize

from hav_sim.errors import HavSimError

#: Physical range of the polytropic exponent: isothermal (1) to adiabatic monatomic (5/3).
GAS_EXPONENT_RANGE = (1.0, 5.0 / 3.0)
#: The cushion is taken as collapsed (the model no longer holds) below this volume ratio.
MIN_VOLUME_RATIO = 0.05
#: Closing speeds below this (m/s) are taken as this when scaling contact damping: a
#: contact that settles (a resting chisel) would otherwise get an unbounded damper.
MIN_CLOSING_SPEED = 0.5
_RK4_WEIGHTS = (1.0 / 6.0, 1.0 / 3.0, 1.0 / 3.0, 1.0 / 6.0)


def crank_offset(theta, r: float, l: float):
    """Piston offset s (m) from its rearmost position, and ds/dtheta, of a slider-crank.

    theta = 0 is the piston's rearmost position (crank pin on the far side of the crank
    centre): s = r (1 - cos theta) + sqrt(l^2 - r^2 sin^2 theta) - l
    """
    sin, cos = np.sin(theta), np.cos(theta)
    root = np.sqrt(l * l - (r * sin) ** 2)
    return r * (1.0 - cos) + root - l, r * sin * (1.0 - r * cos / root)


def gas_force(dl, area: float, length0: float, p0: float, n: float, charge=None):
    """Force (N) of a polytropic cushion along its length change ``dl`` (m).

    F = A p0 [(l_c / (L0 + dl))^n - 1]: positive (pushing the ends apart) when compressed.
    ``charge`` l_c is the cushion length at which the enclosed air is at p0 (default L0);
    a vent resets it.
    """
    charge = length0 if charge is None else charge
    return area * p0 * ((charge / (length0 + dl)) ** n - 1.0)


def gas_energy(dl, area: float, length0: float, p0: float, n: float, charge=None):
    """Energy (J) stored in the cushion: the work done against ``gas_force`` from l = l_c.

    E = A p0 [l_c ((l_c / l)^(n-1) - 1) / (n - 1) + l - l_c], l = L0 + dl
    """
    charge = length0 if charge is None else charge
    length = length0 + dl
    ratio = charge / length
    return area * p0 * (charge * (ratio ** (n - 1.0) - 1.0) / (n - 1.0) + length - charge)


def restitution(chi: float) -> float:
    """Restitution of the contact F = k d (1 + chi d' / v_in) (linear spring, never pulling).

    In units of the contact's own time sqrt(mu / k) and of v_in the impact is
    x'' = -x (1 + chi x'), x(0) = 0, x'(0) = 1, whatever k, mu and v_in: e depends on chi
    alone. It ends when the force vanishes (x = 0, or x' = -1/chi on the way out).
    """
    if chi == 0.0:
        return 1.0

    def rhs(_, y):
        return [y[1], -y[0] * (1.0 + chi * y[1])]

    def released(_, y):
        return y[0] * (1.0 + chi * y[1]) if y[1] < 0 else 1.0

    released.terminal, released.direction = True, -1
    sol = integrate.solve_ivp(rhs, (0.0, 50.0), [0.0, 1.0], events=released, rtol=1e-11, atol=1e-13,
                              max_step=0.01)
    return float(-sol.y_events[0][0][1])


def hysteresis_factor(e: float) -> float:
    """chi that gives restitution ``e`` (inverts :func:`restitution`).

    The form is Hunt & Crossley's (1975), as used by Flores et al. (2011, Multibody
    Syst. Dyn. 25, 357), with chi solved exactly for a linear contact spring. The
    dissipative term grows from zero with the depth, so the force is continuous at
    the onset, unlike a Kelvin-Voigt dashpot, whose jump c v_in costs an explicit
    integrator its accuracy.
    """
    if not 0.05 <= e <= 1.0:
        raise HavSimError(f"restitution coefficient must be in [0.05, 1], got {e!r}")
    if e == 1.0:
        return 0.0
    return float(optimize.brentq(lambda chi: restitution(chi) - e, 0.0, 200.0, xtol=1e-12))


@dataclass
class Element:
    """One callback element bound to a tendon of the compiled model."""

    kind: str  # gas, crank or contact
    tendon: str
    tid: int
    params: tuple
    dofs: np.ndarray = field(default_factory=lambda: np.zeros(0, int))
    coefs: np.ndarray = field(default_factory=lambda: np.zeros(0))


def _tendon_terms(model: mujoco.MjModel, tid: int) -> tuple[np.ndarray, np.ndarray]:
    adr, num = model.tendon_adr[tid], model.tendon_num[tid]
    dofs = np.array([model.jnt_dofadr[model.wrap_objid[w]] for w in range(adr, adr + num)], int)
    return dofs, np.array(model.wrap_prm[adr:adr + num], float)


def elements(model: mujoco.MjModel) -> list[Element]:
    """The ``hav:gas``, ``hav:crank`` and ``hav:restitution`` elements of a compiled model.

    Raises
    ------
    HavSimError
        On an element that names a missing tendon or has non-physical values.
    """
    out = []
    for i in range(model.nnumeric):
        name = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_NUMERIC, i)
        parts = name.split(":")
        if len(parts) != 3 or parts[0] != "hav" or parts[1] not in ("gas", "crank", "restitution"):
            continue
        kind, tendon = parts[1], parts[2]
        tid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_TENDON, tendon)
        if tid < 0:
            raise HavSimError(f"model numeric {name!r}: tendon {tendon!r} does not exist")
        adr, size = model.numeric_adr[i], model.numeric_size[i]
        vals = tuple(float(v) for v in model.numeric_data[adr:adr + size])
        want = {"gas": 5, "crank": 4, "restitution": 1}[kind]
        if len(vals) != want:
            raise HavSimError(f"model numeric {name!r}: expected {want} values, got {len(vals)}")
        dofs, coefs = _tendon_terms(model, tid)
        if kind == "gas":
            area, length0, p0, n, charge0 = vals
            lo, hi = GAS_EXPONENT_RANGE
            if not lo <= n <= hi:
                raise HavSimError(f"n_gas (polytropic exponent of {tendon}): {n:g} is not physical; "
                                  f"allowed {lo:g} (isothermal) to {hi:.3g} (adiabatic, monatomic)")
            if min(area, length0, p0, charge0) <= 0:
                raise HavSimError(f"model numeric {name!r}: area, lengths and pressure must be positive")
        elif kind == "crank":
            r, l, k, c = vals
            if not 0 < r < l or k <= 0 or c < 0:
                raise HavSimError(f"model numeric {name!r}: need 0 < crank radius < rod length, "
                                  "drive stiffness > 0 and damping >= 0")
        else:
            k = float(np.ravel(model.tendon_stiffness[tid])[0])
            lo_band, hi_band = model.tendon_lengthspring[tid]
            if not hi_band > lo_band:
                raise HavSimError(f"model numeric {name!r}: tendon {tendon!r} must be one-sided "
                                  "(springlength=\"-gap 1e9\")")
            vals = (vals[0], k, hysteresis_factor(vals[0]), float(lo_band))
        out.append(Element(kind, tendon, tid, vals, dofs, coefs))
    for i in range(model.ntext):
        name = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_TEXT, i)
        if not name.startswith("hav:vent:"):
            continue
        gas = next((e for e in out if e.kind == "gas" and e.tendon == name.split(":", 2)[2]), None)
        adr, size = model.text_adr[i], model.text_size[i]
        words = bytes(model.text_data[adr:adr + size]).split(b"\0")[0].decode().split()
        travel = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_TENDON, words[0]) if words else -1
        if gas is None or len(words) != 2 or travel < 0:
            raise HavSimError(f"model text {name!r}: needs a hav:gas element of that tendon and "
                              "data 'TRAVEL_TENDON OPEN_ABOVE'")
        out.append(Element("vent", gas.tendon, travel, (float(words[1]), gas.tid)))
    return out


class ToolForces:
    """Passive-force callback for a tool's gas, crank and contact elements.

    Install with ``mujoco.set_mjcb_passive(forces)`` while stepping one model; MuJoCo calls
    it at each of RK4's four stages. While ``integrating`` is true, every call is taken
    as the next RK4 stage and the element powers are accumulated with the RK4 weights:
    ``work_motor`` (crank), ``loss[name]`` (dissipation of each tendon damper and of each
    contact's dashpot and the drive train), per the step ``h``.

    Parameters
    ----------
    model : mujoco.MjModel
    omega : float
        Crank speed (rad/s).
    dampers : sequence of str
        Tendons with MuJoCo dampers whose dissipation is accumulated too.
    """

    def __init__(self, model: mujoco.MjModel, omega: float, dampers=()):
        self.elements = elements(model)
        self.omega = float(omega)
        self.h = float(model.opt.timestep)
        self.integrating = False
        self.stage = 0
        self.work_motor = 0.0
        self.loss: dict[str, float] = {e.tendon: 0.0 for e in self.elements if e.kind != "gas"}
        self.dampers = [(t, mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_TENDON, t),
                         float(np.ravel(model.tendon_damping[mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_TENDON, t)])[0]))
                        for t in dampers]
        self.loss.update({t: 0.0 for t, _, _ in self.dampers})
        self.collapsed_at: float | None = None
        self.on_stage0 = None  # optional hook(data), called at the first stage of each step
        self._data = None
        self._gas = [e for e in self.elements if e.kind == "gas"]
        vents = {e.tendon: e for e in self.elements if e.kind == "vent"}
        #: Air charge of each cushion: the length at which it holds p0 (m); vents reset it.
        self.charge = {e.tendon: e.params[4] for e in self._gas}
        self.vent_open = {e.tendon: False for e in self._gas}
        self.loss.update({f"{e.tendon}_vent": 0.0 for e in self._gas if e.tendon in vents})
        self._crank = [e for e in self.elements if e.kind == "crank"]
        self._contacts = [e for e in self.elements if e.kind == "restitution"]
        # Plain-float tuples: the callback runs four times a step, so it avoids numpy.
        self._fast_gas = [(e.tid, e.tendon, list(zip(e.dofs.tolist(), e.coefs.tolist())), *e.params[:4],
                           vents[e.tendon].tid if e.tendon in vents else -1,
                           vents[e.tendon].params[0] if e.tendon in vents else 0.0) for e in self._gas]
        self._fast_crank = [(e.tid, e.tendon, list(zip(e.dofs.tolist(), e.coefs.tolist())), *e.params)
                            for e in self._crank]
        self._fast_contacts = [(e.tid, e.tendon, list(zip(e.dofs.tolist(), e.coefs.tolist())), *e.params[1:])
                               for e in self._contacts]
        #: Closing speed at the onset of each contact now closed (m/s), None when open.
        self.v_in: dict[str, float | None] = {e.tendon: None for e in self._contacts}
        #: Total force of each contact (N, pushing apart) at the last evaluation outside a step.
        self.contact_force: dict[str, float] = {e.tendon: 0.0 for e in self._contacts}

    def _bind(self, data: mujoco.MjData) -> None:
        # MjData's array attributes build a new numpy view on every access; keep them.
        self._data = data
        self._views = (data.ten_length, data.ten_velocity, data.qfrc_passive)

    def __call__(self, model: mujoco.MjModel, data: mujoco.MjData) -> None:
        if data is not self._data:
            self._bind(data)
        ten_length, ten_velocity, qfrc = self._views
        L, Ld = ten_length.tolist(), ten_velocity.tolist()
        integrating = self.integrating
        w = 0.0
        if integrating:
            w = _RK4_WEIGHTS[self.stage] * self.h
            if self.stage == 0 and self.on_stage0 is not None:
                self.on_stage0(data)
            self.stage = (self.stage + 1) % 4
        forces = {}
        for tid, name, terms, area, length0, p0, n, travel, open_above in self._fast_gas:
            length = length0 + L[tid]
            if travel >= 0:
                # The port is decided once a step, at its first stage, and held for the
                # step: a switch inside a step would break RK4's smoothness assumption.
                if integrating and self.stage == 1:  # this call is a step's first stage
                    is_open = L[travel] > open_above
                    if is_open and not self.vent_open[name]:
                        self.loss[f"{name}_vent"] += float(gas_energy(L[tid], area, length0, p0, n, self.charge[name]))
                    self.vent_open[name] = is_open
                if self.vent_open[name]:
                    if integrating and self.stage == 1:
                        self.charge[name] = length
                    continue
            if length < MIN_VOLUME_RATIO * length0:
                if self.collapsed_at is None:
                    self.collapsed_at = float(data.time)
                length = MIN_VOLUME_RATIO * length0
            f = area * p0 * ((self.charge[name] / length) ** n - 1.0)
            for dof, coef in terms:
                forces[dof] = forces.get(dof, 0.0) + f * coef
        if self._fast_crank:
            theta = self.omega * data.time
            sin, cos = math.sin(theta), math.cos(theta)
        for tid, name, terms, r, l, k, c in self._fast_crank:
            root = math.sqrt(l * l - r * r * sin * sin)
            s = r * (1.0 - cos) + root - l
            ds = r * sin * (1.0 - r * cos / root) * self.omega
            rate = ds - Ld[tid]
            f = k * (s - L[tid]) + c * rate
            for dof, coef in terms:
                forces[dof] = forces.get(dof, 0.0) + f * coef
            if integrating:
                self.work_motor += w * f * ds
                self.loss[name] += w * c * rate * rate
        v_in = self.v_in
        contact_force = self.contact_force
        if not integrating:
            for name in contact_force:
                contact_force[name] = 0.0
        for tid, name, terms, k, chi, lo in self._fast_contacts:
            depth = lo - L[tid]
            if depth <= 0:
                if self.stage == 1 or not integrating:
                    v_in[name] = None
                continue
            v = Ld[tid]
            if v_in[name] is None:
                v_in[name] = max(-v, MIN_CLOSING_SPEED)
            # Spring k d (MuJoCo's dead-band tendon) plus this: the total never pulls.
            f = -k * depth * chi * v / v_in[name]
            if f < -k * depth:
                f = -k * depth
            for dof, coef in terms:
                forces[dof] = forces.get(dof, 0.0) + f * coef
            if integrating:
                self.loss[name] -= w * f * v
            else:
                contact_force[name] = k * depth + f
        for dof, f in forces.items():
            qfrc[dof] += f
        if integrating:
            loss = self.loss
            for t, tid, c in self.dampers:
                v = Ld[tid]
                loss[t] += w * c * v * v
