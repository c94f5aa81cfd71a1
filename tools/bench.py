#!/usr/bin/env python3
"""Benchmark: the whole virtual-shaker pipeline vs the bare simulation vs scipy ZOH.

Usage: ``.venv/bin/python tools/bench.py [--duration 60] [--repeat 1]``

Measured side by side in one run (these machines are too noisy for absolute times):

1. **pipeline** — ``pipeline.run_scenario``: a fixture-driven bent-arm run at the
   default accuracy (RK4, 1e-5 s, 10 kHz output), with sensors, derived channels and
   MCAP logging.
2. **bare** — the same stepped model, forcing, timestep and duration through
   ``mujoco.rollout`` in the same blocks, with sensors, channels and logging off.
3. **zoh** — an exact zero-order-hold state-space simulation (``scipy.signal.dlsim``)
   of the same linearized model at the output rate.

Prints the times and the ratios; the target is pipeline / bare <= 1.3.
"""

from __future__ import annotations

import argparse
import platform
import tempfile
import time
from pathlib import Path

import mujoco
import numpy as np
from mujoco import rollout
from scipy import signal

from hav_sim import pipeline, scenario

SCENARIO = """
name = "bench_fixture_bent_arm"
[model]
hand_arm = "bent_arm"
drive = "fixture"
[excitation]
type = "random"
band_hz = [2.5, 2500.0]
a_hw = 5.25
[simulation]
duration_s = {duration}
seed = 1
"""


def bare(prep: pipeline.Prepared) -> float:
    dm, sim, lc = prep.driven, prep.scenario.simulation, prep.scenario.log
    t0 = time.perf_counter()
    h = dm.timestep
    n_steps = int(round(sim.duration_s / h))
    per_block = int(round(lc.block_s / h))
    z, v, a = prep.excitation.motion_on_grid(h, n_steps, offset=h / 2)
    data = mujoco.MjData(dm.model)
    state = np.zeros(mujoco.mj_stateSize(dm.model, mujoco.mjtState.mjSTATE_FULLPHYSICS))
    spec = int(mujoco.mjtState.mjSTATE_QFRC_APPLIED)
    for s0 in range(0, n_steps, per_block):
        s1 = min(n_steps, s0 + per_block)
        states, _ = rollout.rollout(dm.model, data, state[None], dm.forcing(z[s0:s1], v[s0:s1], a[s0:s1])[None],
                                    control_spec=spec, nstep=s1 - s0)
        state = states[0, -1].copy()
    return time.perf_counter() - t0


def zoh(prep: pipeline.Prepared) -> float:
    dm, sim = prep.driven, prep.scenario.simulation
    t0 = time.perf_counter()
    free = dm.lin.free
    ix = np.ix_(free, free)
    M, C, K = dm.lin.M[ix], dm.lin.C[ix], dm.lin.K[ix]
    n = M.shape[0]
    Minv = np.linalg.inv(M)
    A = np.block([[np.zeros((n, n)), np.eye(n)], [-Minv @ K, -Minv @ C]])
    B = np.vstack([np.zeros((n, 3)), -Minv @ np.column_stack([dm.coupling_z, dm.coupling_v, dm.coupling_a])])
    dt = 1.0 / sim.output_rate_hz
    Ad, Bd, *_ = signal.cont2discrete((A, B, np.eye(2 * n), np.zeros((2 * n, 3))), dt, method="zoh")
    n_out = int(round(sim.duration_s / dt))
    u = np.column_stack(prep.excitation.motion_on_grid(dt, n_out))
    signal.dlsim((Ad, Bd, np.eye(2 * n), np.zeros((2 * n, 3)), dt), u)
    return time.perf_counter() - t0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=60.0, help="simulated seconds (default 60)")
    ap.add_argument("--repeat", type=int, default=1, help="repetitions; the minimum time is kept")
    args = ap.parse_args()
    scn = scenario.parse(SCENARIO.format(duration=args.duration))
    prep = pipeline.build(scn)
    times = {"pipeline": [], "bare": [], "zoh": []}
    with tempfile.TemporaryDirectory() as tmp:
        for _ in range(args.repeat):
            t0 = time.perf_counter()
            pipeline.run_scenario(scn, Path(tmp) / "bench.mcap", force=True)
            times["pipeline"].append(time.perf_counter() - t0)
            times["bare"].append(bare(prep))
            times["zoh"].append(zoh(prep))
        size = (Path(tmp) / "bench.mcap").stat().st_size
    best = {k: min(v) for k, v in times.items()}
    print(f"machine: {platform.machine()}, {platform.processor() or 'cpu'}, "
          f"python {platform.python_version()}, mujoco {mujoco.__version__}")
    print(f"case: fixture-driven bent arm, {args.duration:g} s simulated, RK4 1e-5 s, 10 kHz output, "
          f"MCAP {size / 1e6:.1f} MB")
    for k, v in best.items():
        print(f"  {k:9s} {v:8.2f} s wall  ({v / args.duration:.3f} s per simulated s)")
    print(f"ratio pipeline / bare = {best['pipeline'] / best['bare']:.3f}  (target <= 1.3)")
    print(f"ratio bare / zoh      = {best['bare'] / best['zoh']:.3f}")
    print(f"ratio pipeline / zoh  = {best['pipeline'] / best['zoh']:.3f}")


if __name__ == "__main__":
    main()
