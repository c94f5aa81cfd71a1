#!/usr/bin/env python3
"""Design study of the coupled chipping hammer: docs/explanation/coupled-hammer.md, "Design study", from one sweep.

Usage: ``nice .venv/bin/python tools/tool_design_table.py [-o logs/sweep_tool_design] [--workers 2] [--force]``

Runs ``scenarios/sweep_tool_design.toml`` (``hav-sim sweep``: rigid and isolated handle, two
absorber dampings, low and high speed at 78 and 118 N push, 2 s runs with 1 s settle; a rerun
into the same folder resumes, and ``--force`` reruns the cases whose parameters changed, e.g.
after a recalibration of the tool file), then prints one markdown row per handle and absorber
with the handle's a_hw (m/s^2) and the hand-arm's time-domain VPA (mW) at each condition.
"""

from __future__ import annotations

import argparse
import csv
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
SWEEP = ROOT / "scenarios" / "sweep_tool_design.toml"
CONDITIONS = [(1830.0, 78.0), (1830.0, 118.0), (2600.0, 78.0), (2600.0, 118.0)]
HANDLES = {"sds_max.toml": "rigid", "sds_max_isolated_handle.toml": "isolated"}


def table(rows: list[dict]) -> str:
    """The markdown table: handle x absorber rows, a_hw / VPA per condition."""
    cell = {
        (r["tool.params"], r["tool.c_absorber"], float(r["tool.blows_per_min"]), float(r["tool.push_n"])): r
        for r in rows
    }
    absorbers = list(dict.fromkeys(r["tool.c_absorber"] for r in rows))
    head = " | ".join(f"{'low' if s < 2000 else 'high'} ({s:g}/min), {p:g} N" for s, p in CONDITIONS)
    lines = [
        f"| handle | absorber damping | {head} |",
        "|---|---|" + "---|" * len(CONDITIONS),
    ]
    for handle, label in HANDLES.items():
        for absorber in absorbers:
            values = []
            for speed, push in CONDITIONS:
                r = cell[handle, absorber, speed, push]
                values.append(f"{float(r['a_hw']):.2f} / {float(r['vpa_time_total_mw']):.0f}")
            lines.append(f"| {label} | {absorber.replace('*', ' ')} | " + " | ".join(values) + " |")
    return "\n".join(lines)


def main() -> None:
    from hav_sim.studies import sweep

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("-o", "--output", default=str(ROOT / "logs" / "sweep_tool_design"))
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--force", action="store_true", help="rerun the cases whose parameters changed")
    args = ap.parse_args()
    results = sweep.run(SWEEP, args.output, workers=args.workers, force=args.force)
    with open(results, newline="") as f:
        print("cells: a_hw (m/s²) / VPA, time domain (mW)\n")
        print(table(list(csv.DictReader(f))))


if __name__ == "__main__":
    main()
