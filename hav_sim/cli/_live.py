"""The live view: ``run``'s ``--live``, ``--port`` and ``--live-hold``, and ``layout`` (a Foxglove layout)."""

from __future__ import annotations

import contextlib
import functools
import math
import sys
from pathlib import Path

from hav_sim.cli._output import _print_json
from hav_sim.cli import _signals
from hav_sim.errors import HavSimError
from hav_sim.io import outputs


def add_live_options(p) -> None:
    """``run``'s options of the live view."""
    p.add_argument(
        "--live",
        action="store_true",
        help="also serve the run over the Foxglove WebSocket protocol while it is logged (needs hav-sim[live]); "
        "after the run, its last state stays served until Ctrl-C (see --live-hold)",
    )
    p.add_argument("--port", type=int, metavar="N", help="port of --live (default 8765; 0: any free port)")
    p.add_argument(
        "--live-hold",
        type=float,
        metavar="S",
        help="with --live: after the run, keep serving its last state for S seconds (default: until Ctrl-C)",
    )


@contextlib.contextmanager
def live_view(args):
    """The live server the run's log mirrors to while the block runs, or None without ``--live``."""
    if not args.live:
        for flag, value in (("--port", args.port), ("--live-hold", args.live_hold)):
            if value is not None:
                raise HavSimError(f"{flag}: only with --live")
        yield None
        return
    if args.live_hold is not None and not (math.isfinite(args.live_hold) and args.live_hold >= 0):
        raise HavSimError(f"--live-hold: must be a time >= 0 s, got {args.live_hold!r}")
    from hav_sim.io import live

    with live.serving(live.DEFAULT_PORT if args.port is None else args.port, field="--port") as server:
        print(f"hav-sim: live view at {server.url} (Foxglove: Open connection, Foxglove WebSocket)", file=sys.stderr)
        yield server


def serving_run(command):
    """``run`` with ``--live``: its log mirrored to a live server, which then holds the run's last state.

    The server starts before the scenario loads (a client may connect while the model is
    built) and stops when the command ends, however it ends (an error, Ctrl-C, SIGTERM).
    """

    @functools.wraps(command)
    def run(args) -> int:
        with live_view(args) as server:
            code = command(args)
            if server is not None and code in (0, 3):  # the run finished (3: its energy ledger did not close)
                hold(server, args.live_hold)
        return code

    return run


def hold(server, seconds: float | None) -> None:
    """After the run: serve its last state for ``seconds`` (None: until Ctrl-C); an interrupt ends it quietly."""
    if _stop_signal_came():
        return  # as the log closed (it stays whole); serving on would outlive the user's stop
    how = "until Ctrl-C" if seconds is None else f"for {seconds:g} s"
    if seconds != 0:
        print(f"hav-sim: the run is done; its last state stays at {server.url} {how}", file=sys.stderr)
    with contextlib.suppress(KeyboardInterrupt):  # Ctrl-C (or SIGTERM, SIGHUP) is how the hold ends
        server.hold(seconds)


def _stop_signal_came() -> bool:
    """Whether Ctrl-C, SIGTERM or SIGHUP already came: ``hav-sim`` then ignores the next ones."""
    return bool(_signals.STOPPED)


def add_layout(sub) -> None:
    p = sub.add_parser(
        "layout",
        help="write a Foxglove layout for hav-sim logs and live runs (3D scene, handle, arm and tool plots)",
        description="Write a Foxglove layout: the 3D scene beside plots of the handle acceleration and force, the "
        "arm, the energy ledger and, for tools, the blows. Import it in Foxglove under Layouts, Import from file; "
        "it opens recorded logs and 'hav-sim run --live' alike.",
    )
    p.add_argument("-o", "--output", metavar="PATH", help="the layout file (default hav-sim-layout.json)")
    p.add_argument("--force", action="store_true", help="overwrite an existing layout file")
    p.add_argument("--json", action="store_true", help="print what was written as JSON")


def cmd_layout(args) -> int:
    """``hav-sim layout``: write the Foxglove layout of hav-sim logs."""
    from hav_sim.io import foxglove_layout

    path = Path(args.output if args.output is not None else foxglove_layout.DEFAULT_NAME)
    outputs.write_text(path, foxglove_layout.layout_json(), args.force, what="--output")
    doc = foxglove_layout.layout()
    if args.json:
        _print_json(
            {
                "path": str(path),
                "panels": sorted(doc["configById"]),
                "topics": sorted(foxglove_layout.topics()),
                "plotted": sorted(f"{topic}.{field}" for topic, field in foxglove_layout.plotted()),
            }
        )
        return 0
    print(f"wrote {path}: {len(doc['configById'])} panels; in Foxglove: Layouts, Import from file")
    return 0


#: Each command's parser and function, by name.
SUBCOMMANDS = {
    "layout": (add_layout, cmd_layout),
}
