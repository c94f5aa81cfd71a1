"""The channels: their names and units by topic, and their values from the sensors.

:func:`channel_groups` names every logged channel; :class:`_Sampled` holds the state,
sensors and drive at one block's output samples, from which the drive, acceleration,
force and damper channels (:func:`_motion_channels`) and the drive's energy ledger
(:func:`_shaker_energy`) are computed.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from hav_sim.engine import coupled
from hav_sim.engine._stepped import DrivenModel
from hav_sim.errors import HavSimError
from hav_sim.io.channels import Channel
from hav_sim.model import annotations


def _output_channel(name: str) -> str:
    """The channel of output ``NAME_AXIS``: ``NAME_acc_AXIS``."""
    base, axis = name.rsplit("_", 1)
    return f"{base}_acc_{axis}"


def channel_groups(dm: DrivenModel) -> dict[str, list[Channel]]:
    """The logged channels, by MCAP topic. Units are SI.

    For a free-running tool the handle's motion takes the shaker's ``/hav/drive`` names,
    so that ``hav-sim analyze`` treats it as the driving-point motion (there an output).

    Parameters
    ----------
    dm : DrivenModel
        The prepared model.

    Returns
    -------
    dict of str to list of Channel
        Topic (``/hav/drive``, ``/hav/acceleration``, ``/hav/force``, ``/hav/damper``,
        ``/hav/energy``, and ``/hav/tool`` for a tool) to its channels, in column order.
    """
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
    groups["/hav/force"] += _force_channels(dm)
    groups["/hav/damper"] = []
    groups["/hav/energy"] = _energy_channels(dm.tool is not None)
    for t in logged_dampers(dm):
        groups["/hav/damper"].append(Channel(f"{t['name']}_rel_vel", t["rate_unit"], f"stretch rate of {t['name']}"))
        groups["/hav/damper"].append(Channel(f"{t['name']}_power", "W", f"power dissipated by {t['name']}"))
    if dm.tool is not None:
        groups["/hav/tool"] = [Channel(*c) for c in coupled.TOOL_CHANNELS]
    return groups


def _force_channels(dm: DrivenModel) -> list[Channel]:
    """Each driving point's force per axis it loads, the totals per axis, then each link's force."""
    ann = dm.assembly.annotations
    out, loaded = [], []
    for c in ann.contacts:
        for a, _ in dm.contact_axes[c]:
            out.append(Channel(f"{c}_force_{a}", "N", f"force of the handle on the {c} along {a}_h"))
            loaded += [a] if a not in loaded else []
    out += [
        Channel(f"driving_point_force_{a}", "N", f"total force of the handle on the hand along {a}_h") for a in loaded
    ]
    return out + [Channel(f"{n}_force_z", "N", f"force passed through link {t}") for n, t in ann.forces.items()]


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
    """The declared outputs that have a channel of their own."""
    # A tool's handle accelerometer sits on the grip: its channel would repeat grip_acc_z.
    return {n: v for n, v in dm.outputs.items() if not (dm.tool is not None and n == "handle_z")}


def logged_dampers(dm: DrivenModel) -> list[dict]:
    """Tendons whose damper power is logged: all of them, or a tool's hand-arm ones.

    Parameters
    ----------
    dm : DrivenModel
        The prepared model.

    Returns
    -------
    list of dict
        The tendons (as in ``dm.tendons``) with a damper whose power is logged.
    """
    hand = set(dm.tool.hand_tendons) if dm.tool is not None else None
    return [t for t in dm.tendons if t["c"] > 0 and (hand is None or t["name"] in hand)]


@dataclass
class Ledger:
    """Running energy balance of the free system (J)."""

    energy_in: float = 0.0
    dissipated: float = 0.0
    stored0: float | None = None
    last: tuple | None = None
    peak_input: float = 0.0
    peak_kinetic: float = 0.0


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
