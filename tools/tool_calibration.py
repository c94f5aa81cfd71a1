#!/usr/bin/env python3
"""The calibrated chipping hammer against Table 5.1: the README table and figures ("Percussion tools: calibration").

Usage: ``nice .venv/bin/python tools/tool_calibration.py {table,push,cycle,spectrum,reach,scan,all} [--settle 1]
[--duration 3] [--workers 2] [--figures models_mjcf/chipping_hammer/figures] [--set ...] [--grid ...]``

- ``table``: the uncalibrated (``sds_max.toml``) and calibrated (``sds_max_calibrated.toml``) sets at the
  four Table 5.1 conditions, bent arm in its state at each push: a_rms (2.5-1000 Hz), a_hw, blow energy,
  impact speed, blows per crank turn, with the measured values (markdown).
- ``push``: the calibrated set from 58 to 138 N push at both speeds: a_hw against the push, with the
  mechanism's internal quantities (the nose buffer's mean load, which its damping grows with, and the
  blow energy); ``tool_push_effect.png``.
- ``cycle``: two blow cycles at high speed and 78 N: piston, striker, cushion pressure, impact and buffer
  forces; ``tool_blow_cycle.png``.
- ``spectrum``: the handle spectrum at the four conditions, narrowband and one-third-octave, model
  against the identified spectrum; ``tool_handle_spectra.png``.
- ``reach``: where the a_rms of each condition lies, identified spectrum against the calibrated model: the
  share of a_rms^2 in the bands from 160 Hz (the low speed's 5th blow harmonic and up) and from 250 Hz (the
  800-1000 Hz bands), and the a_rms the identified spectrum would have without them (markdown).
- ``scan``: the estimate (``sds_max.toml``) with the values of ``--set "SYM=VALUE;..."`` replaced, at the two
  78 N conditions, over every combination of ``--grid "SYM=V1|V2|..."`` (repeatable): a_hw, a_rms, blow
  energy and blows per turn at both speeds, the high/low a_hw ratio and how long the nose buffer stands open
  (markdown). It maps where the mechanism can and cannot go (docs/explanation/percussion-calibration.md).
"""

from __future__ import annotations

import argparse
import tempfile
import itertools
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
PARAMS = ROOT / "models_mjcf" / "chipping_hammer" / "params"
SETS = {"uncalibrated": PARAMS / "sds_max.toml", "calibrated": PARAMS / "sds_max_calibrated.toml"}
CONDITIONS = ("low_speed_78N", "low_speed_118N", "high_speed_78N", "high_speed_118N")
PUSHES = (58.0, 78.0, 98.0, 118.0, 138.0)
SPEEDS = {"low speed (1830/min)": 1830.0, "high speed (2600/min)": 2600.0}


def _spec():
    from hav_sim.studies import tool_fit

    return tool_fit.load_spec()


def _run(args):
    """One run, its log kept in ``folder``: (ConditionRun, log path)."""
    from hav_sim.studies import tool_fit

    cond, params_file, settle, duration, folder = args
    log = Path(folder) / f"{cond.name}_{cond.push_n:g}_{Path(params_file).stem}.mcap"
    run = tool_fit.run_condition(cond, params_file, None, "bent_arm", settle, duration, log_path=log)
    return run, log


def _runs(jobs, workers: int):
    with ProcessPoolExecutor(workers) as pool:
        return list(pool.map(_run, jobs))


def table(args) -> str:
    from hav_sim.studies import tool_fit

    spec = _spec()
    with tempfile.TemporaryDirectory() as folder:
        jobs = [(spec.conditions[c], f, args.settle, args.duration, folder) for f in SETS.values() for c in CONDITIONS]
        runs = _runs(jobs, args.workers)
    lines = [
        "| condition | set | a_rms (m/s²) | a_hw (m/s²) | blow energy (J) | impact speed (m/s) | blows per turn |",
        "|---|---|---|---|---|---|---|",
    ]
    for c in CONDITIONS:
        t = tool_fit.target(c)
        lines.append(f"| {c} | measured (Table 5.1) | {t.a_rms:.2f} | {t.a_hw:.2f} | – | – | – |")
        for name, (run, _) in zip(SETS, [r for r in runs if r[0].condition.name == c]):
            s = run.summary()
            lines.append(
                f"| {c} | {name} | {s['a_rms_m_s2']:.2f} ({s['a_rms_m_s2'] / t.a_rms - 1:+.0%}) | "
                f"{s['a_hw_m_s2']:.2f} ({s['a_hw_m_s2'] / t.a_hw - 1:+.0%}) | {s['blow_energy_j']:.2f} | "
                f"{s['impact_velocity_m_s']:.2f} | {s['blows_per_revolution']:.3f} |"
            )
    return "\n".join(lines)


#: Lower edges of the 160 Hz and 250 Hz one-third-octave bands (their exact centres 158.5 and 251 Hz).
EDGES_HZ = (141.0, 224.0)


def reach(args) -> str:
    from hav_sim.studies import tool_fit

    spec = _spec()
    with tempfile.TemporaryDirectory() as folder:
        jobs = [(spec.conditions[c], SETS["calibrated"], args.settle, args.duration, folder) for c in CONDITIONS]
        runs = _runs(jobs, args.workers)
    lines = [
        "| condition | a_rms identified (m/s²) | from 160 Hz: identified | model | from 250 Hz: identified "
        "| model | identified a_rms without 160 Hz and up | without 250 Hz and up |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for c, (run, _) in zip(CONDITIONS, runs):
        t = tool_fit.target(c)
        cells = []
        for cut in EDGES_HZ:
            share = [
                float(np.sum(b[f >= cut] ** 2) / np.sum(b**2))
                for f, b in ((t.centres_hz, t.band_rms), (run.centres_hz, run.band_rms))
            ]
            cells += [f"{share[0]:.0%}", f"{share[1]:.1%}"]
        rest = [np.sqrt(np.sum(t.band_rms[t.centres_hz < cut] ** 2)) for cut in EDGES_HZ]
        lines.append(
            f"| {c} | {t.a_rms:.2f} | "
            + " | ".join(cells)
            + " | "
            + " | ".join(f"{r:.2f} ({r / t.a_rms - 1:+.0%})" for r in rest)
            + " |"
        )
    return "\n".join(lines)


def _scan_run(args):
    from hav_sim.studies import tool_fit

    cond, replaced, settle, duration = args
    return tool_fit.run_condition(cond, SETS["uncalibrated"], replaced, "bent_arm", settle, duration)


def _assignments(text: str, sep: str) -> dict[str, list[str]]:
    """``"A=1 mm;B=2 kg"`` (sep ``;``) or ``"A=1 mm|2 mm"`` (values split on ``|``) as name -> values."""
    out = {}
    for item in filter(None, (t.strip() for t in text.split(sep))):
        name, _, values = item.partition("=")
        if not values:
            raise SystemExit(f"tool_calibration.py: {item!r} is not SYM=VALUE")
        out[name.strip()] = [v.strip() for v in values.split("|")]
    return out


def scan(args) -> str:
    spec = _spec()
    fixed = {k: v[0] for k, v in _assignments(args.set or "", ";").items()}
    grid = {}
    for g in args.grid or []:
        grid.update(_assignments(g, ";"))
    combos = [dict(zip(grid, vals)) for vals in itertools.product(*grid.values())] or [{}]
    names = ("low_speed_78N", "high_speed_78N")
    jobs = [(spec.conditions[c], {**fixed, **combo}, args.settle, args.duration) for combo in combos for c in names]
    with ProcessPoolExecutor(args.workers) as pool:
        runs = list(pool.map(_scan_run, jobs))
    head = " | ".join(grid) or "values"
    lines = [
        f"| {head} | low a_hw | low a_rms | low E (J) | low blows/turn | high a_hw | high a_rms | high E (J) "
        "| high blows/turn | high buffer open | a_hw high/low |",
        "|" + "---|" * (len(grid or [0]) + 10),
    ]
    for i, combo in enumerate(combos):
        lo, hi = runs[2 * i], runs[2 * i + 1]
        cells = " | ".join(combo.values()) or "the estimate"
        if lo.failed or hi.failed:
            lines.append(f"| {cells} | failed: {(lo.failed or hi.failed)[:60]} |")
            continue
        row = []
        for r in (lo, hi):
            s = r.summary()
            row += [f"{s['a_hw_m_s2']:.2f}", f"{s['a_rms_m_s2']:.1f}", f"{s['blow_energy_j']:.1f}"]
            row += [f"{s['blows_per_revolution']:.2f}"]
        row.insert(8, f"{hi.buffer_open_fraction:.0%}")
        lines.append(f"| {cells} | " + " | ".join(row) + f" | {hi.a_hw / lo.a_hw:.2f} |")
    return "\n".join(lines)


def _buffer_load_n(log_path: Path, settle: float) -> float:
    """The nose buffer's mean load (N): what its contact law's damping grows with (README)."""
    from hav_sim.io import mcap_log

    log = mcap_log.read_log(log_path, channels=lambda n: n == "buffer_force_n")
    return float(np.mean(log.channels["buffer_force_n"][int(settle * log.sample_rate_hz) :]))


def _tool_warnings(run) -> list[str]:
    """The run's operating warnings (not the note that the hand-arm set is extrapolated)."""
    return [w for w in run.warnings if "extrapolated" not in w]


def push(args) -> Path:
    from hav_sim.model import params
    from hav_sim.studies import tool_fit

    k_buffer = params.load(SETS["calibrated"]).values["k_buffer"].value
    with tempfile.TemporaryDirectory() as folder:
        jobs = [
            (tool_fit.Condition(f"{s:g}", s, p), SETS["calibrated"], args.settle, args.duration, folder)
            for s in SPEEDS.values()
            for p in PUSHES
        ]
        runs = _runs(jobs, args.workers)
        load = np.array([_buffer_load_n(log, args.settle) for _, log in runs])
    comp = 1e3 * load / k_buffer  # a linear spring: mean compression = mean force / k
    curves = {}
    for i, (label, s) in enumerate(SPEEDS.items()):
        sel = slice(i * len(PUSHES), (i + 1) * len(PUSHES))
        curves[label] = {
            "a_hw": [r.a_hw for r, _ in runs[sel]],
            "measured": [tool_fit.target(f"{'low' if s < 2000 else 'high'}_speed_{p}N").a_hw for p in (78, 118)],
            "load_n": load[sel],
            "energy_j": [r.stats.get("energy_j_mean", np.nan) for r, _ in runs[sel]],
            "warned": [bool(_tool_warnings(r)) for r, _ in runs[sel]],
        }
    for (r, _), c, f in zip(runs, comp, load):
        e, v = r.stats.get("energy_j_mean", np.nan), r.stats.get("impact_velocity_m_s_mean", np.nan)
        print(
            f"{r.condition.blows_per_min:g}/min {r.condition.push_n:g} N: a_hw {r.a_hw:.2f} m/s², a_rms {r.a_rms:.2f}, "
            f"buffer {f:.1f} N, {c:.2f} mm (open {r.buffer_open_fraction:.1%}), blow {e:.2f} J at {v:.2f} m/s; "
            + ("; ".join(_tool_warnings(r)) or "no warning")
        )
    return _save(push_figure(PUSHES, curves), args, "tool_push_effect.png")


def push_figure(pushes, curves: dict):
    """a_hw against the push (left) and the mechanism's nose-buffer load and blow energy (right).

    ``curves``: speed label -> ``a_hw``, ``measured`` (Table 5.1 at 78 and 118 N), ``load_n``,
    ``energy_j`` and ``warned`` (one per push). The style is :func:`hav_sim.analysis.plots.new_figure`'s.
    """
    from hav_sim.analysis.plots import new_figure

    fig, (ax, ax2) = new_figure(
        1, 2, (10, 4.4), "Calibrated chipping hammer against the push (bent arm in its state at each push)"
    )
    ax3 = ax2.twinx()
    for i, (label, c) in enumerate(curves.items()):
        (line,) = ax.plot(pushes, c["a_hw"], "o-", label=f"model, {label}", zorder=4)
        colour = line.get_color()
        ax.plot([78, 118], c["measured"], "s--", color=colour, mfc="none", label=f"Table 5.1, {label}", zorder=3)
        ax2.plot(pushes, c["load_n"], "o-", color=colour, label=f"buffer load (o), {label}")
        warned = [(p, a) for p, a, w in zip(pushes, c["a_hw"], c["warned"]) if w]
        if warned:
            ax.plot(*zip(*warned), "kx", ms=9, label="operating warning (e.g. the tool lifts off)" if i else None)
        ax3.plot(pushes, c["energy_j"], "^:", color=colour)
    ax.set(xlabel="Push force (N)", ylabel="Handle a_hw (m/s²)")
    ax.set_title("a_hw against push", fontsize=10)
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=7)
    ax2.set(xlabel="Push force (N)", ylabel="Mean load on the nose buffer (N), circles")
    ax2.set_title("Mechanism: the ring's load (its damping grows with it), the blows", fontsize=10)
    ax2.grid(True, alpha=0.3)
    ax3.set_ylabel("Blow energy (J), triangles")
    # on the twin axes, which is drawn last (else its triangles cross the legend), where no curve runs
    ax3.legend(*ax2.get_legend_handles_labels(), fontsize=7, loc="center left")
    return fig


def cycle(args) -> Path:
    from hav_sim.io import mcap_log

    spec = _spec()
    cond = spec.conditions["high_speed_78N"]
    with tempfile.TemporaryDirectory() as folder:
        _, log_path = _run((cond, SETS["calibrated"], args.settle, args.duration, folder))
        log = mcap_log.read_log(log_path)
    fs, f_crank = log.sample_rate_hz, cond.blows_per_min / 60.0
    i0 = int(round((args.settle + 0.5) * fs))
    sel = slice(i0, i0 + int(round(2.0 / f_crank * fs)))
    t = 1e3 * (np.arange(sel.stop - sel.start) / fs)
    ch = {k: log.channels[k][sel] for k in CYCLE_CHANNELS}
    return _save(cycle_figure(t, ch), args, "tool_blow_cycle.png")


#: The channels of the blow-cycle figure.
CYCLE_CHANNELS = (
    "piston_offset_m",
    "striker_vel_m_s",
    "cushion_pressure_pa",
    "tip_force_n",
    "impact_force_n",
    "buffer_force_n",
)


def cycle_figure(t_ms, ch: dict):
    """Two blow cycles: piston, striker, cushion pressure, impact and buffer forces, one panel each.

    ``t_ms``: time (ms); ``ch``: the :data:`CYCLE_CHANNELS` over it, SI units. The time axis is
    shared and labelled once, under the last panel.
    """
    from hav_sim.analysis.plots import new_figure

    fig, axes = new_figure(4, 1, (8, 7), "Two crank turns at 2600/min, 78 N push, calibrated set", sharex=True)
    axes[0].plot(t_ms, 1e3 * ch["piston_offset_m"], label="piston offset from the housing")
    axes[1].plot(t_ms, ch["striker_vel_m_s"], label="striker velocity")
    axes[2].plot(t_ms, 1e-5 * ch["cushion_pressure_pa"], label="cushion pressure, absolute")
    axes[3].plot(t_ms, 1e-3 * ch["tip_force_n"], label="chisel-absorber force")
    axes[3].plot(t_ms, 1e-3 * ch["impact_force_n"], ".-", ms=3, label="striker-chisel force (10 kHz samples)")
    axes[3].plot(t_ms, 1e-3 * 20 * ch["buffer_force_n"], label="nose-buffer force, x20")
    for ax, unit in zip(axes, ("Piston (mm)", "Striker (m/s)", "Cushion (bar)", "Force (kN)")):
        ax.set_ylabel(unit)
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=7, loc="upper right")
    axes[-1].set_xlabel("Time (ms)")
    return fig


def spectrum(args) -> Path:
    from hav_sim.fit import spectrum_id
    from hav_sim.io import mcap_log
    from hav_sim.spectral import metrics
    from hav_sim.studies import tool_fit

    spec = _spec()
    with tempfile.TemporaryDirectory() as folder:
        runs = _runs(
            [(spec.conditions[c], SETS["calibrated"], args.settle, args.duration, folder) for c in CONDITIONS], 2
        )
        accs = []
        for _, log_path in runs:
            log = mcap_log.read_log(log_path, channels=lambda n: n == "drive_acc_z")
            accs.append(log.channels["drive_acc_z"][int(args.settle * log.sample_rate_hz) :])
    panels = {}
    for c, (run, _), acc in zip(CONDITIONS, runs, accs):
        ident = spectrum_id.load_identified(c)
        n = tool_fit.whole_turns(acc.size, log.sample_rate_hz, spec.conditions[c].blows_per_min / 60.0)
        f, X = metrics.line_spectrum(acc[:n], log.sample_rate_hz)
        df = f[1] - f[0]
        bands = ident.third_octave_rms(run.centres_hz)
        panels[c] = {
            "model_psd": (f, np.abs(X) ** 2 / 2 / df),
            "identified_psd": ident.narrowband(df),
            "model_bands": run.band_rms,
            "identified_bands": bands["rms_m_s2"],
            "nominal_hz": bands["nominal_hz"],
        }
    return _save(spectrum_figure(panels), args, "tool_handle_spectra.png")


def spectrum_figure(panels: dict):
    """Per condition, the handle PSD (left) and one-third-octave band rms as bars (right), model
    drawn over the identified spectrum.

    ``panels``: condition -> ``model_psd`` and ``identified_psd`` (each (f, PSD)), ``model_bands``,
    ``identified_bands`` (m/s²) and ``nominal_hz``. Frequency axes are labelled under each column.
    """
    from hav_sim.analysis.plots import new_figure

    fig, flat = new_figure(len(panels), 2, (10, 2.3 * len(panels) + 1), "Handle acceleration: model against identified")
    axes = flat.reshape(len(panels), 2)
    for row, (c, p) in zip(axes, panels.items()):
        row[0].semilogy(*p["identified_psd"], lw=0.7, alpha=0.8, color="C1", label="identified (Tables 5.1, 5.6)")
        row[0].semilogy(*p["model_psd"], lw=0.7, color="C0", zorder=4, label="model (calibrated)")
        row[0].set(xlim=(0, 1000), ylim=(1e-4, None), ylabel="PSD ((m/s²)²/Hz)")
        row[0].set_title(c, fontsize=9)
        x = np.arange(len(p["nominal_hz"]))
        row[1].bar(x - 0.2, p["model_bands"], 0.4, color="C0", label="model (calibrated)")
        row[1].bar(x + 0.2, p["identified_bands"], 0.4, color="C1", label="identified")
        row[1].set_xticks(x[::3], [f"{v:g}" for v in p["nominal_hz"][::3]])
        row[1].set(ylabel="Band rms (m/s²)")
        row[1].set_title(f"{c}: one-third octaves", fontsize=9)
        row[0].set_xlabel("Frequency (Hz)")
        row[1].set_xlabel("Band centre (Hz)")
    axes[0, 0].legend(fontsize=7)
    axes[0, 1].legend(fontsize=7)
    return fig


def _save(fig, args, name: str) -> Path:
    path = Path(args.figures) / name
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    return path


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("what", choices=("table", "push", "cycle", "spectrum", "reach", "scan", "all"))
    ap.add_argument("--set", default="", help='scan: values replaced in the estimate, "SYM=VALUE;..."')
    ap.add_argument("--grid", action="append", help='scan: "SYM=V1|V2|..." (repeatable); every combination')
    ap.add_argument("--settle", type=float, default=1.0)
    ap.add_argument("--duration", type=float, default=3.0)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--figures", default=str(ROOT / "models_mjcf" / "chipping_hammer" / "figures"))
    args = ap.parse_args()
    commands = {"table": table, "push": push, "cycle": cycle, "spectrum": spectrum, "reach": reach, "scan": scan}
    for what in ("table", "push", "cycle", "spectrum") if args.what == "all" else (args.what,):
        print(commands[what](args), flush=True)


if __name__ == "__main__":
    main()
