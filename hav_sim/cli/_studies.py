"""The command of many runs: ``sweep``."""

from __future__ import annotations

import json
from pathlib import Path

from hav_sim import validate
from hav_sim.cli import _progress
from hav_sim.cli._output import _print_json
from hav_sim.cli._progress import add_progress_option


def add_sweep(sub) -> None:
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
    add_progress_option(p)
    p.add_argument(
        "--json", action="store_true", help="print the table's and summary's paths and the summary as JSON (no bar)"
    )


#: The bar of ``sweep`` (on a terminal): the cases finished, of all.
SWEEP_BAR = "{desc}: {percentage:3.0f}%|{bar:24}| {n:.0f}/{total:.0f} [{elapsed}<{remaining}]"


def cmd_sweep(args) -> int:
    """``hav-sim sweep``: run every case of a sweep file and tabulate the results."""
    from hav_sim.studies import sweep

    out = (
        validate.output_path("sweep -o", args.output)
        if args.output is not None
        else Path("logs") / Path(args.sweep).stem
    )
    # the bar is drawn at the first report, once the sweep is valid: a bad one stays one line
    with _progress.shown(args, bar_format=SWEEP_BAR):
        table = sweep.run(
            args.sweep,
            out,
            args.workers,
            executor=args.executor,
            scheduler=args.scheduler,
            scheduler_timeout_s=args.scheduler_timeout,
            force=args.force,
        )
    summary = table.parent / "summary.json"
    if args.json:
        _print_json({"table": str(table), "summary_file": str(summary), "summary": json.loads(summary.read_text())})
    else:
        print(f"wrote {table}, {summary}")
    return 0


#: Each command's parser and function, by name.
SUBCOMMANDS = {
    "sweep": (add_sweep, cmd_sweep),
}
