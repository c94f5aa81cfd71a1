"""The commands of a time-domain run: ``run`` (scenario to MCAP log), ``analyze`` (log to results),
``vpa`` (time vs frequency domain) and ``exposure`` (daily exposure A(8))."""

from __future__ import annotations

import sys
from pathlib import Path

from hav_sim import progress
from hav_sim.analysis.report import vpa_text as _vpa_table
from hav_sim.cli import _live
from hav_sim.cli._output import _WARNED, _print_json, _publish_report, _report_folder
from hav_sim.cli import _progress
from hav_sim.cli._parser import _band_option
from hav_sim.cli._progress import add_progress_option
from hav_sim.cli._signals import Terminated
from hav_sim.errors import HavSimError
from hav_sim.io import outputs


def add_run(sub) -> None:
    p = sub.add_parser("run", help="virtual shaker test: simulate a scenario and log it to MCAP")
    p.add_argument(
        "scenario",
        help="scenario file (TOML), e.g. scenarios/shaker_bent_arm.toml, or the name of a shipped scenario, "
        "e.g. shaker_bent_arm (hav-sim examples lists them)",
    )
    p.add_argument("-o", "--output", metavar="PATH", help="MCAP file (default logs/<scenario>-<UTC time>.mcap)")
    p.add_argument("--duration", type=float, metavar="S", help="override simulation.duration_s")
    p.add_argument("--settle", type=float, metavar="S", help="override simulation.settle_s")
    p.add_argument("--seed", type=int, metavar="N", help="override simulation.seed")
    p.add_argument(
        "--integrator", metavar="NAME", help="override simulation.integrator (RK4, Euler, implicitfast, implicit)"
    )
    p.add_argument("--timestep", type=float, metavar="S", help="override simulation.timestep_s")
    p.add_argument(
        "--plot-rate",
        type=float,
        metavar="HZ",
        help="override log.plot_rate_hz: rate of the anti-aliased plot topics /hav/plot/<group> "
        "(default about 500 Hz; divides the output rate by 1 to 100)",
    )
    _live.add_live_options(p)
    p.add_argument("--force", action="store_true", help="overwrite an existing output file")
    add_progress_option(p)
    p.add_argument("--json", action="store_true", help="print the run summary as JSON (no progress bar)")


def add_analyze(sub) -> None:
    p = sub.add_parser("analyze", help="FRFs, VPA in both domains and ISO 5349-1 values of a run log")
    p.add_argument("log", help="MCAP log written by 'hav-sim run'")
    _band_option(p, what=" of the overall values and FRFs")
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
    add_progress_option(p)
    p.add_argument("--json", action="store_true", help="print the JSON summary")


def add_vpa(sub) -> None:
    p = sub.add_parser(
        "vpa",
        help="vibration power absorption of a scenario: frequency domain, and with --compare the time domain",
        description="Without --compare: the model's VPA per substructure in the frequency domain, under the "
        "scenario's prescribed handle acceleration (no simulation; handle-driven one-axis scenarios). With "
        "--compare: a time-domain run of the scenario, and both domains on the same excitation.",
    )
    p.add_argument(
        "scenario",
        help="scenario file (TOML), or the name of a shipped scenario (hav-sim examples lists them)",
    )
    p.add_argument(
        "--compare",
        action="store_true",
        help="also run the time-domain simulation and compare both domains on the same excitation",
    )
    _band_option(p, what=" of the VPA")
    p.add_argument("--duration", type=float, metavar="S", help="override simulation.duration_s")
    p.add_argument("--settle", type=float, metavar="S", help="override simulation.settle_s")
    p.add_argument("--seed", type=int, metavar="N", help="override simulation.seed")
    p.add_argument("-o", "--output", metavar="PATH", help="keep the run's MCAP log here (default: a temporary file)")
    p.add_argument("--force", action="store_true", help="overwrite an existing output file")
    add_progress_option(p)
    p.add_argument("--json", action="store_true", help="print JSON")


def add_exposure(sub) -> None:
    p = sub.add_parser("exposure", help="daily vibration exposure A(8) (ISO 5349-1) and the EU 2002/44/EC verdict")
    p.add_argument(
        "tasks", nargs="+", metavar="AHV:HOURS", help="per task: vibration total value (m/s^2) and hours, e.g. 4.6:2"
    )
    p.add_argument("--json", action="store_true", help="print JSON")


ENERGY_RESIDUAL_LIMIT = 0.05
#: Sizes of the parts of ``analyze --report`` after the analysis (size 1), in rough seconds: figures, text.
REPORT_PARTS = (8, 1)
#: Sizes of the parts of ``vpa --compare``, in rough seconds: the run, its analysis.
COMPARE_PARTS = (3, 1)
#: The bar of ``run`` (on a terminal): simulated seconds, and how many per wall second.
RUN_BAR = "{desc}: {n:.2f}/{total:.2f} s |{bar}| {rate_noinv_fmt} simulated per wall second [{elapsed}<{remaining}]"


@_live.serving_run
def cmd_run(args) -> int:
    """``hav-sim run``: simulate a scenario into an MCAP log; an interrupted run keeps what it logged."""
    from hav_sim import scenario  # the simulation stack loads only when needed
    from hav_sim.runner import pipeline

    # a bare name that is no file here is a shipped scenario (the wheel carries them)
    scn = scenario.load(scenario.shipped.resolve(args.scenario)).with_overrides(
        duration_s=args.duration,
        settle_s=args.settle,
        seed=args.seed,
        integrator=args.integrator,
        timestep_s=args.timestep,
        plot_rate_hz=args.plot_rate,
    )
    out = outputs.check_target(args.output if args.output is not None else pipeline.default_output(scn), args.force)
    try:
        with _progress.shown(args, bar_format=RUN_BAR, unit="s", leave=True):
            summary = pipeline.run_scenario(scn, out, force=args.force)
    except KeyboardInterrupt as exc:
        from hav_sim.io import mcap_log

        why = str(exc) if isinstance(exc, Terminated) else "interrupted"
        print(
            f"hav-sim: {why}; the log up to there is in {mcap_log.final_path(out)}, marked incomplete", file=sys.stderr
        )
        return 128 + exc.signum if isinstance(exc, Terminated) else 130
    return _print_run_json(scn, summary) if args.json else _print_run(scn, summary)


def _energy_ok(summary) -> bool:
    """Whether the energy ledger closes (no energy put in: nothing to close)."""
    return summary.energy_closure is None or abs(summary.energy_closure) <= ENERGY_RESIDUAL_LIMIT


def _print_run_json(scn, summary) -> int:
    """``run --json``: the run summary as strict JSON (docs/explanation/cli-grammar.md); the status as the text's."""
    doc = {
        "scenario": scn.name,
        "path": str(summary.path),
        "complete": summary.complete,
        "reason": summary.reason,
        "a_rms": summary.a_rms,
        "a_hw": summary.a_hw,
        "level_at": "handle_after_settle" if scn.tool is not None else "applied",
        "duration_s": summary.duration_s,
        "wall_s": summary.wall_s,
        "energy_closure": summary.energy_closure,
        "energy_ok": _energy_ok(summary),
        "lines": list(summary.lines),
    }
    _print_json(doc)
    if not doc["energy_ok"]:
        print(
            f"hav-sim: warning: the energy ledger residual {100 * summary.energy_closure:+.3g} % exceeds "
            f"{100 * ENERGY_RESIDUAL_LIMIT:g} %: the results of {summary.path} are not trustworthy",
            file=sys.stderr,
        )
        return 3
    return 0


def _print_run(scn, summary) -> int:
    """Print what ``run`` wrote and found; the exit status: 3 when the energy ledger does not close."""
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
        if not _energy_ok(summary):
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


def cmd_analyze(args) -> int:
    """``hav-sim analyze``: FRFs, VPA and ISO 5349-1 values of a log, optionally a report."""
    from hav_sim import analysis

    folder = _report_folder(args.report, args.force) if args.report is not None else None
    # the parts' sizes in rough seconds: the figures take most of a report's time
    steps = progress.parts(1, *REPORT_PARTS) if folder is not None else progress.parts(1)
    with _progress.shown(args):
        with steps[0]:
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
            _publish_report(folder, lambda tmp: _write_report(result, tmp, *steps[1:]))
    if folder is not None and not args.json:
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


def _write_report(result: dict, folder: Path, figures, text) -> None:
    """The report of ``analyze --report`` into ``folder``: its figures, then report.md and summary.json."""
    from hav_sim.analysis import plots, report

    with figures:
        made = plots.make_figures(result, folder)
    with text:
        progress.report(0, 1, "report.md, summary.json")
        report.write_report(result, folder, made)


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
    """``hav-sim vpa``: the frequency-domain VPA of a scenario; with ``--compare``, the time domain beside it."""
    from hav_sim import scenario

    if not args.compare and args.output is not None:
        raise HavSimError("--output: only with --compare (plain vpa runs no simulation and writes no log)")
    scn = scenario.load(scenario.shipped.resolve(args.scenario)).with_overrides(
        duration_s=args.duration, settle_s=args.settle, seed=args.seed
    )
    if not args.compare:
        return _vpa_frequency(scn, args)
    return _vpa_compare(scn, args)


def _vpa_frequency(scn, args) -> int:
    """Plain ``vpa``: the model's VPA under the scenario's prescribed handle acceleration, line by line (Eq. 5.1)."""
    from hav_sim import validate
    from hav_sim.frequency import vpa
    from hav_sim.runner import pipeline

    if scn.model.axes or scn.model.drive != "handle":
        what = "three axes" if scn.model.axes else f"the {scn.model.drive}"
        raise HavSimError(
            f"vpa: scenario {scn.name!r} drives {what}; plain vpa takes handle-driven one-axis scenarios "
            "(use --compare: a time-domain run, analysed in both domains)"
        )
    lo, hi = validate.band("--band", *args.band)
    prep = pipeline.build(scn)  # the excitation as the run would prescribe it, without stepping
    exc = prep.excitation
    per_damper = vpa.line_power(prep.assembly, exc.frequencies_hz, exc.phasors, lo, hi)
    doc = {
        "scenario": scn.name,
        "domain": "frequency",
        "frequency_mw": {k: 1e3 * v for k, v in vpa.by_substructure(prep.assembly, per_damper).items()},
        "band_hz": [lo, hi],
    }
    if args.json:
        _print_json(doc)
        return 0
    print(f"{scn.name}: VPA in the frequency domain over {lo:g}-{hi:g} Hz (--compare adds the time domain)")
    for name, mw in doc["frequency_mw"].items():
        print(f"  {name:<12} {mw:10.3f} mW")
    return 0


def _vpa_compare(scn, args) -> int:
    """``vpa --compare``: VPA of one excitation in the time and the frequency domain."""
    import tempfile

    from hav_sim import analysis
    from hav_sim.runner import pipeline

    run, analysed = progress.parts(*COMPARE_PARTS)
    with tempfile.TemporaryDirectory() as tmp, _progress.shown(args):
        out = outputs.check_target(args.output if args.output is not None else Path(tmp) / "vpa.mcap", args.force)
        with run:
            pipeline.run_scenario(scn, out, force=args.force)
        with analysed:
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
    """``hav-sim exposure``: the daily exposure A(8) of tasks and the EU verdict."""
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


#: Each command's parser and function, by name.
SUBCOMMANDS = {
    "run": (add_run, cmd_run),
    "analyze": (add_analyze, cmd_analyze),
    "vpa": (add_vpa, cmd_vpa),
    "exposure": (add_exposure, cmd_exposure),
}
