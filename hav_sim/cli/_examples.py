"""The command of the shipped examples: ``examples`` (list them, copy them into a folder)."""

from __future__ import annotations

from hav_sim.cli._output import _print_json
from hav_sim.errors import HavSimError


def add_examples(sub) -> None:
    p = sub.add_parser(
        "examples",
        help="list the shipped example scenarios, or copy them into a folder",
        description="List the shipped scenarios (hav-sim run NAME runs one), or copy them, and the files "
        "they name, into a folder to edit. Examples: 'hav-sim examples'; 'hav-sim examples --copy my_scenarios'.",
    )
    p.add_argument("--copy", metavar="DIR", help="copy every shipped scenario into DIR (created if need be)")
    p.add_argument("--force", action="store_true", help="with --copy: overwrite files of the same name in DIR")
    p.add_argument("--json", action="store_true", help="print JSON")


def cmd_examples(args) -> int:
    """``hav-sim examples``: the shipped scenarios by name, or a copy of them in a folder."""
    from hav_sim.scenario import shipped

    if args.force and args.copy is None:
        raise HavSimError("--force: only with --copy DIR")
    if args.copy is not None:
        written = shipped.copy(args.copy, args.force)
        if args.json:
            _print_json({"copied": [str(p) for p in written]})
        else:
            print(f"copied {len(written)} files into {args.copy}; run one with: hav-sim run {args.copy}/<name>.toml")
        return 0
    rows = [(name, shipped.describe(shipped.find(name))) for name in shipped.names()]
    if args.json:
        _print_json({"folder": str(shipped.folder()), "scenarios": [{"name": n, "about": d} for n, d in rows]})
        return 0
    width = max(len(n) for n, _ in rows)
    for name, about in rows:
        print(f"{name:{width}s}  {about}")
    print("\nrun one by its name, e.g. 'hav-sim run shaker_bent_arm'; 'hav-sim examples --copy DIR' to edit them")
    return 0


#: Each command's parser and function, by name.
SUBCOMMANDS = {
    "examples": (add_examples, cmd_examples),
}
