"""The commands of a tool: ``fit-tool`` (calibrate a free-running tool) and ``tool-spectrum`` (identify a
handle spectrum from published levels)."""

from __future__ import annotations

import json
import sys

from hav_sim import __version__, progress
from hav_sim.cli import _progress
from hav_sim.cli._output import _print_json
from hav_sim.cli._progress import add_progress_option
from hav_sim.cli._parser import _deprecated_option, _model_options, _pairs, _parameter_set
from hav_sim.errors import HavSimError
from hav_sim.io import outputs
from hav_sim.model import assembly


def add_fit_tool(sub) -> None:
    p = sub.add_parser("fit-tool", help="calibrate a free-running tool to measured handle vibration (Table 5.1)")
    p.add_argument("spec", nargs="?", help="calibration spec (TOML; default: the chipping hammer's fit_tool.toml)")
    p.add_argument("--free", metavar="SYM,...", help="tool parameters to fit (default: the spec's subset)")
    _deprecated_option(p, "--params", "--free", "free", metavar="SYM,...")  # --params is a parameter FILE elsewhere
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
    p.add_argument(
        "--freeze",
        action="store_true",
        help="freeze SPEC before its held-out runs: write <spec>.freeze.toml (hash, UTC time, selection history); "
        "no fit (--force: freeze a changed spec anew)",
    )
    p.add_argument(
        "--history", action="append", metavar="TEXT", help="with --freeze: a selection-history entry (repeatable)"
    )
    p.add_argument("-o", "--output", metavar="PARAMS.toml", help="write the calibrated parameter file")
    p.add_argument("--default", action="store_true", help="mark the written file as the tool's default set")
    p.add_argument("--force", action="store_true", help="overwrite an existing output file")
    add_progress_option(p)
    p.add_argument("--json", action="store_true", help="print JSON")


def add_tool_spectrum(sub) -> None:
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
    add_progress_option(p)
    p.add_argument("--json", action="store_true", help="print JSON")


def cmd_fit_tool(args) -> int:
    """``hav-sim fit-tool``: calibrate a free-running tool to measured handle vibration."""
    from hav_sim.studies import tool_fit

    if args.freeze or args.history:
        return _freeze(args)
    if args.output is not None:
        outputs.check_target(args.output, args.force, "--output")
    bounds = dict(tool_fit.parse_bound_option(b) for b in args.bound or [])
    spec = tool_fit.load_spec(args.spec, args.free, args.start, args.max_evaluations, bounds)

    # the parts' sizes in runs: the trials' at the calibration conditions, then the predictions
    predictions = 0 if args.no_predict else len([c for c in spec.predict if c not in spec.calibrate])
    fitting, predicting = progress.parts(spec.max_evaluations * len(spec.calibrate), predictions)
    with _progress.shown(args) as bar:

        def trial_line(n, trial):
            values = ", ".join(f"{k} {v}" for k, v in tool_fit.value_texts(spec.start, trial.values).items())
            _progress.log_line(bar, f"trial {n}: cost {trial.cost:.4g} ({values})")

        with fitting:
            result = tool_fit.fit_tool(spec, args.workers, trial_line)
        if not args.no_predict:
            with predicting:
                tool_fit.predict(result, args.workers)
    if args.output:
        command = "hav-sim fit-tool " + " ".join(sys.argv[2:] if sys.argv[1:2] == ["fit-tool"] else [])
        tool_fit.write_calibrated(result, args.output, command.strip(), args.default, args.force)
    print(json.dumps(tool_fit.summary(result), indent=2) if args.json else tool_fit.text(result))
    return 0


def _freeze(args) -> int:
    """``hav-sim fit-tool --freeze SPEC``: freeze a calibration spec (no fit)."""
    from hav_sim.studies import tool_fit

    if not args.freeze:
        raise HavSimError("--history: only with --freeze (a selection-history entry of the freeze)")
    if args.spec is None:
        raise HavSimError("--freeze: give the calibration spec to freeze (hav-sim fit-tool --freeze SPEC)")
    given = [f for f in ("free", "start", "bound", "max_evaluations", "output") if getattr(args, f) is not None]
    if given:
        raise HavSimError(f"--freeze: freezes the spec as it is; --{given[0].replace('_', '-')} is not allowed with it")
    path = tool_fit.freeze_spec(args.spec, args.history or [], args.force)
    freeze = tool_fit.read_freeze(args.spec)
    if args.json:
        _print_json({"freeze_file": str(path), **freeze.provenance()})
    else:
        print(f"froze {args.spec} on {freeze.frozen_utc}: sha256 {freeze.spec_sha256} ({path})")
    return 0


def cmd_tool_spectrum(args) -> int:
    """``hav-sim tool-spectrum``: identify handle spectra from a_rms, a_hw and VPA targets."""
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
    found = []
    with _progress.shown(args):
        # one part per target, and the figure as two of them (it takes about as long)
        steps = progress.parts(*[1] * len(targets), *([2] if args.plot else []))
        for t, step in zip(targets, steps):
            with step:
                progress.report(0, 1, f"spectrum {t.name}")
                found.append(
                    percussion.identify_hammer(
                        t, asm, prior=args.prior, regularization=args.regularization, weights=weights
                    )
                )
        for s, o in zip(found, outs):
            if o is not None:
                spectrum_id.write(s, o, args.force, _tool_spectrum_command(args), _utc_date(), __version__)
        if args.plot:
            with steps[-1]:
                progress.report(0, 1, "figure")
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
    flags = ("targets", "blow_rate", "a_rms", "a_hw", "vpa", "model", "basis", "grip", "push", "stage", "params")
    for flag in (*flags, "prior", "regularization", "weights"):
        value = getattr(args, flag)
        if value is not None:
            parts.append(f"--{flag.replace('_', '-')} {value}")
    parts += ["-o", str(args.output), "--force"]
    return " ".join(parts)


#: Each command's parser and function, by name.
SUBCOMMANDS = {
    "fit-tool": (add_fit_tool, cmd_fit_tool),
    "tool-spectrum": (add_tool_spectrum, cmd_tool_spectrum),
}
