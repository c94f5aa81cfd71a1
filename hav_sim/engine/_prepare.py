"""Building the stepped model of an assembly (:func:`prepare`).

The driven joints are removed and their coupling to the free coordinates kept as
matrices, one integrator-dynamics force actuator is added per coordinate, a tool's
elements are bound, and the sensors the channels read are added; then the tendons,
sites and bodies are described as the channels need them.
"""

from __future__ import annotations

import mujoco
import numpy as np

from hav_sim.engine import coupled
from hav_sim.engine._stepped import INTEGRATORS, DrivenModel, ToolPoint, _name
from hav_sim.engine._timestep import choose_timestep
from hav_sim.errors import HavSimError
from hav_sim.model import annotations, linear
from hav_sim.model.assembly import Assembly


def prepare(
    asm: Assembly, integrator: str = "RK4", timestep: float | None = 1e-5, tool_point: ToolPoint | None = None
) -> DrivenModel:
    """Build the stepped model of an assembly: driven joint removed, tool elements bound, sensors added.

    A prescribed base motion (``asm.driven``), a free-running tool (``tool_point``) and
    both at once are configurations of the same stepped model.

    Parameters
    ----------
    asm : Assembly
        The assembled model.
    integrator : str, optional
        One of :data:`INTEGRATORS` (a free-running tool: RK4 only).
    timestep : float or None, optional
        The timestep, s, checked against the stability limit; None leaves it to
        :func:`hav_sim.engine.simulate.choose_timestep` (``"auto"`` needs the prepared
        model's eigenvalues).
    tool_point : ToolPoint, optional
        A free-running tool's operating point (None: no tool).

    Returns
    -------
    DrivenModel

    Raises
    ------
    HavSimError
        If the integrator is unknown, nothing drives the assembly, the driven body
        carries other bodies, a tool element is non-physical, or the timestep is above
        the explicit stability limit of the assembled model.
    """
    _check_configuration(asm, integrator, tool_point)
    full = asm.model
    lin = linear.linearize(full, asm.driven)
    drives = list(lin.drives)
    if drives and np.any(np.abs(lin.M[np.ix_(lin.free, drives)]) > 1e-12 * np.abs(lin.M).max()):
        raise HavSimError(f"model: the driven body of {asm.driven!r} must not carry other moving bodies")
    spec = _stepped_spec(asm, lin, integrator, tool_point)
    grip_site, site_names, tendon_names = _observed(asm)
    _add_sensors(spec, site_names, tendon_names)
    model = _compile(spec, asm.name)
    _skip_empty_constraint_stage(model)
    dm = _driven_model(asm, model, integrator, grip_site, lin)
    _describe(dm, full, site_names, tendon_names)
    if tool_point is not None:
        dm.tool = coupled.setup(model, asm.hand_tendons, tool_point.blows_per_min, tool_point.push_n)
    if timestep is not None:
        choose_timestep(dm, timestep)
    return dm


def _check_configuration(asm: Assembly, integrator: str, tool_point: ToolPoint | None) -> None:
    """Refuse an integrator, a drive or a tool configuration that the engine does not step."""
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


def _stepped_spec(
    asm: Assembly, lin: linear.LinearModel, integrator: str, tool_point: ToolPoint | None
) -> mujoco.MjSpec:
    """The assembly's spec with the driven joints replaced by force actuators and the tool's accumulators."""
    full = asm.model
    spec = asm.spec.copy()
    if lin.drives:
        _remove_driven(spec, full, lin)
        _add_force_actuators(spec)
    if tool_point is not None:
        coupled.check_operating_point(full, tool_point.blows_per_min, tool_point.push_n)
        coupled.add_accumulators(spec, full)
    spec.option.integrator = INTEGRATORS[integrator]
    spec.option.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_AUTORESET)
    return spec


def _observed(asm: Assembly) -> tuple[str | None, list[str], list[str]]:
    """The grip site, the sites with sensors (outputs, driving points, grip) and every tendon."""
    full, ann = asm.model, asm.annotations
    grip_site = next(iter(ann.contacts.values()))[0] if ann.contacts else _site_on_grip(full)
    site_names = sorted(
        {s for s, _ in ann.outputs.values()}
        | {s for s, _ in ann.contacts.values()}
        | ({grip_site} if grip_site else set())
    )
    tendon_names = [_name(full, mujoco.mjtObj.mjOBJ_TENDON, t) for t in range(full.ntendon)]
    return grip_site, site_names, tendon_names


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
    """Acceleration and velocity sensors on each site, length and velocity sensors on each tendon."""
    # sensors and logged channels are named after the site or tendon: one name, one thing
    both = sorted(set(site_names) & set(tendon_names))
    if both:
        raise HavSimError(
            f"model: {', '.join(map(repr, both))} names both a site and a tendon "
            "(allowed: distinct site and tendon names; the logged channels are named after them)"
        )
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
    ann = dm.assembly.annotations
    e_full, _ = _frame_matrix(full, ann, dm.lin)
    dm.tendons.extend(_tendon(dm, full, t, e_full) for t in tendon_names)
    fdata = mujoco.MjData(full)
    mujoco.mj_forward(full, fdata)
    _describe_sites(dm, full, fdata, site_names, e_full)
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


def _tendon(dm: DrivenModel, full: mujoco.MjModel, t: str, e_full: np.ndarray) -> dict:
    """One tendon as the channels read it: stiffness, damping, sensors and its terms on the drive."""
    model, lin = dm.model, dm.lin
    coef = linear.tendon_coefficients(full, t)
    k, c = linear.tendon_stiffness_damping(full, t)
    rotational = all(full.jnt_type[full.dof_jntid[i]] == int(mujoco.mjtJoint.mjJNT_HINGE) for i in np.nonzero(coef)[0])
    return {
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


def _describe_sites(
    dm: DrivenModel, full: mujoco.MjModel, fdata: mujoco.MjData, site_names: list[str], e_full: np.ndarray
) -> None:
    """Each sensed site's sensors, mass, moving-frame motion and response to the force knots."""
    model = dm.model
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
    """Compile the stepped spec; MuJoCo's refusal becomes one line naming the model."""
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
    """The sensordata address of sensor ``name``."""
    return int(model.sensor_adr[mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SENSOR, name)])
