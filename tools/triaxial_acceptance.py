"""The tri-axial acceptance figures (docs/explanation/triaxial.md): one multisine run of the test's scenario.

Prints, per axis, the largest DPMI error against the frequency-domain core up to 500 Hz and
1 kHz, a_hw from the raw logged accelerations against the analysis, a_hv, and the total VPA
against the sum of the axes' and the logged dissipation. ``.venv/bin/python tools/triaxial_acceptance.py``
"""

from __future__ import annotations

import tempfile
from pathlib import Path

import numpy as np

from hav_sim import analysis, scenario
from hav_sim.frequency import biodynamics
from hav_sim.io import mcap_log
from hav_sim.runner import pipeline
from hav_sim.spectral import weighting

SCENARIO = Path(__file__).resolve().parent.parent / "scenarios" / "triaxial_multisine.toml"


def main() -> None:
    scn = scenario.load(SCENARIO)
    settle_s = scn.simulation.settle_s
    res_hz = 1.0 / (scn.simulation.duration_s - settle_s)  # one period is logged after the settle
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "run.mcap"
        pipeline.run_scenario(scn, out)
        log, result, prep = mcap_log.read_log(out), analysis.analyze(out), pipeline.build(scn)
    fs = scn.simulation.output_rate_hz
    n = int(round(fs / res_hz))
    a_hw = {}
    for a in "xyz":
        f = prep.excitation.axes[a].frequencies_hz
        spec = {k: np.fft.rfft(log.channels[k][-n:]) for k in (f"drive_acc_{a}", f"driving_point_force_{a}")}
        k = np.rint(f * n / fs).astype(int)
        got = spec[f"driving_point_force_{a}"][k] / (spec[f"drive_acc_{a}"][k] / (2j * np.pi * f))
        want = biodynamics.dpmi(prep.assembly, biodynamics.respond(prep.assembly, f, f"grip_{a}"))
        err = np.abs(got / want - 1)
        phase = np.abs(np.degrees(np.angle(got / want)))
        g = np.fft.rfft(log.channels[f"grip_acc_{a}"][-n:]) * 2 / n
        a_hw[a] = np.sqrt(np.sum(np.abs(weighting.w_h(np.fft.rfftfreq(n, 1 / fs)[1:]) * g[1:]) ** 2) / 2)
        print(
            f"{a}_h ({prep.scenario.model.axes[a].hand_arm}): DPMI error <= 500 Hz {err[f <= 500].max():.2e} "
            f"({phase[f <= 500].max():.2e} deg), <= 1 kHz {err.max():.2e}; a_hw {result['a_hw'][a]:.6f} m/s^2 "
            f"(from the raw accelerations: {a_hw[a]:.6f}); VPA {result['vpa_time_mw'][a]:.4f} mW time, "
            f"{result['vpa_frequency_mw'][a]:.4f} mW frequency"
        )
    independent = np.sqrt(sum(v * v for v in a_hw.values()))
    window = log.time_s["dissipation_w"] >= settle_s - 1e-9
    print(
        f"a_hv {result['a_hv']:.9f} m/s^2, from the raw accelerations {independent:.9f} "
        f"(relative {result['a_hv'] / independent - 1:.1e}); "
        f"total VPA {result['vpa_time_mw']['total']:.6f} mW = sum of the axes "
        f"{sum(result['vpa_time_mw'][a] for a in 'xyz'):.6f} mW; mean logged dissipation "
        f"{1e3 * np.mean(log.channels['dissipation_w'][window]):.6f} mW"
    )


if __name__ == "__main__":
    main()
