"""What a free-running tool's run logs besides its blocks: one event per blow, statistics, invariants, warnings."""

from __future__ import annotations

import json

import numpy as np

from hav_sim.engine import coupled
from hav_sim.io.mcap_log import LogWriter
from hav_sim.runner import _tool_invariants
from hav_sim.spectral import metrics

#: JSON schema of the per-blow messages on ``/hav/blows`` (Foxglove-readable).
BLOW_SCHEMA = {
    "title": "hav_sim.Blow",
    "type": "object",
    "properties": {
        "time_s": {"type": "number", "description": "contact onset, s"},
        "impact_velocity_m_s": {"type": "number", "description": "striker velocity at impact, m/s"},
        "energy_j": {"type": "number", "description": "blow energy (striker kinetic energy at impact), J"},
        "peak_force_n": {"type": "number", "description": "peak striker-chisel contact force, N"},
        "duration_s": {"type": "number", "description": "contact duration, s"},
        "contact_step_energy_j": {
            "type": "number",
            "description": "striker kinetic energy at the first step inside the contact, J",
        },
        "interval_s": {"type": "number", "description": "time since the previous blow, s"},
        "rebound_velocity_m_s": {
            "type": "number",
            "description": "minus the striker velocity when the contact opens (> 0: flying back), m/s",
        },
    },
}


class _ToolLog:
    """What a tool run logs besides its blocks: one event per blow, statistics, warnings."""

    def __init__(self, writer: LogWriter, ts: coupled.ToolSetup, settle_s: float, rate_hz: float):
        """Start a tool run's log beside ``writer``: tool ``ts``, statistics after ``settle_s`` on the output rate."""
        self.writer, self.ts, self.settle_s, self.rate_hz = writer, ts, settle_s, rate_hz
        self.state = coupled.RunState()
        self.handle: list[np.ndarray] = []
        self.written = 0

    def block(self, block) -> None:
        """Keep a block's handle acceleration and write the blows it completed."""
        self.handle.append(block.data["/hav/drive"][:, 2])
        blows = self.state.blows
        for i, b in enumerate(blows[self.written :], start=self.written):
            interval = b.time_s - blows[i - 1].time_s if i > 0 else 0.0
            self.writer.write_event("/hav/blows", BLOW_SCHEMA, b.time_s, {**b.__dict__, "interval_s": interval})
        self.written = len(blows)

    def finish(self) -> list[str]:
        """Write the blow statistics, warnings and ledger; the lines for the command line."""
        ts, state = self.ts, self.state
        stats = blow_statistics(state.blows, self.settle_s, ts.crank_hz)
        warnings = _tool_warnings(stats, state, ts)
        # The invariants' warnings stay with them (and on the command line), not in the run's
        # warnings that the analysis and the tool fit carry on.
        inv = _tool_invariants.invariants(state, ts, self.settle_s)
        self.writer.add_metadata(
            "hav_sim.tool",
            {
                "blow_statistics": json.dumps(stats),
                "warnings": json.dumps(warnings),
                "energy_ledger_j": json.dumps(
                    {
                        "motor_work": state.energy_in_j,
                        "stored_change": state.stored_change_j,
                        "dissipated": state.dissipated_j,
                        "residual": state.residual_j,
                    }
                ),
                "vent_open_fraction": repr(state.vent_open_fraction),
                "retainer_fraction": repr(state.retainer_fraction),
                "buffer_open_fraction": repr(state.buffer_open_fraction),
                "invariants": json.dumps(inv),
            },
        )
        lines = [
            f"blows: {stats['blows']} after the settle time, "
            f"{stats.get('blow_rate_hz', 0):.3f} Hz at a crank frequency of {ts.crank_hz:.3f} Hz; "
            f"blow energy {stats.get('energy_j_mean', 0):.2f} J, impact velocity "
            f"{stats.get('impact_velocity_m_s_mean', 0):.2f} m/s, "
            f"peak force {stats.get('peak_force_n_mean', 0) / 1e3:.1f} kN"
        ]
        return lines + [f"warning: {w}" for w in warnings] + _tool_invariants.summary_lines(inv)

    def handle_vibration(self) -> tuple[float, float]:
        """a_rms and a_hw (m/s^2) of the handle after the settle time."""
        from hav_sim.spectral import weighting

        rate = self.rate_hz
        acc = np.concatenate(self.handle)[int(round(self.settle_s * rate)) :]
        return weighting.a_hw_of_lines(*metrics.line_spectrum(acc, rate))


def blow_statistics(blows: list, t_from: float, crank_hz: float) -> dict:
    """Blow rate, energy, impact velocity and peak force over the blows after ``t_from``.

    Parameters
    ----------
    blows : list of coupled.Blow
        The blows of a run.
    t_from : float
        Count blows from this time on, s (the settle time).
    crank_hz : float
        Crank frequency, Hz.

    Returns
    -------
    dict
        ``blows`` and ``crank_hz``; with two blows or more also the rate, means and spreads.
    """
    sel = [b for b in blows if b.time_s >= t_from]
    if len(sel) < 2:
        return {"blows": len(sel), "crank_hz": crank_hz}
    times = np.array([b.time_s for b in sel])
    energy = np.array([b.energy_j for b in sel])
    first_step = np.array([b.contact_step_energy_j for b in sel])
    vel = np.array([b.impact_velocity_m_s for b in sel])
    peak = np.array([b.peak_force_n for b in sel])
    rate = (len(sel) - 1) / (times[-1] - times[0])
    return {
        "blows": len(sel),
        "crank_hz": crank_hz,
        "blow_rate_hz": float(rate),
        "blows_per_revolution": float(rate / crank_hz),
        "energy_j_mean": float(energy.mean()),
        "energy_j_std": float(energy.std()),
        "contact_step_energy_j_mean": float(first_step.mean()),
        "impact_velocity_m_s_mean": float(vel.mean()),
        "peak_force_n_mean": float(peak.mean()),
        "interval_s_cv": float(np.std(np.diff(times)) / np.mean(np.diff(times))),
        "on_workpiece_fraction": float(np.mean([b.on_workpiece for b in sel])),
    }


def _tool_warnings(stats: dict, state, ts) -> list[str]:
    """Operating problems worth a line in the log and on the command line."""
    out = []
    if state.vent_open_fraction > 0.05:
        out.append(
            f"the idle port was open {100 * state.vent_open_fraction:.0f} % of the time: the push force "
            f"{ts.push_n:g} N is too small to keep the tool on the workpiece (it lifts off and idles)"
        )
    if state.retainer_fraction > 0.0:
        out.append(
            f"the chisel hung on its retainer {100 * state.retainer_fraction:.1f} % of the time: "
            f"the tool jumps off the workpiece at {ts.push_n:g} N push"
        )
    bpr = stats.get("blows_per_revolution")
    if bpr is None or abs(bpr - 1.0) > 0.01:
        out.append(
            f"irregular operation: {stats['blows']} blows, "
            f"{bpr if bpr is not None else 0:.3g} blows per crank revolution (a working hammer strikes once)"
        )
    return out
