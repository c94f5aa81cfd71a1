"""The command of many hand-arm models at once: ``population``."""

from __future__ import annotations

from hav_sim.cli._output import _print_json
from hav_sim.errors import HavSimError
from hav_sim.io import outputs


def add_population(sub) -> None:
    p = sub.add_parser(
        "population",
        help="evaluate a population of hand-arm variants at once: percentile bands, share inside ISO 10068",
        description="Draw variants of a hand-arm model (hand forces, body or hand mass, log-normal spreads), "
        "evaluate them in batches in the frequency domain and report percentiles 5/25/50/75/95 of |DPMI|, "
        "|apparent mass|, transmissibilities and VPA per substructure, and the share inside the "
        "ISO 10068:2012 range per band.",
    )
    p.add_argument(
        "spec", metavar="SPEC|MODEL", help="a population spec (TOML), or a hand-arm model (its default population)"
    )
    p.add_argument("--n", type=int, metavar="N", help="variants (replaces the spec's; default 1000)")
    p.add_argument("--seed", type=int, help="random seed (replaces the spec's; default 1)")
    p.add_argument(
        "--executor",
        choices=("local", "dask"),
        default="local",
        help="local: this process, threads over chunks (default); dask: Dask, threaded unless --scheduler",
    )
    p.add_argument("--workers", type=int, help="threads or Dask workers (default: the cores, at most 4)")
    p.add_argument(
        "--chunk", type=int, metavar="N", help="variants per chunk (default: at most 2000, the same for every worker)"
    )
    p.add_argument(
        "--scheduler", metavar="ADDRESS", help="address of a running Dask scheduler (implies --executor dask)"
    )
    p.add_argument("--plot", metavar="FILE", help="write the figure (png, svg or pdf)")
    p.add_argument(
        "-o", "--output", metavar="FILE", help="write every variant (parameters, draws, |DPMI|, VPA) to FILE (.npz)"
    )
    p.add_argument("--force", action="store_true", help="overwrite --plot and --output files")
    p.add_argument("--json", action="store_true", help="print the report as JSON")


def cmd_population(args) -> int:
    """``hav-sim population``: draw, evaluate and summarise a population of hand-arm models."""
    from hav_sim.studies import population as pop

    if args.plot:
        outputs.check_target(args.plot, args.force, "--plot")
    if args.output:
        if not str(args.output).endswith(".npz"):
            raise HavSimError(f"--output: got {args.output!r} (allowed: a file name ending in .npz)")
        outputs.check_target(args.output, args.force, "--output")
    spec = pop.spec_of(args.spec, args.n, args.seed)
    result = pop.run(
        spec,
        executor=args.executor,
        workers=args.workers,
        chunk=args.chunk,
        scheduler=args.scheduler,
        keep_variants=bool(args.output),
    )
    doc = pop.document(result)
    if args.plot:
        from hav_sim.analysis import population_plots, spectrum_plots

        spectrum_plots.save(population_plots.population_figure(doc), args.plot, args.force)
    if args.output:
        pop.save_variants(result, args.output, args.force)
    if args.json:
        _print_json(doc)
    else:
        print(_text(doc))
    return 0


def _text(doc: dict) -> str:
    lines = [
        f"{doc['model']}: {doc['n']} variants ({doc['rejected']} rejected) on {doc['lines']} lines "
        f"{doc['frequency_hz'][0]:g}-{doc['frequency_hz'][-1]:g} Hz in {doc['compute_s']:.2f} s",
        f"  excitation: {doc['excitation']['kind']}, {doc['excitation']['a_rms_m_s2']:.3g} m/s^2 r.m.s. over the lines",
        "  VPA, mW        p5        p50       p95",
    ]
    for name, p in doc["percentiles"]["vpa_mw"].items():
        lines.append(f"  {name:<12} {p['p5']:9.3f} {p['p50']:9.3f} {p['p95']:9.3f}")
    iso = doc.get("iso10068")
    if iso:
        share = ", ".join(f"{f:g} Hz {100 * s:.0f} %" for f, s in zip(iso["frequency_hz"], iso["share_inside"]))
        lines.append(f"  inside the ISO 10068:2012 {iso['axis']}_h range: {share}")
        lines.append(f"  median inside in {sum(iso['median_inside'])}/{len(iso['median_inside'])} bands")
    return "\n".join(lines)


#: Each command's parser and function, by name.
SUBCOMMANDS = {
    "population": (add_population, cmd_population),
}
