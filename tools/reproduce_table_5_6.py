#!/usr/bin/env python3
"""Chipping-hammer VPA of the bent-arm model, side by side with Adewusi (2009) Table 5.6.

Usage: ``.venv/bin/python tools/reproduce_table_5_6.py [--duration 8] [--seed 1]``

Each BOSCH 11313 EVS condition (Table 5.1) is a parametric impact trajectory
(:mod:`hav_sim.percussion`) calibrated to its a_rms and a_hw, applied to the handle of
the bent-arm model (Table 4.4, 30 N / 50 N, after sensitivity analysis). The VPA per
substructure over 2.5-1000 Hz is the model's, line by line, for that trajectory (the
time-domain simulation of the same excitation gives the same numbers: ``hav-sim vpa
scenarios/chipping_hammer_high_speed_78N.toml --compare``). The thesis applied measured
handle spectra; a parametric pulse train matches their a_rms and a_hw, not their exact
spectra, so read the comparison for its trends: the wrist's share, speed and push-force effects.
"""

from __future__ import annotations

import argparse

from hav_sim import assembly, percussion, vpa

TABLE_5_6 = {  # mW, Adewusi (2009) Table 5.6
    "low_78N": {
        "fingers": 31.21,
        "palm": 61.58,
        "hand_back": 4.61,
        "wrist": 184.27,
        "elbow": 52.79,
        "shoulder": 7.10,
        "trunk": 0.02,
        "total": 341.56,
    },
    "low_118N": {
        "fingers": 27.02,
        "palm": 40.24,
        "hand_back": 2.95,
        "wrist": 135.03,
        "elbow": 39.33,
        "shoulder": 5.29,
        "trunk": 0.01,
        "total": 249.87,
    },
    "high_78N": {
        "fingers": 79.56,
        "palm": 307.37,
        "hand_back": 20.09,
        "wrist": 853.90,
        "elbow": 177.88,
        "shoulder": 25.65,
        "trunk": 0.04,
        "total": 1464.48,
    },
    "high_118N": {
        "fingers": 88.52,
        "palm": 168.30,
        "hand_back": 11.97,
        "wrist": 390.71,
        "elbow": 81.54,
        "shoulder": 11.78,
        "trunk": 0.04,
        "total": 752.86,
    },
}


def vpa_of_trajectory(asm, exc, band=(2.5, 1000.0)) -> dict[str, float]:
    """Model VPA per substructure (mW) for an excitation's lines inside the band."""
    per_damper = vpa.line_power(asm, exc.frequencies_hz, exc.phasors, *band)
    return {k: 1e3 * v for k, v in vpa.by_substructure(asm, per_damper).items()}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=8.0, help="trajectory period, s (default 8)")
    ap.add_argument("--seed", type=int, default=1)
    args = ap.parse_args()
    asm = assembly.handle_driven("bent_arm")
    results = {}
    for name in TABLE_5_6:
        exc = percussion.chipping_hammer_preset(name, args.duration, args.seed)
        results[name] = (exc, vpa_of_trajectory(asm, exc))
    keys = list(TABLE_5_6["low_78N"])
    print("| substructure | " + " | ".join(f"{n}: thesis / hav-sim (mW)" for n in TABLE_5_6) + " |")
    print("|---|" + "---|" * len(TABLE_5_6))
    for k in keys:
        cells = [f"{TABLE_5_6[n][k]:.2f} / {results[n][1][k]:.2f}" for n in TABLE_5_6]
        print(f"| {k} | " + " | ".join(cells) + " |")
    print(
        "| a_rms / a_hw (m/s^2) | "
        + " | ".join(f"{results[n][0].a_rms:.2f} / {results[n][0].a_hw:.2f}" for n in TABLE_5_6)
        + " |"
    )
    for n, (_, r) in results.items():
        share = max((v, k) for k, v in r.items() if k != "total")
        print(f"{n}: largest share {share[1]} ({100 * share[0] / r['total']:.0f} %), total {r['total']:.1f} mW")


if __name__ == "__main__":
    main()
