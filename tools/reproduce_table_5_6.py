#!/usr/bin/env python3
"""Chipping-hammer VPA of the bent-arm model, side by side with Adewusi (2009) Table 5.6.

Usage: ``.venv/bin/python tools/reproduce_table_5_6.py [--duration 8] [--seed 1] [--figures DIR] [--force]``

Each BOSCH 11313 EVS condition (Tables 5.1, 5.6) is applied to the handle of the bent-arm
model (Table 4.4, 30 N / 50 N, after sensitivity analysis) in two forms:

- the preset (``preset = "low_78N"`` ...): a blow train carrying the spectrum identified
  from the condition's a_rms, a_hw and Table 5.6 VPA (``hav-sim tool-spectrum``,
  ``models_mjcf/chipping_hammer/spectra``);
- the parametric pulse train (``spectrum = "pulse"``), calibrated to a_rms and a_hw only.

The VPA per substructure over 2.5-1000 Hz is the model's, line by line, for that
trajectory (the time-domain simulation of the same excitation gives the same numbers:
``hav-sim vpa scenarios/chipping_hammer_high_speed_78N.toml --compare``). With
``--figures DIR`` it also writes ``chipping_hammer_spectra.png`` (the identified spectra,
narrowband and one-third-octave) and ``chipping_hammer_vpa.png`` (VPA per substructure
against Table 5.6).
"""

from __future__ import annotations

import argparse
from pathlib import Path

from hav_sim.analysis import spectrum_plots
from hav_sim.excitation import percussion
from hav_sim.fit import spectrum_id
from hav_sim.frequency import vpa
from hav_sim.model import assembly

#: mW, Adewusi (2009) Table 5.6, by preset name (the one copy lives in hav_sim.fit.spectrum_id).
TABLE_5_6 = {
    name: {**spectrum_id.TARGETS[c].vpa_mw, "total": spectrum_id.TABLE_5_6_TOTAL_MW[c]}
    for name, c in percussion.PRESET_CONDITIONS.items()
}


def vpa_of_trajectory(asm, exc, band=(2.5, 1000.0)) -> dict[str, float]:
    """Model VPA per substructure (mW) for an excitation's lines inside the band."""
    per_damper = vpa.line_power(asm, exc.frequencies_hz, exc.phasors, *band)
    return {k: 1e3 * v for k, v in vpa.by_substructure(asm, per_damper).items()}


def _table(results: dict) -> list[str]:
    keys = list(TABLE_5_6["low_78N"])
    rows = [
        "| substructure | " + " | ".join(f"{n}: thesis / identified / pulse" for n in TABLE_5_6) + " |",
        "|---|" + "---|" * len(TABLE_5_6),
    ]
    for k in keys:
        cells = []
        for n in TABLE_5_6:
            got, pulse = results[n]["identified"][1][k], results[n]["pulse"][1][k]
            cells.append(
                f"{TABLE_5_6[n][k]:.2f} / {got:.2f} ({100 * (got / TABLE_5_6[n][k] - 1):+.0f} %) / {pulse:.2f}"
            )
        rows.append(f"| {k} | " + " | ".join(cells) + " |")
    levels = [
        f"{r['identified'][0].a_rms:.2f} / {r['identified'][0].a_hw:.2f}; {r['pulse'][0].a_rms:.2f} / "
        f"{r['pulse'][0].a_hw:.2f}"
        for r in results.values()
    ]
    rows.append("| a_rms / a_hw (m/s^2): identified; pulse | " + " | ".join(levels) + " |")
    return rows


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=8.0, help="trajectory period, s (default 8)")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--figures", metavar="DIR", help="write the two figures into DIR")
    ap.add_argument("--force", action="store_true", help="overwrite existing figures")
    args = ap.parse_args()
    asm = assembly.handle_driven("bent_arm")
    results = {}
    for name in TABLE_5_6:
        results[name] = {}
        for spectrum in percussion.SPECTRA:
            exc = percussion.chipping_hammer_preset(name, args.duration, args.seed, spectrum=spectrum)
            results[name][spectrum] = (exc, vpa_of_trajectory(asm, exc))
    print("\n".join(_table(results)))
    if args.figures:
        folder = Path(args.figures)
        spectra = [spectrum_id.load_identified(c) for c in spectrum_id.CONDITIONS]
        spectrum_plots.save(spectrum_plots.spectrum_figure(spectra), folder / "chipping_hammer_spectra.png", args.force)
        rows = {
            name: {
                "reference": TABLE_5_6[name],
                "identified spectrum": r["identified"][1],
                "pulse train": r["pulse"][1],
            }
            for name, r in results.items()
        }
        spectrum_plots.save(spectrum_plots.vpa_figure(rows), folder / "chipping_hammer_vpa.png", args.force)
        print(f"figures: {folder / 'chipping_hammer_spectra.png'}, {folder / 'chipping_hammer_vpa.png'}")


if __name__ == "__main__":
    main()
