#!/usr/bin/env python3
"""FRF estimators on the README default scenario: Welch H1 against whole-period DFTs.

Usage: ``.venv/bin/python tools/periodic_frf.py [--duration S]``

Runs ``scenarios/shaker_bent_arm.toml`` as shipped (float64 log) and with float32 samples,
analyses each log with ``hav-sim analyze``'s two FRF estimators (``welch`` and the
``periodic`` one that ``auto`` picks for these logs), and prints the largest relative
complex error of every estimated FRF against the frequency-domain core of the same
compiled model, at the estimate's lines from 2.5 Hz to 1 kHz, and below 10 Hz.
"""

from __future__ import annotations

import argparse
import re
import tempfile
import warnings
from pathlib import Path

import numpy as np

from hav_sim import analysis, scenario
from hav_sim.frequency import biodynamics
from hav_sim.runner import pipeline

ROOT = Path(__file__).resolve().parent.parent
DEFAULT = ROOT / "scenarios" / "shaker_bent_arm.toml"


def _complex(curve: dict) -> np.ndarray:
    return np.asarray(curve["magnitude"]) * np.exp(1j * np.radians(curve["phase_deg"]))


def errors(log: Path, scn: scenario.Scenario, estimator: str) -> dict[str, tuple[float, float, float]]:
    """FRF -> (largest error 2.5 Hz-1 kHz, largest error below 10 Hz, smallest coherence below 10 Hz)."""
    r = analysis.analyze(log, model=False, estimator=estimator)
    frf = r["frf"]
    f = np.asarray(frf["frequency_hz"])
    asm = pipeline.analysis_assembly(scn)
    resp = biodynamics.respond(asm, f)
    model = {"dpmi": biodynamics.dpmi(asm, resp)}
    model.update({f"dpmi_{c}": biodynamics.dpmi(asm, resp, c) for c in asm.annotations.contacts})
    model.update(biodynamics.transmissibility(asm, resp))
    curves = {k: frf[k] for k in model if k in frf} | frf["transmissibility"]
    low = f < 10.0
    out = {}
    for key, want in model.items():
        err = np.abs(_complex(curves[key]) / want - 1.0)
        coh = curves[key].get("coherence")
        out[key] = (float(err.max()), float(err[low].max()), float(np.min(np.asarray(coh)[low])) if coh else np.nan)
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=None, help="override simulation.duration_s")
    args = parser.parse_args()
    warnings.simplefilter("ignore", RuntimeWarning)
    with tempfile.TemporaryDirectory() as tmp:
        table = {}
        for precision in ("float32", "float64"):
            path = Path(tmp) / f"{precision}.toml"
            text = re.sub(r'precision = "float(32|64)"', f'precision = "{precision}"', DEFAULT.read_text())
            path.write_text(text.replace('name = "shaker_bent_arm"', f'name = "shaker_bent_arm_{precision}"'))
            scn = scenario.load(path).with_overrides(duration_s=args.duration)
            log = Path(tmp) / f"{precision}.mcap"
            pipeline.run_scenario(scn, log)
            for est in ("welch", "periodic"):
                table[(precision, est)] = errors(log, scn, est)
    sim = scn.simulation
    print(f"README default scenario, {sim.duration_s:g} s, {sim.settle_s:g} s settle: largest |H_est / H_model - 1|")
    print("(2.5 Hz - 1 kHz; below 10 Hz in brackets, with the smallest Welch coherence there)")
    cols = list(table)
    print("| FRF | " + " | ".join(f"{est} ({prec})" for prec, est in cols) + " |")
    print("|---|" + "---|" * len(cols))
    for key in table[cols[0]]:
        cells = []
        for c in cols:
            worst, low, coh = table[c][key]
            cells.append(f"{worst:.2e} ({low:.2e}" + (f", γ² {coh:.3f})" if np.isfinite(coh) else ")"))
        print(f"| {key} | " + " | ".join(cells) + " |")


if __name__ == "__main__":
    main()
