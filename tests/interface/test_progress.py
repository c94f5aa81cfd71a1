"""Progress of long work (issue 27, item 4): reported per block, step or evaluation, shown only on a terminal.

The API's ``progress=`` callback sees monotonic counts that end at their total, in the
work's own unit (simulated seconds; the analysis's steps; model evaluations, counted here
independently by the assemblies the study builds); the results are the same with and
without it; ``hav-sim`` draws a bar on stderr when it is a terminal and nothing otherwise,
or with ``--json`` (stdout stays strict JSON).
"""

from __future__ import annotations

import contextlib
import io
import json
import math

import numpy as np
import pytest

import hav_sim as hs
from hav_sim import cli, progress
from hav_sim.errors import HavSimError
from hav_sim.model import assembly
from hav_sim.runner import pipeline
from helpers import mini_scenario

#: A 0.3 s run in blocks of 0.1 s: three blocks, so a report per block shows as three.
MINI = mini_scenario(0.3, 0.05, "[log]\nblock_s = 0.1\n")


class Recorder:
    """A progress callback that keeps every report."""

    def __init__(self):
        self.calls: list[tuple[float, float, str]] = []

    def __call__(self, done, total, what):
        self.calls.append((done, total, what))

    def check(self) -> float:
        """The total, after checking one total, counts that never go back, and the end at the total."""
        done = [d for d, _, _ in self.calls]
        totals = {t for _, t, _ in self.calls}
        assert len(totals) == 1, totals
        assert all(b >= a for a, b in zip(done, done[1:])), done
        assert done[-1] == self.calls[-1][1], done
        assert all(isinstance(w, str) and w for _, _, w in self.calls)
        return self.calls[-1][1]


@pytest.fixture(scope="module")
def mini(tmp_path_factory):
    folder = tmp_path_factory.mktemp("progress")
    (folder / "mini.toml").write_text(MINI)
    return folder


@pytest.fixture(scope="module")
def runs(mini):
    """The mini run with and without a progress callback: the two logs and the reports."""
    seen = Recorder()
    with_bar = hs.run(mini / "mini.toml", mini / "with.mcap", progress=seen)
    without = hs.run(mini / "mini.toml", mini / "without.mcap")
    return with_bar, without, seen


def test_run_reports_each_block_in_simulated_seconds(runs):
    _, _, seen = runs
    assert seen.check() == pytest.approx(0.3)
    # one report per 0.1 s block and one at the end: per block, never per step (~1e4 steps)
    assert len(seen.calls) == 3 + 1
    assert [d for d, _, _ in seen.calls[:3]] == pytest.approx([0.1, 0.2, 0.3])
    assert {w for _, _, w in seen.calls} == {"simulated"}


def test_run_logs_the_same_with_and_without_progress(runs):
    with_bar, without, _ = runs
    a, b = hs.read_log(with_bar), hs.read_log(without)
    assert sorted(a.channels) == sorted(b.channels)
    for name in a.channels:
        np.testing.assert_array_equal(a.channels[name], b.channels[name], err_msg=name)


def test_analyze_reports_its_steps_and_finds_the_same(runs):
    log = runs[1]
    seen = Recorder()
    found = hs.analyze(log, (2.5, 500.0), resolution_hz=10.0, model=False, progress=seen)
    assert seen.check() == 3 and [d for d, _, _ in seen.calls] == [1, 2, 3]
    plain = hs.analyze(log, (2.5, 500.0), resolution_hz=10.0, model=False)
    assert json.dumps(found.to_dict()) == json.dumps(plain.to_dict())  # every figure, to the last digit


def test_sensitivity_counts_its_model_evaluations(monkeypatch):
    built = []
    real = assembly.handle_driven
    monkeypatch.setattr(assembly, "handle_driven", lambda *a, **k: built.append(1) or real(*a, **k))
    seen = Recorder()
    found = hs.sensitivity("iso10068", progress=seen)  # the smallest model: 9 parameters
    # every model the study assembles is one evaluation: 1 + n, 1 + n and 1 + 8 n
    n = len(found["variation_effects"])
    assert n == 9 and seen.check() == len(built) == 3 + 10 * n
    assert len(seen.calls) == 3 * (n + 1)  # per parameter in each study, and each study's end


def test_sweep_counts_its_cases(mini, tmp_path):
    sweep = tmp_path / "two.toml"
    sweep.write_text(
        f'scenario = "{mini / "mini.toml"}"\n[[cases]]\n"simulation.seed" = 1\n[[cases]]\n"simulation.seed" = 2\n'
    )
    seen = Recorder()
    table = hs.sweep(sweep, tmp_path / "out", progress=seen)
    # per case, not per block: each case's own run reports nothing into the sweep's count
    assert seen.calls == [(0, 2, "cases"), (1, 2, "cases"), (2, 2, "cases")] and len(table["cases"]) == 2


def test_progress_true_draws_a_bar_on_stderr(runs, capsys):
    hs.analyze(runs[1], (2.5, 500.0), resolution_hz=10.0, model=False, progress=True)
    out, err = capsys.readouterr()
    assert out == "" and "analysis" in err and "%|" in err


def test_a_bad_callback_is_one_line_before_any_work(mini):
    one_line = r"^progress: got .* \(allowed: None, True .*progress\(done, total, what\)\)$"
    with pytest.raises(HavSimError, match=one_line):
        hs.run(mini / "mini.toml", mini / "never.mcap", progress=lambda t: None)  # the old progress(t)
    with pytest.raises(HavSimError, match="^progress: got 3"):
        hs.sensitivity("iso10068", progress=3)
    assert not (mini / "never.mcap").exists()


def test_parts_make_one_count_and_other_processes_are_not_heard(monkeypatch):
    seen = Recorder()
    with progress.reporting(seen):
        first, second = progress.parts(2, 1)
        with first:
            progress.report(0.5, 0.5, "a run")  # a part holding work of two counts never goes back
            progress.report(1, 3, "its analysis")
        with second:
            monkeypatch.setattr(progress.os, "getpid", lambda: -1)  # as in a forked pool worker
            progress.report(1, 1, "from a worker")
            monkeypatch.undo()
    assert seen.calls == [(2, 3, "a run"), (2, 3, "its analysis"), (2, 3, "its analysis"), (3, 3, "done")]
    assert seen.check() == 3


class Terminal(io.StringIO):
    """stderr as a terminal."""

    def isatty(self):
        return True


def _cli(stderr: io.StringIO, *args) -> tuple[int, str, str]:
    out = io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(stderr):
        rc = cli.main([str(a) for a in args])
    return rc, out.getvalue(), stderr.getvalue()


@pytest.fixture
def fast_bar(monkeypatch):
    """Bars that draw every report (tqdm otherwise waits 0.1 s between draws)."""
    real = progress.Bar.__init__
    monkeypatch.setattr(progress.Bar, "__init__", lambda self, **kw: real(self, mininterval=0, miniters=1, **kw))


def test_cli_draws_a_bar_on_a_terminal_only(runs, mini, fast_bar):
    log = runs[1]
    argv = ("analyze", log, "--band", "2.5", "500", "--resolution", "10", "--no-model")
    rc, text, err = _cli(Terminal(), *argv)
    assert rc == 0 and "a_hw" in text
    assert "100%|" in err and "analysis" in err  # the bar, drawn to its end
    rc, again, err = _cli(io.StringIO(), *argv)  # piped: the same output, no bar
    assert (rc, again, err) == (0, text, "")
    rc, _, err = _cli(Terminal(), *argv, "--no-progress")
    assert (rc, err) == (0, "")
    rc, out, err = _cli(Terminal(), "run", mini / "mini.toml", "-o", mini / "cli.mcap", "--force")
    assert rc == 0 and "simulated: 0.30/0.30 s" in err


def test_cli_json_mode_draws_nothing(runs, fast_bar):
    argv = ("analyze", runs[1], "--band", "2.5", "500", "--resolution", "10", "--no-model", "--json")
    rc, out, err = _cli(Terminal(), *argv)
    assert (rc, err) == (0, "")

    def strict(word):
        raise AssertionError(f"not strict JSON: {word}")

    doc = json.loads(out, parse_constant=strict)
    assert math.isfinite(doc["a_hw"])


def test_the_runner_reports_nothing_without_a_listener(mini):
    # no listener: the engine gets the caller's callback itself (None: no Python per block either)
    assert pipeline._each_block(None, 0.3) is None
    with progress.reporting(Recorder()):
        assert callable(pipeline._each_block(None, 0.3))
