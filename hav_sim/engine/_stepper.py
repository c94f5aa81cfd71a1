"""The run loop: the bare simulation stepped in C block by block (:class:`Stepper`), and
:func:`run`, which samples it on the output grid and yields the channels.
"""

from __future__ import annotations

import contextlib
import copy
from collections.abc import Iterator
from dataclasses import dataclass

import mujoco
import numpy as np
from mujoco import rollout

from hav_sim.engine import coupled, native, tool
from hav_sim.engine._channels import Ledger, _motion_channels, _Sampled, _shaker_energy, channel_groups
from hav_sim.engine._drive import hold, motion_on_grid, per_drive
from hav_sim.engine._grid import OutputGrid
from hav_sim.engine._stepped import DrivenModel, _name
from hav_sim.engine._timestep import check_run_size
from hav_sim.engine._toolrun import _ToolRun
from hav_sim.errors import HavSimError
from hav_sim.excitation import Excitation

_BADQACC = int(mujoco.mjtWarning.mjWARN_BADQACC)


@dataclass
class Block:
    """One block of output samples: ``data[topic]`` is (n, nchannels) at t0 + i / rate."""

    t0: float
    data: dict[str, np.ndarray]
    q: np.ndarray  # (n, nv_full) coordinates at the output samples, driven one included


def run(
    dm: DrivenModel,
    exc: Excitation | None,
    duration_s: float,
    grid: OutputGrid | float,
    block_s: float = 0.1,
    progress=None,
    state: coupled.RunState | None = None,
) -> Iterator[Block]:
    """Step the model and yield blocks of output channels.

    Parameters
    ----------
    dm : DrivenModel
        The prepared model, its timestep set (:func:`hav_sim.engine.simulate.choose_timestep`).
    exc : Excitation, a per-axis excitation, or None
        Prescribed motion of the driven coordinate (acceleration in m/s^2), or for
        several driven coordinates an object whose ``axes`` maps each one's axis letter
        to its Excitation (:func:`per_drive`); None for a free-running tool with nothing driven.
    duration_s : float
        Simulated time, s.
    grid : OutputGrid or float
        The output grid, or its rate in Hz; the rate divides the step rate.
    block_s : float, optional
        Simulated time of one block, s.
    progress : callable, optional
        Called with the simulated seconds done after each block.
    state : coupled.RunState, optional
        Filled as a tool run goes (blows, ledger totals).

    Yields
    ------
    Block
        The channels of each block of output samples, in time order.

    Raises
    ------
    HavSimError
        If the output rate does not divide the step rate, the run exceeds the step or
        memory bounds, the simulation diverges (NaN, MuJoCo's bad-qacc warning, energy
        blow-up) or a tool's air cushion collapses.
    """
    grid = OutputGrid.of(grid)
    h = dm.timestep
    decim = grid.steps_per_sample(h)
    check_run_size(dm, exc, duration_s, grid.rate_hz, block_s)
    n_steps = int(round(duration_s / h))
    n_out = n_steps // decim
    per_block = max(1, int(round(block_s * grid.rate_hz)))
    loop = _Loop(dm, exc, n_steps, n_out, decim, grid, state)
    for start in range(0, n_out, per_block):
        stop = min(n_out, start + per_block)
        yield loop.block(start, stop)
        if progress is not None:
            progress(stop * decim * h)


class _Loop:
    """One run's stepper, drive on the output grid, ledger and channels: block after block."""

    def __init__(
        self,
        dm: DrivenModel,
        exc: Excitation | None,
        n_steps: int,
        n_out: int,
        decim: int,
        grid: OutputGrid,
        state: coupled.RunState | None,
    ):
        self.dm, self.decim, self.grid = dm, decim, grid
        self.stepper = Stepper(dm, exc, n_steps)
        drives = per_drive(dm, exc) if exc is not None else None
        self.drive = motion_on_grid(drives, dm.timestep * decim, n_out + 1) if drives is not None else None
        self.ledger = Ledger()
        self.groups = channel_groups(dm)
        self.tool_run = _ToolRun(dm, state) if dm.tool is not None else None

    def block(self, start: int, stop: int) -> Block:
        """Step output samples ``start .. stop - 1`` and compute their channels."""
        dm, decim, stepper = self.dm, self.decim, self.stepper
        before = stepper.state.copy()
        states, sens, knots = stepper.advance(start * decim, stop * decim)
        t_now = stop * decim * dm.timestep
        # Output samples are the states before steps s0, s0 + decim, ...: t_k = k h; the
        # sensors of a step are computed from the state at its start.
        at_out = np.vstack([before[None], states[decim - 1 : -1 : decim]])
        smp = _Sampled(dm, at_out, sens[::decim], self.drive, slice(start, stop), knots[:-1:decim])
        block = _motion_channels(dm, self.groups, smp)
        if self.tool_run is None:
            block["/hav/energy"] = _shaker_energy(dm, smp, self.ledger, self.grid.period_s, t_now)
        else:
            self.tool_run.block(block, smp, before, states, decim, t_now, stepper.collapsed_at)
        for topic, chans in self.groups.items():
            if block[topic].shape[1] != len(chans):
                raise AssertionError(f"{topic}: {block[topic].shape[1]} columns for {len(chans)} channels")
        return Block(start / self.grid.rate_hz, block, smp.q_full)


class Stepper:
    """The bare simulation: a prepared model stepped block by block in C (``mujoco.rollout``).

    Parameters
    ----------
    dm : DrivenModel
        The prepared model, its timestep set.
    exc : Excitation, a per-axis excitation, or None
        The prescribed motion of the driven coordinates (None: nothing driven).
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

        Parameters
        ----------
        s0, s1 : int
            The first step to take and the one after the last (``s0`` continues the
            steps taken before).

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
        m = self.model
        ctrl, knots = self._knots(s0, s1)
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
        self._check(states)
        self.state = states[-1].copy()
        return states, sens[0], knots

    def _knots(self, s0: int, s1: int) -> tuple[np.ndarray, np.ndarray]:
        """The actuators' controls (the force's slope over each step) and the force knots of steps s0 .. s1."""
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
        return ctrl, knots

    def _check(self, states: np.ndarray) -> None:
        """Refuse a block the kernel did not step or that diverged; note a collapsed cushion."""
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
