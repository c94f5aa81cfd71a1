#!/usr/bin/env python3
"""The coupled chipping hammer under each operating condition, side by side (README table).

Usage: ``.venv/bin/python tools/coupled_hammer_table.py [--duration 4] [--settle 1] [--workers 2]
[--speeds 1300,1500,...] [--hand-push N]``

Runs the four ``chipping_hammer_coupled_*`` scenarios with the bent arm, then the high-speed,
78 N case with the extended arm, the ISO 10068 model and the isolated handle, through the
whole pipeline (MCAP log, ``hav-sim analyze``), and prints one markdown row per case: blow
rate against the crank frequency, blow energy, handle a_rms and a_hw, VPA of the hand-arm
(time and frequency domain), the ledger residual and any operating warning.

``--speeds`` instead runs the 78 N, bent-arm scenario at each of these crank speeds
(blows/min): the tool's operating map over its speed range.

The hand-arm parameter set is the scenarios' own: at the tool's push (``model.push_n``
defaults to ``tool.push_n``). ``--hand-push 50`` takes it at 50 N push instead, the
reference set of Tables 4.4 and 4.7, with which the README's tables were made.
"""

from __future__ import annotations

import argparse
import re
import tempfile
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

SCENARIOS = Path(__file__).resolve().parent.parent / "scenarios"
CASES = [
    ("low", 78, "bent_arm", None),
    ("low", 118, "bent_arm", None),
    ("high", 78, "bent_arm", None),
    ("high", 118, "bent_arm", None),
    ("high", 78, "extended_arm", None),
    ("high", 78, "iso10068", None),
    ("high", 78, "bent_arm", "sds_max_isolated_handle.toml"),
]


def run_case(case, duration: float, settle: float, folder: str, hand_push: float | None = None) -> str:
    from hav_sim import analysis, scenario
    from hav_sim.runner import pipeline

    speed, push, hand, params, *blows_per_min = case
    path = SCENARIOS / f"chipping_hammer_coupled_{speed}_speed_{push}N.toml"
    text = path.read_text().replace('hand_arm = "bent_arm"', f'hand_arm = "{hand}"')
    if hand_push is not None and hand != "iso10068":  # ISO 10068 has one set, at no stated force
        text = text.replace('drive = "tool"', f'drive = "tool"\npush_n = {hand_push!r}')
    if blows_per_min:
        text = re.sub(r"(?m)^blows_per_min = .*$", f"blows_per_min = {blows_per_min[0]}", text)
    if params:
        tool_params = SCENARIOS.parent / "models_mjcf" / "chipping_hammer" / "params" / params
        text = text.replace('model = "chipping_hammer"', f'model = "chipping_hammer"\nparams = "{tool_params}"')
    scn = scenario.parse(text, path).with_overrides(duration_s=duration, settle_s=settle)
    out = Path(folder) / f"{scn.tool.blows_per_min:g}_{push}_{hand}_{params or 'rigid'}.mcap"
    s = pipeline.run_scenario(scn, out, force=True)
    r = analysis.analyze(out)
    nan = float("nan")
    b = {"blow_rate_hz": nan, "energy_j_mean": nan, "impact_velocity_m_s_mean": nan, **r["tool"]["blow_statistics"]}
    handle = "isolated" if params else "rigid"
    warn = "; ".join(r["warnings"]) or "none"
    return (
        f"| {speed} ({scn.tool.blows_per_min:g}/min) | {push} | {hand} | {handle} | "
        f"{b['blow_rate_hz']:.3f} / {b['crank_hz']:.3f} | {b['energy_j_mean']:.2f} | "
        f"{b['impact_velocity_m_s_mean']:.2f} | {s.a_rms:.1f} | {s.a_hw:.2f} | "
        f"{r['vpa_time_mw']['total']:.0f} / {r['vpa_frequency_mw']['total']:.0f} | "
        f"{100 * s.energy_closure:+.3f} % | {warn} |"
    )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=4.0)
    ap.add_argument("--settle", type=float, default=1.0)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--speeds", help="comma-separated crank speeds (blows/min) for the operating map")
    ap.add_argument("--hand-push", type=float, help="hand-arm set at this push (N) instead of the tool's push")
    args = ap.parse_args()
    cases = CASES if not args.speeds else [("low", 78, "bent_arm", None, float(v)) for v in args.speeds.split(",")]
    print(
        "| speed | push (N) | hand-arm | handle | blow rate / crank (Hz) | blow energy (J) | impact velocity (m/s) "
        "| a_rms (m/s²) | a_hw (m/s²) | VPA time / freq. (mW) | ledger residual | warnings |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|---|---|")
    with tempfile.TemporaryDirectory() as folder, ProcessPoolExecutor(args.workers) as pool:
        rows = pool.map(
            run_case,
            cases,
            [args.duration] * len(cases),
            [args.settle] * len(cases),
            [folder] * len(cases),
            [args.hand_push] * len(cases),
        )
        for row in rows:
            print(row, flush=True)


if __name__ == "__main__":
    main()
