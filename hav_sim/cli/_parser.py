"""The parser of ``hav-sim``: one-line usage errors, finite numbers, old spellings that warn, the shared options."""

from __future__ import annotations

import argparse
import math

from hav_sim import validate
from hav_sim.cli._output import _deprecated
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

    def format_help(self) -> str:  # noqa: D102
        # argparse rewraps an epilog into one paragraph; the examples keep one command a line
        epilog, self.epilog = self.epilog, None
        try:
            text = super().format_help()
        finally:
            self.epilog = epilog
        return text + (f"\n{epilog}\n" if epilog else "")


class _Deprecated(argparse.Action):
    """An old spelling kept for one release: stores its value as the new spelling does, and warns once.

    Hidden from the help (only the new spelling is documented); ``use`` names the new spelling
    for the warning ``hav-sim: warning: --OLD is deprecated; use --NEW``.
    """

    def __init__(self, option_strings, dest, use: str, **kwargs):
        self.use = use
        kwargs.setdefault("help", argparse.SUPPRESS)
        kwargs.setdefault("default", argparse.SUPPRESS)  # the new spelling's default stands
        super().__init__(option_strings, dest, **kwargs)

    def __call__(self, parser, namespace, values, option_string=None):
        _deprecated(option_string, self.use)
        setattr(namespace, self.dest, values)


def _deprecated_option(p: argparse.ArgumentParser, old: str, new: str, dest: str, **kwargs) -> None:
    """``old``, an earlier spelling of ``new`` (same ``dest``), kept working with a warning."""
    p.add_argument(old, action=_Deprecated, use=new, dest=dest, **kwargs)


#: The band of the frequency-domain commands when none is given, Hz.
DEFAULT_BAND = (2.5, 1000.0)


def _band_option(p: argparse.ArgumentParser, default=DEFAULT_BAND, old_edges: bool = False, what: str = "") -> None:
    """``--band F1 F2``, the one spelling of a frequency band; ``old_edges`` adds the deprecated --fmin/--fmax."""
    shown = f"{default[0]:g} {default[1]:g}"
    p.add_argument(
        "--band",
        type=float,
        nargs=2,
        default=None if old_edges else default,
        metavar=("F1", "F2"),
        help=f"frequency band{what}, Hz (default {shown})",
    )
    if old_edges:
        for edge in ("--fmin", "--fmax"):
            _deprecated_option(p, edge, "--band F1 F2", edge[2:], type=float, default=None)


def _band(args, default=DEFAULT_BAND) -> tuple[float, float]:
    """The band of a command with the deprecated --fmin/--fmax: the edges given, in the user's spelling."""
    if args.fmin is None and args.fmax is None:
        return validate.band("--band", *(args.band or default))
    if args.band is not None:
        raise HavSimError("--band: give --band F1 F2 or the deprecated --fmin/--fmax, not both")
    lo = default[0] if args.fmin is None else args.fmin
    hi = default[1] if args.fmax is None else args.fmax
    return validate.band("--fmin/--fmax", lo, hi)  # named as typed: the user gave these flags


def _model_options(p: argparse.ArgumentParser, nargs: str | None = None, default: str | None = None) -> None:
    what = f"{', '.join(registry.HAND_ARM_MODELS)}, or the path of your own MJCF model"
    if default is None:
        p.add_argument("model", nargs=nargs, help=what)
    else:
        p.add_argument("--model", default=default, help=f"{what} (default {default})")
    p.add_argument(
        "--basis", choices=params.BASES, help="identification basis of the parameter set (default: combined)"
    )
    _deprecated_option(p, "--fit", "--basis", "basis", choices=params.BASES)
    p.add_argument("--grip", type=float, metavar="N", help="grip force, N (default 30; off the tables: interpolated)")
    p.add_argument("--push", type=float, metavar="N", help="push force, N (default 50; off the tables: interpolated)")
    p.add_argument(
        "--stage",
        choices=("before_sensitivity", "after_sensitivity"),
        help="Table 4.4 combined columns: before or after the sensitivity analysis (default after)",
    )
    p.add_argument("--params", metavar="FILE", help="a parameter file to use instead of --basis/--grip/--push")


def _parameter_set(args) -> params.ParameterSet | None:
    if args.model in registry.HOLDER_MODELS:
        raise HavSimError(
            f"model: {args.model!r} is a holder, not a hand-arm model; use 'hav-sim handle' "
            f"or one of {', '.join(registry.HAND_ARM_MODELS)}"
        )
    if args.params:
        if any(v is not None for v in (args.basis, args.grip, args.push, args.stage)):
            raise HavSimError("--params: give either a parameter file or --basis/--grip/--push/--stage, not both")
        return params.load(args.params)
    for flag, value, which in (("--grip", args.grip, "grip_n"), ("--push", args.push, "push_n")):
        if value is not None:
            validate.hand_force(flag, value, which)
    return params.at_force(args.model, args.grip, args.push, basis=args.basis, stage=args.stage)


def _pairs(text: str | None, what: str) -> dict[str, float]:
    return validate.pairs(text, what)  # one parser: a repeated key is an error, not "last wins"
