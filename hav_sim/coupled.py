"""Time-domain simulation of a free-running percussive tool held by a hand-arm model.

Unlike the virtual shaker (:mod:`hav_sim.simulate`), nothing is prescribed here: the
motor turns the crank at a constant speed, the air cushion throws the striker at the
chisel, the chisel drives the absorber, and the handle vibration that reaches the hand
emerges from the coupling of tool, hand-arm and push force.

The operator's push
-------------------
The hand-arm models are linear about their static posture. The push force is carried
through them by preloading the hand-arm's springs: each hand-arm tendon's rest length
is shifted by its stretch in the static state where the arm, grounded at its support
(the pelvis, and the earth-fixed rotations), presses the handle with ``push_n``. At
qpos = 0 the arm therefore pushes the handle with exactly ``push_n`` and every other
hand-arm coordinate is in equilibrium; the support takes the reaction. The preload
stores energy like any spring, so the ledger stays conservative.

Stepping and the energy ledger
------------------------------
MuJoCo steps the assembled model with RK4 (:data:`DEFAULT_TIMESTEP`);
:class:`hav_sim.tool.ToolForces` adds the crank, gas and contact forces at each stage
and integrates motor work and every dissipation with RK4's weights. Before each output
sample one forward pass (not counted in the ledger) gives accelerations and forces.
The ledger: motor work = change of stored energy (kinetic, springs, preload, cushion,
drive train) + dissipation (impact face, absorber, hand-arm, tool's own dampers).

Blows
-----
A blow is a closing of the striker-chisel contact (``hav:blow``) faster than
:data:`BLOW_MIN_SPEED`. For each: onset time, striker impact velocity (ground frame),
blow energy (the striker's kinetic energy at impact, as EN/ISO blow-energy tests
define it), the peak contact force and the contact duration, sampled at the time step.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Iterator

import mujoco
import numpy as np

from hav_sim import conventions, linear, models, tool
from hav_sim.assembly import Assembly
from hav_sim.errors import HavSimError
from hav_sim.simulate import Block, Channel

DEFAULT_TIMESTEP = 1e-5
#: Contact closings slower than this (m/s) are chatter, not blows.
BLOW_MIN_SPEED = 1.0
_BADQACC = int(mujoco.mjtWarning.mjWARN_BADQACC)


@dataclass
class Blow:
    """One impact of the striker on the chisel."""

    time_s: float
    impact_velocity_m_s: float
    energy_j: float
    peak_force_n: float = 0.0
    duration_s: float = 0.0
    on_workpiece: bool = True


@dataclass
class ToolModel:
    """An assembled tool + hand-arm model prepared for stepping.

    Attributes
    ----------
    assembly : Assembly
    model : mujoco.MjModel
        The stepped model (preload applied, integrator and timestep set).
    blows_per_min : float
        Crank speed (one piston stroke per turn).
    push_n : float
        Feed force carried by the hand-arm (N).
    forces : tool.ToolForces
    hand_tendons : list of str
        Tendons of the hand-arm model (the preloaded ones).
    """

    assembly: Assembly
    model: mujoco.MjModel
    blows_per_min: float
    push_n: float
    forces: tool.ToolForces
    hand_tendons: list[str]
    mass: np.ndarray
    tendons: list[dict] = field(default_factory=list)
    impact: str = "striker_chisel"
    striker_dof: int = 0
    tip: str = "chisel_anvil"
    #: Constant geometry (slides along fixed axes): the grip's dof and qpos index, each
    #: output site's world Jacobian, each contact tendon's coefficient on the grip.
    grip_dof: int = 0
    grip_qpos: int = 0
    site_jac: dict[str, np.ndarray] = field(default_factory=dict)
    grip_coef: dict[str, float] = field(default_factory=dict)

    @property
    def crank_hz(self) -> float:
        return self.blows_per_min / 60.0

    @property
    def timestep(self) -> float:
        return float(self.model.opt.timestep)


def _text(model: mujoco.MjModel, name: str) -> str | None:
    tid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_TEXT, name)
    if tid < 0:
        return None
    adr, size = model.text_adr[tid], model.text_size[tid]
    return bytes(model.text_data[adr:adr + size]).split(b"\0")[0].decode()


def _numeric(model: mujoco.MjModel, name: str) -> tuple[float, ...] | None:
    nid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_NUMERIC, name)
    if nid < 0:
        return None
    adr, size = model.numeric_adr[nid], model.numeric_size[nid]
    return tuple(float(v) for v in model.numeric_data[adr:adr + size])


def speed_range(model: mujoco.MjModel) -> tuple[float, float]:
    """The tool's crank speed range (blows/min), from ``hav:speed_range`` (Hz)."""
    rng = _numeric(model, "hav:speed_range")
    if rng is None or len(rng) != 2:
        raise HavSimError("model: the tool needs numeric hav:speed_range (min and max crank frequency, Hz)")
    return 60.0 * rng[0], 60.0 * rng[1]


def initial_positions(model: mujoco.MjModel) -> dict[str, float]:
    """Start positions ``hav:initial:JOINT`` (m) of a tool's parts; others start at 0."""
    out = {}
    for i in range(model.nnumeric):
        name = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_NUMERIC, i)
        if name.startswith("hav:initial:"):
            joint = name.split(":", 2)[2]
            if mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, joint) < 0:
                raise HavSimError(f"model numeric {name!r}: joint {joint!r} does not exist")
            out[joint] = float(model.numeric_data[model.numeric_adr[i]])
    return out


def hand_tendon_names(hand_arm: str) -> list[str]:
    """Tendons of a hand-arm model file, in file order."""
    spec = mujoco.MjSpec.from_file(str(models.model_file(hand_arm)))
    return [t.name for t in spec.tendons]


def preload(model: mujoco.MjModel, tendons: list[str], push_n: float) -> dict[str, float]:
    """Shift the rest lengths of ``tendons`` so that at qpos = 0 they press ``grip`` with ``push_n``.

    Solves the static deflection q_s of the sub-system those tendons span (grip free),
    K_a q_s = -push_n e_grip, and sets each rest length to -(its stretch at q_s).

    Returns
    -------
    dict
        Tendon -> rest-length shift (m or rad).
    """
    rows = np.array([linear.tendon_coefficients(model, t) for t in tendons])
    k = np.array([linear.tendon_stiffness_damping(model, t)[0] for t in tendons])
    dofs = np.flatnonzero(np.any(rows != 0, axis=0))
    J = rows[:, dofs]
    K = J.T @ (k[:, None] * J)
    grip = model.jnt_dofadr[mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, conventions.GRIP_JOINT)]
    f = np.zeros(dofs.size)
    f[list(dofs).index(grip)] = -push_n
    try:
        q = np.linalg.solve(K, f)
    except np.linalg.LinAlgError:
        raise HavSimError("model: the hand-arm is not grounded; it cannot carry a push force") from None
    stretch = J @ q
    out = {}
    for name, s in zip(tendons, stretch):
        tid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_TENDON, name)
        model.tendon_lengthspring[tid] = (-s, -s)
        out[name] = float(-s)
    return out


def prepare(asm: Assembly, hand_arm: str | None, blows_per_min: float, push_n: float,
            timestep: float = DEFAULT_TIMESTEP) -> ToolModel:
    """Check the operating point and prepare the assembled model for stepping.

    Raises
    ------
    HavSimError
        On a crank speed outside the tool's range, a non-positive push, a non-physical
        tool element (see :func:`hav_sim.tool.elements`) or an unstable timestep.
    """
    model = asm.model
    lo, hi = speed_range(model)
    if not lo <= blows_per_min <= hi:
        raise HavSimError(f"tool.blows_per_min: {blows_per_min:g} is outside the tool's range "
                          f"{lo:g}-{hi:g} blows/min")
    if not push_n > 0:
        raise HavSimError(f"tool.push_n: must be > 0 N (the operator's feed force), got {push_n:g}")
    if hand_arm is None:
        raise HavSimError("model.hand_arm: a free-running tool needs a hand-arm model to hold it")
    model.opt.timestep = timestep
    model.opt.integrator = mujoco.mjtIntegrator.mjINT_RK4
    model.opt.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_AUTORESET)
    hand = hand_tendon_names(hand_arm)
    preload(model, hand, push_n)
    blow = (_text(model, "hav:blow") or "").split()
    if len(blow) != 2:
        raise HavSimError("model: the tool needs text hav:blow = 'IMPACT_TENDON STRIKER_JOINT'")
    tip = (_text(model, "hav:workpiece") or "").split()
    dampers = [mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_TENDON, i) for i in range(model.ntendon)
               if np.ravel(model.tendon_damping[i])[0] > 0]
    forces = tool.ToolForces(model, 2.0 * math.pi * blows_per_min / 60.0, dampers)
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    mass = np.zeros((model.nv, model.nv))
    mujoco.mj_fullM(model, data, mass)
    tendons = []
    for i in range(model.ntendon):
        name = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_TENDON, i)
        k, c = linear.tendon_stiffness_damping(model, name)
        lo_, hi_ = (float(x) for x in model.tendon_lengthspring[i])
        tendons.append({"name": name, "id": i, "k": k, "c": c, "lo": lo_, "hi": hi_,
                        "rate_unit": "m/s" if _is_translational(model, i) else "rad/s"})
    gj = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, conventions.GRIP_JOINT)
    grip_dof = int(model.jnt_dofadr[gj])
    site_jac = {}
    for site, _ in asm.annotations.outputs.values():
        jacp = np.zeros((3, model.nv))
        mujoco.mj_jacSite(model, data, jacp, None, mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, site))
        site_jac[site] = jacp
    grip_coef = {t: float(linear.tendon_coefficients(model, t)[grip_dof])
                 for _, tendons in asm.annotations.contacts.values() for t in tendons}
    sj = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, blow[1])
    if sj < 0:
        raise HavSimError(f"model: hav:blow names joint {blow[1]!r}, which does not exist")
    tm = ToolModel(asm, model, float(blows_per_min), float(push_n), forces, hand, mass, tendons,
                   impact=blow[0], striker_dof=int(model.jnt_dofadr[sj]), tip=tip[0] if tip else "",
                   grip_dof=grip_dof, grip_qpos=int(model.jnt_qposadr[gj]), site_jac=site_jac, grip_coef=grip_coef)
    limit = stability_limit(tm)
    if timestep > limit:
        raise HavSimError(f"simulation.timestep_s: {timestep:g} s exceeds the stability limit {limit:.3g} s "
                          "of the stiffest contact or mode; lower it")
    return tm


def _is_translational(model: mujoco.MjModel, tid: int) -> bool:
    adr, num = model.tendon_adr[tid], model.tendon_num[tid]
    slide = int(mujoco.mjtJoint.mjJNT_SLIDE)
    return all(model.jnt_type[model.wrap_objid[w]] == slide for w in range(adr, adr + num))


def stability_limit(tm: ToolModel) -> float:
    """RK4's stability bound (2.78 / max |lambda|) with every contact closed.

    The linear part (tendon springs and dampers, contacts closed, drive train) bounds
    the step; the air cushion's stiffness is far below the contacts', and the contacts'
    hysteretic damping starts from zero at each onset.
    """
    m = tm.model
    n = m.nv
    K = np.zeros((n, n))
    C = np.zeros((n, n))
    for t in tm.tendons:
        row = linear.tendon_coefficients(m, t["name"])
        K += t["k"] * np.outer(row, row)
        C += t["c"] * np.outer(row, row)
    for e in tm.forces.elements:
        row = np.zeros(n)
        row[e.dofs] = e.coefs
        if e.kind == "crank":
            K += e.params[2] * np.outer(row, row)
            C += e.params[3] * np.outer(row, row)
    A = np.block([[np.zeros((n, n)), np.eye(n)], [-np.linalg.solve(tm.mass, K), -np.linalg.solve(tm.mass, C)]])
    return 2.78 / float(np.abs(np.linalg.eigvals(A)).max())


def channel_groups(tm: ToolModel) -> dict[str, list[Channel]]:
    """The logged channels, by MCAP topic (SI units).

    The handle's motion takes the shaker's ``/hav/drive`` names, so that
    ``hav-sim analyze`` treats it as the driving-point motion (here an output).
    """
    ann = tm.assembly.annotations
    groups = {
        "/hav/drive": [
            Channel("drive_disp_z", "m", "handle displacement along z_h (emergent, not prescribed)"),
            Channel("drive_vel_z", "m/s", "handle velocity along z_h"),
            Channel("drive_acc_z", "m/s^2", "handle acceleration along z_h"),
            Channel("grip_vel_z", "m/s", "velocity of the gripped surface (driving point)"),
        ],
        "/hav/acceleration": [Channel("grip_acc_z", "m/s^2", "acceleration of the gripped surface (driving point)")]
        + [Channel(f"{n.rsplit('_', 1)[0]}_acc_{n.rsplit('_', 1)[1]}", "m/s^2", f"absolute acceleration at site {s}")
           for n, (s, _) in ann.outputs.items() if n != "handle_z"],
        "/hav/force": [Channel(f"{c}_force_z", "N", f"force of the handle on the {c} (driving point)") for c in ann.contacts]
        + [Channel("driving_point_force_z", "N", "total force of the handle on the hand")],
        "/hav/tool": [
            Channel("piston_offset_m", "m", "piston position relative to the housing"),
            Channel("striker_vel_m_s", "m/s", "striker velocity (ground frame)"),
            Channel("cushion_pressure_pa", "Pa", "absolute pressure of the air cushion"),
            Channel("impact_force_n", "N", "striker-chisel contact force"),
            Channel("tip_force_n", "N", "chisel-workpiece contact force"),
            Channel("buffer_force_n", "N", "housing-chisel collar (nose buffer) force"),
            Channel("drive_force_n", "N", "crank drive force on the piston"),
            Channel("motor_power_w", "W", "mechanical power of the crank motor"),
        ],
        "/hav/damper": [],
        "/hav/energy": [
            Channel("power_in_w", "W", "motor power (crank)"),
            Channel("dissipation_w", "W", "power dissipated by every damper and contact"),
            Channel("stored_energy_j", "J", "kinetic + spring + preload + cushion + drive-train energy"),
            Channel("energy_in_j", "J", "motor work, cumulative (RK4-integrated)"),
            Channel("energy_residual_j", "J", "motor work - dissipated - stored-energy change, cumulative"),
            Channel("loss_impact_j", "J", "dissipated at the striker-chisel face, cumulative"),
            Channel("loss_absorber_j", "J", "dissipated in the absorber (tip contact + ball column), cumulative"),
            Channel("loss_hand_arm_j", "J", "dissipated in the hand-arm, cumulative"),
            Channel("loss_tool_j", "J", "dissipated in the tool (mount, buffer, retainer, drive train), cumulative"),
        ],
    }
    for name in tm.hand_tendons:
        t = next(t for t in tm.tendons if t["name"] == name)
        if t["c"] > 0:
            groups["/hav/damper"].append(Channel(f"{name}_rel_vel", t["rate_unit"], f"stretch rate of {name}"))
    return groups


def _loss_group(tm: ToolModel, name: str) -> str:
    if name == tm.impact:
        return "impact"
    if name.endswith("_vent"):
        return "tool"
    if name == tm.tip or name.startswith("absorber"):
        return "absorber"
    if name in tm.hand_tendons:
        return "hand_arm"
    return "tool"


@dataclass
class _Tracker:
    """Blow detection at the first RK4 stage of every step."""

    tm: ToolModel
    blows: list = field(default_factory=list)
    current: Blow | None = None
    prev_depth: float = 0.0
    prev_time: float = 0.0

    def __post_init__(self):
        m = self.tm.model
        self.tid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_TENDON, self.tm.impact)
        self.tip = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_TENDON, self.tm.tip) if self.tm.tip else -1
        e = next(e for e in self.tm.forces.elements if e.kind == "restitution" and e.tid == self.tid)
        _, self.k, self.chi, self.lo = e.params
        self.m_striker = float(self.tm.mass[self.tm.striker_dof, self.tm.striker_dof])
        self.lo_tip = float(m.tendon_lengthspring[self.tip][0]) if self.tip >= 0 else 0.0

    def __call__(self, data: mujoco.MjData) -> None:
        depth = self.lo - data.ten_length[self.tid]
        if depth > 0:
            rate = -data.ten_velocity[self.tid]
            if self.current is None and self.prev_depth <= 0 and rate > BLOW_MIN_SPEED:
                # Onset between the previous step and this one, by linear interpolation.
                frac = -self.prev_depth / (depth - self.prev_depth) if depth != self.prev_depth else 1.0
                t0 = self.prev_time + frac * (data.time - self.prev_time)
                v = float(data.qvel[self.tm.striker_dof])
                on = self.tip < 0 or self.lo_tip - data.ten_length[self.tip] > 0
                self.current = Blow(float(t0), v, 0.5 * self.m_striker * v * v, on_workpiece=bool(on))
            v_in = self.tm.forces.v_in.get(self.tm.impact)
            if self.current is not None and v_in:
                f = self.k * depth * max(1.0 + self.chi * rate / v_in, 0.0)
                self.current.peak_force_n = max(self.current.peak_force_n, float(f))
        elif self.current is not None:
            self.current.duration_s = float(data.time) - self.current.time_s
            self.blows.append(self.current)
            self.current = None
        self.prev_depth = float(depth)
        self.prev_time = float(data.time)


@dataclass
class RunState:
    """What a run leaves behind besides its blocks: blows, ledger, warnings."""

    blows: list = field(default_factory=list)
    energy_in_j: float = 0.0
    dissipated_j: dict = field(default_factory=dict)
    residual_j: float = 0.0
    stored_change_j: float = 0.0
    retainer_fraction: float = 0.0
    buffer_open_fraction: float = 0.0
    vent_open_fraction: float = 0.0


def run(tm: ToolModel, duration_s: float, output_rate_hz: float, block_s: float = 0.5,
        progress=None, state: RunState | None = None) -> Iterator[Block]:
    """Step the tool and hand-arm and yield blocks of output channels.

    Parameters
    ----------
    tm : ToolModel
    duration_s, output_rate_hz, block_s : float
    progress : callable, optional
        Called with the simulated seconds done after each block.
    state : RunState, optional
        Filled as the run goes (blows, ledger totals).

    Raises
    ------
    HavSimError
        If the simulation diverges or the air cushion collapses.
    """
    m = tm.model
    h = tm.timestep
    decim = int(round(1.0 / (h * output_rate_hz)))
    if decim < 1 or abs(decim * h * output_rate_hz - 1.0) > 1e-9:
        raise HavSimError(f"simulation.output_rate_hz: must divide the step rate {1 / h:g} Hz by a whole number")
    n_out = int(round(duration_s * output_rate_hz))
    per_block = max(1, int(round(block_s * output_rate_hz)))
    state = state if state is not None else RunState()
    data = mujoco.MjData(m)
    for joint, value in initial_positions(m).items():
        data.qpos[m.jnt_qposadr[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, joint)]] = value
    forces = tm.forces
    tracker = _Tracker(tm)
    forces.on_stage0 = tracker
    groups = channel_groups(tm)
    nt = m.ntendon
    k = np.array([t["k"] for t in tm.tendons])
    c = np.array([t["c"] for t in tm.tendons])
    lo = np.array([t["lo"] for t in tm.tendons])
    hi = np.array([t["hi"] for t in tm.tendons])
    by_name = {t["name"]: t for t in tm.tendons}
    elements = {e.tendon: e for e in forces.elements if e.kind != "vent"}
    loss_names = list(forces.loss)
    group_of = [_loss_group(tm, n) for n in loss_names]
    stored0 = None
    retainer = by_name.get("chisel_retainer")
    buffer = by_name.get("nose_buffer")
    n_retainer = n_buffer_open = n_total = n_vent = 0
    gas_name = next(e.tendon for e in forces.elements if e.kind == "gas")
    contact_names = list(forces.contact_force)
    mujoco.set_mjcb_passive(forces)
    try:
        for start in range(0, n_out, per_block):
            stop = min(n_out, start + per_block)
            n = stop - start
            Q = np.empty((n, m.nq))
            V = np.empty((n, m.nv))
            A = np.empty((n, m.nv))
            TL = np.empty((n, nt))
            TV = np.empty((n, nt))
            T = np.empty(n)
            W = np.empty(n)
            D = np.empty((n, len(loss_names)))
            G = np.empty((n, 2))  # the cushion's air charge (m) and whether its vent is open
            F = np.empty((n, len(contact_names)))  # contact forces (N)
            for i in range(n):
                forces.integrating = False
                mujoco.mj_forward(m, data)
                Q[i], V[i], A[i] = data.qpos, data.qvel, data.qacc
                TL[i], TV[i] = data.ten_length, data.ten_velocity
                T[i] = data.time
                W[i] = forces.work_motor
                D[i] = [forces.loss[name] for name in loss_names]
                G[i] = forces.charge[gas_name], forces.vent_open[gas_name]
                F[i] = [forces.contact_force[c_] for c_ in contact_names]
                forces.integrating = True
                forces.stage = 0
                mujoco.mj_step(m, data, nstep=decim)
            forces.integrating = False
            if not np.all(np.isfinite(data.qpos)) or data.warning[_BADQACC].number > 0:
                raise HavSimError(f"simulation diverged near t = {data.time:.6g} s (non-finite state or bad qacc); "
                                  "reduce simulation.timestep_s")
            if forces.collapsed_at is not None:
                raise HavSimError(f"the air cushion collapsed (volume below {tool.MIN_VOLUME_RATIO:g} of its "
                                  f"length at p0) at t = {forces.collapsed_at:.6g} s; the tool parameters are "
                                  "outside the model's validity")
            block = _channels(tm, groups, Q, V, A, TL, TV, T, W, D, G, dict(zip(contact_names, F.T)), k, c, lo, hi,
                              elements, group_of, stored0)
            energy = block["/hav/energy"]
            stored = energy[:, 2]
            if stored0 is None:
                stored0 = float(stored[0])
            if np.abs(energy[:, 2]).max() > 100.0 * (abs(energy[:, 3]).max() + abs(stored0) + 1.0):
                raise HavSimError(f"simulation diverged near t = {data.time:.6g} s (stored energy grew beyond "
                                  "the motor work); reduce simulation.timestep_s")
            if retainer is not None:
                n_retainer += int(np.sum(TL[:, retainer["id"]] < retainer["lo"]))
            if buffer is not None:
                n_buffer_open += int(np.sum(TL[:, buffer["id"]] >= buffer["lo"]))
            n_total += n
            n_vent += int(G[:, 1].sum())
            state.vent_open_fraction = n_vent / n_total
            state.blows = list(tracker.blows)
            state.energy_in_j = float(energy[-1, 3])
            state.residual_j = float(energy[-1, 4])
            state.stored_change_j = float(stored[-1] - stored0)
            state.dissipated_j = {g: float(v) for g, v in zip(("impact", "absorber", "hand_arm", "tool"),
                                                               energy[-1, 5:9])}
            state.retainer_fraction = n_retainer / n_total
            state.buffer_open_fraction = n_buffer_open / n_total
            yield Block(start / output_rate_hz, block, Q)
            if progress is not None:
                progress(stop / output_rate_hz)
    finally:
        mujoco.set_mjcb_passive(None)
        forces.on_stage0 = None


def _channels(tm, groups, Q, V, A, TL, TV, T, W, D, G, contact_force, k, c, lo, hi, elements, group_of,
              stored0) -> dict[str, np.ndarray]:
    """Output channels of one block; ``stored0`` is the run's first stored energy (None: this block's)."""
    m = tm.model
    ann = tm.assembly.annotations
    grip, gq = tm.grip_dof, tm.grip_qpos
    out = {"/hav/drive": np.column_stack([Q[:, gq], V[:, grip], A[:, grip], V[:, grip]])}
    cols = [A[:, grip]]
    for name, (site, axis) in ann.outputs.items():
        if name == "handle_z":
            continue
        cols.append(A @ tm.site_jac[site].T @ ann.axes[axis])  # J qacc: slides along fixed axes
    out["/hav/acceleration"] = np.column_stack(cols)

    # Spring force of each tendon along its length (dead band for one-sided contacts).
    spring = -k * (np.minimum(TL - lo, 0.0) + np.maximum(TL - hi, 0.0))
    by_id = {t["name"]: t["id"] for t in tm.tendons}
    cols = []
    for cname, (site, tendons) in ann.contacts.items():
        body = m.site_bodyid[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, site)]
        f = m.body_mass[body] * A[:, grip]
        for t in tendons:
            tension = -(spring[:, by_id[t]] - c[by_id[t]] * TV[:, by_id[t]])
            f = f + tm.grip_coef[t] * tension
        cols.append(f)
    cols.append(np.sum(cols, axis=0))
    out["/hav/force"] = np.column_stack(cols)

    def contact(name):
        return contact_force.get(name, np.zeros(len(T)))

    gas = next(e for e in elements.values() if e.kind == "gas")
    area, length0, p0, n, _ = gas.params
    vented = G[:, 1] > 0
    pressure = np.where(vented, p0, p0 + tool.gas_force(TL[:, gas.tid], area, length0, p0, n, G[:, 0]) / area)
    crank = next(e for e in elements.values() if e.kind == "crank")
    r, l, kd, cd = crank.params
    s, ds = tool.crank_offset(tm.forces.omega * T, r, l)
    ds = ds * tm.forces.omega
    f_drive = kd * (s - TL[:, crank.tid]) + cd * (ds - TV[:, crank.tid])
    out["/hav/tool"] = np.column_stack([TL[:, crank.tid], V[:, tm.striker_dof], pressure, contact(tm.impact),
                                        contact(tm.tip), contact("nose_buffer"), f_drive, f_drive * ds])

    out["/hav/damper"] = np.column_stack([TV[:, by_id[t]] for t in tm.hand_tendons if c[by_id[t]] > 0])

    kinetic = 0.5 * np.einsum("ij,jk,ik->i", V, tm.mass, V)
    stretch = np.minimum(TL - lo, 0.0) + np.maximum(TL - hi, 0.0)
    springs = 0.5 * (k * stretch * stretch).sum(axis=1)
    stored = kinetic + springs + np.where(vented, 0.0, tool.gas_energy(TL[:, gas.tid], *gas.params[:4], G[:, 0])) \
        + 0.5 * kd * (s - TL[:, crank.tid]) ** 2
    # Dissipation power from the logged velocities (display); the cumulative columns are
    # the RK4-integrated losses.
    diss_w = (c * TV * TV).sum(axis=1) + cd * (ds - TV[:, crank.tid]) ** 2
    for name, f in contact_force.items():
        i = by_id[name]
        _, kk, _, low = elements[name].params
        diss_w -= (f - kk * np.maximum(low - TL[:, i], 0.0)) * TV[:, i]  # the hysteretic part's power
    groups_cum = {g: D[:, [j for j, gg in enumerate(group_of) if gg == g]].sum(axis=1)
                  for g in ("impact", "absorber", "hand_arm", "tool")}
    dissipated = sum(groups_cum.values())
    residual = W - dissipated - (stored - (stored[0] if stored0 is None else stored0))
    out["/hav/energy"] = np.column_stack([f_drive * ds, diss_w, stored, W, residual,
                                          groups_cum["impact"], groups_cum["absorber"],
                                          groups_cum["hand_arm"], groups_cum["tool"]])
    for topic, chans in groups.items():
        if out[topic].shape[1] != len(chans):
            raise AssertionError(f"{topic}: {out[topic].shape[1]} columns for {len(chans)} channels")
    return out
