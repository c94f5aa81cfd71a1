#!/usr/bin/env python3
"""The coupled chipping hammer on each installed MuJoCo, side by side (CI and the docs' table).

Usage: ``.venv/bin/python tools/engine_versions.py [--duration 1.5] [--settle 0.5]
[--tolerance 0.005] PYTHON [PYTHON ...]``

Each ``PYTHON`` is the interpreter of a virtual environment with hav-sim installed (the
locked ``.venv``, a venv with the newest versions the ranges admit, one with the oldest
admitted MuJoCo minor). Each runs the high-speed, 78 N coupled hammer through the whole
pipeline (MCAP log) in its own process and reports its MuJoCo version, the handle's
weighted acceleration a_hw, the number of blows and the mean blow energy.

The table is printed in markdown; the exit status is 1 when a_hw or the blow energy of any
environment differs from the first one's by more than ``--tolerance`` (relative), or when
any run fails. The tool engine's configuration and its ``mjData`` layout must not depend on
the MuJoCo release: this is the check that they do not.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
from pathlib import Path

SCENARIO = Path(__file__).resolve().parent.parent / "scenarios" / "chipping_hammer_coupled_high_speed_78N.toml"

# Runs in the interpreter under test: only what that environment has installed.
_CASE = r"""
import json, sys
from pathlib import Path
import mujoco
import hav_sim as hs
from hav_sim import scenario
from hav_sim.runner import pipeline
path, out, duration, settle = Path(sys.argv[1]), Path(sys.argv[2]), float(sys.argv[3]), float(sys.argv[4])
scn = scenario.load(path).with_overrides(duration_s=duration, settle_s=settle)
s = pipeline.run_scenario(scn, out, force=True)
blows = json.loads(hs.read_log(out).metadata["hav_sim.tool"]["blow_statistics"])
print(json.dumps({"mujoco": mujoco.__version__, "complete": s.complete, "a_hw": s.a_hw, "a_rms": s.a_rms,
                  "blows": blows["blows"], "energy_j": blows["energy_j_mean"], "wall_s": s.wall_s}))
"""


def run_one(python: str, folder: Path, duration: float, settle: float) -> dict:
    """One environment's figures, or ``{"error": ...}`` with the run's last line."""
    out = folder / f"{abs(hash(python))}.mcap"
    cmd = [python, "-c", _CASE, str(SCENARIO), str(out), repr(duration), repr(settle)]
    p = subprocess.run(cmd, capture_output=True, text=True)
    if p.returncode != 0 or not p.stdout.strip():
        tail = (p.stderr.strip() or p.stdout.strip() or "no output").splitlines()[-1]
        return {"python": python, "error": tail}
    return {"python": python, **json.loads(p.stdout.strip().splitlines()[-1])}


def spread(rows: list[dict], key: str) -> float:
    """The largest relative difference of ``key`` from the first row's value."""
    ref = rows[0][key]
    return max(abs(r[key] - ref) / abs(ref) for r in rows)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("pythons", nargs="+", help="interpreters of venvs with hav-sim installed")
    ap.add_argument("--duration", type=float, default=1.5, help="simulated time after the settle, s")
    ap.add_argument("--settle", type=float, default=0.5, help="settle time, s")
    ap.add_argument("--tolerance", type=float, default=0.005, help="relative spread allowed")
    a = ap.parse_args(argv)
    with tempfile.TemporaryDirectory() as folder:
        rows = [run_one(p, Path(folder), a.duration, a.settle) for p in a.pythons]
    print("| environment | MuJoCo | complete | a_hw, m/s² | a_rms, m/s² | blows | blow energy, J | wall, s |")
    print("|---|---|---|---|---|---|---|---|")
    for r in rows:
        if "error" in r:
            print(f"| `{r['python']}` | – | error: {r['error']} | | | | | |")
            continue
        print(
            f"| `{r['python']}` | {r['mujoco']} | {r['complete']} | {r['a_hw']:.4f} | {r['a_rms']:.3f} "
            f"| {r['blows']} | {r['energy_j']:.4f} | {r['wall_s']:.1f} |"
        )
    if any("error" in r or not r["complete"] for r in rows):
        print("engine_versions: a run failed", file=sys.stderr)
        return 1
    s_hw, s_e = spread(rows, "a_hw"), spread(rows, "energy_j")
    print(f"\nlargest spread from the first: a_hw {100 * s_hw:.3f} %, blow energy {100 * s_e:.3f} %")
    if max(s_hw, s_e) > a.tolerance:
        print(f"engine_versions: spread beyond {100 * a.tolerance:g} %", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
