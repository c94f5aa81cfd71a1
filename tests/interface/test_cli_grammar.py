"""One CLI grammar (issue 27, item 3; docs/explanation/cli-grammar.md), held over the parser itself.

Walks ``build_parser()``: each concept has one flag in every command (an old spelling only as
a hidden alias that warns), every command takes ``--json`` and prints strict JSON, and every
command's help ends with examples that the parser accepts.
"""

from __future__ import annotations

import argparse
import contextlib
import io
import json
import shlex

import pytest

from helpers import ROOT, run_cli
from hav_sim.cli import build_parser

#: concept -> (its flag, spellings it must not have, attributes every use of the flag shares).
CONCEPTS = {
    "frequency band": ("--band", ("--fmin", "--fmax", "--frequency-band", "--freq-band"), {"nargs": 2}),
    "parameter file": ("--params", ("--param-file", "--parameters", "--parameter-file"), {"metavar": "FILE"}),
    "fit basis": ("--basis", ("--fit", "--variant"), {}),
    "JSON output": ("--json", ("--as-json", "--json-output"), {"nargs": 0}),
    "output path": ("--output", ("--out", "--output-file", "--output-dir", "--outdir"), {}),
    "overwrite": ("--force", ("--overwrite", "--clobber"), {"nargs": 0}),
    "seed": ("--seed", ("--random-seed", "--rng-seed"), {"type": int}),
    "duration": ("--duration", ("--duration-s", "--time"), {"metavar": "S"}),
    "settle time": ("--settle", ("--settle-s", "--settle-time"), {"metavar": "S"}),
}
#: (command, flag) spelt like a synonym but carrying another concept, and why.
OTHER_CONCEPTS = {("handle", "--fmax"): "one frequency (the highest a measurement must reach), not a band"}


def _commands() -> dict[str, argparse.ArgumentParser]:
    parser = build_parser()
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    return dict(sub.choices)


def _options(p: argparse.ArgumentParser):
    return [a for a in p._actions if a.option_strings and not isinstance(a, argparse._HelpAction)]


def _hidden(action) -> bool:
    return action.help == argparse.SUPPRESS


def _warning_of(command: argparse.ArgumentParser, action, flag: str) -> str:
    """What ``action`` prints on stderr when given on the command line as ``flag``."""
    from hav_sim.cli import _output

    _output._WARNED.clear()
    value = [] if action.nargs == 0 else "1" if action.nargs is None else ["1", "2"]
    err = io.StringIO()
    with contextlib.redirect_stderr(err):
        action(command, argparse.Namespace(), value, flag)
    _output._WARNED.clear()
    return err.getvalue()


def test_each_concept_has_one_flag_in_every_command():
    seen = {concept: 0 for concept in CONCEPTS}
    for name, command in _commands().items():
        for action in _options(command):
            for concept, (flag, synonyms, shared) in CONCEPTS.items():
                for old in set(action.option_strings) & set(synonyms):
                    if (name, old) in OTHER_CONCEPTS:
                        assert not _hidden(action), f"{name} {old}: a concept of its own is documented"
                        continue
                    # an old spelling: hidden from the help, and it names the new one when used
                    assert _hidden(action), f"{name}: {old} is a second spelling of {flag} ({concept})"
                    assert _warning_of(command, action, old).startswith(
                        f"hav-sim: warning: {old} is deprecated; use {flag}"
                    ), f"{name} {old}"
                if flag in action.option_strings and not _hidden(action):
                    seen[concept] += 1
                    long = [s for s in action.option_strings if s.startswith("--")]
                    assert long == [flag], f"{name}: {concept} spelt {action.option_strings}"
                    for key, value in shared.items():
                        assert getattr(action, key) == value, f"{name} {flag}: {key} {getattr(action, key)!r}"
    assert all(seen.values()), f"a concept no command has: {seen}"


def test_no_destination_has_two_visible_spellings():
    """The generic form: what a namespace attribute holds is typed one way in every command."""
    spellings: dict[str, set[str]] = {}
    for command in _commands().values():
        for action in _options(command):
            if not _hidden(action):
                spellings.setdefault(action.dest, set()).add(max(action.option_strings, key=len))
    assert {d: s for d, s in spellings.items() if len(s) > 1} == {}


def test_every_command_takes_json():
    for name, command in _commands().items():
        assert any("--json" in a.option_strings for a in _options(command)), name


def test_every_help_ends_with_examples_the_parser_accepts():
    parser = build_parser()
    for name, command in _commands().items():
        lines = command.format_help().rstrip().splitlines()
        examples = lines[lines.index("examples:") + 1 :]
        assert 1 <= len(examples) <= 2, f"{name}: {examples}"
        for line in examples:
            argv = shlex.split(line.split(">")[0])
            assert argv[:2] == ["hav-sim", name], line
            err = io.StringIO()
            with contextlib.redirect_stderr(err):
                parser.parse_args(argv[1:])  # an example in the grammar: no usage error ...
            assert "deprecated" not in err.getvalue(), line  # ... and no old spelling


def _strict(text: str):
    """``text`` parsed as strict JSON: NaN and Infinity are refused."""

    def refuse(word):
        raise AssertionError(f"not strict JSON: {word}")

    return json.loads(text, parse_constant=refuse)


@pytest.fixture(scope="module")
def small_run(tmp_path_factory):
    """``run --json`` of a 0.3 s shaker run: its document and its log."""
    log = tmp_path_factory.mktemp("grammar") / "r.mcap"
    res = run_cli("run", "shaker_bent_arm", "--duration", "0.3", "--settle", "0.05", "-o", str(log), "--json")
    assert res.returncode == 0, res.stderr
    return _strict(res.stdout), log


def test_run_json_is_the_summary(small_run):
    doc, log = small_run
    assert doc["path"] == str(log) and log.is_file() and doc["complete"] is True
    assert doc["duration_s"] == pytest.approx(0.3) and doc["energy_ok"] is True
    # the scenario's a_hw is 5.25 m/s^2 over 2.5-2500 Hz; a 0.25 s window's lines land close to it
    assert doc["a_hw"] == pytest.approx(5.25, rel=0.05)


@pytest.mark.parametrize(
    "argv",
    [
        ["modes", "bent_arm", "--json"],
        ["frf", "bent_arm", "--band", "10", "100", "--points", "5", "--json"],
        ["validate", "bent_arm", "--json"],
        ["examples", "--json"],
        ["exposure", "4:8", "--json"],
        ["handle", "--json"],
        ["handle", "--design", "--fmax", "500", "--json"],
        ["vpa", "shaker_bent_arm", "--duration", "0.6", "--settle", "0.1", "--json"],
    ],
    ids=lambda argv: " ".join(argv[:2]),
)
def test_reporting_commands_print_strict_json(argv):
    res = run_cli(*argv)
    assert res.returncode == 0, res.stderr
    assert isinstance(_strict(res.stdout), (dict, list))


def test_analyze_and_sweep_print_strict_json(small_run, tmp_path):
    _, log = small_run
    res = run_cli("analyze", str(log), "--no-model", "--json")
    assert res.returncode == 0, res.stderr
    assert _strict(res.stdout)["band_hz"] == [2.5, 1000.0]
    sweep = tmp_path / "one.toml"
    sweep.write_text(
        f'scenario = "{ROOT / "scenarios" / "shaker_bent_arm.toml"}"\n'
        '[[cases]]\n"simulation.duration_s" = 0.3\n"simulation.settle_s" = 0.05\n'
    )
    res = run_cli("sweep", str(sweep), "-o", str(tmp_path / "out"), "--json")
    assert res.returncode == 0, res.stderr
    doc = _strict(res.stdout)
    assert doc["summary"]["cases"] == 1 and (tmp_path / "out" / "results.csv").samefile(doc["table"])
    assert "cases:" not in res.stderr  # no progress bar under --json


def test_plain_vpa_is_the_frequency_domain_of_compare(tmp_path):
    """Plain ``vpa`` runs nothing; ``--compare``'s frequency domain of the same excitation equals it."""
    short = ("--duration", "0.4", "--settle", "0.1", "--band", "11", "499", "--json")  # edges off the lines
    plain = _strict(run_cli("vpa", "shaker_bent_arm", *short).stdout)
    both = _strict(run_cli("vpa", "shaker_bent_arm", "--compare", *short).stdout)
    assert plain["domain"] == "frequency" and "time_mw" not in plain
    for part, mw in both["frequency_mw"].items():
        assert plain["frequency_mw"][part] == pytest.approx(mw, rel=1e-9, abs=1e-12), part
    res = run_cli("vpa", "shaker_bent_arm", "-o", str(tmp_path / "v.mcap"))
    assert res.returncode == 2 and "--output: only with --compare" in res.stderr


def test_an_old_spelling_works_and_warns_once():
    new = run_cli("frf", "bent_arm", "--band", "10", "100", "--points", "5", "--json")
    old = run_cli("frf", "bent_arm", "--fmin", "10", "--fmax", "100", "--points", "5", "--json")
    assert old.returncode == 0 and old.stdout == new.stdout and new.stderr == ""
    assert old.stderr.splitlines() == [
        "hav-sim: warning: --fmin is deprecated; use --band F1 F2",
        "hav-sim: warning: --fmax is deprecated; use --band F1 F2",
    ]
    twice = run_cli("modes", "bent_arm", "--fit", "dpmi", "--fit", "dpmi", "--json")
    assert twice.stdout == run_cli("modes", "bent_arm", "--basis", "dpmi", "--json").stdout
    assert twice.stderr.splitlines() == ["hav-sim: warning: --fit is deprecated; use --basis"]


def test_old_spellings_reach_the_new_destinations():
    parser = build_parser()
    with contextlib.redirect_stderr(io.StringIO()):
        assert parser.parse_args(["fit", "t.csv", "--variant", "dpmi"]).basis == "dpmi"
        assert parser.parse_args(["fit-tool", "--params", "k_spring"]).free == "k_spring"
        assert parser.parse_args(["sensitivity", "bent_arm", "--fmax", "500"]).fmax == 500.0
    assert parser.parse_args(["fit", "t.csv"]).basis == "combined"
    assert parser.parse_args(["fit-tool", "--free", "k_spring"]).free == "k_spring"
