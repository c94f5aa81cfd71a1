"""The parser of ``hav-sim``: one-line usage errors, finite numbers, the options of the model commands."""

from __future__ import annotations

import argparse
import math

from hav_sim import validate
from hav_sim.errors import HavSimError
from hav_sim.model import params, registry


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


def _pairs(text: str | None, what: str) -> dict[str, float]:
    return validate.pairs(text, what)  # one parser: a repeated key is an error, not "last wins"
