#!/usr/bin/env python3
"""Benchmark: ``hav-sim analyze`` vs a bare numpy/scipy baseline on the same log.

Usage: ``.venv/bin/python tools/bench_analyze.py [--log LOG.mcap] [--duration 60]``

Without ``--log`` it first runs the README default scenario for ``--duration`` seconds
(10 kHz output, ~40 channels). Then, side by side in one run:

1. **analyze** — ``analysis.analyze(log, estimator="welch")``: MCAP read, H1 FRFs with
   coherence (Welch, what the baseline computes; ``auto`` would take the periodic
   estimator for this log, which costs about the same), VPA in both domains (the model
   rebuilt from the log), ISO 5349-1 values.
2. **baseline** — the same channel arrays loaded from ``.npy`` files, and one
   ``scipy.signal.csd`` per FRF pair (same resolution).

Prints both times and the ratio; the target is analyze / baseline <= 3.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import numpy as np
from scipy import signal

from hav_sim import analysis, scenario
from hav_sim.io import mcap_log
from hav_sim.runner import pipeline

ROOT = Path(__file__).resolve().parent.parent


def measure(log_path: Path, tmp: Path, repeat: int = 3) -> dict:
    """Time ``analysis.analyze`` and the numpy/scipy baseline on one log, side by side.

    Returns
    -------
    dict
        ``analyze_s`` and ``baseline_s`` (the minimum of ``repeat`` runs each), their
        ``ratio``, and the log's ``channels``, ``samples``, ``sample_rate_hz``, ``frf_pairs``, ``mb``.
    """
    log = mcap_log.read_log(log_path)
    names = sorted(log.channels)
    for n in names:
        np.save(tmp / f"{n}.npy", log.channels[n])
    fs = log.sample_rate_hz
    ref = "drive_acc_z"
    pairs = [
        "driving_point_force_z",
        "fingers_force_z",
        "palm_force_z",
        "wrist_acc_z",
        "elbow1_acc_z",
        "elbow2_acc_z",
        "shoulder_acc_z",
    ]
    pairs = [p for p in pairs if p in log.channels]
    t_analyze, t_base = [], []
    for _ in range(repeat):
        t0 = time.perf_counter()
        result = analysis.analyze(log_path, estimator="welch")
        t_analyze.append(time.perf_counter() - t0)
        t0 = time.perf_counter()
        arrays = {n: np.load(tmp / f"{n}.npy") for n in names}
        for p in pairs:
            signal.csd(arrays[ref], arrays[p], fs=fs, nperseg=int(fs / result["resolution_hz"]))
        t_base.append(time.perf_counter() - t0)
        del arrays
    return {
        "analyze_s": min(t_analyze),
        "baseline_s": min(t_base),
        "ratio": min(t_analyze) / min(t_base),
        "channels": len(names),
        "samples": int(log.channels[ref].size),
        "sample_rate_hz": fs,
        "frf_pairs": len(pairs),
        "mb": log_path.stat().st_size / 1e6,
    }


def default_log(path: Path, duration_s: float) -> Path:
    """Run the README default scenario for ``duration_s`` into ``path``."""
    scn = scenario.load(ROOT / "scenarios" / "shaker_bent_arm.toml").with_overrides(duration_s=duration_s)
    pipeline.run_scenario(scn, path)
    return path


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--log", help="an existing run log (default: run the default scenario first)")
    ap.add_argument("--duration", type=float, default=60.0, help="simulated seconds of that run (default 60)")
    ap.add_argument("--repeat", type=int, default=3, help="repetitions; the minimum of each is kept (default 3)")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        log_path = Path(args.log) if args.log else default_log(Path(tmp) / "bench.mcap", args.duration)
        r = measure(log_path, Path(tmp), args.repeat)
    print(f"log: {r['channels']} channels x {r['samples']} samples at {r['sample_rate_hz']:g} Hz, {r['mb']:.1f} MB")
    print(
        f"  analyze   {r['analyze_s']:7.2f} s  (MCAP read, {r['frf_pairs']} H1 FRFs + coherence, VPA both domains, "
        "model, ISO 5349-1)"
    )
    print(f"  baseline  {r['baseline_s']:7.2f} s  (.npy load of all channels, one scipy.signal.csd per FRF pair)")
    print(f"ratio analyze / baseline = {r['ratio']:.2f}  (target <= 3)")


if __name__ == "__main__":
    main()
