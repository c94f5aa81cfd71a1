"""The commands on a hand-arm model in the frequency domain: ``modes``, ``frf``, ``validate``, ``sensitivity``,
``fit`` (identification from measured responses) and ``handle`` (the bare handle on the shaker fixture)."""

from __future__ import annotations

import csv
import sys
from pathlib import Path

import numpy as np

from hav_sim import progress, validate
from hav_sim.cli import _progress
from hav_sim.cli._output import _print_json, _publish_report, _report_folder
from hav_sim.cli._progress import add_progress_option
from hav_sim.cli._parser import _band, _band_option, _deprecated_option, _model_options, _pairs, _parameter_set
from hav_sim.errors import HavSimError
from hav_sim.frequency.biodynamics import frf_document
from hav_sim.frequency.fixture import handle_design, handle_document
from hav_sim.io import outputs
from hav_sim.model import assembly, linear, modal, params, registry
from hav_sim.model.assembly import parameter_sources as _source


def add_modes(sub) -> None:
    p = sub.add_parser("modes", help="natural and damped frequencies of a hand-arm model (handle clamped)")
    _model_options(p)
    p.add_argument("--json", action="store_true", help="print JSON")


def add_frf(sub) -> None:
    p = sub.add_parser("frf", help="DPMI, apparent mass and transmissibility on a prescribed handle")
    _model_options(p)
    _band_option(p, old_edges=True)
    p.add_argument("--points", type=int, default=500, help="number of log-spaced frequencies (default 500)")
    out = p.add_mutually_exclusive_group()
    out.add_argument("--json", action="store_true", help="print JSON")
    out.add_argument("--csv", action="store_true", help="print CSV")


def add_validate(sub) -> None:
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


def add_sensitivity(sub) -> None:
    p = sub.add_parser("sensitivity", help="logarithmic sensitivity of the responses to each parameter (Eq. 4.25)")
    _model_options(p)
    p.add_argument("--step", type=float, default=0.2, help="relative parameter change (default 0.2, as the thesis)")
    p.add_argument(
        "--threshold", type=float, default=0.11, help="|S| below which a parameter is insensitive (default 0.11)"
    )
    _band_option(p, old_edges=True, what=" of the responses")
    add_progress_option(p)
    p.add_argument("--json", action="store_true", help="print JSON")


def add_fit(sub) -> None:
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
    bases = ("combined", "dpmi", "transmissibility", "all")
    p.add_argument(
        "--basis",
        choices=bases,
        default="combined",
        help="error function: combined (default), DPMI only (alpha_1 = 0), transmissibility only "
        "(alpha_2 = 0), or all three compared in the report",
    )
    _deprecated_option(p, "--variant", "--basis", "basis", choices=bases)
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
    add_progress_option(p)
    p.add_argument("--json", action="store_true", help="print JSON")


def add_handle(sub) -> None:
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


def cmd_modes(args) -> int:
    """``hav-sim modes``: the natural and damped frequencies, handle clamped."""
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
    """``hav-sim frf``: DPMI, apparent mass and transmissibility, as a table, CSV or JSON."""
    lo, hi = _band(args)
    validate.count("--points", args.points, 2, validate.MAX_FRF_POINTS)
    asm = assembly.handle_driven(args.model, _parameter_set(args))
    doc = frf_document(asm, np.geomspace(lo, hi, args.points))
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
    """``hav-sim handle``: the bare handle on the fixture, or with ``--design`` the f_n a measurement needs."""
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


PLOT_SUFFIXES = (".png", ".svg", ".pdf")


def cmd_validate(args) -> int:
    """``hav-sim validate``: the driving-point impedance against the ISO 10068:2012 range."""
    from hav_sim.fit import iso10068

    if args.all == (args.model is not None):
        raise HavSimError("validate: give a MODEL or --all (every shipped hand-arm model), not both or neither")
    if args.all and (args.axis or args.params or any(v is not None for v in (args.basis, args.grip, args.push))):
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


def cmd_sensitivity(args) -> int:
    """``hav-sim sensitivity``: the logarithmic sensitivity of the responses to each parameter."""
    from hav_sim.frequency import sensitivity

    if not 0 < args.step < 1:
        raise HavSimError(f"--step: must lie between 0 and 1, got {args.step:g}")
    ps = _parameter_set(args)
    if ps is None:
        raise HavSimError(f"model {args.model!r}: sensitivity needs a parameter file (--params)")
    name = args.model if args.model in registry.HAND_ARM_MODELS else registry.model_file(args.model).stem
    lo, hi = _band(args)
    freqs = np.geomspace(lo, hi, 200)
    with _progress.shown(args):
        doc = sensitivity.study(args.model, ps, freqs, args.step, args.threshold)
    doc["model"], doc["parameters"] = name, ps.path.name
    if args.json:
        _print_json(doc)
        return 0
    print(
        f"{name} ({ps.path.name}): max |S| over the masses' responses, {lo:g}-{hi:g} Hz, {100 * args.step:g} % change"
    )
    for symbol, value in doc["ranking"]:
        flag = "  insensitive" if value <= args.threshold else ""
        print(f"  {symbol:6s} {value:7.3f}{flag}")
    print(f"insensitive (|S| <= {args.threshold:g}): {', '.join(doc['insensitive'])}")
    return 0


def cmd_fit(args) -> int:
    """``hav-sim fit``: identify the parameters from measured responses, optionally written and reported."""
    from hav_sim.fit import identify

    if args.output is not None:
        outputs.check_target(args.output, args.force, "--output")
    folder = _report_folder(args.report, args.force) if args.report is not None else None
    # the options first: cheap to check, and a bad one should not wait for a large target file
    identify.check_options(args.starts, args.seed)
    characteristic = identify.characteristic_option(args.characteristic)
    weights = _pairs(args.weights, "--weights")
    targets = _fit_targets(args)
    name, start = _fit_start(args)
    fixed = tuple(s.strip() for s in (args.fixed or "").split(",") if s.strip())
    variants = identify.VARIANTS if args.basis == "all" else (args.basis,)
    results = {}
    with _progress.shown(args):
        for v, step in zip(variants, progress.parts(*[1] * len(variants))):
            with step:
                results[v] = identify.fit(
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
    result = results[variants[0]]
    if args.output:
        identify.write_parameter_file(result, args.model, Path(args.output), targets, args.force)
    ev_modes = identify.fitted_modes(args.model, start, result.values)
    doc = _fit_document(name, result, results, ev_modes)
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


def _fit_start(args) -> tuple[str, params.ParameterSet]:
    """The model's name and the start parameter set of ``fit``: ``--start``, or the model's default set."""
    path = registry.model_file(args.model)
    name = args.model if args.model in registry.HAND_ARM_MODELS else path.stem
    start = params.load(args.start) if args.start else params.select(registry.params_dir(path), name)
    if start is None:
        raise HavSimError(f"--start: model {args.model!r} has no default parameter file; give one")
    return name, start


def _fit_document(name: str, result, results: dict, ev_modes) -> dict:
    """The JSON summary of a fit (docs/reference/cli.md): the first variant's result, every variant's cost."""
    return {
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


def _fit_targets(args):
    from hav_sim.fit import identify, iso10068

    if args.targets == iso10068.NAME:
        return iso10068.fit_targets(args.model, args.axis)
    if args.axis is not None:
        raise HavSimError(f"--axis: only with the {iso10068.NAME} target (allowed: no --axis with a targets file)")
    return identify.read_targets(args.targets)


def _fit_verdict(result) -> str:
    from hav_sim.fit.identify import USABLE_RMS

    how = "converged" if result.status > 0 else "did not converge"
    use = (
        f"usable (every fitted response within {100 * USABLE_RMS:g} % rms)"
        if result.usable
        else f"not usable (a fitted response is off by more than {100 * USABLE_RMS:g} % rms)"
    )
    return f"{how} after {result.evaluations} evaluations: {result.message} The fit is {use}."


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
    lines += _fit_report_tables(result, results, ev_modes)
    lines += ["", "![targets vs fit](fit.png)", ""]
    (rep / "report.md").write_text("\n".join(lines))


def _fit_report_tables(result, results: dict, ev_modes) -> list[str]:
    """The Markdown tables of a fit report after the errors: variants compared, parameters, modes."""
    lines = []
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
    return lines


#: Each command's parser and function, by name.
SUBCOMMANDS = {
    "modes": (add_modes, cmd_modes),
    "frf": (add_frf, cmd_frf),
    "validate": (add_validate, cmd_validate),
    "sensitivity": (add_sensitivity, cmd_sensitivity),
    "fit": (add_fit, cmd_fit),
    "handle": (add_handle, cmd_handle),
}
