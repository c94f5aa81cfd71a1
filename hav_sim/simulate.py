"""Time-domain simulation of an assembly under a prescribed base motion.

How the drive is made exact
---------------------------
The driven coordinate b (``grip_z`` for a handle-driven run, ``fixture_z`` for a
fixture-driven one) is removed from the model that MuJoCo steps: its joint is deleted
and every tendon term on it is dropped. The free coordinates q are stepped in absolute
coordinates, except the slides a model lists in ``hav:moving_frame`` (the handle body
and cap on their stiff force-sensor links), which are stepped relative to the drive:
q = q_rel + e z_b with e = 1 for those. The stepped coordinates then obey exactly

    M q_rel'' + C q_rel' + K q_rel = -M e a_b - (C e + C_fb) v_b - (K e + K_fb) z_b,

with M, C, K and the coupling column read from the compiled full model (the driven
body carries no other body, M_fb = 0, checked; the pelvis stays grounded to the earth).
Why two kinds of coordinates: under a force held over each step, a coordinate tied to
the drive by a 5e7 N/m link would feel a staircase of k_h z_b forces whose ripple its
1.3 kHz mode answers (an error growing as h^3 k_h^2); in the moving frame that link
sees only the smooth inertial load. Conversely a distal segment that barely moves at
high frequency is best computed directly, not as the small difference q_rel + z_b.
The driven point's motion is the prescribed one by construction.

How the force enters a step (:func:`hold`): each coordinate carries an actuator with
integrator dynamics whose activation is its base-motion force and whose control is the
force's slope over the step. Under RK4 the force then varies linearly within each step
(a first-order hold through the knots f(t_k)) instead of being held constant; the Euler
family uses the activation at the start of the step, so there the knots sit at the step
midpoints t_k + h/2 (a zero-order hold). Either hold passes a sinusoid of frequency f
with the gain sinc(f h)^2 (first order) or sinc(f h) (zero order) and no phase shift;
since every excitation is a sum of sinusoids, the knots are taken from the excitation
with each phasor divided by that gain, so the hold passes every line exactly. What
remains are the hold's images at m/h +- f, which the output sampling folds back onto f:
about (f h)^2 relative for the first-order hold against (f h) for the zero-order one
(the accuracy table of ``tools/bench.py`` measures it). Steps run in C through
``mujoco.rollout``, one block at a time, on a model without sensors (the bare
simulation). At the output samples only, MuJoCo evaluates the sensors on a copy of the
model that has them, from the stepped state and the exact applied force at t_k (a
batched one-step rollout whose sensors are computed before its step), so logging costs
a small fraction of the stepping.

Channels (all SI; see :func:`channel_groups`): the prescribed drive motion,
accelerations at every declared output site and at the driving point, interface and
link forces, each damper's relative velocity and dissipated power, and an energy
ledger (input power, dissipation, stored energy, cumulative residual).
"""

from __future__ import annotations

import copy
from dataclasses import dataclass, field, replace
from typing import Iterator

import mujoco
import numpy as np
from mujoco import rollout

from hav_sim import conventions, linear
from hav_sim.assembly import Assembly
from hav_sim.errors import HavSimError
from hav_sim.excitation import Excitation

INTEGRATORS = {
    "RK4": mujoco.mjtIntegrator.mjINT_RK4,
    "Euler": mujoco.mjtIntegrator.mjINT_EULER,
    "implicitfast": mujoco.mjtIntegrator.mjINT_IMPLICITFAST,
    "implicit": mujoco.mjtIntegrator.mjINT_IMPLICIT,
}
# Largest |h lambda| on the negative real axis / imaginary axis inside each method's
# stability region (RK4: 2.785 and 2.828; the Euler family is explicit in stiffness).
_STABILITY = {"RK4": 2.78, "Euler": 2.0, "implicitfast": 2.0, "implicit": 2.0}
_BADQACC = int(mujoco.mjtWarning.mjWARN_BADQACC)

# The accuracy "auto" timesteps are chosen for (see auto_timestep): FRF error at most
# ACCURACY_TOL up to ACCURACY_HZ (the analysis band's default upper edge) or the
# excitation's highest frequency, whichever is lower.
ACCURACY_TOL = 1e-3
ACCURACY_HZ = 1000.0
# Measured error laws (tools/bench.py accuracy table: handle-driven bent arm, multisine,
# every DPMI and transmissibility line against the frequency-domain core). RK4 with the
# compensated first-order hold: error = 6.7 (f h)^4 at the line frequency f (4.2e-5 at
# 500 Hz and 6.7e-4 at 1 kHz for h = 1e-4 s); the factor is rounded up to 10. The Euler
# family is first order in the fastest mode: error = 3.9 |lambda_max| h (3.7e-2 for
# h = 1e-5 s, |lambda_max| = 961 /s), at every frequency; rounded up to 5.
_RK4_FORCING_GAIN = 10.0
_EULER_MODE_GAIN = 5.0


@dataclass(frozen=True)
class Channel:
    name: str
    unit: str
    description: str = ""


@dataclass
class DrivenModel:
    """An assembly prepared for stepping: the free coordinates as their own MjModel.

    Attributes
    ----------
    assembly : Assembly
        The full assembly (driven coordinate included).
    model : mujoco.MjModel
        Free coordinates only, with the force actuators and the sensors (frame
        accelerations and velocities, tendon lengths and velocities); integrator and
        timestep set. This is what is stepped.
    integrator : str
    grip_site : str or None
        Site of the gripped surface: the first driving point, else a site on ``grip``.
    coupling_z, coupling_v, coupling_a : ndarray, shape (nv,)
        Generalized force per unit driven displacement, velocity and acceleration
        (K e + K_fb, C e + C_fb, M e) in the stepped model's coordinate order.
    frame : ndarray, shape (nv,)
        e: 1 for the coordinates that ride with the moving frame, 0 otherwise.
    actuator_dof : ndarray of int, shape (nv,)
        The coordinate that each force actuator of ``model`` drives.
    """

    assembly: Assembly
    model: mujoco.MjModel
    integrator: str
    grip_site: str | None
    coupling_z: np.ndarray
    coupling_v: np.ndarray
    coupling_a: np.ndarray
    frame: np.ndarray
    lin: linear.LinearModel
    mass: np.ndarray
    actuator_dof: np.ndarray  # the coordinate each force actuator drives
    tendons: list[dict] = field(default_factory=list)
    sites: dict[str, dict] = field(default_factory=dict)
    outputs: dict[str, tuple[str, np.ndarray]] = field(default_factory=dict)
    driven_jac: dict[str, np.ndarray] = field(default_factory=dict)
    bodies: list[dict] = field(default_factory=list)

    @property
    def timestep(self) -> float:
        return float(self.model.opt.timestep)

    def forcing(self, z: np.ndarray, v: np.ndarray, a: np.ndarray) -> np.ndarray:
        """Generalized force (n, nv) of the base motion on the free coordinates."""
        return -(np.outer(z, self.coupling_z) + np.outer(v, self.coupling_v) + np.outer(a, self.coupling_a))


def _name(model, obj, i) -> str:
    return mujoco.mj_id2name(model, obj, i)


def prepare(asm: Assembly, integrator: str = "RK4", timestep: float | None = 1e-5) -> DrivenModel:
    """Build the stepped model of an assembly: driven joint removed, sensors added.

    ``timestep=None`` leaves the timestep to be set afterwards with :func:`set_timestep`
    (e.g. from :func:`auto_timestep`, which needs the prepared model's eigenvalues).

    Raises
    ------
    HavSimError
        If the integrator is unknown, the driven body carries other bodies, or the
        timestep is above the explicit stability limit of the assembled model.
    """
    if integrator not in INTEGRATORS:
        raise HavSimError(f"simulation.integrator: {integrator!r} is not allowed; choose one of {', '.join(INTEGRATORS)}")
    full = asm.model
    lin = linear.linearize(full, asm.driven)
    b, free = lin.driven, lin.free
    if np.any(np.abs(lin.M[free, b]) > 1e-12 * np.abs(lin.M).max()):
        raise HavSimError(f"model: the driven body of {asm.driven!r} must not carry other moving bodies")

    spec = asm.spec.copy()
    for tid in range(full.ntendon):
        name = _name(full, mujoco.mjtObj.mjOBJ_TENDON, tid)
        coef = linear.tendon_coefficients(full, name)
        if coef[b] == 0.0:
            continue
        wraps = [(lin.dof_names[i], float(coef[i])) for i in np.nonzero(coef)[0]]
        old = spec.tendon(name)
        stiffness, damping, springlength = old.stiffness.copy(), old.damping.copy(), old.springlength.copy()
        spec.delete(old)
        new = spec.add_tendon(name=name, stiffness=stiffness, damping=damping, springlength=springlength)
        for j, coef in wraps:
            if j != asm.driven:
                new.wrap_joint(j, coef)
    spec.delete(spec.joint(asm.driven))

    # The base-motion force enters through one integrator-dynamics actuator per
    # coordinate (activation = force, control = its slope; see the module notes).
    for joint in list(spec.joints):
        act = spec.add_actuator(name=f"hav_force:{joint.name}", target=joint.name,
                                trntype=mujoco.mjtTrn.mjTRN_JOINT, dyntype=mujoco.mjtDyn.mjDYN_INTEGRATOR,
                                gaintype=mujoco.mjtGain.mjGAIN_FIXED, biastype=mujoco.mjtBias.mjBIAS_NONE)
        act.gainprm[0] = 1.0
        act.ctrllimited = act.actlimited = mujoco.mjtLimited.mjLIMITED_FALSE
    spec.option.integrator = INTEGRATORS[integrator]
    if timestep is not None:
        spec.option.timestep = timestep
    spec.option.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_AUTORESET)

    ann = asm.annotations
    grip_site = next(iter(ann.contacts.values()))[0] if ann.contacts else _site_on_grip(full)
    site_names = sorted({s for s, _ in ann.outputs.values()} | {s for s, _ in ann.contacts.values()}
                        | ({grip_site} if grip_site else set()))
    for s in site_names:
        spec.add_sensor(name=f"acc:{s}", type=mujoco.mjtSensor.mjSENS_FRAMELINACC,
                        objtype=mujoco.mjtObj.mjOBJ_SITE, objname=s)
        spec.add_sensor(name=f"vel:{s}", type=mujoco.mjtSensor.mjSENS_FRAMELINVEL,
                        objtype=mujoco.mjtObj.mjOBJ_SITE, objname=s)
    tendon_names = [_name(full, mujoco.mjtObj.mjOBJ_TENDON, t) for t in range(full.ntendon)]
    for t in tendon_names:
        spec.add_sensor(name=f"len:{t}", type=mujoco.mjtSensor.mjSENS_TENDONPOS, objtype=mujoco.mjtObj.mjOBJ_TENDON, objname=t)
        spec.add_sensor(name=f"vel:{t}", type=mujoco.mjtSensor.mjSENS_TENDONVEL, objtype=mujoco.mjtObj.mjOBJ_TENDON, objname=t)
    model = _compile(spec, asm.name)
    _skip_empty_constraint_stage(model)

    names = linear.dof_names(model)
    full_free = [lin.dof_names[i] for i in free]
    if list(names) != full_free:
        raise HavSimError("model: coordinate order changed when the driven joint was removed")
    order = [lin.dof_names.index(n) for n in names]
    mass = np.zeros((model.nv, model.nv))
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    mujoco.mj_fullM(model, data, mass)

    e_full = _frame_vector(full, ann, asm.driven)
    e = e_full[order]
    ix = np.ix_(order, order)
    dm = DrivenModel(asm, model, integrator, grip_site,
                     coupling_z=lin.K[ix] @ e + lin.K[order, b], coupling_v=lin.C[ix] @ e + lin.C[order, b],
                     coupling_a=lin.M[ix] @ e, frame=e, lin=lin, mass=mass,
                     actuator_dof=model.jnt_dofadr[model.actuator_trnid[:, 0]].copy())
    for t in tendon_names:
        coef = linear.tendon_coefficients(full, t)
        k, c = linear.tendon_stiffness_damping(full, t)
        rotational = all(full.jnt_type[full.dof_jntid[i]] == int(mujoco.mjtJoint.mjJNT_HINGE)
                         for i in np.nonzero(coef)[0])
        dm.tendons.append({
            # beta: the tendon's term on the driven coordinate (input power);
            # gamma: its stretch per unit translation of the moving frame.
            "name": t, "k": k, "c": c, "beta": float(coef[b]), "gamma": float(coef @ e_full), "coef_full": coef,
            "len": _sensor(model, f"len:{t}"),
            "vel": _sensor(model, f"vel:{t}"),
            "rate_unit": "rad/s" if rotational else "m/s",
        })
    for s in site_names:
        sid = mujoco.mj_name2id(full, mujoco.mjtObj.mjOBJ_SITE, s)
        jac = np.zeros((3, full.nv))
        fdata = mujoco.MjData(full)
        mujoco.mj_forward(full, fdata)
        mujoco.mj_jacSite(full, fdata, jac, None, sid)
        jac_stepped = np.zeros((3, model.nv))
        mujoco.mj_jacSite(model, data, jac_stepped, None, mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, s))
        dm.sites[s] = {
            "adr": _sensor(model, f"acc:{s}"),
            "vel": _sensor(model, f"vel:{s}"),
            "frame": jac @ e_full,  # site motion per unit translation of the moving frame
            "mass": float(full.body_mass[full.site_bodyid[sid]]),
            # site acceleration per unit generalized force (J M^-1): see run()
            "per_force": jac_stepped @ np.linalg.inv(mass),
        }
    for name, (site, axis) in ann.outputs.items():
        dm.outputs[name] = (site, ann.axes[axis])
    fdata = mujoco.MjData(full)
    mujoco.mj_forward(full, fdata)
    for bid in range(1, full.nbody):
        jp, jr = np.zeros((3, full.nv)), np.zeros((3, full.nv))
        mujoco.mj_jacBody(full, fdata, jp, jr, bid)
        dm.bodies.append({"name": _name(full, mujoco.mjtObj.mjOBJ_BODY, bid), "pos": fdata.xpos[bid].copy(),
                          "quat": fdata.xquat[bid].copy(), "jacp": jp, "jacr": jr})
    if timestep is not None:
        set_timestep(dm, timestep)
    return dm


def _frame_vector(model: mujoco.MjModel, ann: conventions.Annotations, driven: str) -> np.ndarray:
    """e: 1 for the driven coordinate and the ``hav:moving_frame`` slides, 0 elsewhere."""
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    e = np.zeros(model.nv)
    for name in (driven,) + ann.moving_frame:
        j = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, name)
        if j < 0 or model.jnt_type[j] != int(mujoco.mjtJoint.mjJNT_SLIDE):
            raise HavSimError(f"model: hav:moving_frame joint {name!r} must be an existing slide joint")
        if abs(abs(float(data.xaxis[j] @ ann.axes["z"])) - 1.0) > 1e-12:
            raise HavSimError(f"model: hav:moving_frame joint {name!r} must slide along z_h")
        e[model.jnt_dofadr[j]] = float(data.xaxis[j] @ ann.axes["z"])
    return e


def _site_on_grip(model: mujoco.MjModel) -> str | None:
    """A site on the gripped body (e.g. the bare handle's cap accelerometer), if any."""
    bid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, conventions.GRIP_BODY)
    for sid in range(model.nsite):
        if model.site_bodyid[sid] == bid:
            return mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_SITE, sid)
    return None


def _compile(spec: mujoco.MjSpec, name: str) -> mujoco.MjModel:
    try:
        return spec.compile()
    except ValueError as exc:
        raise HavSimError(f"model {name}: MuJoCo rejected the stepped model: {str(exc).splitlines()[0]}") from None


def _skip_empty_constraint_stage(model: mujoco.MjModel) -> None:
    """Switch off MuJoCo's collision and constraint stages when nothing can use them.

    The biodynamic models have no contacts, limits or equality constraints, so these
    stages only cost time (about a fifth of an RK4 step of the bent arm); a model that
    has any of them keeps both.
    """
    touching = np.any(model.geom_contype) or np.any(model.geom_conaffinity)
    if model.neq or touching or np.any(model.jnt_limited) or np.any(model.tendon_limited) or model.ntendon and np.any(
            model.tendon_frictionloss) or np.any(model.dof_frictionloss):
        return
    model.opt.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_CONSTRAINT) | int(mujoco.mjtDisableBit.mjDSBL_CONTACT)


def _sensor(model: mujoco.MjModel, name: str) -> int:
    return int(model.sensor_adr[mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SENSOR, name)])


def stability_limit(dm: DrivenModel) -> float:
    """Largest stable timestep (s): the method's stability bound over max |lambda| of the free system."""
    return _STABILITY[dm.integrator] / float(np.abs(_eigenvalues(dm)).max())


def _eigenvalues(dm: DrivenModel) -> np.ndarray:
    """Eigenvalues of the free system (1/s): the stepped coordinates with the drive held."""
    n = dm.model.nv
    ix = np.ix_(dm.lin.free, dm.lin.free)
    M, C, K = dm.lin.M[ix], dm.lin.C[ix], dm.lin.K[ix]
    A = np.block([[np.zeros((n, n)), np.eye(n)], [-np.linalg.solve(M, K), -np.linalg.solve(M, C)]])
    return np.linalg.eigvals(A)


def auto_timestep(dm: DrivenModel, forcing_hz: float, output_rate_hz: float) -> tuple[float, str]:
    """The timestep ``simulation.timestep_s = "auto"`` chooses, and why.

    The largest h = 1 / (n output_rate_hz), n a whole number, that meets three limits:

    - the forcing: RK4's error at the line frequency f is 10 (f h)^4 (measured, see
      ``_RK4_FORCING_GAIN``), held to ``ACCURACY_TOL`` at f = min(forcing_hz,
      ``ACCURACY_HZ``, output Nyquist frequency);
    - the modes: RK4 shifts a mode's frequency by (|lambda| h)^4 / 120 relative, which a
      mode of damping ratio zeta turns into an FRF error of about that over zeta at its
      resonance; held to ``ACCURACY_TOL`` for every eigenvalue lambda of the free system;
      the Euler family's first-order error 5 |lambda_max| h (measured) likewise;
    - stability: at most half the method's stability limit (:func:`stability_limit`).

    Parameters
    ----------
    dm : DrivenModel
    forcing_hz : float
        Highest frequency of the excitation, Hz.
    output_rate_hz : float
        The log's sample rate, Hz; h divides its sample period.

    Returns
    -------
    h : float
        Timestep, s.
    reason : str
        Which limit set it, with the numbers (for the run's metadata).
    """
    lam = _eigenvalues(dm)
    mag = np.abs(lam)
    limits = {"stability": 0.5 * _STABILITY[dm.integrator] / float(mag.max())}
    if dm.integrator == "RK4":
        f_acc = min(forcing_hz, ACCURACY_HZ, 0.5 * output_rate_hz)
        limits["forcing"] = (ACCURACY_TOL / _RK4_FORCING_GAIN) ** 0.25 / f_acc
        zeta = np.clip(-lam.real / np.where(mag > 0, mag, 1.0), 1e-6, 1.0)
        per_mode = (120.0 * ACCURACY_TOL * zeta) ** 0.25 / np.where(mag > 0, mag, np.inf)
        limits["modes"] = float(per_mode.min())
        worst = int(np.argmin(per_mode))
        detail = {"forcing": f"10 (f h)^4 <= {ACCURACY_TOL:g} at f = {f_acc:g} Hz",
                  "modes": f"(|lambda| h)^4 / 120 <= {ACCURACY_TOL:g} zeta for the mode at "
                           f"{mag[worst] / (2 * np.pi):.4g} Hz, zeta = {zeta[worst]:.3g}"}
    else:
        limits["modes"] = ACCURACY_TOL / (_EULER_MODE_GAIN * float(mag.max()))
        detail = {"modes": f"5 |lambda_max| h <= {ACCURACY_TOL:g}, |lambda_max| = {mag.max():.4g} /s"}
    detail["stability"] = f"half the {dm.integrator} stability limit {2 * limits['stability']:.3g} s"
    which = min(limits, key=limits.get)
    period = 1.0 / output_rate_hz
    n = max(1, int(np.ceil(period / limits[which] * (1 - 1e-9))))
    h = period / n
    return h, (f"{h:.6g} s = output period / {n}; set by the {which} limit {limits[which]:.3g} s "
               f"({detail[which]}); other limits: "
               + ", ".join(f"{k} {v:.3g} s" for k, v in limits.items() if k != which))


def set_timestep(dm: DrivenModel, timestep: float) -> None:
    """Set the stepped model's timestep, checked against the stability limit.

    Raises
    ------
    HavSimError
        If the timestep is above the explicit stability limit of the assembled model.
    """
    limit = stability_limit(dm)
    if timestep > limit:
        raise HavSimError(f"simulation.timestep_s: {timestep:g} s is above the {dm.integrator} stability limit "
                          f"{limit:.3g} s of this assembly; use a smaller timestep or \"auto\"")
    dm.model.opt.timestep = timestep


def _output_channel(name: str) -> str:
    base, axis = name.rsplit("_", 1)
    return f"{base}_acc_{axis}"


def channel_groups(dm: DrivenModel) -> dict[str, list[Channel]]:
    """The logged channels, by MCAP topic. Units are SI."""
    ann = dm.assembly.annotations
    drive = dm.assembly.driven
    groups = {
        "/hav/drive": [
            Channel("drive_disp_z", "m", f"prescribed displacement of {drive} along z_h"),
            Channel("drive_vel_z", "m/s", f"prescribed velocity of {drive} along z_h"),
            Channel("drive_acc_z", "m/s^2", f"prescribed acceleration of {drive} along z_h"),
            Channel("grip_vel_z", "m/s", "velocity of the gripped surface (driving point)"),
        ],
        "/hav/acceleration": [Channel("grip_acc_z", "m/s^2", "acceleration of the gripped surface (driving point)")]
        + [Channel(_output_channel(n), "m/s^2", f"absolute acceleration at site {s}") for n, (s, _) in ann.outputs.items()],
        "/hav/force": [Channel(f"{c}_force_z", "N", f"force of the handle on the {c} (driving point)") for c in ann.contacts]
        + ([Channel("driving_point_force_z", "N", "total force of the handle on the hand")] if ann.contacts else [])
        + [Channel(f"{n}_force_z", "N", f"force passed through link {t}") for n, t in ann.forces.items()],
        "/hav/damper": [],
        "/hav/energy": [
            Channel("power_in_w", "W", "power put in by the drive"),
            Channel("dissipation_w", "W", "power dissipated by all dampers"),
            Channel("stored_energy_j", "J", "kinetic + spring energy of the free system"),
            Channel("energy_in_j", "J", "energy put in by the drive, cumulative"),
            Channel("energy_residual_j", "J", "input - dissipated - stored-energy change, cumulative"),
        ],
    }
    for t in dm.tendons:
        if t["c"] > 0:
            groups["/hav/damper"].append(Channel(f"{t['name']}_rel_vel", t["rate_unit"], f"stretch rate of {t['name']}"))
            groups["/hav/damper"].append(Channel(f"{t['name']}_power", "W", f"power dissipated by {t['name']}"))
    return groups


@dataclass
class Block:
    """One block of output samples: ``data[topic]`` is (n, nchannels) at t0 + i / rate."""

    t0: float
    data: dict[str, np.ndarray]
    q: np.ndarray  # (n, nv_full) coordinates at the output samples, driven one included


@dataclass
class Ledger:
    """Running energy balance of the free system (J)."""

    energy_in: float = 0.0
    dissipated: float = 0.0
    stored0: float | None = None
    last: tuple | None = None
    peak_input: float = 0.0
    peak_kinetic: float = 0.0


def run(dm: DrivenModel, exc: Excitation, duration_s: float, output_rate_hz: float,
        block_s: float = 0.1, progress=None) -> Iterator[Block]:
    """Step the model under an excitation and yield blocks of output channels.

    Parameters
    ----------
    dm : DrivenModel
    exc : Excitation
        Prescribed motion of the driven coordinate (acceleration in m/s^2).
    duration_s, output_rate_hz, block_s : float
    progress : callable, optional
        Called with the simulated seconds done after each block.

    Raises
    ------
    HavSimError
        If the simulation diverges (NaN, MuJoCo's bad-qacc warning, energy blow-up).
    """
    h = dm.timestep
    decim = int(round(1.0 / (h * output_rate_hz)))
    n_steps = int(round(duration_s / h))
    n_out = n_steps // decim
    per_block = max(1, int(round(block_s * output_rate_hz)))
    stepper = Stepper(dm, exc, n_steps)
    z_out, v_out, a_out = exc.motion_on_grid(h * decim, n_out + 1)
    m = dm.model
    nv = m.nv
    ledger = Ledger()
    groups = channel_groups(dm)
    for start in range(0, n_out, per_block):
        stop = min(n_out, start + per_block)
        s0, s1 = start * decim, stop * decim
        before = stepper.state.copy()
        states, sens, knots = stepper.advance(s0, s1)
        t_now = s1 * h
        # Output samples are the states before steps s0, s0 + decim, ...: t_k = k h; the
        # sensors of a step are computed from the state at its start.
        at_out = np.vstack([before[None], states[decim - 1:-1:decim]])
        q, qd = at_out[:, 1:1 + m.nq], at_out[:, 1 + m.nq:1 + m.nq + nv]
        sl = slice(start, stop)
        # MuJoCo computed the accelerations under the actuators' knot forces; the exact
        # force at t_k differs by the hold compensation, and acceleration is linear in it.
        force_error = dm.forcing(z_out[sl], v_out[sl], a_out[sl]) - knots[:-1:decim]
        block = _channels(dm, groups, sens[::decim], q, qd, z_out[sl], v_out[sl], a_out[sl], ledger,
                          1.0 / output_rate_hz, force_error)
        # A passive system's kinetic energy never exceeds the energy put in (plus what
        # it started with); growth far beyond that is a numerical or model instability.
        if ledger.peak_kinetic > 10.0 * (ledger.peak_input + abs(ledger.stored0)) + 1e-12:
            raise HavSimError(f"simulation diverged near t = {t_now:.6g} s (kinetic energy grew beyond the energy put in); "
                              "reduce simulation.timestep_s")
        q_full = np.zeros((stop - start, dm.lin.M.shape[0]))
        q_full[:, dm.lin.free] = q + np.outer(z_out[sl], dm.frame)
        q_full[:, dm.lin.driven] = z_out[sl]
        yield Block(start / output_rate_hz, block, q_full)
        if progress is not None:
            progress(t_now)


def hold(dm: DrivenModel, exc: Excitation) -> tuple[Excitation, float]:
    """The excitation whose samples are the force knots of the stepping, and their offset.

    Parameters
    ----------
    dm : DrivenModel
    exc : Excitation
        The prescribed motion.

    Returns
    -------
    knots : Excitation
        ``exc`` with every phasor divided by the hold's gain at its frequency:
        sinc(f h)^2 for RK4's first-order hold, sinc(f h) for the Euler family's
        zero-order hold (``numpy.sinc(x) = sin(pi x) / (pi x)``).
    offset : float
        Time of the knot within each step, s: 0 (RK4) or h / 2.
    """
    fh = exc.frequencies_hz * dm.timestep
    if dm.integrator == "RK4":
        return replace(exc, phasors=exc.phasors / np.sinc(fh) ** 2), 0.0
    return replace(exc, phasors=exc.phasors / np.sinc(fh)), 0.5 * dm.timestep


class Stepper:
    """The bare simulation: a driven model stepped under an excitation, block by block.

    Parameters
    ----------
    dm : DrivenModel
    exc : Excitation
        The prescribed motion of the driven coordinate.
    n_steps : int
        Steps of the whole run (the force knots are computed once for all of them).
    sensors : bool, optional
        False: MuJoCo's sensor stage switched off (the bare simulation of the benchmark).

    Attributes
    ----------
    state : ndarray
        MuJoCo's full physics state after the last step taken.
    act : slice
        Where the force actuators' activations lie in ``state``.
    """

    def __init__(self, dm: DrivenModel, exc: Excitation, n_steps: int, sensors: bool = True):
        self.dm = dm
        knots, offset = hold(dm, exc)
        self._zva = knots.motion_on_grid(dm.timestep, n_steps + 1, offset=offset)
        m = dm.model
        if not sensors:
            m = copy.deepcopy(m)
            m.opt.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_SENSOR)
        self.model, self.data = m, mujoco.MjData(m)
        self.state = np.zeros(mujoco.mj_stateSize(m, mujoco.mjtState.mjSTATE_FULLPHYSICS))
        self.act = slice(1 + m.nq + m.nv, 1 + m.nq + m.nv + m.na)

    def advance(self, s0: int, s1: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Take steps s0 .. s1 - 1.

        Returns
        -------
        states : ndarray, shape (s1 - s0, nstate)
            The state after each step.
        sensordata : ndarray, shape (s1 - s0, nsensordata)
            The sensors of each step, computed from the state at its start.
        knots : ndarray, shape (s1 - s0 + 1, nv)
            The force knots (generalized force per coordinate): the actuators' force at
            the start of each step, and after the last.

        Raises
        ------
        HavSimError
            If the state becomes non-finite or MuJoCo warns of a bad qacc.
        """
        dm = self.dm
        z, v, a = (x[s0:s1 + 1] for x in self._zva)
        knots = dm.forcing(z, v, a)
        force = knots[:, dm.actuator_dof]
        # Restarting the activations at each block's first knot keeps rounding from accumulating.
        self.state[self.act] = force[0]
        slope = np.diff(force, axis=0) / dm.timestep
        states, sens = rollout.rollout(self.model, self.data, self.state[None], slope[None],
                                       control_spec=int(mujoco.mjtState.mjSTATE_CTRL), nstep=s1 - s0)
        states = states[0]
        if not np.all(np.isfinite(states[-1])) or self.data.warning[_BADQACC].number > 0:
            raise HavSimError(f"simulation diverged near t = {s1 * dm.timestep:.6g} s (non-finite state or bad qacc); "
                              "reduce simulation.timestep_s")
        self.state = states[-1].copy()
        return states, sens[0], knots


def _channels(dm, groups, sens, q, qd, z_b, v_b, a_b, ledger: Ledger, dt_out, force_error) -> dict[str, np.ndarray]:
    ann = dm.assembly.annotations
    n = q.shape[0]
    acc = {}
    for s, info in dm.sites.items():
        acc[s] = sens[:, info["adr"]:info["adr"] + 3] + np.outer(a_b, info["frame"]) + force_error @ info["per_force"].T
    stretch, rate, tension = {}, {}, {}
    for t in dm.tendons:
        stretch[t["name"]] = sens[:, t["len"]] + t["gamma"] * z_b
        rate[t["name"]] = sens[:, t["vel"]] + t["gamma"] * v_b
        tension[t["name"]] = t["k"] * stretch[t["name"]] + t["c"] * rate[t["name"]]
    axis_z = ann.axes["z"]
    contacts = list(ann.contacts.items())
    grip_site = dm.grip_site
    if grip_site:
        info = dm.sites[grip_site]
        grip_vel = (sens[:, info["vel"]:info["vel"] + 3] + np.outer(v_b, info["frame"])) @ axis_z
    else:
        grip_vel = v_b
    out = {"/hav/drive": np.column_stack([z_b, v_b, a_b, grip_vel])}
    cols = [acc[grip_site] @ axis_z if grip_site else a_b]
    for name, (site, axis) in dm.outputs.items():
        cols.append(acc[site] @ axis)
    out["/hav/acceleration"] = np.column_stack(cols)

    grip_dof = dm.lin.dof_names.index(conventions.GRIP_JOINT) if conventions.GRIP_JOINT in dm.lin.dof_names else None
    by_name = {t["name"]: t for t in dm.tendons}
    cols = []
    for c, (site, tendons) in contacts:
        f = dm.sites[site]["mass"] * (acc[site] @ axis_z)
        for t in tendons:
            f = f + by_name[t]["coef_full"][grip_dof] * tension[t]
        cols.append(f)
    if contacts:
        cols.append(np.sum(cols, axis=0))
    for name, t in ann.forces.items():
        cols.append(-tension[t])  # the link's stretch runs from its base to its tip
    out["/hav/force"] = np.column_stack(cols) if cols else np.zeros((n, 0))

    cols, dissipation = [], np.zeros(n)
    for t in dm.tendons:
        if t["c"] > 0:
            p = t["c"] * rate[t["name"]] ** 2
            cols += [rate[t["name"]], p]
            dissipation += p
    out["/hav/damper"] = np.column_stack(cols) if cols else np.zeros((n, 0))

    power_in = v_b * sum(t["beta"] * tension[t["name"]] for t in dm.tendons)
    qd_abs = qd + np.outer(v_b, dm.frame)
    kinetic = 0.5 * np.einsum("ij,jk,ik->i", qd_abs, dm.mass, qd_abs)
    ledger.peak_kinetic = max(ledger.peak_kinetic, float(kinetic.max()))
    stored = kinetic + sum(0.5 * t["k"] * stretch[t["name"]] ** 2 for t in dm.tendons)
    if ledger.stored0 is None:
        ledger.stored0 = float(stored[0])
    cum_in = _cumulative(ledger.energy_in, None if ledger.last is None else ledger.last[0], power_in, dt_out)
    cum_d = _cumulative(ledger.dissipated, None if ledger.last is None else ledger.last[1], dissipation, dt_out)
    ledger.energy_in, ledger.dissipated = float(cum_in[-1]), float(cum_d[-1])
    ledger.last = (float(power_in[-1]), float(dissipation[-1]))
    ledger.peak_input = max(ledger.peak_input, float(np.abs(cum_in).max()))
    residual = cum_in - cum_d - (stored - ledger.stored0)
    out["/hav/energy"] = np.column_stack([power_in, dissipation, stored, cum_in, residual])
    for topic, chans in groups.items():
        if out[topic].shape[1] != len(chans):
            raise AssertionError(f"{topic}: {out[topic].shape[1]} columns for {len(chans)} channels")
    return out


def _cumulative(total: float, previous: float | None, samples: np.ndarray, dt: float) -> np.ndarray:
    """Running trapezoid integral, continued from the previous block's last sample."""
    if previous is None:
        steps = np.concatenate([[0.0], 0.5 * (samples[1:] + samples[:-1]) * dt])
    else:
        joined = np.concatenate([[previous], samples])
        steps = 0.5 * (joined[1:] + joined[:-1]) * dt
    return total + np.cumsum(steps)
