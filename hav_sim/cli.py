"""Command-line interface: ``hav-sim modes | frf | handle``.

The JSON printed with ``--json`` is a stable contract (README, "CLI reference").
Errors from bad input print one line, ``hav-sim: error: ...``, and exit with status 2.
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import os
import signal
import sys
import threading
import traceback
import warnings
from pathlib import Path

import numpy as np

from hav_sim import __version__, validate
from hav_sim.io import outputs
from hav_sim.model import assembly, linear, modal, params, registry
from hav_sim.model.assembly import parameter_sources as _source
from hav_sim.frequency.biodynamics import frf_document
from hav_sim.errors import HavSimError
from hav_sim.frequency.fixture import handle_design, handle_document
from hav_sim.analysis.report import vpa_text as _vpa_table


def _finite_float(text: str) -> float:
    """``type=float`` of every option: a finite number (``float()`` also takes nan, inf and 1e400)."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"got {text!r} (allowed: a number)") from None
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"got {text!r} (allowed: a finite number)")
    return value


class _Parser(argparse.ArgumentParser):
    """argparse, but usage errors are one line like every other error, and ``type=float`` is finite."""

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        self.register("type", float, _finite_float)  # argparse looks type= up in this registry first

    def error(self, message: str):  # noqa: D102
        # "argument --push: got ..." -> "--push: got ...", the wording of every other error
        raise HavSimError(f"{message.removeprefix('argument ')} (see '{self.prog} --help')")


def _model_options(p: argparse.ArgumentParser, nargs: str | None = None, default: str | None = None) -> None:
    what = f"{', '.join(registry.HAND_ARM_MODELS)}, or the path of your own MJCF model"
    if default is None:
        p.add_argument("model", nargs=nargs, help=what)
    else:
        p.add_argument("--model", default=default, help=f"{what} (default {default})")
    p.add_argument("--fit", choices=params.BASES, help="identification basis of the parameter set (default: combined)")
    p.add_argument("--grip", type=float, metavar="N", help="grip force, N (default 30; off the tables: interpolated)")
    p.add_argument("--push", type=float, metavar="N", help="push force, N (default 50; off the tables: interpolated)")
    p.add_argument(
        "--stage",
        choices=("before_sensitivity", "after_sensitivity"),
        help="Table 4.4 combined columns: before or after the sensitivity analysis (default after)",
    )
    p.add_argument("--params", metavar="FILE", help="a parameter file to use instead of --fit/--grip/--push")


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="hav-sim", description="Hand-arm vibration simulator (MuJoCo).")
    parser.add_argument("--version", action="version", version=f"hav-sim {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)

    p = sub.add_parser("modes", help="natural and damped frequencies of a hand-arm model (handle clamped)")
    _model_options(p)
    p.add_argument("--json", action="store_true", help="print JSON")

    p = sub.add_parser("frf", help="DPMI, apparent mass and transmissibility on a prescribed handle")
    _model_options(p)
    p.add_argument("--fmin", type=float, default=2.5, help="lowest frequency, Hz (default 2.5)")
    p.add_argument("--fmax", type=float, default=1000.0, help="highest frequency, Hz (default 1000)")
    p.add_argument("--points", type=int, default=500, help="number of log-spaced frequencies (default 500)")
    out = p.add_mutually_exclusive_group()
    out.add_argument("--json", action="store_true", help="print JSON")
    out.add_argument("--csv", action="store_true", help="print CSV")

    p = sub.add_parser("validate", help="a model's driving-point impedance against the ISO 10068:2012 reference range")
    _model_options(p, nargs="?")
    p.add_argument("--axis", help="x, y or z (default: the axis the model drives)")
    p.add_argument("--all", action="store_true", help="every shipped hand-arm model, each on its own axis")
    p.add_argument("--markdown", action="store_true", help="print the summary as a Markdown table")
    p.add_argument("--json", action="store_true", help="print JSON")
    p.add_argument("--plot", metavar="FILE", help="write the magnitude and phase against the range (.png, .svg, .pdf)")
    p.add_argument("--force", action="store_true", help="overwrite an existing --plot file")
    p.add_argument(
        "--strict",
        action="store_true",
        help=f"exit {validate.EXIT_OUTSIDE_RANGE} when any band's |Z| lies outside the ISO range (default: exit 0)",
    )

    p = sub.add_parser("run", help="virtual shaker test: simulate a scenario and log it to MCAP")
    p.add_argument("scenario", help="scenario file (TOML), e.g. scenarios/shaker_bent_arm.toml")
    p.add_argument("-o", "--output", metavar="PATH", help="MCAP file (default logs/<scenario>-<UTC time>.mcap)")
    p.add_argument("--duration", type=float, metavar="S", help="override simulation.duration_s")
    p.add_argument("--settle", type=float, metavar="S", help="override simulation.settle_s")
    p.add_argument("--seed", type=int, metavar="N", help="override simulation.seed")
    p.add_argument(
        "--integrator", metavar="NAME", help="override simulation.integrator (RK4, Euler, implicitfast, implicit)"
    )
    p.add_argument("--timestep", type=float, metavar="S", help="override simulation.timestep_s")
    p.add_argument("--force", action="store_true", help="overwrite an existing output file")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")

    p = sub.add_parser("analyze", help="FRFs, VPA in both domains and ISO 5349-1 values of a run log")
    p.add_argument("log", help="MCAP log written by 'hav-sim run'")
    p.add_argument(
        "--band",
        type=float,
        nargs=2,
        default=(2.5, 1000.0),
        metavar=("F1", "F2"),
        help="band for overall values and FRFs, Hz (default 2.5 1000)",
    )
    p.add_argument(
        "--resolution",
        type=float,
        default=None,
        metavar="HZ",
        help="Welch frequency resolution for FRFs and spectra, Hz (default 1, coarser for a window shorter than 1 s)",
    )
    p.add_argument("--location", choices=("b", "h"), help="fixture-driven logs: refer to the fixture (b) or handle (h)")
    cancel = p.add_mutually_exclusive_group()
    cancel.add_argument(
        "--cancel-mass", type=float, metavar="KG", help="handle inertia cancellation by a stated mass (Eq. 2.9)"
    )
    cancel.add_argument("--bare", metavar="LOG", help="handle inertia cancellation by a bare-handle run log")
    p.add_argument("--exposure-hours", type=float, metavar="H", help="daily exposure time for A(8) and the EU verdict")
    p.add_argument("--report", metavar="DIR", help="write report.md, summary.json and figures to DIR")
    p.add_argument("--force", action="store_true", help="overwrite an existing report in DIR")
    p.add_argument("--no-model", action="store_true", help="skip the model's frequency-domain results")
    p.add_argument(
        "--estimator",
        default="auto",
        help="FRF estimator: whole-period DFTs at the excitation lines when the log's excitation repeats over "
        "the window (auto, the default, or periodic), or Welch H1 with coherence (welch)",
    )
    p.add_argument("--json", action="store_true", help="print the JSON summary")

    p = sub.add_parser("vpa", help="vibration power absorption of a scenario, time vs frequency domain")
    p.add_argument("scenario", help="scenario file (TOML)")
    p.add_argument(
        "--compare",
        action="store_true",
        required=True,
        help="run the time-domain simulation and the frequency-domain evaluation on the same excitation",
    )
    p.add_argument("--band", type=float, nargs=2, default=(2.5, 1000.0), metavar=("F1", "F2"))
    p.add_argument("--duration", type=float, metavar="S", help="override simulation.duration_s")
    p.add_argument("--settle", type=float, metavar="S", help="override simulation.settle_s")
    p.add_argument("--seed", type=int, metavar="N", help="override simulation.seed")
    p.add_argument("-o", "--output", metavar="PATH", help="keep the run's MCAP log here (default: a temporary file)")
    p.add_argument("--force", action="store_true", help="overwrite an existing output file")
    p.add_argument("--json", action="store_true", help="print JSON")

    p = sub.add_parser("exposure", help="daily vibration exposure A(8) (ISO 5349-1) and the EU 2002/44/EC verdict")
    p.add_argument(
        "tasks", nargs="+", metavar="AHV:HOURS", help="per task: vibration total value (m/s^2) and hours, e.g. 4.6:2"
    )
    p.add_argument("--json", action="store_true", help="print JSON")

    p = sub.add_parser("sensitivity", help="logarithmic sensitivity of the responses to each parameter (Eq. 4.25)")
    _model_options(p)
    p.add_argument("--step", type=float, default=0.2, help="relative parameter change (default 0.2, as the thesis)")
    p.add_argument(
        "--threshold", type=float, default=0.11, help="|S| below which a parameter is insensitive (default 0.11)"
    )
    p.add_argument("--fmin", type=float, default=2.5)
    p.add_argument("--fmax", type=float, default=1000.0)
    p.add_argument("--json", action="store_true", help="print JSON")

    p = sub.add_parser("fit", help="identify model parameters from measured DPMI and transmissibility (Eqs. 4.22-4.24)")
    p.add_argument(
        "targets", help="targets: CSV (hav-sim frf --csv layout), UFF58 (.uff/.unv), or iso10068_2012 (the ISO mean)"
    )
    p.add_argument("--axis", help="with the iso10068_2012 target: x, y or z (default: the axis the model drives)")
    p.add_argument(
        "--model",
        default="bent_arm",
        help=f"{', '.join(registry.HAND_ARM_MODELS)} or the path of your own MJCF model (default bent_arm)",
    )
    p.add_argument("--start", metavar="PARAMS", help="start parameter file (default: the model's default set)")
    p.add_argument(
        "--variant",
        choices=("combined", "dpmi", "transmissibility", "all"),
        default="combined",
        help="error function: combined (default), DPMI only (alpha_1 = 0), transmissibility only "
        "(alpha_2 = 0), or all three compared in the report",
    )
    p.add_argument("--weights", metavar="K=W,...", help="weights per response, e.g. dpmi=1,wrist_z=2,dpmi:phase=0.3")
    p.add_argument("--fixed", metavar="SYM,...", help="parameters held at their start values, e.g. m_tf,c_3,C_e")
    p.add_argument("--characteristic", metavar="HZ,...", help="optional measured characteristic (damped) frequencies")
    p.add_argument(
        "--eta",
        type=float,
        default=0.6,
        help="anthropometric mass limit about Table 4.1 (Eq. 4.24; default 0.6, which admits every shipped set)",
    )
    p.add_argument(
        "--starts", type=int, default=3, help=f"number of starts (default 3, at most {validate.MAX_FIT_STARTS})"
    )
    p.add_argument("--seed", type=int, default=0, help="seed of the extra starts (an integer >= 0)")
    p.add_argument("-o", "--output", metavar="PARAMS.toml", help="write the fitted parameter file")
    p.add_argument("--report", metavar="DIR", help="write a report (targets vs fit, modes)")
    p.add_argument("--force", action="store_true", help="overwrite an existing output file")
    p.add_argument("--json", action="store_true", help="print JSON")

    p = sub.add_parser("fit-tool", help="calibrate a free-running tool to measured handle vibration (Table 5.1)")
    p.add_argument("spec", nargs="?", help="calibration spec (TOML; default: the chipping hammer's fit_tool.toml)")
    p.add_argument("--params", metavar="SYM,...", help="tool parameters to fit (default: the spec's subset)")
    p.add_argument("--start", metavar="PARAMS", help="start parameter file (default: the spec's selection.start)")
    p.add_argument(
        "--bound", action="append", metavar="SYM=LOWER,UPPER", help='bounds with units, e.g. "L_charge=24 mm,34 mm"'
    )
    p.add_argument("--max-evaluations", type=int, metavar="N", help="trial budget (default: the spec's)")
    p.add_argument(
        "--workers",
        type=int,
        default=2,
        help="worker processes (default 2; at most min(64, 4 per core, memory / 512 MiB))",
    )
    p.add_argument("--no-predict", action="store_true", help="skip the prediction conditions after the fit")
    p.add_argument("-o", "--output", metavar="PARAMS.toml", help="write the calibrated parameter file")
    p.add_argument("--default", action="store_true", help="mark the written file as the tool's default set")
    p.add_argument("--force", action="store_true", help="overwrite an existing output file")
    p.add_argument("--json", action="store_true", help="print JSON")

    p = sub.add_parser("sweep", help="run a grid or list of scenario variants and tabulate the results")
    p.add_argument("sweep", help="sweep file (TOML): base scenario and [grid] or [[cases]]")
    p.add_argument("-o", "--output", metavar="DIR", default=None, help="output folder (default logs/<sweep name>)")
    p.add_argument(
        "--workers",
        type=int,
        default=1,
        help="worker processes: the local pool's, or the Dask LocalCluster's (default 1; at most "
        "min(64, 4 per core, available memory / 512 MiB), never more than the cases)",
    )
    p.add_argument(
        "--executor",
        choices=("processes", "dask"),
        default="processes",
        help="processes: a local process pool (default); dask: Dask distributed, a LocalCluster "
        "unless --scheduler names a running scheduler",
    )
    p.add_argument(
        "--scheduler",
        metavar="ADDRESS",
        help="address of a running Dask scheduler, e.g. tcp://host:8786 (implies --executor dask; "
        "its workers must see the output folder)",
    )
    p.add_argument(
        "--scheduler-timeout",
        type=float,
        default=10.0,
        metavar="S",
        help="how long to try to reach --scheduler, s (default 10, at most 3600)",
    )
    p.add_argument(
        "--force",
        action="store_true",
        help="rerun, in the output folder, the cases whose stored results belong to a different sweep",
    )

    p = sub.add_parser("handle", help="bare instrumented handle on the shaker fixture: k_h, c_h, modes, f_L")
    p.add_argument("--fn", type=float, metavar="HZ", help="handle natural frequency, Hz (default: the preset's)")
    p.add_argument(
        "--preset",
        default=None,
        help="Table 2.3 handle: instrumented_40mm (default), instrumented_50mm, tubular_40mm, solid_40mm",
    )
    p.add_argument(
        "--design",
        action="store_true",
        help="required handle natural frequency for a measurement up to --fmax within --error",
    )
    p.add_argument("--fmax", type=float, metavar="HZ", help="with --design: highest frequency to be measured, Hz")
    p.add_argument("--error", type=float, default=0.05, help="with --design: allowed APMS error (default 0.05)")
    p.add_argument("--json", action="store_true", help="print JSON")

    p = sub.add_parser("tool-spectrum", help="identify a handle spectrum from a_rms, a_hw and VPA per substructure")
    p.add_argument("condition", nargs="?", help="a published condition (e.g. high_speed_78N) or 'all'")
    p.add_argument("--targets", metavar="FILE", help="targets file (TOML [targets] table) instead of a condition")
    p.add_argument("--blow-rate", type=float, metavar="HZ", help="targets on the command line: blow rate, Hz")
    p.add_argument("--a-rms", type=float, metavar="M_S2", help="targets on the command line: a_rms, m/s^2")
    p.add_argument("--a-hw", type=float, metavar="M_S2", help="targets on the command line: a_hw, m/s^2")
    p.add_argument("--vpa", metavar="NAME=MW,...", help="targets on the command line: VPA per substructure, mW")
    _model_options(p, default="bent_arm")
    p.add_argument("--prior", choices=("pulse", "none"), default="pulse", help="shape prior (default pulse)")
    p.add_argument("--regularization", type=float, default=1e-6, help="weight of the prior rows (default 1e-6)")
    p.add_argument("--weights", metavar="K=W,...", help="row weights, e.g. a_rms=10,a_hw=10,palm=2")
    p.add_argument("-o", "--output", metavar="PATH", help="write the spectrum file (a folder with 'all')")
    p.add_argument("--plot", metavar="FILE", help="narrowband and one-third-octave figure (.png, .svg, .pdf)")
    p.add_argument("--force", action="store_true", help="overwrite existing outputs")
    p.add_argument("--json", action="store_true", help="print JSON")
    return parser


def _null_non_finite(obj, where: str, bad: list[str]):
    """``obj`` with every NaN or infinity replaced by None; their paths go to ``bad``."""
    if isinstance(obj, float) and not math.isfinite(obj):
        bad.append(where or "value")
        return None
    if isinstance(obj, dict):
        return {k: _null_non_finite(v, f"{where}.{k}" if where else str(k), bad) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_null_non_finite(v, f"{where}[{i}]", bad) for i, v in enumerate(obj)]
    return obj


def _print_json(doc, **kwargs) -> None:
    """Print strict JSON: NaN and Infinity are not JSON, so they become null, with a warning."""
    bad: list[str] = []
    clean = _null_non_finite(doc, "", bad)
    if bad:
        shown = ", ".join(bad[:5]) + (f" and {len(bad) - 5} more" if len(bad) > 5 else "")
        print(
            f"hav-sim: warning: {len(bad)} values are not finite numbers and are printed as null: {shown}",
            file=sys.stderr,
        )
    print(json.dumps(clean, allow_nan=False, **kwargs))


def _parameter_set(args) -> params.ParameterSet | None:
    if args.model in registry.HOLDER_MODELS:
        raise HavSimError(
            f"model: {args.model!r} is a holder, not a hand-arm model; use 'hav-sim handle' "
            f"or one of {', '.join(registry.HAND_ARM_MODELS)}"
        )
    if args.params:
        if any(v is not None for v in (args.fit, args.grip, args.push, args.stage)):
            raise HavSimError("--params: give either a parameter file or --fit/--grip/--push/--stage, not both")
        return params.load(args.params)
    for flag, value, which in (("--grip", args.grip, "grip_n"), ("--push", args.push, "push_n")):
        if value is not None:
            validate.hand_force(flag, value, which)
    return params.at_force(args.model, args.grip, args.push, basis=args.fit, stage=args.stage)


def cmd_modes(args) -> int:
    asm = assembly.handle_driven(args.model, _parameter_set(args))
    lin = linear.linearize(asm.model, asm.driven)
    result = modal.modes(lin)
    if args.json:
        doc = {
            "model": asm.name,
            "parameters": _source(asm),
            "modes": [
                {
                    "natural_hz": m.natural_hz,
                    "damped_hz": m.damped_hz,
                    "damping_ratio": m.damping_ratio,
                    "dominant_dof": m.dominant_dof,
                    "shape": dict(zip((lin.dof_names[i] for i in lin.free), m.shape.tolist())),
                }
                for m in result
            ],
        }
        _print_json(doc, indent=2)
        return 0
    print(f"{asm.name} — {', '.join(ps.label for ps in asm.parameter_sets.values()) or 'MJCF defaults'}")
    print(f"{'natural (Hz)':>13} {'damped (Hz)':>12} {'zeta':>7}  dominant")
    for m in result:
        damped = f"{m.damped_hz:12.2f}" if m.damped_hz is not None else f"{'over-damped':>12}"
        print(f"{m.natural_hz:13.2f} {damped} {m.damping_ratio:7.3f}  {m.dominant_dof}")
    return 0


def cmd_frf(args) -> int:
    validate.band("--fmin/--fmax", args.fmin, args.fmax)
    validate.count("--points", args.points, 2, validate.MAX_FRF_POINTS)
    asm = assembly.handle_driven(args.model, _parameter_set(args))
    doc = frf_document(asm, np.geomspace(args.fmin, args.fmax, args.points))
    if args.json:
        _print_json(doc)
        return 0
    columns = {"dpmi": doc["dpmi"]}
    columns.update({k: v for k, v in doc.items() if k.startswith("dpmi_")})
    columns["apparent_mass"] = doc["apparent_mass"]
    columns.update(doc["transmissibility"])
    if args.csv:
        w = csv.writer(sys.stdout)
        w.writerow(["frequency_hz"] + [f"{k}_{part}" for k in columns for part in ("magnitude", "phase_deg")])
        for i, f in enumerate(doc["frequency_hz"]):
            w.writerow(
                [f"{f:.9g}"] + [f"{columns[k][part][i]:.9g}" for k in columns for part in ("magnitude", "phase_deg")]
            )
        return 0
    names = list(columns)
    print(f"{asm.name}: magnitude (DPMI N s/m, apparent mass kg, transmissibility 1)")
    print(f"{'f (Hz)':>9} " + " ".join(f"{n:>13}" for n in names))
    step = max(1, len(doc["frequency_hz"]) // 25)
    for i in range(0, len(doc["frequency_hz"]), step):
        print(f"{doc['frequency_hz'][i]:9.2f} " + " ".join(f"{columns[n]['magnitude'][i]:13.4g}" for n in names))
    return 0


def cmd_handle(args) -> int:
    if args.design:
        if args.fmax is None:
            raise HavSimError("--design: needs --fmax HZ")
        doc = handle_design(args.fmax, args.error, args.preset)
        if args.json:
            _print_json(doc, indent=2)
        else:
            print(
                f"to measure up to {doc['fmax_hz']:g} Hz within {100 * doc['error']:g} %: handle f_n >= "
                f"{doc['fn_base_hz']:.0f} Hz with base acceleration ({doc['ratio_base']:.2f} f_max), "
                f"{doc['fn_handle_hz']:.0f} Hz with handle acceleration ({doc['ratio_handle']:.2f} f_max); "
                "Table 2.4 (measured): 5.4 and 2.6 f_max"
            )
        return 0
    doc = handle_document(args.fn, args.preset)
    if args.json:
        _print_json(doc, indent=2)
        return 0
    print(f"handle {doc['preset']}: f_n = {doc['fn_hz']:.1f} Hz, second mode {doc['second_mode_hz']:.1f} Hz")
    print(f"  k_h = {doc['k_h'] / 1e3:.0f} kN/m, c_h = {doc['c_h']:.2f} N s/m")
    print(f"  f_L (5 % APMS deviation): base {doc['fl_base_hz']:.1f} Hz, handle {doc['fl_handle_hz']:.1f} Hz")
    return 0


def cmd_run(args) -> int:
    from hav_sim import scenario  # the simulation stack loads only when needed
    from hav_sim.runner import pipeline

    scn = scenario.load(args.scenario).with_overrides(
        duration_s=args.duration,
        settle_s=args.settle,
        seed=args.seed,
        integrator=args.integrator,
        timestep_s=args.timestep,
    )
    out = outputs.check_target(args.output if args.output is not None else pipeline.default_output(scn), args.force)
    bar = None
    if not args.no_progress:
        from tqdm import tqdm

        bar = tqdm(
            total=scn.simulation.duration_s,
            unit="s",
            desc="simulated",
            bar_format="{desc}: {n:.2f}/{total:.2f} s |{bar}| {rate_noinv_fmt} simulated per wall second "
            "[{elapsed}<{remaining}]",
            file=sys.stderr,
            dynamic_ncols=True,
        )

    def progress(t: float) -> None:
        bar.update(t - bar.n)

    try:
        summary = pipeline.run_scenario(scn, out, force=args.force, progress=progress if bar else None)
    except KeyboardInterrupt as exc:
        from hav_sim.io import mcap_log

        if bar:
            bar.close()
        why = str(exc) if isinstance(exc, Terminated) else "interrupted"
        print(
            f"hav-sim: {why}; the log up to there is in {mcap_log.final_path(out)}, marked incomplete", file=sys.stderr
        )
        return 128 + exc.signum if isinstance(exc, Terminated) else 130
    finally:
        if bar:
            bar.close()
    print(f"wrote {summary.path}")
    how = "handle (after the settle time)" if scn.tool is not None else "applied"
    print(
        f"{how} a_rms = {summary.a_rms:.4g} m/s^2, a_hw = {summary.a_hw:.4g} m/s^2 "
        f"({scn.simulation.duration_s:g} s simulated in {summary.wall_s:.1f} s)"
    )
    for line in summary.lines:
        print(line)
    if summary.energy_closure is not None:
        print(f"energy ledger residual: {100 * summary.energy_closure:+.3f} % of the input energy")
        if not abs(summary.energy_closure) <= ENERGY_RESIDUAL_LIMIT:
            # The ledger checks the integration itself: a residual this large means the
            # model or timestep is outside what the integrator resolves.
            print(
                f"hav-sim: warning: the energy ledger residual {100 * summary.energy_closure:+.3g} % exceeds "
                f"{100 * ENERGY_RESIDUAL_LIMIT:g} %: the results of {summary.path} are not trustworthy; "
                "check the model's parameters (e.g. model.handle_fn_hz) or give a smaller timestep",
                file=sys.stderr,
            )
            return 3
    return 0


def _summary(result: dict) -> dict:
    keys = ("a_rms", "a_hw", "a_hv", "band_hz", "vpa_time_mw", "vpa_frequency_mw", "vpa_dpmi_mw", "frf", "tool", "axes")
    keys += ("exposure",) if "axes" in result else ()
    keys += ("vpa_time_uncertainty_mw",)  # null where not estimable (deterministic excitation), never 0
    return {k: result[k] for k in keys if k in result} | {
        "complete": result["complete"],
        "warnings": result["warnings"],
    }


ENERGY_RESIDUAL_LIMIT = 0.05
REPORT_SUFFIXES = (".md", ".json", ".png", ".svg", ".pdf")


def _report_folder(path: str, force: bool) -> Path:
    """Check a --report folder before any work: a report already there needs --force."""
    folder = outputs.check_target(path, force, "--report", folder=True)
    if folder.is_dir() and not force:
        there = sorted(p.name for p in folder.iterdir() if p.suffix in REPORT_SUFFIXES and not p.name.startswith("."))
        if there:
            raise HavSimError(
                f"--report: {folder} already holds {', '.join(there[:3])}"
                f"{' ...' if len(there) > 3 else ''}; use --force to overwrite"
            )
    return folder


def _publish_report(folder: Path, write) -> None:
    """Run ``write(tmp)`` into a hidden folder inside ``folder``, then move each file in.

    Each file replaces its old version by one rename, so a failure part-way leaves the
    previous report's files whole, and a second writer of the same folder is refused.
    """
    outputs.publish(folder, write, "--report")


def cmd_analyze(args) -> int:
    from hav_sim import analysis

    folder = _report_folder(args.report, args.force) if args.report is not None else None
    result = analysis.analyze(
        args.log,
        args.band,
        args.resolution,
        args.location,
        args.cancel_mass,
        args.bare,
        args.exposure_hours,
        model=not args.no_model,
        estimator=args.estimator,
    )
    if folder is not None:
        from hav_sim.analysis import plots, report

        _publish_report(folder, lambda tmp: report.write_report(result, tmp, plots.make_figures(result, tmp)))
        if not args.json:
            print(f"wrote {folder / 'report.md'}")
    if args.json:
        _print_json(_summary(result))
        return 0
    for w in result["warnings"]:
        if w not in _WARNED:
            print(f"warning: {w}", file=sys.stderr)
    if "axes" in result:
        print(_triaxial_text(result))
        return 0
    print(
        f"{result['scenario']}: a_rms = {result['a_rms']:.4g} m/s^2, a_hw = {result['a_hw']:.4g} m/s^2, "
        f"band {result['band_hz'][0]:g}-{result['band_hz'][1]:g} Hz, window {result['window_s'][0]:g}-"
        f"{result['window_s'][1]:g} s"
    )
    print(f"FRFs: {result['frf']['estimator']['method']}, {result['frf']['estimator']['description']}")
    if "vpa_time_mw" in result:
        print(_vpa_table(result))
        print(f"VPA from the estimated DPMI (Eq. 1.3): {result['vpa_dpmi_mw']:.3f} mW")
    if "exposure" in result:
        e = result["exposure"]
        print(f"A(8) = {e['a8_m_s2']:.3g} m/s^2 for {e['hours']:g} h: {e['verdict']}")
    return 0


def _triaxial_text(result: dict) -> str:
    """The terminal summary of a tri-axial log: levels and DPMI checks per axis, VPA, a_hv and A(8)."""
    lines = [
        f"{result['scenario']}: tri-axial, band {result['band_hz'][0]:g}-{result['band_hz'][1]:g} Hz, window "
        f"{result['window_s'][0]:g}-{result['window_s'][1]:g} s"
    ]
    for a, r in result["axes"].items():
        lines.append(
            f"{a}_h ({r['model']}): a_rms = {r['a_rms']:.4g} m/s^2, a_hw = {r['a_hw']:.4g} m/s^2; "
            f"FRFs: {r['frf']['estimator']['method']}"
        )
        if "vpa_time_mw" in r:
            lines.append(_vpa_table(r))
    lines.append(f"vibration total value a_hv = {result['a_hv']:.4g} m/s^2 (ISO 5349-1)")
    if "vpa_time_mw" in result:
        lines += ["VPA per axis and in total:", _vpa_table(result)]
    if "exposure" in result:
        e = result["exposure"]
        lines.append(f"A(8) = {e['a8_m_s2']:.3g} m/s^2 from a_hv for {e['hours']:g} h: {e['verdict']}")
    return "\n".join(lines)


def cmd_vpa(args) -> int:
    import tempfile

    from hav_sim import analysis, scenario
    from hav_sim.runner import pipeline

    scn = scenario.load(args.scenario).with_overrides(duration_s=args.duration, settle_s=args.settle, seed=args.seed)
    with tempfile.TemporaryDirectory() as tmp:
        out = outputs.check_target(args.output if args.output is not None else Path(tmp) / "vpa.mcap", args.force)
        pipeline.run_scenario(scn, out, force=args.force)
        result = analysis.analyze(out, args.band)
    if "vpa_frequency_mw" not in result:
        raise HavSimError("vpa: the frequency-domain evaluation failed: " + "; ".join(result["warnings"]))
    doc = {
        "time_mw": result["vpa_time_mw"],
        "frequency_mw": result["vpa_frequency_mw"],
        "difference_pct": result["difference_pct"],
        "time_uncertainty_mw": result["vpa_time_uncertainty_mw"],
        "band_hz": result["band_hz"],
        "window_s": result["window_s"],
        "a_hw": result["a_hw"],
        "a_rms": result["a_rms"],
    } | ({"a_hv": result["a_hv"]} if "a_hv" in result else {})
    if args.json:
        _print_json(doc)
        return 0
    level = f"a_hv = {doc['a_hv']:.4g}" if "a_hv" in doc else f"a_hw = {doc['a_hw']:.4g}"
    print(
        f"{scn.name}: VPA over {doc['band_hz'][0]:g}-{doc['band_hz'][1]:g} Hz, analysis window "
        f"{doc['window_s'][0]:g}-{doc['window_s'][1]:g} s, {level} m/s^2"
    )
    print(_vpa_table(result))
    return 0


def cmd_exposure(args) -> int:
    from hav_sim.spectral import weighting

    tasks = []
    for text in args.tasks:
        try:
            a, h = (float(x) for x in text.split(":"))
        except ValueError:
            raise HavSimError(f"tasks: {text!r} is not AHV:HOURS, e.g. 4.6:2") from None
        tasks.append((a, h))
    a8 = weighting.daily_exposure(tasks)
    doc = {
        "tasks": [{"a_hv_m_s2": a, "hours": h, "a8_m_s2": weighting.daily_exposure([(a, h)])} for a, h in tasks],
        "a8_m_s2": a8,
        "verdict": weighting.eu_verdict(a8),
    }
    if args.json:
        _print_json(doc)
    else:
        print(f"A(8) = {a8:.3g} m/s^2: {doc['verdict']}")
    return 0


def cmd_sensitivity(args) -> int:
    from hav_sim.frequency import sensitivity

    if not 0 < args.step < 1:
        raise HavSimError(f"--step: must lie between 0 and 1, got {args.step:g}")
    ps = _parameter_set(args)
    if ps is None:
        raise HavSimError(f"model {args.model!r}: sensitivity needs a parameter file (--params)")
    name = args.model if args.model in registry.HAND_ARM_MODELS else registry.model_file(args.model).stem
    freqs = np.geomspace(*validate.band("--fmin/--fmax", args.fmin, args.fmax), 200)
    sens = sensitivity.log_sensitivity(args.model, ps, freqs, args.step)
    doc = sensitivity.summary(sens, freqs, args.threshold)
    doc["eigen_sensitivity"] = sensitivity.eigen_sensitivity(args.model, ps, args.step)
    doc["variation_effects"] = sensitivity.variation_effects(args.model, ps, freqs)
    doc["model"], doc["parameters"] = name, ps.path.name
    if args.json:
        _print_json(doc)
        return 0
    print(
        f"{name} ({ps.path.name}): max |S| over the masses' responses, {args.fmin:g}-{args.fmax:g} Hz, "
        f"{100 * args.step:g} % change"
    )
    for symbol, value in doc["ranking"]:
        flag = "  insensitive" if value <= args.threshold else ""
        print(f"  {symbol:6s} {value:7.3f}{flag}")
    print(f"insensitive (|S| <= {args.threshold:g}): {', '.join(doc['insensitive'])}")
    return 0


def _pairs(text: str | None, what: str) -> dict[str, float]:
    return validate.pairs(text, what)  # one parser: a repeated key is an error, not "last wins"


def _fit_verdict(result) -> str:
    from hav_sim.fit.identify import USABLE_RMS

    how = "converged" if result.status > 0 else "did not converge"
    use = (
        f"usable (every fitted response within {100 * USABLE_RMS:g} % rms)"
        if result.usable
        else f"not usable (a fitted response is off by more than {100 * USABLE_RMS:g} % rms)"
    )
    return f"{how} after {result.evaluations} evaluations: {result.message} The fit is {use}."


def cmd_fit_tool(args) -> int:
    from hav_sim.studies import tool_fit

    if args.output is not None:
        outputs.check_target(args.output, args.force, "--output")
    bounds = dict(tool_fit.parse_bound_option(b) for b in args.bound or [])
    spec = tool_fit.load_spec(args.spec, args.params, args.start, args.max_evaluations, bounds)

    def progress(n, trial):
        values = ", ".join(f"{k} {v}" for k, v in tool_fit.value_texts(spec.start, trial.values).items())
        print(f"trial {n}: cost {trial.cost:.4g} ({values})", file=sys.stderr, flush=True)

    result = tool_fit.fit_tool(spec, args.workers, progress)
    if not args.no_predict:
        tool_fit.predict(result, args.workers)
    if args.output:
        command = "hav-sim fit-tool " + " ".join(sys.argv[2:] if sys.argv[1:2] == ["fit-tool"] else [])
        tool_fit.write_calibrated(result, args.output, command.strip(), args.default, args.force)
    print(json.dumps(tool_fit.summary(result), indent=2) if args.json else tool_fit.text(result))
    return 0


def cmd_fit(args) -> int:
    from hav_sim.fit import identify

    if args.output is not None:
        outputs.check_target(args.output, args.force, "--output")
    folder = _report_folder(args.report, args.force) if args.report is not None else None
    # the options first: cheap to check, and a bad one should not wait for a large target file
    identify.check_options(args.starts, args.seed)
    characteristic = identify.characteristic_option(args.characteristic)
    weights = _pairs(args.weights, "--weights")
    targets = _fit_targets(args)
    path = registry.model_file(args.model)
    name = args.model if args.model in registry.HAND_ARM_MODELS else path.stem
    start = params.load(args.start) if args.start else params.select(registry.params_dir(path), name)
    if start is None:
        raise HavSimError(f"--start: model {args.model!r} has no default parameter file; give one")
    fixed = tuple(s.strip() for s in (args.fixed or "").split(",") if s.strip())
    variants = identify.VARIANTS if args.variant == "all" else (args.variant,)
    results = {
        v: identify.fit(
            args.model,
            targets,
            start,
            v,
            args.eta,
            args.starts,
            args.seed,
            weights,
            fixed,
            characteristic_hz=characteristic,
        )
        for v in variants
    }
    result = results[variants[0]]
    if args.output:
        identify.write_parameter_file(result, args.model, Path(args.output), targets, args.force)
    ev_modes = identify.fitted_modes(args.model, start, result.values)
    doc = {
        "model": name,
        "variant": result.variant,
        "cost": result.cost,
        "success": result.success,
        "converged": result.status > 0,
        "stop_reason": result.message,
        "evaluations": result.evaluations,
        "usable": result.usable,
        "penalty": result.penalty,
        "rms_error": result.rms_error,
        "parameters": result.values,
        "at_bound": result.at_bound,
        "start_outside_bounds": result.start_outside,
        "variants": {v: {"cost": r.cost, "rms_error": r.rms_error} for v, r in results.items()},
        "modes": [
            {
                "natural_hz": m.natural_hz,
                "damped_hz": m.damped_hz,
                "damping_ratio": m.damping_ratio,
                "dominant_dof": m.dominant_dof,
            }
            for m in ev_modes
        ],
    }
    if folder is not None:
        _publish_report(folder, lambda tmp: _fit_report(tmp, args, name, start, targets, result, results, ev_modes))
    if args.json:
        _print_json(doc)
        return 0
    print(
        f"{name}: fit ({result.variant}) cost {result.cost:.6g}; rms relative errors: "
        + ", ".join(f"{k} {100 * v:.2f} %" for k, v in result.rms_error.items())
    )
    print(f"optimizer: {_fit_verdict(result)}")
    if args.output:
        print(f"wrote {args.output}")
    return 0


def _fit_targets(args):
    from hav_sim.fit import identify, iso10068

    if args.targets == iso10068.NAME:
        return iso10068.fit_targets(args.model, args.axis)
    if args.axis is not None:
        raise HavSimError(f"--axis: only with the {iso10068.NAME} target (allowed: no --axis with a targets file)")
    return identify.read_targets(args.targets)


PLOT_SUFFIXES = (".png", ".svg", ".pdf")


def cmd_validate(args) -> int:
    from hav_sim.fit import iso10068

    if args.all == (args.model is not None):
        raise HavSimError("validate: give a MODEL or --all (every shipped hand-arm model), not both or neither")
    if args.all and (args.axis or args.params or any(v is not None for v in (args.fit, args.grip, args.push))):
        raise HavSimError("--all: takes each model's default parameter set on its own axis; drop --axis/--params")
    if args.plot is not None:
        if args.all or Path(args.plot).suffix.lower() not in PLOT_SUFFIXES:
            raise HavSimError(f"--plot: got {args.plot!r} (allowed: one MODEL and a {', '.join(PLOT_SUFFIXES)} file)")
        outputs.check_target(args.plot, args.force, "--plot")
    if args.all:
        comparisons = iso10068.compare_shipped()
    else:
        comparisons = [iso10068.compare(assembly.handle_driven(args.model, _parameter_set(args)), args.axis)]
    if args.plot is not None:
        from hav_sim.analysis import plots

        fig = plots.iso_reference_figure(comparisons[0].document())
        with outputs.atomic(args.plot, args.force, "--plot") as tmp:
            fig.savefig(tmp, format=Path(args.plot).suffix[1:].lower(), dpi=150)
    if args.json:
        docs = [c.document() for c in comparisons]
        _print_json(docs if args.all else docs[0])
    elif args.markdown:
        print(iso10068.markdown_table(comparisons))
    else:
        for c in comparisons:
            print(c.text())
    outside = [line for line in (c.outside_text() for c in comparisons) if line]
    for line in outside:  # on stderr: stdout stays the table or the JSON
        how = f"exit {validate.EXIT_OUTSIDE_RANGE}" if args.strict else f"--strict exits {validate.EXIT_OUTSIDE_RANGE}"
        print(f"hav-sim: {line}; {how}", file=sys.stderr)
    return validate.EXIT_OUTSIDE_RANGE if args.strict and outside else 0


def _fit_report(rep: Path, args, name, start, targets, result, results, ev_modes) -> None:
    """report.md and fit.png of a fit."""
    from hav_sim.analysis import plots
    from hav_sim.fit import identify

    fitted = identify.fitted_responses(args.model, start, result.values, targets)
    keys = [k for k in targets.magnitude if k in fitted]
    fig = plots.fit_figure(
        targets.frequency_hz,
        {k: targets.magnitude[k] for k in keys},
        {k: abs(fitted[k]) for k in keys},
        f"{name}: fit ({result.variant}) of {Path(args.targets).name}",
        {k: targets.phase_deg[k] for k in keys if k in targets.phase_deg},
        {k: np.degrees(np.angle(fitted[k])) for k in keys},
    )
    fig.savefig(rep / "fit.png", dpi=120)
    lines = [
        f"# hav-sim fit: {name}",
        "",
        f"targets: `{args.targets}`, variant {result.variant}, "
        f"{args.starts} starts, eta {args.eta:g}, cost {result.cost:.6g}",
        "",
        f"optimizer: {_fit_verdict(result)}",
        "",
        "ended at a bound: "
        + (", ".join(f"{r['parameter']} ({r['bound']}, {r['limit']:.4g} SI)" for r in result.at_bound) or "none"),
        "",
        "| response | rms relative error |",
        "|---|---|",
    ]
    lines += [f"| {k} | {100 * v:.2f} % |" for k, v in result.rms_error.items()]
    if len(results) > 1:
        keys_all = list(result.rms_error)
        lines += [
            "",
            "Comparison of the error functions (rms relative error of each response):",
            "",
            "| variant | " + " | ".join(keys_all) + " |",
            "|---|" + "---|" * len(keys_all),
        ]
        lines += [
            f"| {v} | " + " | ".join(f"{100 * r.rms_error[k]:.1f} %" for k in keys_all) + " |"
            for v, r in results.items()
        ]
    lines += ["", "| parameter | value (SI) |", "|---|---|"] + [f"| {k} | {v:.6g} |" for k, v in result.values.items()]
    if ev_modes:
        lines += ["", "| natural (Hz) | damped (Hz) | zeta | dominant |", "|---|---|---|---|"]
        lines += [
            f"| {m.natural_hz:.2f} | {'over-damped' if m.damped_hz is None else f'{m.damped_hz:.2f}'} | "
            f"{m.damping_ratio:.3f} | {m.dominant_dof} |"
            for m in ev_modes
        ]
    lines += ["", "![targets vs fit](fit.png)", ""]
    (rep / "report.md").write_text("\n".join(lines))


def cmd_sweep(args) -> int:
    from tqdm import tqdm

    from hav_sim.studies import sweep

    out = (
        validate.output_path("sweep -o", args.output)
        if args.output is not None
        else Path("logs") / Path(args.sweep).stem
    )
    bars = []  # made at the first progress report, once the sweep is valid: a bad one stays one line

    def progress(done, total):
        if not bars:
            bars.append(tqdm(desc="cases", unit="case", file=sys.stderr, total=total))
        bars[0].update(done if done is not None else 1)

    try:
        table = sweep.run(
            args.sweep,
            out,
            args.workers,
            progress,
            executor=args.executor,
            scheduler=args.scheduler,
            scheduler_timeout_s=args.scheduler_timeout,
            force=args.force,
        )
    finally:
        for bar in bars:
            bar.close()
    print(f"wrote {table}, {table.parent / 'summary.json'}")
    return 0


def cmd_tool_spectrum(args) -> int:
    from hav_sim.analysis import spectrum_plots
    from hav_sim.excitation import percussion
    from hav_sim.fit import spectrum_id

    targets = _spectrum_targets(args)
    outs = [None] * len(targets)
    if args.output:
        folder = len(targets) > 1 or args.condition == "all"
        path = outputs.check_target(args.output, args.force, "--output", folder=folder)
        outs = [path / f"{t.name}.toml" for t in targets] if folder else [path]
        for o in outs:
            outputs.check_target(o, args.force, "--output")
    if args.plot:
        outputs.check_target(args.plot, args.force, "--plot")
    asm = assembly.handle_driven(args.model, _parameter_set(args))
    weights = _pairs(args.weights, "--weights") if args.weights else None
    found = [
        percussion.identify_hammer(t, asm, prior=args.prior, regularization=args.regularization, weights=weights)
        for t in targets
    ]
    for s, o in zip(found, outs):
        if o is not None:
            spectrum_id.write(s, o, args.force, _tool_spectrum_command(args), _utc_date(), __version__)
    if args.plot:
        spectrum_plots.save(spectrum_plots.spectrum_figure(found), args.plot, args.force)
    if args.json:
        doc = [spectrum_id.summary(s) for s in found]
        _print_json(doc[0] if len(doc) == 1 and args.condition != "all" else doc)
    else:
        print("\n\n".join(spectrum_id.text(s) for s in found))
    return 0


def _spectrum_targets(args) -> list:
    """The targets of ``tool-spectrum``: a condition, ``all``, a targets file or the command line."""
    from hav_sim.fit import spectrum_id

    given = {"blow_rate_hz": args.blow_rate, "a_rms": args.a_rms, "a_hw": args.a_hw, "vpa_mw": args.vpa}
    inline = any(v is not None for v in given.values())
    if sum((args.condition is not None, args.targets is not None, inline)) != 1:
        raise HavSimError(
            "condition: give one of a condition (or 'all'), --targets FILE, or --blow-rate/--a-rms/--a-hw/--vpa"
        )
    if args.condition == "all":
        return list(spectrum_id.TARGETS.values())
    if args.condition is not None:
        return [spectrum_id.target(args.condition)]
    if args.targets is not None:
        return [spectrum_id.load_targets(args.targets)]
    given["vpa_mw"] = _pairs(args.vpa, "--vpa") if args.vpa else None
    table = {"name": "command_line", **{k: v for k, v in given.items() if v is not None}}
    return [spectrum_id.targets_from_table(table, "command line")]


def _utc_date() -> str:
    import datetime

    return datetime.datetime.now(datetime.UTC).strftime("%Y-%m-%d")


def _tool_spectrum_command(args) -> str:
    """The command line that regenerates one spectrum file, as recorded in it."""
    parts = ["hav-sim", "tool-spectrum"] + ([args.condition] if args.condition else [])
    flags = ("targets", "blow_rate", "a_rms", "a_hw", "vpa", "model", "fit", "grip", "push", "stage", "params")
    for flag in (*flags, "prior", "regularization", "weights"):
        value = getattr(args, flag)
        if value is not None:
            parts.append(f"--{flag.replace('_', '-')} {value}")
    parts += ["-o", str(args.output), "--force"]
    return " ".join(parts)


COMMANDS = {
    "sweep": cmd_sweep,
    "fit": cmd_fit,
    "fit-tool": cmd_fit_tool,
    "sensitivity": cmd_sensitivity,
    "modes": cmd_modes,
    "validate": cmd_validate,
    "frf": cmd_frf,
    "handle": cmd_handle,
    "run": cmd_run,
    "analyze": cmd_analyze,
    "vpa": cmd_vpa,
    "exposure": cmd_exposure,
    "tool-spectrum": cmd_tool_spectrum,
}


class Terminated(KeyboardInterrupt):
    """SIGTERM or SIGHUP (kill, timeout, a closed terminal, a container stop).

    A KeyboardInterrupt, so that it unwinds exactly like Ctrl-C: every open log is closed
    with its footer and marked incomplete on the way out.
    """

    def __init__(self, signum: int):
        super().__init__(f"stopped by {signal.Signals(signum).name}")
        self.signum = signum


def _on_signal(signum, frame) -> None:
    from hav_sim.io import mcap_log

    for sig in _SIGNALS:  # a second signal must not interrupt the log's closing
        signal.signal(sig, signal.SIG_IGN)
    mcap_log.interrupt(KeyboardInterrupt() if signum == signal.SIGINT else Terminated(signum))


_SIGNALS = (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)
_WARNED: list[str] = []


def _one_line_warning(message, category, filename, lineno, file=None, line=None) -> None:
    # Python's default shows the source line; a user needs the message, once.
    text = " ".join(str(message).split())
    if text not in _WARNED:
        _WARNED.append(text)
        print(f"hav-sim: warning: {text}", file=sys.stderr)


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``hav-sim`` console script."""
    # Signal handlers can only be set from the main thread (an embedding caller may not be).
    main_thread = threading.current_thread() is threading.main_thread()
    previous = {sig: signal.signal(sig, _on_signal) for sig in _SIGNALS} if main_thread else {}
    _WARNED.clear()
    try:
        with warnings.catch_warnings():
            warnings.showwarning = _one_line_warning
            return _main(argv)
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)


def _main(argv: list[str] | None) -> int:
    try:
        args = build_parser().parse_args(argv)
        return COMMANDS[args.command](args)
    except HavSimError as exc:
        print(f"hav-sim: error: {exc}", file=sys.stderr)
        return 2
    except Terminated as exc:
        print(f"hav-sim: {exc}", file=sys.stderr)
        return 128 + exc.signum
    except KeyboardInterrupt:
        print("hav-sim: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:
        return 0
    except OSError as exc:  # the file system refused (full, read-only, gone): not a bug; its words, one line
        where = exc.filename if exc.filename is not None else "the file system"
        print(f"hav-sim: error: {where}: {outputs.reason(exc)}", file=sys.stderr)
        return 2
    except Exception as exc:  # a bug, not bad input: still one line unless asked
        if os.environ.get("HAV_SIM_DEBUG"):
            traceback.print_exc()
        print(
            f"hav-sim: internal error: {type(exc).__name__}: {exc} (set HAV_SIM_DEBUG=1 for a traceback)",
            file=sys.stderr,
        )
        return 1


if __name__ == "__main__":
    sys.exit(main())
