"""The one time-domain engine: every assembly is stepped here.

A prescribed base motion (handle- or fixture-driven), a free-running tool with its
compiled force elements (:mod:`hav_sim.engine.coupled`), and both at once are configurations of
one stepped model (:func:`prepare`), one stepper (:class:`Stepper`, ``mujoco.rollout`` in
C, block by block) and one run loop (:func:`run`) with one set of channels. The tool's
forces and ledger run inside MuJoCo as compiled callbacks; nothing here runs Python per
step.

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
The driven point's motion is the prescribed one by construction. Several driven
coordinates (a tri-axial handle: ``grip_x``, ``grip_y``, ``grip_z``, one excitation
each) are the same with b, e and the coupling terms one column per driven coordinate:
the force is the sum of the columns, each weighted by its coordinate's motion.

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

import contextlib
import copy
from dataclasses import dataclass, field, replace
from collections.abc import Iterator

import mujoco
import numpy as np
from mujoco import rollout

from hav_sim import validate
from hav_sim.engine import coupled, native, tool
from hav_sim.model import annotations, linear, params
from hav_sim.model.assembly import Assembly
from hav_sim.io.channels import Channel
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
    coupling_z, coupling_v, coupling_a : ndarray, shape (nv, nd)
        Generalized force per unit displacement, velocity and acceleration of each of
        the nd driven coordinates (K e + K_fb, C e + C_fb, M e) in the stepped model's
        coordinate order (nd = 0 for a free-running tool).
    frame : ndarray, shape (nv, nd)
        e: 1 where a coordinate rides with a driven coordinate's moving frame, 0 otherwise.
    actuator_dof : ndarray of int, shape (nv,)
        The coordinate that each force actuator of ``model`` drives.
    drive_axes : tuple of str
        The basicentric axis (``"x"``, ``"y"``, ``"z"``) of each driven coordinate, in
        ``lin.drives`` order; ``("z",)`` for a free-running tool (its handle's own motion
        stands where the drive's would). They name the drive channels.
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
    bodies: list[dict] = field(default_factory=list)
    tool: coupled.ToolSetup | None = None  # the tool's elements, when a free-running tool is stepped
    drive_axes: tuple[str, ...] = ("z",)
    #: contact -> ((axis, handle dof of the full model), ...) of the handle slides its tendons load
    contact_axes: dict[str, tuple[tuple[str, int], ...]] = field(default_factory=dict)

    @property
    def timestep(self) -> float:
        return float(self.model.opt.timestep)

    def forcing(self, z: np.ndarray, v: np.ndarray, a: np.ndarray) -> np.ndarray:
        """Generalized force (n, nv) of the base motion (n, nd each) on the free coordinates."""
        return -(z @ self.coupling_z.T + v @ self.coupling_v.T + a @ self.coupling_a.T)


def _name(model, obj, i) -> str:
    return mujoco.mj_id2name(model, obj, i)


@dataclass(frozen=True)
class ToolPoint:
    """The operating point of a free-running tool: crank speed and the operator's push."""

    blows_per_min: float
    push_n: float

    def __post_init__(self) -> None:
        # The operator's feed force has the hand's push range (a push of 1e308 N overflows the preload).
        validate.hand_force("tool.push_n", self.push_n, "push_n")


def prepare(
    asm: Assembly, integrator: str = "RK4", timestep: float | None = 1e-5, tool_point: ToolPoint | None = None
) -> DrivenModel:
    """Build the stepped model of an assembly: driven joint removed, tool elements bound, sensors added.

    A prescribed base motion (``asm.driven``), a free-running tool (``tool_point``) and
    both at once are configurations of the same stepped model.
    ``timestep=None`` leaves the timestep to be set afterwards with :func:`set_timestep`
    (e.g. from :func:`auto_timestep`, which needs the prepared model's eigenvalues).

    Raises
    ------
    HavSimError
        If the integrator is unknown, nothing drives the assembly, the driven body
        carries other bodies, a tool element is non-physical, or the timestep is above
        the explicit stability limit of the assembled model.
    """
    if integrator not in INTEGRATORS:
        raise HavSimError(
            f"simulation.integrator: {integrator!r} is not allowed; choose one of {', '.join(INTEGRATORS)}"
        )
    if tool_point is not None and integrator != "RK4":
        raise HavSimError(
            "simulation.integrator: a free-running tool is stepped with RK4 only "
            "(its contact and cushion forces are evaluated at each RK4 stage)"
        )
    if asm.driven is None and tool_point is None:
        raise HavSimError("model: nothing drives this assembly (no driven joint and no tool)")
    if asm.annotations.drive != annotations.DEFAULT_DRIVE:
        # The engine's channels, moving frame and contact forces are those of the z_h shaker.
        raise HavSimError(
            f"model {asm.name}: drives {asm.annotations.drive}_h (hav:drive); time-domain runs drive the handle "
            f"along z_h (allowed: a model with hav:drive {annotations.DEFAULT_DRIVE}; the frequency-domain "
            "commands take any axis)"
        )
    full = asm.model
    lin = linear.linearize(full, asm.driven)
    drives = list(lin.drives)
    if drives and np.any(np.abs(lin.M[np.ix_(lin.free, drives)]) > 1e-12 * np.abs(lin.M).max()):
        raise HavSimError(f"model: the driven body of {asm.driven!r} must not carry other moving bodies")
    spec = asm.spec.copy()
    if drives:
        _remove_driven(spec, full, lin)
        _add_force_actuators(spec)
    if tool_point is not None:
        coupled.check_operating_point(full, tool_point.blows_per_min, tool_point.push_n)
        coupled.add_accumulators(spec, full)
    spec.option.integrator = INTEGRATORS[integrator]
    if timestep is not None:
        spec.option.timestep = timestep
    spec.option.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_AUTORESET)
    ann = asm.annotations
    grip_site = next(iter(ann.contacts.values()))[0] if ann.contacts else _site_on_grip(full)
    site_names = sorted(
        {s for s, _ in ann.outputs.values()}
        | {s for s, _ in ann.contacts.values()}
        | ({grip_site} if grip_site else set())
    )
    tendon_names = [_name(full, mujoco.mjtObj.mjOBJ_TENDON, t) for t in range(full.ntendon)]
    _add_sensors(spec, site_names, tendon_names)
    model = _compile(spec, asm.name)
    _skip_empty_constraint_stage(model)
    dm = _driven_model(asm, model, integrator, grip_site, lin)
    _describe(dm, full, site_names, tendon_names)
    if tool_point is not None:
        dm.tool = coupled.setup(model, asm.hand_tendons, tool_point.blows_per_min, tool_point.push_n)
    if timestep is not None:
        set_timestep(dm, timestep)
    return dm


def _remove_driven(spec: mujoco.MjSpec, full: mujoco.MjModel, lin: linear.LinearModel) -> None:
    """Delete the driven joints and every tendon term on them (the rest of each tendon stays)."""
    driven = [lin.dof_names[b] for b in lin.drives]
    for tid in range(full.ntendon):
        name = _name(full, mujoco.mjtObj.mjOBJ_TENDON, tid)
        coef = linear.tendon_coefficients(full, name)
        if not np.any(coef[list(lin.drives)]):
            continue
        wraps = [(lin.dof_names[i], float(coef[i])) for i in np.nonzero(coef)[0]]
        old = spec.tendon(name)
        stiffness, damping, springlength = old.stiffness.copy(), old.damping.copy(), old.springlength.copy()
        spec.delete(old)
        new = spec.add_tendon(name=name, stiffness=stiffness, damping=damping, springlength=springlength)
        for j, c in wraps:
            if j not in driven:
                new.wrap_joint(j, c)
    for joint in driven:
        spec.delete(spec.joint(joint))


def _add_force_actuators(spec: mujoco.MjSpec) -> None:
    """One integrator-dynamics actuator per coordinate (activation = base-motion force,
    control = its slope; see the module notes)."""
    for joint in list(spec.joints):
        coupled.joint_actuator(spec, f"hav_force:{joint.name}", joint.name, mujoco.mjtDyn.mjDYN_INTEGRATOR, 1.0)


def _add_sensors(spec: mujoco.MjSpec, site_names: list[str], tendon_names: list[str]) -> None:
    for s in site_names:
        spec.add_sensor(
            name=f"acc:{s}", type=mujoco.mjtSensor.mjSENS_FRAMELINACC, objtype=mujoco.mjtObj.mjOBJ_SITE, objname=s
        )
        spec.add_sensor(
            name=f"vel:{s}", type=mujoco.mjtSensor.mjSENS_FRAMELINVEL, objtype=mujoco.mjtObj.mjOBJ_SITE, objname=s
        )
    for t in tendon_names:
        spec.add_sensor(
            name=f"len:{t}", type=mujoco.mjtSensor.mjSENS_TENDONPOS, objtype=mujoco.mjtObj.mjOBJ_TENDON, objname=t
        )
        spec.add_sensor(
            name=f"vel:{t}", type=mujoco.mjtSensor.mjSENS_TENDONVEL, objtype=mujoco.mjtObj.mjOBJ_TENDON, objname=t
        )


def _driven_model(asm: Assembly, model: mujoco.MjModel, integrator: str, grip_site, lin) -> DrivenModel:
    """The coupling of the stepped coordinates to the drive (zero for a free-running tool)."""
    names = linear.dof_names(model)
    full_free = [lin.dof_names[i] for i in lin.free]
    if list(names) != full_free:
        raise HavSimError("model: coordinate order changed when the driven joint was removed")
    order = [lin.dof_names.index(n) for n in names]
    mass = np.zeros((model.nv, model.nv))
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    mujoco.mj_fullM(model, data, mass)
    e_full, axes = _frame_matrix(asm.model, asm.annotations, lin)
    e = e_full[order]
    ix, ib = np.ix_(order, order), np.ix_(order, list(lin.drives))
    forces = [i for i in range(model.nu) if _name(model, mujoco.mjtObj.mjOBJ_ACTUATOR, i).startswith("hav_force:")]
    return DrivenModel(
        asm,
        model,
        integrator,
        grip_site,
        coupling_z=lin.K[ix] @ e + lin.K[ib],
        coupling_v=lin.C[ix] @ e + lin.C[ib],
        coupling_a=lin.M[ix] @ e,
        frame=e,
        lin=lin,
        mass=mass,
        actuator_dof=model.jnt_dofadr[model.actuator_trnid[forces, 0]].copy(),
        drive_axes=axes or ("z",),
    )


def _describe(dm: DrivenModel, full: mujoco.MjModel, site_names: list[str], tendon_names: list[str]) -> None:
    """Tendons, sites, outputs and bodies of the stepped model, as the channels need them."""
    model, lin, ann = dm.model, dm.lin, dm.assembly.annotations
    e_full, _ = _frame_matrix(full, ann, lin)
    for t in tendon_names:
        coef = linear.tendon_coefficients(full, t)
        k, c = linear.tendon_stiffness_damping(full, t)
        rotational = all(
            full.jnt_type[full.dof_jntid[i]] == int(mujoco.mjtJoint.mjJNT_HINGE) for i in np.nonzero(coef)[0]
        )
        dm.tendons.append(
            {
                # beta: the tendon's terms on the driven coordinates (input power);
                # gamma: its stretch per unit translation of each moving frame.
                "name": t,
                "tid": mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_TENDON, t),
                "k": k,
                "c": c,
                "beta": coef[list(lin.drives)],
                "gamma": coef @ e_full,
                "coef_full": coef,
                "len": _sensor(model, f"len:{t}"),
                "vel": _sensor(model, f"vel:{t}"),
                "rate_unit": "rad/s" if rotational else "m/s",
            }
        )
    fdata = mujoco.MjData(full)
    mujoco.mj_forward(full, fdata)
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    inv_mass = np.linalg.inv(dm.mass)
    for s in site_names:
        sid = mujoco.mj_name2id(full, mujoco.mjtObj.mjOBJ_SITE, s)
        jac = np.zeros((3, full.nv))
        mujoco.mj_jacSite(full, fdata, jac, None, sid)
        jac_stepped = np.zeros((3, model.nv))
        mujoco.mj_jacSite(model, data, jac_stepped, None, mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, s))
        dm.sites[s] = {
            "adr": _sensor(model, f"acc:{s}"),
            "vel": _sensor(model, f"vel:{s}"),
            "frame": jac @ e_full,  # site motion per unit translation of the moving frame
            "mass": float(full.body_mass[full.site_bodyid[sid]]),
            "per_force": jac_stepped @ inv_mass,  # site acceleration per unit generalized force (see run())
        }
    for name, (site, axis) in ann.outputs.items():
        dm.outputs[name] = (site, ann.axes[axis])
    dm.contact_axes = _contact_axes(full, ann)
    for bid in range(1, full.nbody):
        jp, jr = np.zeros((3, full.nv)), np.zeros((3, full.nv))
        mujoco.mj_jacBody(full, fdata, jp, jr, bid)
        dm.bodies.append(
            {
                "name": _name(full, mujoco.mjtObj.mjOBJ_BODY, bid),
                "pos": fdata.xpos[bid].copy(),
                "quat": fdata.xquat[bid].copy(),
                "jacp": jp,
                "jacr": jr,
            }
        )


def _frame_matrix(
    model: mujoco.MjModel, ann: annotations.Annotations, lin: linear.LinearModel
) -> tuple[np.ndarray, tuple[str, ...]]:
    """e (nv, nd) and the basicentric axis of each driven coordinate.

    Column j is 1 for driven coordinate j and for the ``hav:moving_frame`` slides along
    its axis (-1 for one pointing the other way), 0 elsewhere.
    """
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    e = np.zeros((model.nv, len(lin.drives)))
    if not lin.drives:
        return e, ()
    directions = []
    for j, b in enumerate(lin.drives):
        e[b, j] = 1.0
        directions.append(data.xaxis[model.dof_jntid[b]].copy())
    for name in ann.moving_frame:
        jid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, name)
        if jid < 0 or model.jnt_type[jid] != int(mujoco.mjtJoint.mjJNT_SLIDE):
            raise HavSimError(f"model: hav:moving_frame joint {name!r} must be an existing slide joint")
        dots = np.array([float(data.xaxis[jid] @ d) for d in directions])
        along = np.nonzero(np.abs(np.abs(dots) - 1.0) <= 1e-12)[0]
        if along.size != 1:
            raise HavSimError(f"model: hav:moving_frame joint {name!r} must slide along z_h (the driven axis)")
        e[model.jnt_dofadr[jid], along[0]] = dots[along[0]]
    return e, tuple(_axis_letter(ann, d, lin.dof_names[b]) for d, b in zip(directions, lin.drives))


def _axis_letter(ann: annotations.Annotations, direction: np.ndarray, joint: str) -> str:
    """The basicentric axis a slide moves along (its channels' suffix)."""
    for letter, axis in ann.axes.items():
        if abs(float(direction @ axis) - 1.0) <= 1e-12:
            return letter
    raise HavSimError(
        f"model: driven joint {joint!r} slides along {np.round(direction, 6).tolist()}, which is none of the "
        f"declared axes (allowed: the direction of hav:axis:{'/'.join(ann.axes)})"
    )


def _contact_axes(model: mujoco.MjModel, ann: annotations.Annotations) -> dict[str, tuple[tuple[str, int], ...]]:
    """For each driving point, the handle slides (axis, full-model dof) that its tendons load."""
    grips = []
    for letter, joint in annotations.GRIP_JOINTS.items():
        jid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, joint)
        if jid >= 0:
            grips.append((letter, int(model.jnt_dofadr[jid])))
    out = {}
    for c, (_, tendons) in ann.contacts.items():
        coefs = [linear.tendon_coefficients(model, t) for t in tendons]
        out[c] = tuple((a, g) for a, g in grips if any(k[g] for k in coefs))
    return out


def _site_on_grip(model: mujoco.MjModel) -> str | None:
    """A site on the gripped body (e.g. the bare handle's cap accelerometer), if any."""
    bid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, annotations.GRIP_BODY)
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
    if (
        model.neq
        or touching
        or np.any(model.jnt_limited)
        or np.any(model.tendon_limited)
        or model.ntendon
        and np.any(model.tendon_frictionloss)
        or np.any(model.dof_frictionloss)
    ):
        return
    model.opt.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_CONSTRAINT) | int(mujoco.mjtDisableBit.mjDSBL_CONTACT)


def _sensor(model: mujoco.MjModel, name: str) -> int:
    return int(model.sensor_adr[mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SENSOR, name)])


def stability_limit(dm: DrivenModel) -> float:
    """Largest stable timestep (s): the method's stability bound over max |lambda| of the free system."""
    return _STABILITY[dm.integrator] / float(np.abs(_eigenvalues(dm)).max())


def _eigenvalues(dm: DrivenModel) -> np.ndarray:
    """Eigenvalues of the free system (1/s): the stepped coordinates with the drive held.

    For a tool every contact is taken closed and the crank's drive train engaged: the
    stiffest configuration bounds the step (the air cushion is far softer than the
    contacts, and the contacts' hysteretic damping starts from zero at each onset).
    """
    n = dm.model.nv
    if dm.tool is None:
        ix = np.ix_(dm.lin.free, dm.lin.free)
        M, C, K = dm.lin.M[ix], dm.lin.C[ix], dm.lin.K[ix]
    else:
        M, K, C = dm.mass, np.zeros((n, n)), np.zeros((n, n))
        for t in dm.tendons:
            K += t["k"] * np.outer(t["coef_full"], t["coef_full"])
            C += t["c"] * np.outer(t["coef_full"], t["coef_full"])
        for e in dm.tool.elements:
            if e.kind == "crank":
                row = np.zeros(n)
                row[e.dofs] = e.coefs
                K += e.params[2] * np.outer(row, row)
                C += e.params[3] * np.outer(row, row)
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
        detail = {
            "forcing": f"10 (f h)^4 <= {ACCURACY_TOL:g} at f = {f_acc:g} Hz",
            "modes": f"(|lambda| h)^4 / 120 <= {ACCURACY_TOL:g} zeta for the mode at "
            f"{mag[worst] / (2 * np.pi):.4g} Hz, zeta = {zeta[worst]:.3g}",
        }
    else:
        limits["modes"] = ACCURACY_TOL / (_EULER_MODE_GAIN * float(mag.max()))
        detail = {"modes": f"5 |lambda_max| h <= {ACCURACY_TOL:g}, |lambda_max| = {mag.max():.4g} /s"}
    detail["stability"] = f"half the {dm.integrator} stability limit {2 * limits['stability']:.3g} s"
    return _step_within(limits, detail, output_rate_hz)


def _step_within(limits: dict[str, float], detail: dict[str, str], output_rate_hz: float) -> tuple[float, str]:
    """The largest h = output period / n (n whole) below every limit, and which limit set it."""
    which = min(limits, key=limits.get)
    period = 1.0 / output_rate_hz
    n = max(1, int(np.ceil(period / limits[which] * (1 - 1e-9))))
    h = period / n
    return h, (
        f"{h:.6g} s = output period / {n}; set by the {which} limit {limits[which]:.3g} s "
        f"({detail[which]}); other limits: " + ", ".join(f"{k} {v:.3g} s" for k, v in limits.items() if k != which)
    )


#: Steps per contact time of the stiffest tool contact that ``timestep_s = "auto"`` takes.
#: The timestep study (``tools/bench.py --only coupled``, README "Performance"): blow
#: energy, a_hw and a_rms of the chipping hammer change by less than 0.25 % when the step
#: is halved from as coarse as 4.8 steps per contact (25 us), but the energy ledger's
#: residual, RK4's energy error in the stiff contacts, grows as h^4: 0.2 % at 12 steps,
#: 0.4-0.55 % at 9.6 and 7 % at 4.8. The rule keeps it well inside the ledger's 1 %.
CONTACT_STEPS = 9.5


def tool_timestep(dm: DrivenModel, output_rate_hz: float) -> tuple[float, str]:
    """The timestep ``simulation.timestep_s = "auto"`` chooses for a free-running tool, and why.

    The blows are the fastest events: the contact time of a restitution contact is
    pi sqrt(mu / k) (half a period of the contact spring with the reduced mass mu of the
    parts it joins). The step is the largest h = 1 / (n output_rate_hz), n whole, with at
    least :data:`CONTACT_STEPS` steps per contact time of the stiffest contact and at most
    half the RK4 stability limit, of the free system and of the steepest dry friction
    (below its slip speed a friction is a damper of slope F / v_slip, which the free
    system's eigenvalues do not hold).
    """
    inv_mass = np.linalg.inv(dm.mass)
    times, slopes = {}, {}
    for e in dm.tool.elements:
        row = np.zeros(dm.model.nv)
        row[e.dofs] = e.coefs
        if e.kind == "restitution":
            times[e.tendon] = np.pi * np.sqrt(1.0 / float(row @ inv_mass @ row) / e.params[1])
        elif tool.friction_acts(e):
            slopes[e.tendon] = e.params[0] / e.params[1] * float(row @ inv_mass @ row)
    stiffest = min(times, key=times.get)
    limits = {"contact": times[stiffest] / CONTACT_STEPS, "stability": 0.5 * stability_limit(dm)}
    detail = {
        "contact": f"{CONTACT_STEPS} steps per {times[stiffest] * 1e6:.4g} us contact of {stiffest}",
        "stability": f"half the RK4 stability limit {2 * limits['stability']:.3g} s",
    }
    if slopes:
        steepest = max(slopes, key=slopes.get)
        limits["friction"] = 0.5 * _STABILITY[dm.integrator] / slopes[steepest]
        detail["friction"] = f"half the RK4 stability limit of the friction of {steepest}"
    return _step_within(limits, detail, output_rate_hz)


#: Bytes one step of a block holds while it is stepped and sampled: MuJoCo's state, sensors,
#: controls and force knots, each float64, twice (the rollout's output and its copies).
_STEP_COPIES = 2


def check_run_size(
    dm: DrivenModel, exc, duration_s: float, output_rate_hz: float, block_s: float, rule: str | None = None
) -> None:
    """Bound a run's steps and memory at its timestep before anything is allocated.

    Every path passes here (one handle, a tri-axial handle, a free-running tool): the
    drive motion of every driven axis on the step grid (72 bytes a step and axis, 48 for
    its one-period FFT) and one block's steps (:data:`_STEP_COPIES` float64 copies of
    state, sensors, controls and knots). ``rule`` is the timestep's reason (None: not
    known); the error names the fastest element and the parameters that set it.

    Raises
    ------
    HavSimError
        One line naming the cause, the steps and the memory, if a bound is exceeded.
    """
    h, m = dm.timestep, dm.model
    n_steps = duration_s / h
    per_block = max(1, round(block_s * output_rate_hz)) * max(1, round(1.0 / (h * output_rate_hz)))
    state = mujoco.mj_stateSize(m, mujoco.mjtState.mjSTATE_FULLPHYSICS)
    per_step = 8 * _STEP_COPIES * (state + m.nsensordata + m.nu + m.nv)
    grid = 0.0
    for e in per_drive(dm, exc) if exc is not None else []:
        grid += 72 * (n_steps + 1) + (48 * e.period_s / h if e.period_s else 0.0)
    if n_steps <= validate.MAX_STEPS and max(per_step * min(per_block, n_steps), grid) <= validate.MAX_MEMORY_BYTES:
        return  # within the bounds: the fastest element is looked for only for the message
    how = "auto, " if rule is not None and not rule.startswith("given") else ""
    cause = f"simulation.timestep_s = {how}{h:.3g} s (the element needing the smallest step: {_driver(dm)})"
    validate.stepping(n_steps, min(per_block, n_steps), per_step, grid, cause)


def _driver(dm: DrivenModel) -> str:
    """The element that needs the smallest step (what makes an automatic step small) and its parameters, in words.

    mu is the reduced mass of what an element joins (1 / (row M^-1 row)). A tool's
    restitution contact needs :data:`CONTACT_STEPS` steps per contact time pi sqrt(mu / k);
    any other spring (rate sqrt(k / mu)), damper (c / mu) or dry friction (slope
    F / (v_slip mu)) half the integrator's stability limit at its rate.
    """
    lin = dm.lin
    half = 0.5 * _STABILITY[dm.integrator]
    inv_m = np.linalg.inv(lin.M[np.ix_(lin.free, lin.free)])
    contacts = {e.tendon for e in dm.tool.elements if e.kind == "restitution"} if dm.tool is not None else set()
    need: dict[tuple[str, str, str], tuple[float, np.ndarray]] = {}
    for t in dm.tendons:
        row = np.asarray(t["coef_full"], float)
        w = float(row[lin.free] @ inv_m @ row[lin.free])
        factor = np.pi / CONTACT_STEPS if t["name"] in contacts else half
        need["tendon", t["name"], "stiffness"] = (factor / max(np.sqrt(max(t["k"], 0.0) * w), 1e-300), row)
        need["tendon", t["name"], "damping"] = (half / max(t["c"] * w, 1e-300), row)
    for e in dm.tool.elements if dm.tool is not None else []:
        if tool.friction_acts(e):  # a tool: nothing driven, the stepped coordinates are the full ones
            row = np.zeros(lin.M.shape[0])
            row[e.dofs] = e.coefs
            w = float(row[lin.free] @ inv_m @ row[lin.free])
            need["numeric", f"hav:friction:{e.tendon}", "0"] = (half * e.params[1] / (e.params[0] * w), row)
    key = min(need, key=lambda k: need[k][0])
    full = dm.assembly.model
    bodies = {_name(full, mujoco.mjtObj.mjOBJ_BODY, full.dof_bodyid[i]) for i in np.nonzero(need[key][1])[0]}
    kind, name, attribute = key
    what = f"friction {name.removeprefix('hav:friction:')}" if kind == "numeric" else f"tendon {name} {attribute}"
    found = _parameters_of(dm.assembly, key, bodies)
    return what + (f" ({', '.join(found)})" if found else "")


def _parameters_of(asm: Assembly, key: tuple[str, str, str], bodies: set[str]) -> list[str]:
    """``symbol = value`` of the parameters that set element ``key`` or a mass of ``bodies``; derived sets' origin."""
    found = []
    for role, table in asm.targets.items():
        ps = asm.parameter_sets[role]
        mine = [
            f"{symbol} = {ps.values[symbol].value:.4g} {params.si_unit(ps.values[symbol].quantity)}"
            for symbol, targets in table.items()
            if symbol in ps.values
            and any((t.kind, t.name, t.attribute) == key or (t.kind == "body" and t.name in bodies) for t in targets)
        ]
        if mine and ps.derived and ps.source.get("column"):
            mine.append(f"{role} at {ps.source['column']}")
        found += mine
    return found


def set_timestep(dm: DrivenModel, timestep: float) -> None:
    """Set the stepped model's timestep, checked against the stability limit.

    Raises
    ------
    HavSimError
        If the timestep is above the explicit stability limit of the assembled model.
    """
    limit = stability_limit(dm)
    if timestep > limit:
        raise HavSimError(
            f"simulation.timestep_s: {timestep:g} s is above the {dm.integrator} stability limit "
            f'{limit:.3g} s of this assembly; use a smaller timestep or "auto"'
        )
    dm.model.opt.timestep = timestep


def _output_channel(name: str) -> str:
    base, axis = name.rsplit("_", 1)
    return f"{base}_acc_{axis}"


def channel_groups(dm: DrivenModel) -> dict[str, list[Channel]]:
    """The logged channels, by MCAP topic. Units are SI.

    For a free-running tool the handle's motion takes the shaker's ``/hav/drive`` names,
    so that ``hav-sim analyze`` treats it as the driving-point motion (there an output).
    """
    ann = dm.assembly.annotations
    drives = [dm.lin.dof_names[b] for b in dm.lin.drives] or [None]
    groups = {"/hav/drive": [], "/hav/acceleration": [], "/hav/force": []}
    for a, drive in zip(dm.drive_axes, drives):
        what = f"prescribed {{}} of {drive}" if drive else "handle {} (emergent, not prescribed)"
        groups["/hav/drive"] += [
            Channel(f"drive_disp_{a}", "m", what.format("displacement") + f" along {a}_h"),
            Channel(f"drive_vel_{a}", "m/s", what.format("velocity") + f" along {a}_h"),
            Channel(f"drive_acc_{a}", "m/s^2", what.format("acceleration") + f" along {a}_h"),
            Channel(f"grip_vel_{a}", "m/s", f"velocity of the gripped surface (driving point) along {a}_h"),
        ]
        groups["/hav/acceleration"].append(
            Channel(f"grip_acc_{a}", "m/s^2", f"acceleration of the gripped surface (driving point) along {a}_h")
        )
    groups["/hav/acceleration"] += [
        Channel(_output_channel(n), "m/s^2", f"absolute acceleration at site {s}") for n, (s, _) in _outputs(dm).items()
    ]
    loaded = []
    for c in ann.contacts:
        for a, _ in dm.contact_axes[c]:
            groups["/hav/force"].append(Channel(f"{c}_force_{a}", "N", f"force of the handle on the {c} along {a}_h"))
            loaded += [a] if a not in loaded else []
    groups["/hav/force"] += [
        Channel(f"driving_point_force_{a}", "N", f"total force of the handle on the hand along {a}_h") for a in loaded
    ]
    groups["/hav/force"] += [
        Channel(f"{n}_force_z", "N", f"force passed through link {t}") for n, t in ann.forces.items()
    ]
    groups["/hav/damper"] = []
    groups["/hav/energy"] = _energy_channels(dm.tool is not None)
    for t in logged_dampers(dm):
        groups["/hav/damper"].append(Channel(f"{t['name']}_rel_vel", t["rate_unit"], f"stretch rate of {t['name']}"))
        groups["/hav/damper"].append(Channel(f"{t['name']}_power", "W", f"power dissipated by {t['name']}"))
    if dm.tool is not None:
        groups["/hav/tool"] = [Channel(*c) for c in coupled.TOOL_CHANNELS]
    return groups


def _energy_channels(tool_run: bool) -> list[Channel]:
    """The ledger: the drive's (trapezoid over the samples) or a tool's (RK4-integrated, by loss group)."""
    source, what = ("motor (crank)", "motor work") if tool_run else ("the drive", "energy put in by the drive")
    out = [
        Channel("power_in_w", "W", f"power put in by {source}"),
        Channel("dissipation_w", "W", "power dissipated by every damper" + (" and contact" if tool_run else "")),
        Channel(
            "stored_energy_j",
            "J",
            "kinetic + spring" + (" + preload + cushion + drive-train" if tool_run else "") + " energy",
        ),
        Channel("energy_in_j", "J", f"{what}, cumulative" + (" (RK4-integrated)" if tool_run else "")),
        Channel("energy_residual_j", "J", "input - dissipated - stored-energy change, cumulative"),
    ]
    if tool_run:
        out += [Channel(f"loss_{g}_j", "J", d) for g, d in coupled.LOSS_DESCRIPTIONS.items()]
    return out


def _outputs(dm: DrivenModel) -> dict[str, tuple[str, np.ndarray]]:
    # A tool's handle accelerometer sits on the grip: its channel would repeat grip_acc_z.
    return {n: v for n, v in dm.outputs.items() if not (dm.tool is not None and n == "handle_z")}


def logged_dampers(dm: DrivenModel) -> list[dict]:
    """Tendons whose damper power is logged: all of them, or a tool's hand-arm ones."""
    hand = set(dm.tool.hand_tendons) if dm.tool is not None else None
    return [t for t in dm.tendons if t["c"] > 0 and (hand is None or t["name"] in hand)]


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


def run(
    dm: DrivenModel,
    exc: Excitation | None,
    duration_s: float,
    output_rate_hz: float,
    block_s: float = 0.1,
    progress=None,
    state: coupled.RunState | None = None,
) -> Iterator[Block]:
    """Step the model and yield blocks of output channels.

    Parameters
    ----------
    dm : DrivenModel
    exc : Excitation, a per-axis excitation, or None
        Prescribed motion of the driven coordinate (acceleration in m/s^2), or for
        several driven coordinates an object whose ``axes`` maps each one's axis letter
        to its Excitation (:func:`per_drive`); None for a free-running tool with nothing driven.
    duration_s, output_rate_hz, block_s : float
    progress : callable, optional
        Called with the simulated seconds done after each block.
    state : coupled.RunState, optional
        Filled as a tool run goes (blows, ledger totals).

    Raises
    ------
    HavSimError
        If the simulation diverges (NaN, MuJoCo's bad-qacc warning, energy blow-up) or
        a tool's air cushion collapses.
    """
    h = dm.timestep
    decim = int(round(1.0 / (h * output_rate_hz)))
    if decim < 1 or abs(decim * h * output_rate_hz - 1.0) > 1e-9:
        raise HavSimError(f"simulation.output_rate_hz: must divide the step rate {1 / h:g} Hz by a whole number")
    check_run_size(dm, exc, duration_s, output_rate_hz, block_s)
    n_steps = int(round(duration_s / h))
    n_out = n_steps // decim
    per_block = max(1, int(round(block_s * output_rate_hz)))
    stepper = Stepper(dm, exc, n_steps)
    drive = motion_on_grid(per_drive(dm, exc), h * decim, n_out + 1) if exc is not None else None
    ledger = Ledger()
    groups = channel_groups(dm)
    tool_run = _ToolRun(dm, state, stepper) if dm.tool is not None else None
    for start in range(0, n_out, per_block):
        stop = min(n_out, start + per_block)
        before = stepper.state.copy()
        states, sens, knots = stepper.advance(start * decim, stop * decim)
        t_now = stop * decim * h
        # Output samples are the states before steps s0, s0 + decim, ...: t_k = k h; the
        # sensors of a step are computed from the state at its start.
        at_out = np.vstack([before[None], states[decim - 1 : -1 : decim]])
        smp = _Sampled(dm, at_out, sens[::decim], drive, slice(start, stop), knots[:-1:decim])
        block = _motion_channels(dm, groups, smp)
        if tool_run is None:
            block["/hav/energy"] = _shaker_energy(dm, smp, ledger, 1.0 / output_rate_hz, t_now)
        else:
            tool_run.block(block, smp, before, states, decim, t_now)
        for topic, chans in groups.items():
            if block[topic].shape[1] != len(chans):
                raise AssertionError(f"{topic}: {block[topic].shape[1]} columns for {len(chans)} channels")
        yield Block(start / output_rate_hz, block, smp.q_full)
        if progress is not None:
            progress(t_now)


class _Sampled:
    """The state, sensors and drive at one block's output samples."""

    def __init__(self, dm: DrivenModel, at_out, sens, drive, sl: slice, knots):
        m = dm.model
        self.state, self.sens = at_out, sens
        self.q, self.qd = at_out[:, 1 : 1 + m.nq], at_out[:, 1 + m.nq : 1 + m.nq + m.nv]
        self.act = at_out[:, 1 + m.nq + m.nv : 1 + m.nq + m.nv + m.na]
        n = at_out.shape[0]
        if drive is not None:
            z, v, a = (x[sl] for x in drive)
            # MuJoCo computed the accelerations under the actuators' knot forces; the exact
            # force at t_k differs by the hold compensation, and acceleration is linear in it.
            self.force_error = dm.forcing(z, v, a) - knots
            self.zb, self.vb, self.ab = z, v, a
        else:
            # A free tool: the handle's own motion stands where the drive's would.
            grip = dm.lin.dof_names.index(annotations.GRIP_JOINT)
            info = dm.sites[dm.grip_site]
            z, v = self.q[:, [grip]], self.qd[:, [grip]]
            a = (sens[:, info["adr"] : info["adr"] + 3] @ dm.assembly.annotations.axes["z"])[:, None]
            self.force_error = np.zeros((n, m.nv))
            self.zb = self.vb = self.ab = np.zeros((n, 0))
        # (n, nd) each: the drive channels' motion; zb, vb, ab: the driven coordinates' (none for a tool)
        self.z, self.v, self.a = z, v, a
        self.q_full = np.zeros((n, dm.lin.M.shape[0]))
        self.q_full[:, dm.lin.free] = self.q + self.zb @ dm.frame.T
        self.q_full[:, list(dm.lin.drives)] = self.zb


def per_drive(dm: DrivenModel, exc) -> list[Excitation]:
    """The excitation of each driven coordinate, in the stepped model's drive order.

    Parameters
    ----------
    dm : DrivenModel
    exc : Excitation or object with ``axes``
        One Excitation for one driven coordinate, or (several) a mapping ``exc.axes``
        from each driven coordinate's axis letter (``dm.drive_axes``) to its Excitation.

    Raises
    ------
    HavSimError
        If the excitation does not give exactly one motion per driven coordinate.
    """
    if isinstance(exc, Excitation):
        if len(dm.drive_axes) != 1:
            raise HavSimError(
                f"excitation: this assembly drives {len(dm.drive_axes)} axes ({', '.join(dm.drive_axes)}) "
                "(allowed: one excitation per axis)"
            )
        return [exc]
    given = dict(getattr(exc, "axes", {}))
    if sorted(given) != sorted(dm.drive_axes) or not all(isinstance(e, Excitation) for e in given.values()):
        raise HavSimError(
            f"excitation: got axes {', '.join(sorted(given)) or 'none'} "
            f"(allowed: one Excitation for each driven axis {', '.join(dm.drive_axes)})"
        )
    return [given[a] for a in dm.drive_axes]


def motion_on_grid(
    excitations: list[Excitation], dt: float, n: int, offset: float = 0.0
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """z, v, a of several excitations on one grid, shape (n, len(excitations)) each."""
    parts = [e.motion_on_grid(dt, n, offset=offset) for e in excitations]
    return tuple(np.column_stack([p[i] for p in parts]) for i in range(3))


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
    """The bare simulation: a prepared model stepped block by block in C (``mujoco.rollout``).

    Parameters
    ----------
    dm : DrivenModel
    exc : Excitation or None
        The prescribed motion of the driven coordinate (None: nothing driven).
    n_steps : int
        Steps of the whole run (the force knots are computed once for all of them).
    sensors : bool, optional
        False: MuJoCo's sensor stage switched off (the bare simulation of the benchmark).
    tool_forces : bool, optional
        False: a tool's compiled elements are not installed (the benchmark's bare stepping).

    Attributes
    ----------
    state : ndarray
        MuJoCo's full physics state after the last step taken.
    """

    def __init__(
        self, dm: DrivenModel, exc: Excitation | None, n_steps: int, sensors: bool = True, tool_forces: bool = True
    ):
        self.dm = dm
        m = dm.model
        if not sensors:
            m = copy.deepcopy(m)
            m.opt.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_SENSOR)
        self.model, self.data = m, mujoco.MjData(m)
        self.state = np.zeros(mujoco.mj_stateSize(m, mujoco.mjtState.mjSTATE_FULLPHYSICS))
        act0 = 1 + m.nq + m.nv
        self._force_ids = np.array(
            [i for i in range(m.nu) if _name(m, mujoco.mjtObj.mjOBJ_ACTUATOR, i).startswith("hav_force:")], int
        )
        self._force_act = act0 + m.actuator_actadr[self._force_ids]
        self._zva = None
        if exc is not None:
            held = [hold(dm, e) for e in per_drive(dm, exc)]
            self._zva = motion_on_grid([k for k, _ in held], dm.timestep, n_steps + 1, held[0][1])
        self._tool = dm.tool is not None and tool_forces
        if dm.tool is not None:
            for joint, value in coupled.initial_positions(m).items():
                self.state[1 + m.jnt_qposadr[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, joint)]] = value
            self.state[act0 : act0 + m.na] += coupled.initial_act(dm.tool, m.na)
        #: Time (s) the tool's air cushion first collapsed, if it has (see the kernel).
        self.collapsed_at: float | None = None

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
            the start of each step, and after the last (zero when nothing is driven).

        Raises
        ------
        HavSimError
            If the state becomes non-finite or MuJoCo warns of a bad qacc.
        """
        dm, m = self.dm, self.model
        ctrl = np.zeros((s1 - s0, m.nu))
        knots = np.zeros((s1 - s0 + 1, m.nv))
        if self._zva is not None:
            z, v, a = (x[s0 : s1 + 1] for x in self._zva)
            knots = dm.forcing(z, v, a)
            force = knots[:, dm.actuator_dof]
            # Restarting the activations at each block's first knot keeps rounding from accumulating.
            self.state[self._force_act] = force[0]
            ctrl[:, self._force_ids] = np.diff(force, axis=0) / dm.timestep
        # The kernel's scratch starts at zero in every rollout, as MuJoCo 4.2's rollout leaves
        # it, so that every version steps alike (the kernel reloads its state from act).
        self.data.userdata[:] = 0.0
        with native.installed() if self._tool else contextlib.nullcontext():
            states, sens = rollout.rollout(
                m,
                self.data,
                self.state[None],
                ctrl[None],
                control_spec=int(mujoco.mjtState.mjSTATE_CTRL),
                nstep=s1 - s0,
            )
        states = states[0]
        if self._tool and self.data.userdata[tool.KERNEL_LOADED] != 1.0:
            raise HavSimError(
                f"the tool kernel did not accept this model's program (configuration check on MuJoCo "
                f"{mujoco.__version__}): it needs numeric {tool.KERNEL_NUMERIC!r}, the accumulator actuators "
                "last and userdata for its scratch (coupled.setup builds them)"
            )
        if self._tool and self.collapsed_at is None and self.data.userdata[tool.KERNEL_COLLAPSED_COUNT] > 0:
            self.collapsed_at = float(self.data.userdata[tool.KERNEL_COLLAPSED_TIME])
        if not np.all(np.isfinite(states[-1])) or self.data.warning[_BADQACC].number > 0:
            raise HavSimError(self._diverged(states))
        self.state = states[-1].copy()
        return states, sens[0], knots

    def _diverged(self, states: np.ndarray) -> str:
        """The one line that says where a run stopped and what grew."""
        m, bad = self.model, self.data.warning[_BADQACC]
        # MuJoCo resets the state when it meets a bad acceleration: the first step whose time
        # is not the previous one's plus a step (or is not finite) is where it happened.
        t = states[:, 0]
        broken = ~np.isfinite(states).all(axis=1)
        broken[1:] |= np.abs(np.diff(t) - m.opt.timestep) > 0.5 * m.opt.timestep
        first = int(np.argmax(broken)) if broken.any() else len(t)
        at = float(t[max(first - 1, 0)])
        if bad.number > 0 and 0 <= bad.lastinfo < m.nv:
            joint = _name(m, mujoco.mjtObj.mjOBJ_JOINT, m.dof_jntid[bad.lastinfo])
            what = f"t = {at:.6g} s: the acceleration of joint {joint} became non-finite or huge"
        else:
            what = f"t = {at:.6g} s: the state became non-finite"
        note = (
            f" (the tool kernel passed its self-test on MuJoCo {mujoco.__version__}, so its configuration "
            "is not the cause)"
            if self._tool
            else ""
        )
        return f"simulation diverged at {what}{note}; reduce simulation.timestep_s"


def _deadband(length: np.ndarray, lo: float, hi: float) -> np.ndarray:
    """Spring stretch of a tendon with rest-length band [lo, hi] (a one-sided contact's gap)."""
    return np.minimum(length - lo, 0.0) + np.maximum(length - hi, 0.0)


def _motion_channels(dm: DrivenModel, groups, smp: _Sampled) -> dict[str, np.ndarray]:
    """Drive, acceleration, force and damper channels of one block (any configuration)."""
    ann, sens = dm.assembly.annotations, smp.sens
    n = sens.shape[0]
    acc = {
        s: sens[:, info["adr"] : info["adr"] + 3] + smp.ab @ info["frame"].T + smp.force_error @ info["per_force"].T
        for s, info in dm.sites.items()
    }
    smp.length, smp.rate, smp.stretch, smp.tension = {}, {}, {}, {}
    for t in dm.tendons:
        lo, hi = dm.model.tendon_lengthspring[t["tid"]]
        smp.length[t["name"]] = sens[:, t["len"]] + smp.zb @ t["gamma"]
        smp.rate[t["name"]] = sens[:, t["vel"]] + smp.vb @ t["gamma"]
        smp.stretch[t["name"]] = _deadband(smp.length[t["name"]], lo, hi)
        smp.tension[t["name"]] = t["k"] * smp.stretch[t["name"]] + t["c"] * smp.rate[t["name"]]
    grip_site = dm.grip_site
    drive_cols, grip_acc = [], []
    for j, letter in enumerate(dm.drive_axes):
        if grip_site:
            info = dm.sites[grip_site]
            grip_vel = (sens[:, info["vel"] : info["vel"] + 3] + smp.vb @ info["frame"].T) @ ann.axes[letter]
        else:
            grip_vel = smp.v[:, j]
        drive_cols += [smp.z[:, j], smp.v[:, j], smp.a[:, j], grip_vel]
        grip_acc.append(acc[grip_site] @ ann.axes[letter] if grip_site else smp.a[:, j])
    out = {"/hav/drive": np.column_stack(drive_cols)}
    out["/hav/acceleration"] = np.column_stack(grip_acc + [acc[site] @ axis for site, axis in _outputs(dm).values()])
    cols = _contact_forces(dm, acc, smp) + [-smp.tension[t] for t in ann.forces.values()]  # link: base to tip
    out["/hav/force"] = np.column_stack(cols) if cols else np.zeros((n, 0))
    cols = []
    for t in logged_dampers(dm):
        cols += [smp.rate[t["name"]], t["c"] * smp.rate[t["name"]] ** 2]
    out["/hav/damper"] = np.column_stack(cols) if cols else np.zeros((n, 0))
    return out


def _contact_forces(dm: DrivenModel, acc: dict, smp: _Sampled) -> list[np.ndarray]:
    """Force of the handle on each driving point along each axis it loads, then the totals per axis.

    Along axis a, the contact tissue's inertia m a_site . a plus the tension of each of its
    tendons times the tendon's coefficient on the handle slide along a.
    """
    ann = dm.assembly.annotations
    by_name = {t["name"]: t for t in dm.tendons}
    cols, totals = [], {}
    for c, (site, tendons) in ann.contacts.items():
        for letter, g in dm.contact_axes[c]:
            f = dm.sites[site]["mass"] * (acc[site] @ ann.axes[letter])
            for t in tendons:
                f = f + by_name[t]["coef_full"][g] * smp.tension[t]
            cols.append(f)
            totals[letter] = totals.get(letter, 0.0) + f
    return cols + list(totals.values())


def _shaker_energy(dm: DrivenModel, smp: _Sampled, ledger: Ledger, dt_out: float, t_now: float) -> np.ndarray:
    """The drive's energy ledger at the samples (trapezoid over the output samples)."""
    dissipation = sum((t["c"] * smp.rate[t["name"]] ** 2 for t in logged_dampers(dm)), np.zeros(len(smp.z)))
    power_in = np.sum(smp.vb * sum(np.outer(smp.tension[t["name"]], t["beta"]) for t in dm.tendons), axis=1)
    qd_abs = smp.qd + smp.vb @ dm.frame.T
    kinetic = 0.5 * np.einsum("ij,jk,ik->i", qd_abs, dm.mass, qd_abs)
    ledger.peak_kinetic = max(ledger.peak_kinetic, float(kinetic.max()))
    stored = kinetic + sum(0.5 * t["k"] * smp.stretch[t["name"]] ** 2 for t in dm.tendons)
    if ledger.stored0 is None:
        ledger.stored0 = float(stored[0])
    cum_in = _cumulative(ledger.energy_in, None if ledger.last is None else ledger.last[0], power_in, dt_out)
    cum_d = _cumulative(ledger.dissipated, None if ledger.last is None else ledger.last[1], dissipation, dt_out)
    ledger.energy_in, ledger.dissipated = float(cum_in[-1]), float(cum_d[-1])
    ledger.last = (float(power_in[-1]), float(dissipation[-1]))
    ledger.peak_input = max(ledger.peak_input, float(np.abs(cum_in).max()))
    # A passive system's kinetic energy never exceeds the energy put in (plus what it
    # started with); growth far beyond that is a numerical or model instability.
    if ledger.peak_kinetic > 10.0 * (ledger.peak_input + abs(ledger.stored0)) + 1e-12:
        raise HavSimError(
            f"simulation diverged near t = {t_now:.6g} s (kinetic energy grew beyond the energy "
            "put in); reduce simulation.timestep_s"
        )
    residual = cum_in - cum_d - (stored - ledger.stored0)
    return np.column_stack([power_in, dissipation, stored, cum_in, residual])


def _cumulative(total: float, previous: float | None, samples: np.ndarray, dt: float) -> np.ndarray:
    """Running trapezoid integral, continued from the previous block's last sample."""
    if previous is None:
        steps = np.concatenate([[0.0], 0.5 * (samples[1:] + samples[:-1]) * dt])
    else:
        joined = np.concatenate([[previous], samples])
        steps = 0.5 * (joined[1:] + joined[:-1]) * dt
    return total + np.cumsum(steps)


class _ToolRun:
    """A free-running tool's blows, internal channels and RK4 ledger, block by block."""

    def __init__(self, dm: DrivenModel, state: coupled.RunState | None, stepper: Stepper):
        self.dm, self.ts, self.stepper = dm, dm.tool, stepper
        self.state = state if state is not None else coupled.RunState()
        self.tracker = coupled.BlowTracker(self.ts, dm.model, dm.mass)
        self.stored0: float | None = None
        self.counts = {"total": 0, "retainer": 0, "buffer_open": 0, "vent": 0}
        self.names = [t["name"] for t in dm.tendons]
        m = dm.model
        self._joint_names = [_name(m, mujoco.mjtObj.mjOBJ_JOINT, m.dof_jntid[i]) for i in range(m.nv)]
        self._parts: dict[str, np.ndarray] = {}

    def block(self, block: dict, smp: _Sampled, before, states, decim: int, t_now: float) -> None:
        m = self.dm.model
        nq, nv, na = m.nq, m.nv, m.na
        starts = np.vstack([before[None], states[:-1]])  # the state at the start of every step
        act_after = states[:, 1 + nq + nv : 1 + nq + nv + na]
        self.tracker.feed(starts[:, 0], starts[:, 1 : 1 + nq], starts[:, 1 + nq : 1 + nq + nv], act_after)
        tool_smp = coupled.Samples(
            t=smp.state[:, 0],
            v=smp.qd,
            act=smp.act,
            act_next=act_after[::decim][: len(smp.z)],
            length=np.column_stack([smp.length[n] for n in self.names]),
            rate=np.column_stack([smp.rate[n] for n in self.names]),
        )
        block["/hav/tool"], block["/hav/energy"], vented = self._channels(tool_smp)
        self._check(block["/hav/energy"], t_now)
        self._tally(tool_smp, vented)

    def _channels(self, s: coupled.Samples):
        ts, m = self.ts, self.dm.model
        contact = coupled.contact_forces(ts, s)
        vented = coupled.vent_open(ts, s)
        gas = ts.element("gas")
        area, length0, p0, n, _ = gas.params
        charge = s.act[:, ts.act[f"charge:{gas.tendon}"]]
        pressure = np.where(vented, p0, p0 + tool.gas_force(s.length[:, gas.tid], area, length0, p0, n, charge) / area)
        crank = ts.element("crank")
        r, l, kd, cd = crank.params
        sd, ds = tool.crank_offset(ts.omega * s.t, r, l)
        ds = ds * ts.omega
        f_drive = kd * (sd - s.length[:, crank.tid]) + cd * (ds - s.rate[:, crank.tid])
        zeros = np.zeros(len(s.t))
        tool_cols = np.column_stack(
            [
                s.length[:, crank.tid],
                s.v[:, ts.striker_dof],
                pressure,
                contact.get(ts.impact, zeros),
                contact.get(ts.tip, zeros),
                contact.get("nose_buffer", zeros),
                f_drive,
                f_drive * ds,
            ]
        )
        k = np.array([t["k"] for t in self.dm.tendons])
        c = np.array([t["c"] for t in self.dm.tendons])
        lo, hi = m.tendon_lengthspring[:, 0], m.tendon_lengthspring[:, 1]
        stretch = np.minimum(s.length - lo, 0.0) + np.maximum(s.length - hi, 0.0)
        # The stored energy by where it sits, so that a divergence can name what grew.
        parts = {
            f"the kinetic energy of joint {self._joint_names[i]}": 0.5 * s.v[:, i] * (s.v @ self.dm.mass[i])
            for i in range(s.v.shape[1])
        }
        parts |= {f"the spring of tendon {name}": 0.5 * k[i] * stretch[:, i] ** 2 for i, name in enumerate(self.names)}
        parts["the crank's drive spring"] = 0.5 * kd * (sd - s.length[:, crank.tid]) ** 2
        parts[f"the air cushion {gas.tendon}"] = np.where(
            vented, 0.0, tool.gas_energy(s.length[:, gas.tid], area, length0, p0, n, charge)
        )
        self._parts = parts
        stored = sum(parts.values())
        # Dissipation power from the logged velocities (display); the cumulative columns are
        # the RK4-integrated losses.
        diss_w = (c * s.rate * s.rate).sum(axis=1) + cd * (ds - s.rate[:, crank.tid]) ** 2
        for e in ts.elements:
            if e.kind == "restitution":
                diss_w -= (
                    contact[e.tendon] - e.params[1] * np.maximum(e.params[3] - s.length[:, e.tid], 0.0)
                ) * s.rate[:, e.tid]
        losses = {
            g: sum((s.act[:, ts.act[name]] for name, gg in ts.loss_group.items() if gg == g), zeros)
            for g in tuple(coupled.LOSS_DESCRIPTIONS)
        }
        work = s.act[:, ts.act["motor_work"]]
        if self.stored0 is None:
            self.stored0 = float(stored[0])
        residual = work - sum(losses.values()) - (stored - self.stored0)
        energy = np.column_stack(
            [f_drive * ds, diss_w, stored, work, residual] + [losses[g] for g in tuple(coupled.LOSS_DESCRIPTIONS)]
        )
        return tool_cols, energy, vented

    def _check(self, energy: np.ndarray, t_now: float) -> None:
        if np.abs(energy[:, 2]).max() > 100.0 * (abs(energy[:, 3]).max() + abs(self.stored0) + 1.0):
            row = int(np.abs(energy[:, 2]).argmax())
            what, value = max(((n, float(v[row])) for n, v in self._parts.items()), key=lambda p: abs(p[1]))
            raise HavSimError(
                f"simulation diverged near t = {t_now:.6g} s: {what} grew to {value:.3g} J against "
                f"{energy[row, 3]:.3g} J of motor work (the kernel passed its self-test on MuJoCo "
                f"{mujoco.__version__}, so its configuration is not the cause); reduce "
                "simulation.timestep_s or check the tool parameters"
            )
        collapsed = self.stepper.collapsed_at
        if collapsed is not None:
            raise HavSimError(
                f"the air cushion collapsed (volume below {tool.MIN_VOLUME_RATIO:g} of its length at "
                f"p0) at t = {collapsed:.6g} s; the tool parameters are outside the model's validity"
            )
        st = self.state
        st.energy_in_j = float(energy[-1, 3])
        st.residual_j = float(energy[-1, 4])
        st.stored_change_j = float(energy[-1, 2] - self.stored0)
        st.dissipated_j = {g: float(v) for g, v in zip(tuple(coupled.LOSS_DESCRIPTIONS), energy[-1, 5:9])}
        st.blows = list(self.tracker.blows)

    def _tally(self, s: coupled.Samples, vented: np.ndarray) -> None:
        m, cnt = self.dm.model, self.counts
        ids = {t["name"]: t["tid"] for t in self.dm.tendons}
        if "chisel_retainer" in ids:
            i = ids["chisel_retainer"]
            cnt["retainer"] += int(np.sum(s.length[:, i] < m.tendon_lengthspring[i, 0]))
        if "nose_buffer" in ids:
            i = ids["nose_buffer"]
            cnt["buffer_open"] += int(np.sum(s.length[:, i] >= m.tendon_lengthspring[i, 0]))
        cnt["total"] += len(s.t)
        cnt["vent"] += int(vented.sum())
        self.state.retainer_fraction = cnt["retainer"] / cnt["total"]
        self.state.buffer_open_fraction = cnt["buffer_open"] / cnt["total"]
        self.state.vent_open_fraction = cnt["vent"] / cnt["total"]
