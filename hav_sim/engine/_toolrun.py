"""A free-running tool's run, block by block: its blows, internal channels and RK4 ledger."""

from __future__ import annotations

import mujoco
import numpy as np

from hav_sim.engine import coupled, tool
from hav_sim.engine._channels import _Sampled
from hav_sim.engine._stepped import DrivenModel, _name
from hav_sim.errors import HavSimError


class _ToolRun:
    """A free-running tool's blows, internal channels and RK4 ledger, block by block."""

    def __init__(self, dm: DrivenModel, state: coupled.RunState | None):
        self.dm, self.ts = dm, dm.tool
        self.state = state if state is not None else coupled.RunState()
        self.tracker = coupled.BlowTracker(self.ts, dm.model, dm.mass)
        self.stored0: float | None = None
        self.counts = {"total": 0, "retainer": 0, "buffer_open": 0, "vent": 0}
        self.names = [t["name"] for t in dm.tendons]
        m = dm.model
        self._joint_names = [_name(m, mujoco.mjtObj.mjOBJ_JOINT, m.dof_jntid[i]) for i in range(m.nv)]
        self._parts: dict[str, np.ndarray] = {}

    def block(
        self, block: dict, smp: _Sampled, before, states, decim: int, t_now: float, collapsed_at: float | None
    ) -> None:
        """Track the blows of a block's steps and add its ``/hav/tool`` and ``/hav/energy`` channels."""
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
        self._check(block["/hav/energy"], t_now, collapsed_at)
        self._tally(tool_smp, vented)

    def _channels(self, s: coupled.Samples) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The tool's channels, its energy ledger and where the idle port is open, at the samples."""
        ts = self.ts
        contact = coupled.contact_forces(ts, s)
        vented = coupled.vent_open(ts, s)
        gas, crank = ts.element("gas"), ts.element("crank")
        area, length0, p0, n, _ = gas.params
        charge = s.act[:, ts.act[f"charge:{gas.tendon}"]]
        pressure = np.where(vented, p0, p0 + tool.gas_force(s.length[:, gas.tid], area, length0, p0, n, charge) / area)
        r, l, kd, cd = crank.params
        sd, ds = tool.crank_offset(ts.omega * s.t, r, l)
        ds = ds * ts.omega
        f_drive = kd * (sd - s.length[:, crank.tid]) + cd * (ds - s.rate[:, crank.tid])
        zeros = np.zeros(len(s.t))
        power_in = f_drive * ds
        tool_cols = np.column_stack(
            [
                s.length[:, crank.tid],
                s.v[:, ts.striker_dof],
                pressure,
                contact.get(ts.impact, zeros),
                contact.get(ts.tip, zeros),
                contact.get("nose_buffer", zeros),
                f_drive,
                power_in,
            ]
        )
        self._parts = self._stored_parts(s, vented, charge, sd)
        energy = self._energy(s, contact, power_in, cd * (ds - s.rate[:, crank.tid]) ** 2)
        return tool_cols, energy, vented

    def _stored_parts(self, s: coupled.Samples, vented: np.ndarray, charge: np.ndarray, sd: np.ndarray) -> dict:
        """The stored energy by where it sits, so that a divergence can name what grew."""
        ts, m = self.ts, self.dm.model
        gas, crank = ts.element("gas"), ts.element("crank")
        area, length0, p0, n, _ = gas.params
        kd = crank.params[2]
        k = np.array([t["k"] for t in self.dm.tendons])
        lo, hi = m.tendon_lengthspring[:, 0], m.tendon_lengthspring[:, 1]
        stretch = np.minimum(s.length - lo, 0.0) + np.maximum(s.length - hi, 0.0)
        parts = {
            f"the kinetic energy of joint {self._joint_names[i]}": 0.5 * s.v[:, i] * (s.v @ self.dm.mass[i])
            for i in range(s.v.shape[1])
        }
        parts |= {f"the spring of tendon {name}": 0.5 * k[i] * stretch[:, i] ** 2 for i, name in enumerate(self.names)}
        parts["the crank's drive spring"] = 0.5 * kd * (sd - s.length[:, crank.tid]) ** 2
        parts[f"the air cushion {gas.tendon}"] = np.where(
            vented, 0.0, tool.gas_energy(s.length[:, gas.tid], area, length0, p0, n, charge)
        )
        return parts

    def _energy(self, s: coupled.Samples, contact: dict, power_in: np.ndarray, crank_loss: np.ndarray) -> np.ndarray:
        """The ledger columns: power in, dissipation, stored energy, work, residual, losses by group."""
        ts, zeros = self.ts, np.zeros(len(s.t))
        c = np.array([t["c"] for t in self.dm.tendons])
        stored = sum(self._parts.values())
        # Dissipation power from the logged velocities (display); the cumulative columns are
        # the RK4-integrated losses.
        diss_w = (c * s.rate * s.rate).sum(axis=1) + crank_loss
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
        return np.column_stack(
            [power_in, diss_w, stored, work, residual] + [losses[g] for g in tuple(coupled.LOSS_DESCRIPTIONS)]
        )

    def _check(self, energy: np.ndarray, t_now: float, collapsed: float | None) -> None:
        """Refuse a diverging ledger or a collapsed cushion; copy the ledger totals to the run state."""
        if np.abs(energy[:, 2]).max() > 100.0 * (abs(energy[:, 3]).max() + abs(self.stored0) + 1.0):
            row = int(np.abs(energy[:, 2]).argmax())
            what, value = max(((n, float(v[row])) for n, v in self._parts.items()), key=lambda p: abs(p[1]))
            raise HavSimError(
                f"simulation diverged near t = {t_now:.6g} s: {what} grew to {value:.3g} J against "
                f"{energy[row, 3]:.3g} J of motor work (the kernel passed its self-test on MuJoCo "
                f"{mujoco.__version__}, so its configuration is not the cause); reduce "
                "simulation.timestep_s or check the tool parameters"
            )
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
        """The fractions of the samples with the chisel on its retainer, the buffer open, the port open."""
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
