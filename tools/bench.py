#!/usr/bin/env python3
"""Benchmark harness: the speed and accuracy figures of docs/explanation/performance.md.

Usage: ``.venv/bin/python tools/bench.py [--quick] [--json logs/bench.json] [--duration 60]``

Every figure that is a comparison is measured side by side in one run (these machines
are too noisy for absolute times; the ratios are what to compare):

a. **overhead** — ``pipeline.run_scenario`` (stepping, sensors, derived channels, MCAP)
   of a fixture-driven bent-arm run vs the bare simulation: the same stepped model,
   forcing, timestep and duration through ``simulate.Stepper`` with MuJoCo's sensor
   stage off and nothing else. Target pipeline / bare <= 1.3.
b. **exact** — the handle-driven bent-arm pipeline at the default ("auto") timestep vs an
   exact zero-order-hold state-space simulation (``scipy.signal.dlsim``) of the same
   linearized model at the 10 kHz output rate. Target pipeline / ZOH <= 3.0.
c. **accuracy** — per integrator (RK4, Euler, implicitfast) and timestep: the largest
   relative FRF error (DPMI and the four transmissibilities, complex) of a multisine
   run against the frequency-domain core, at 100 Hz and 1 kHz, and the worst up to 500 Hz.
d. **mcap** — ``LogWriter`` write and ``read_log`` read throughput, MB/s of sample data,
   20 channels at 10 kHz.
e. **analyze** — ``analysis.analyze`` of a 60 s, 10 kHz log of the default scenario vs a
   numpy/scipy baseline (``tools/bench_analyze.py``).
f. **sweep** — 8 cases with 1 and 2 workers. Target 2-worker / 1-worker <= 0.6.
g. **fit** — ``identify.fit`` of the bent arm (default start) to a 99-line DPMI-only target
   (10-500 Hz, the Table 4.4 DPMI set's response), one start. Target <= 20 s.
h. **coupled** — the free-running chipping hammer held by the bent arm
   (``chipping_hammer_coupled_high_speed_78N``): ``pipeline.run_scenario`` (stepping, the
   compiled tool forces, sensors, blows, ledger, MCAP) vs the bare stepping of the same
   assembled model at the same timestep with the tool forces, sensors and logging off.
   Target pipeline / bare <= 1.3. Also the start-up (a fresh interpreter from the first
   import to the first step, kernel cache warm) and the timestep study: blow energy,
   a_hw and a_rms at the "auto" step and at half and twice it.

i. **physical** — the same for the physical hammer (``chipping_hammer_physical``: striker and
   chisel as steel rods, at the step its striker rod sets): pipeline vs bare stepping of its
   own model at its own timestep. Target pipeline / bare <= 1.3.

j. **population** — ``hav-sim population bent_arm``: 10,000 variants on 99 lines (10-500 Hz) and
   the 18 ISO bands through the batch kernel (``compute_s``: draw, checks, solves, percentiles)
   vs the single-model path per variant (the variant's parameter file, ``hs.load_model(...).frf``
   on the same frequencies, the frequency core's VPA density; and its leanest form, the set
   compiled in memory and ``biodynamics`` directly). Target compute <= 3 s and >= 100x per variant. Also
   100,000 variants on Dask in chunks of 5,000: the same percentiles as one process.

``--only NAME[,NAME]`` runs only those sections (a..j by their names above).

``--quick`` shortens every case (for the smoke test); its figures are not the README's.
"""

from __future__ import annotations

import argparse
import json
import platform
import sys
import subprocess
import tempfile
import time
from pathlib import Path

import mujoco
import numpy as np
from scipy import signal

sys.path.insert(0, str(Path(__file__).resolve().parent))
import bench_analyze  # noqa: E402  (a sibling tool)

from hav_sim import scenario  # noqa: E402,E501
from hav_sim.engine import simulate
from hav_sim.fit import identify
from hav_sim.frequency import biodynamics
from hav_sim.io import mcap_log
from hav_sim.model import assembly, params, registry
from hav_sim.runner import pipeline
from hav_sim.studies import sweep

ROOT = Path(__file__).resolve().parent.parent

RUN = """
name = "bench_{drive}_bent_arm"
[model]
hand_arm = "bent_arm"
drive = "{drive}"
[excitation]
type = "random"
band_hz = [2.5, 2500.0]
a_hw = 5.25
[simulation]
duration_s = {duration}
seed = 1
"""

MULTISINE = """
[model]
hand_arm = "bent_arm"
[excitation]
type = "multisine"
band_hz = [10.0, 1000.0]
resolution_hz = 10.0
a_rms = 20.0
[simulation]
duration_s = {duration}
settle_s = {settle}
integrator = "{integrator}"
timestep_s = {timestep}
seed = 3
"""

ACCURACY = [(i, h) for i in ("RK4", "Euler", "implicitfast") for h in (1e-4, 5e-5, 2e-5, 1e-5)]
# The smoke test's subset: enough for its order checks (RK4 vs Euler, Euler's first order).
QUICK_ACCURACY = [("RK4", 1e-4), ("Euler", 1e-4), ("Euler", 2e-5), ("implicitfast", 1e-4)]

SWEEP = """
scenario = "{scenario}"
[grid]
"simulation.seed" = [1, 2, 3, 4, 5, 6, 7, 8]
"simulation.duration_s" = [{duration}]
"simulation.settle_s" = [{settle}]
"""


def _best(fn, repeat: int) -> float:
    """Minimum wall time of ``repeat`` calls of fn()."""
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times)


def bare(prep: pipeline.Prepared) -> None:
    """The same stepping as the pipeline, with MuJoCo's sensors and everything after them off."""
    dm, sim, lc = prep.driven, prep.scenario.simulation, prep.scenario.log
    n_steps = int(round(sim.duration_s / dm.timestep))
    per_block = int(round(lc.block_s / dm.timestep))
    stepper = simulate.Stepper(dm, prep.excitation, n_steps, sensors=False)
    for s0 in range(0, n_steps, per_block):
        stepper.advance(s0, min(n_steps, s0 + per_block))


def zoh(prep: pipeline.Prepared) -> None:
    """Exact ZOH discretization of the linearized stepped model, simulated at the output rate."""
    dm, sim = prep.driven, prep.scenario.simulation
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


def pipeline_vs(drive: str, duration: float, repeat: int, tmp: Path, baselines: dict) -> dict:
    """Wall seconds of the pipeline and of each baseline on one scenario, side by side."""
    scn = scenario.parse(RUN.format(drive=drive, duration=duration))
    prep = pipeline.build(scn)
    out = tmp / f"{drive}.mcap"
    times = {"pipeline_s": _best(lambda: pipeline.run_scenario(scn, out, force=True), repeat)}
    for name, fn in baselines.items():
        times[f"{name}_s"] = _best(lambda fn=fn: fn(prep), repeat)
    return {
        "drive": drive,
        "duration_s": duration,
        "timestep_s": prep.driven.timestep,
        "timestep_rule": prep.timestep_rule,
        "mcap_mb": out.stat().st_size / 1e6,
        **times,
        **{f"pipeline_per_{k[:-2]}": times["pipeline_s"] / v for k, v in times.items() if k != "pipeline_s"},
    }


def _lines(x: np.ndarray, n_period: int, bins: np.ndarray) -> np.ndarray:
    """Complex amplitude of the last full period of x at the given FFT bins."""
    return np.fft.rfft(x[-n_period:])[bins]


def frf_errors(integrator: str, timestep: float, settle: float) -> dict:
    """Largest relative FRF error of a multisine run vs the frequency-domain core."""
    scn = scenario.parse(
        MULTISINE.format(duration=settle + 0.1, settle=settle, integrator=integrator, timestep=timestep)
    )
    prep = pipeline.build(scn)
    fs, f = scn.simulation.output_rate_hz, prep.excitation.frequencies_hz
    groups = simulate.channel_groups(prep.driven)
    blocks = list(simulate.run(prep.driven, prep.excitation, scn.simulation.duration_s, fs, 0.5))
    ch = {
        c.name: np.concatenate([b.data[t][:, j] for b in blocks])
        for t, chans in groups.items()
        for j, c in enumerate(chans)
    }
    n_period, bins = int(round(0.1 * fs)), np.rint(f * 0.1).astype(int)
    acc = _lines(ch["drive_acc_z"], n_period, bins)
    got = {"dpmi": _lines(ch["driving_point_force_z"], n_period, bins) / (acc / (2j * np.pi * f))}
    for site in ("wrist", "elbow1", "elbow2", "shoulder"):
        got[f"{site}_z"] = _lines(ch[f"{site}_acc_z"], n_period, bins) / acc
    r = biodynamics.respond(prep.assembly, f)
    want = {"dpmi": biodynamics.dpmi(prep.assembly, r), **biodynamics.transmissibility(prep.assembly, r)}
    err = np.max([np.abs(got[k] / want[k] - 1.0) for k in want], axis=0)
    return {
        "integrator": integrator,
        "timestep_s": timestep,
        "error_100hz": float(err[np.argmin(np.abs(f - 100.0))]),
        "error_1khz": float(err[np.argmin(np.abs(f - 1000.0))]),
        "error_max_500hz": float(err[f <= 500.0].max()),
    }


def mcap_throughput(duration: float, tmp: Path) -> dict:
    """Write and read MB/s of 20 float32 channels at 10 kHz through LogWriter / read_log."""
    fs, nch, block = 10_000.0, 20, 5000
    names = [f"ch{i:02d}_acc_z" for i in range(nch)]
    group = mcap_log.Group("/hav/acceleration", tuple(mcap_log.Channel(n, "m/s^2") for n in names))
    n = int(round(duration * fs))
    data = np.random.default_rng(0).normal(size=(n, nch))
    path = tmp / "throughput.mcap"

    def write() -> None:
        with mcap_log.LogWriter(path, [group], sample_rate_hz=fs, metadata={}, force=True) as w:
            for i0 in range(0, n, block):
                w.write_block(i0 / fs, {"/hav/acceleration": data[i0 : i0 + block]})
            w.close(complete=True)

    t_write = _best(write, 2)
    t_read = _best(lambda: mcap_log.read_log(path), 2)
    mb = n * nch * 4 / 1e6  # float32 sample data
    return {
        "channels": nch,
        "samples": n,
        "sample_mb": mb,
        "file_mb": path.stat().st_size / 1e6,
        "write_s": t_write,
        "read_s": t_read,
        "write_mb_s": mb / t_write,
        "read_mb_s": mb / t_read,
    }


def sweep_scaling(duration: float, tmp: Path) -> dict:
    """Wall time of an 8-case sweep with 1 and with 2 workers."""
    path = tmp / "sweep.toml"
    path.write_text(
        SWEEP.format(
            scenario=ROOT / "scenarios" / "shaker_bent_arm.toml", duration=duration, settle=min(1.0, duration / 2)
        )
    )
    times = {}
    for workers in (1, 2):
        t0 = time.perf_counter()
        sweep.run(path, tmp / f"sweep{workers}", workers=workers)
        times[workers] = time.perf_counter() - t0
    return {
        "cases": 8,
        "case_duration_s": duration,
        "workers_1_s": times[1],
        "workers_2_s": times[2],
        "ratio_2_to_1": times[2] / times[1],
    }


def fit_case() -> dict:
    """Wall time of a one-start bent-arm fit to a 99-line DPMI target, and how it ended."""
    folder = registry.params_dir(registry.model_file("bent_arm"))
    truth = assembly.handle_driven("bent_arm", params.load(folder / "table_4_4_dpmi.toml"))
    f = np.geomspace(10.0, 500.0, 99)
    z = biodynamics.dpmi(truth, biodynamics.respond(truth, f))
    targets = identify.Targets(f, {"dpmi": np.abs(z)}, {"dpmi": np.degrees(np.angle(z))}, "bench")
    t0 = time.perf_counter()
    r = identify.fit("bent_arm", targets, params.select(folder, "bent_arm"), "combined", starts=1)
    return {
        "lines": int(f.size),
        "wall_s": time.perf_counter() - t0,
        "evaluations": r.evaluations,
        "converged": r.status > 0,
        "stop_reason": r.message,
        "usable": r.usable,
        "rms_dpmi": r.rms_error["dpmi"],
    }


COUPLED = ROOT / "scenarios" / "chipping_hammer_coupled_high_speed_78N.toml"
STARTUP = """
import time
t0 = time.perf_counter()
from hav_sim import scenario
from hav_sim.engine import native
from hav_sim.runner import pipeline
prep = pipeline.build(scenario.load({path!r}))
native.kernel()
print(time.perf_counter() - t0)
"""


def bare_tool(prep: pipeline.Prepared) -> None:
    """The stepped tool model alone: no tool forces, sensors, channels or log."""
    dm, sim, lc = prep.driven, prep.scenario.simulation, prep.scenario.log
    n_steps = int(round(sim.duration_s / dm.timestep))
    per_block = int(round(lc.block_s / dm.timestep))
    stepper = simulate.Stepper(dm, None, n_steps, sensors=False, tool_forces=False)
    for s0 in range(0, n_steps, per_block):
        stepper.advance(s0, min(n_steps, s0 + per_block))


def coupled_metrics(duration: float, settle: float, timestep, tmp: Path) -> dict:
    """Blow energy, handle a_hw and a_rms of the coupled hammer at one timestep."""
    scn = scenario.load(COUPLED).with_overrides(duration_s=duration, settle_s=settle, timestep_s=timestep)
    out = tmp / "coupled_step.mcap"
    s = pipeline.run_scenario(scn, out, force=True)
    stats = json.loads(mcap_log.read_log(out).metadata["hav_sim.tool"]["blow_statistics"])
    return {"energy_j": stats["energy_j_mean"], "a_hw": s.a_hw, "a_rms": s.a_rms, "wall_s": s.wall_s}


def coupled_case(duration: float, repeat: int, study: float, tmp: Path) -> dict:
    """Coupled pipeline vs bare stepping, the start-up time, and the timestep study."""
    settle = min(1.0, duration / 2)
    scn = scenario.load(COUPLED).with_overrides(duration_s=duration, settle_s=settle)
    prep = pipeline.build(scn)
    out = tmp / "coupled.mcap"
    times = {
        "pipeline_s": _best(lambda: pipeline.run_scenario(scn, out, force=True), repeat),
        "bare_s": _best(lambda: bare_tool(prep), repeat),
    }
    code = STARTUP.format(path=str(COUPLED))
    startup = min(
        float(
            subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.split()[-1]
        )
        for _ in range(max(2, repeat) if duration >= 1.0 else 1)  # one launch for the smoke test
    )
    h = prep.driven.timestep
    rows = []
    for factor in (2.0, 1.0, 0.5):
        r = coupled_metrics(study, min(1.0, study / 2), h * factor, tmp)
        r["timestep_s"] = h * factor
        rows.append(r)
    ref = rows[1]
    change = {k: abs(rows[2][k] / ref[k] - 1.0) for k in ("energy_j", "a_hw", "a_rms")}
    coarse = {k: abs(ref[k] / rows[0][k] - 1.0) for k in ("energy_j", "a_hw", "a_rms")}
    return {
        "duration_s": duration,
        "timestep_s": h,
        "timestep_rule": prep.timestep_rule,
        **times,
        "pipeline_per_bare": times["pipeline_s"] / times["bare_s"],
        "startup_s": startup,
        "study_duration_s": study,
        "study": rows,
        "halving_change": change,
        "doubling_change": coarse,
    }


def physical_case(duration: float, repeat: int, tmp: Path) -> dict:
    """The physical hammer (striker and chisel rods): coupled pipeline vs bare stepping of its own model."""
    text = COUPLED.read_text().replace('model = "chipping_hammer"', 'model = "chipping_hammer_physical"')
    scn = scenario.parse(text, COUPLED).with_overrides(duration_s=duration, settle_s=min(1.0, duration / 2))
    prep = pipeline.build(scn)
    out = tmp / "physical.mcap"
    times = {
        "pipeline_s": _best(lambda: pipeline.run_scenario(scn, out, force=True), repeat),
        "bare_s": _best(lambda: bare_tool(prep), repeat),
    }
    return {
        "duration_s": duration,
        "timestep_s": prep.driven.timestep,
        "timestep_rule": prep.timestep_rule,
        **times,
        "pipeline_per_bare": times["pipeline_s"] / times["bare_s"],
    }


def population_case(quick: bool) -> dict:
    """Batched population vs the single-model path per variant; Dask chunks vs one process."""
    from hav_sim.frequency import vpa
    from hav_sim.studies import population

    n, singles, n_dask = (1000, 5, 4000) if quick else (10000, 50, 100000)
    spec = population.spec_of("bent_arm", n, 1)
    population.prepare(spec)  # the parameter map, built once per process (setup, not compute)
    r = population.run(spec)
    prep = r["prepared"]
    f = np.concatenate([prep.frequency_hz, prep.iso.frequency_hz])
    import hav_sim as hs

    # the single-model path as a user takes it: the variant's parameter file, hs.load_model(...).frf
    # on the same lines and bands, and the frequency core's VPA density on the lines
    t0 = time.perf_counter()
    with tempfile.TemporaryDirectory() as folder:
        for i in range(singles):
            path = Path(folder) / f"variant_{i}.toml"
            path.write_text(params.to_toml(population.variant_parameters(prep, r["values"], i)))
            model = hs.load_model("bent_arm", parameters=path)
            model.frf(f)
            vpa.power_density(model.assembly, prep.frequency_hz, 1.0)
    single = (time.perf_counter() - t0) / singles
    # its leanest form: the variant's set compiled in memory, then the frequency core
    t0 = time.perf_counter()
    for i in range(singles):
        asm = assembly.handle_driven("bent_arm", population.variant_parameters(prep, r["values"], i))
        resp = biodynamics.respond(asm, f)
        biodynamics.dpmi(asm, resp), biodynamics.transmissibility(asm, resp)
        vpa.power_density(asm, prep.frequency_hz, 1.0)
    core = (time.perf_counter() - t0) / singles
    dask_spec = population.spec_of("bent_arm", n_dask, 2)
    one = population.run(dask_spec, chunk=n_dask)
    many = population.run(dask_spec, executor="dask", chunk=n_dask // 20)
    same = json.dumps(one["summary"], sort_keys=True) == json.dumps(many["summary"], sort_keys=True)
    if not same:
        raise SystemExit("population: the Dask percentiles differ from one process's")
    return {
        "variants": n,
        "lines": int(prep.frequency_hz.size),
        "compute_s": r["compute_s"],
        "direct_solves": r["direct_solves"],
        "per_variant_s": r["compute_s"] / n,
        "single_per_variant_s": single,
        "speedup_per_variant": single / (r["compute_s"] / n),
        "single_core_per_variant_s": core,
        "speedup_per_variant_core": core / (r["compute_s"] / n),
        "dask_variants": n_dask,
        "dask_chunks": 20,
        "dask_s": many["compute_s"],
        "one_process_s": one["compute_s"],
        "dask_same": same,
    }


def machine() -> dict:
    cpu = platform.processor() or "cpu"
    try:
        cpu = next(line.split(":", 1)[1].strip() for line in open("/proc/cpuinfo") if line.startswith("model name"))
    except (OSError, StopIteration):
        pass
    import os

    return {
        "cpu": cpu,
        "cores": os.cpu_count(),
        "arch": platform.machine(),
        "python": platform.python_version(),
        "mujoco": mujoco.__version__,
    }


def main(argv: list[str] | None = None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="short cases, for the smoke test (figures not for the README)")
    ap.add_argument(
        "--json", default="logs/bench.json", metavar="PATH", help="write the figures here (default logs/bench.json)"
    )
    ap.add_argument(
        "--duration", type=float, default=None, help="simulated seconds of the pipeline runs (default 60; quick 0.25)"
    )
    ap.add_argument("--repeat", type=int, default=1, help="repetitions of the pipeline timings; the minimum is kept")
    ap.add_argument("--only", default="", help="comma-separated sections to run (default: all)")
    args = ap.parse_args(argv)
    only = set(filter(None, args.only.split(",")))
    want = lambda name: not only or name in only  # noqa: E731
    q = args.quick
    duration = args.duration or (0.25 if q else 60.0)
    doc: dict = {"machine": machine(), "quick": q, "command": "tools/bench.py " + " ".join(argv or sys.argv[1:])}
    with tempfile.TemporaryDirectory() as tmp_name:
        tmp = Path(tmp_name)
        if want("overhead"):
            doc["overhead"] = pipeline_vs("fixture", duration, args.repeat, tmp, {"bare": bare})
        if want("exact"):
            doc["exact"] = pipeline_vs("handle", duration, args.repeat, tmp, {"zoh": zoh})
        if want("accuracy"):
            doc["accuracy"] = [
                frf_errors(integ, h, 1.0 if q else 2.0) for integ, h in (QUICK_ACCURACY if q else ACCURACY)
            ]
        if want("mcap"):
            doc["mcap"] = mcap_throughput(0.5 if q else 60.0, tmp)
        if want("analyze"):
            log = bench_analyze.default_log(tmp / "analyze.mcap", 3.0 if q else 60.0)
            doc["analyze"] = bench_analyze.measure(log, tmp, 1 if q else 3)
        if want("sweep"):
            doc["sweep"] = sweep_scaling(0.2 if q else 20.0, tmp)
        if want("coupled"):
            doc["coupled"] = coupled_case(0.15 if q else 10.0, args.repeat, 0.1 if q else 4.0, tmp)
        if want("physical") and (not q or "physical" in only):  # the smoke test leaves out its fine step
            doc["physical"] = physical_case(0.05 if q else 1.0, args.repeat, tmp)
        if want("fit"):
            doc["fit"] = fit_case()
        if want("population"):
            doc["population"] = population_case(q)
    report(doc)
    out = Path(args.json)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(doc, indent=2))
    print(f"wrote {out}")
    return doc


def report(doc: dict) -> None:
    m = doc["machine"]
    print(f"machine: {m['cpu']}, {m['cores']} cores, {m['arch']}, python {m['python']}, mujoco {m['mujoco']}")
    for r in (doc[k] for k in ("overhead", "exact") if k in doc):
        print(
            f"{r['drive']}-driven bent arm, {r['duration_s']:g} s simulated, RK4 h = {r['timestep_s']:.4g} s "
            f"(auto: {r['timestep_rule'].split('; ')[1]}), MCAP {r['mcap_mb']:.1f} MB"
        )
        for k in (k for k in r if k.endswith("_s") and k not in ("duration_s", "timestep_s")):
            print(f"  {k[:-2]:9s} {r[k]:8.2f} s wall  ({r[k] / r['duration_s']:.4f} s per simulated s)")
    if "overhead" in doc:
        print(f"(a) ratio pipeline / bare = {doc['overhead']['pipeline_per_bare']:.3f}  (target <= 1.3)")
    if "exact" in doc:
        print(f"(b) ratio pipeline / ZOH  = {doc['exact']['pipeline_per_zoh']:.3f}  (target <= 3.0)")
    if "accuracy" in doc:
        print("(c) FRF error vs the frequency-domain core (max over DPMI and 4 transmissibilities)")
        print(f"    {'integrator':12s} {'dt (s)':>8s} {'100 Hz':>9s} {'1 kHz':>9s} {'<=500 Hz':>9s}")
        for r in doc["accuracy"]:
            print(
                f"    {r['integrator']:12s} {r['timestep_s']:8.0e} {r['error_100hz']:9.2e} {r['error_1khz']:9.2e} "
                f"{r['error_max_500hz']:9.2e}"
            )
    if "mcap" in doc:
        mc = doc["mcap"]
        print(
            f"(d) MCAP {mc['channels']} ch x {mc['samples']} samples ({mc['sample_mb']:.0f} MB float32, "
            f"file {mc['file_mb']:.0f} MB): write {mc['write_mb_s']:.0f} MB/s, read {mc['read_mb_s']:.0f} MB/s"
        )
    if "analyze" in doc:
        a = doc["analyze"]
        print(
            f"(e) analyze {a['channels']} ch x {a['samples']} samples at {a['sample_rate_hz']:g} Hz "
            f"({a['mb']:.0f} MB): "
            f"{a['analyze_s']:.2f} s; baseline {a['baseline_s']:.2f} s; ratio {a['ratio']:.2f} (target <= 3)"
        )
    if "sweep" in doc:
        s = doc["sweep"]
        print(
            f"(f) sweep {s['cases']} cases x {s['case_duration_s']:g} s: 1 worker {s['workers_1_s']:.1f} s, "
            f"2 workers {s['workers_2_s']:.1f} s, ratio {s['ratio_2_to_1']:.3f}  (target <= 0.6)"
        )
    if "fit" in doc:
        fit = doc["fit"]
        print(
            f"(g) fit, bent arm, {fit['lines']}-line DPMI, 1 start: {fit['wall_s']:.1f} s, {fit['evaluations']} "
            f"evaluations, {'converged' if fit['converged'] else 'stopped'} ({fit['stop_reason']}), "
            f"rms {100 * fit['rms_dpmi']:.2f} %  (target <= 20 s)"
        )
    if "coupled" in doc:
        _report_coupled(doc["coupled"])
    if "population" in doc:
        p = doc["population"]
        print(
            f"(j) population, bent arm, {p['variants']} variants on {p['lines']} lines + 18 ISO bands: "
            f"{p['compute_s']:.2f} s compute (target <= 3 s; {p['direct_solves']} variants past the kernel's guard "
            f"to the direct solve); single-model path {1e3 * p['single_per_variant_s']:.1f} "
            f"ms per variant: {p['speedup_per_variant']:.0f}x per variant (target >= 100; against its leanest "
            f"form, {1e3 * p['single_core_per_variant_s']:.1f} ms: {p['speedup_per_variant_core']:.0f}x); Dask "
            f"{p['dask_variants']} variants in {p['dask_chunks']} chunks {p['dask_s']:.1f} s, one process "
            f"{p['one_process_s']:.1f} s, the same percentiles: {p['dask_same']}"
        )
    if "physical" in doc:
        c = doc["physical"]
        print(
            f"(i) physical chipping hammer (rods) + bent arm, {c['duration_s']:g} s simulated, RK4 h = "
            f"{c['timestep_s']:.4g} s (auto: {c['timestep_rule']})"
        )
        print(
            f"    pipeline {c['pipeline_s']:.2f} s, bare stepping of its own model {c['bare_s']:.2f} s: "
            f"ratio {c['pipeline_per_bare']:.3f} (target <= 1.3)"
        )


def _report_coupled(c: dict) -> None:
    d = c["duration_s"]
    print(
        f"(h) coupled chipping hammer + bent arm, {d:g} s simulated, RK4 h = {c['timestep_s']:.4g} s "
        f"(auto: {c['timestep_rule']})"
    )
    print(
        f"    pipeline {c['pipeline_s']:.2f} s ({c['pipeline_s'] / d:.3f} s per simulated s), bare stepping "
        f"{c['bare_s']:.2f} s ({c['bare_s'] / d:.3f} s/s): ratio {c['pipeline_per_bare']:.3f} (target <= 1.3)"
    )
    print(f"    start-up (fresh interpreter to the first step) {c['startup_s']:.2f} s (target <= 2)")
    print(f"    timestep study, {c['study_duration_s']:g} s runs:")
    for r in c["study"]:
        print(
            f"      h = {r['timestep_s']:.3g} s: blow energy {r['energy_j']:.4f} J, a_hw {r['a_hw']:.4f}, "
            f"a_rms {r['a_rms']:.4f} m/s^2 ({r['wall_s']:.1f} s wall)"
        )
    print(
        "    halving the auto step changes: "
        + ", ".join(f"{k} {100 * v:.3f} %" for k, v in c["halving_change"].items())
        + " (rule: < 0.5 %)"
    )
    print("    doubling it would change: " + ", ".join(f"{k} {100 * v:.3f} %" for k, v in c["doubling_change"].items()))


if __name__ == "__main__":
    main()
