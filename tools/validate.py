#!/usr/bin/env python3
"""Print the validation table of the README: hav-sim vs the dissertation's own tables.

Usage: ``.venv/bin/python tools/validate.py``

The thesis numbers below are transcribed from Adewusi (2009) (see
models_mjcf/REFERENCE_VALUES.md for line numbers); hav-sim's numbers are computed from
the compiled MuJoCo models. Deviations are printed, not tuned away (models_mjcf/README.md).
"""

from __future__ import annotations

from hav_sim.frequency import vpa
from hav_sim.model import assembly, linear, modal
from hav_sim.spectral import weighting
from hav_sim.frequency.fixture import handle_document

TABLE_2_6 = {900: (200, 475), 1305: (290, 685), 2000: (445, 1045), 4000: (875, 2100)}
TABLE_3_3 = {
    "2-DOF motion-excited": [(87.32, 0.67), (4.81, 0.77)],
    "3-DOF force-excited": [(102.83, 0.47), (4.14, 0.16)],
}
TABLE_4_5 = [153.92, 69.06, 63.90, 18.39, 10.03, 4.17]
TABLE_4_8 = [117.81, 88.28, 51.28, 35.39, 28.28, 12.86, 2.23]
TABLE_5_4 = {
    "bent_arm": {
        "fingers": 22.06,
        "palm": 43.06,
        "hand_back": 2.55,
        "wrist": 301.83,
        "elbow": 228.57,
        "shoulder": 117.06,
        "trunk": 83.42,
        "total": 798.56,
    },
    "extended_arm": {
        "fingers": 29.61,
        "palm": 140.69,
        "hand_back": 5.78,
        "wrist": 155.66,
        "elbow": 375.32,
        "shoulder": 1093.80,
        "trunk": 13.76,
        "total": 1814.62,
    },
}


def pct(a: float, b: float) -> str:
    return f"{100.0 * (a - b) / b:+.1f} %"


def main() -> None:
    print("| check | thesis | hav-sim | deviation |")
    print("|---|---|---|---|")
    h = handle_document()
    print(f"| k_h, 1305 Hz handle (kN/m) | 52120 | {h['k_h'] / 1e3:.0f} | {pct(h['k_h'], 52120e3)} |")
    print(f"| c_h (N s/m) | 105.09 | {h['c_h']:.2f} | {pct(h['c_h'], 105.09)} |")
    for fn, (fb, fh) in TABLE_2_6.items():
        d = handle_document(float(fn))
        print(f"| Table 2.6 f_L base, f_n = {fn} Hz | {fb} | {d['fl_base_hz']:.1f} | {pct(d['fl_base_hz'], fb)} |")
        print(
            f"| Table 2.6 f_L handle, f_n = {fn} Hz | {fh} | {d['fl_handle_hz']:.1f} | {pct(d['fl_handle_hz'], fh)} |"
        )
    iso = assembly.handle_driven("iso10068")
    for label, driven in (("2-DOF motion-excited", iso.driven), ("3-DOF force-excited", None)):
        ms = sorted(
            (m for m in modal.modes(linear.linearize(iso.model, driven)) if m.damped_hz), key=lambda m: -m.damped_hz
        )
        for m, (fd, z) in zip(ms, TABLE_3_3[label]):
            print(
                f"| Table 3.3 {label}: f_d (Hz) / zeta | {fd} / {z} | {m.damped_hz:.2f} / {m.damping_ratio:.3f} "
                f"| {pct(m.damped_hz, fd)} / {pct(m.damping_ratio, z)} |"
            )
    for model, table, name in (("bent_arm", TABLE_4_5, "Table 4.5"), ("extended_arm", TABLE_4_8, "Table 4.8")):
        asm = assembly.handle_driven(model)
        got = sorted((m.natural_hz for m in modal.modes(linear.linearize(asm.model, asm.driven))), reverse=True)
        for g, t in zip(got, sorted(table, reverse=True)):
            print(f"| {name} natural frequency (Hz) | {t} | {g:.2f} | {pct(g, t)} |")
    G = weighting.flat_psd_for_a_hw(5.25, 2.5, 2500.0)
    for model, table in TABLE_5_4.items():
        asm = assembly.handle_driven(model)
        got = vpa.by_substructure(asm, vpa.absorbed_power(asm, vpa.flat_psd(G, 2.5, 2500.0), 2.5, 1000.0))
        for key, t in table.items():
            print(f"| Table 5.4 {model} VPA {key} (mW) | {t} | {got[key] * 1e3:.2f} | {pct(got[key] * 1e3, t)} |")


if __name__ == "__main__":
    main()
