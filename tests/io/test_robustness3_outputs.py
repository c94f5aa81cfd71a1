"""Regression tests of issue 24, "Robustness, round 3", share "outputs".

No write lands on a name the run did not create; an output that cannot be written (a
read-only or virtual file system, a full disk, a folder or link in the way) is one line,
``<field>: cannot write <path>: <reason>``, and leaves nothing behind; temporary files of
killed runs are removed by the next writer. Each test failed on the code before the fix.
"""

from __future__ import annotations

import builtins
import errno
import io
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import matplotlib.figure
import numpy as np
import pytest

from helpers import ROOT
from hav_sim import cli, scenario
from hav_sim.io import _mcap_writer, mcap_log, outputs
from hav_sim.cli import _entry as cli_entry
from hav_sim.cli import _output as cli_output
from hav_sim.runner import pipeline
from hav_sim.errors import HavSimError
from hav_sim.io.mcap_log import Channel, Group, LogWriter, read_log

SCENARIO = ROOT / "scenarios" / "shaker_bent_arm.toml"
SHORT = ("--duration", "0.2", "--settle", "0")
GROUPS = [Group("/hav/force", (Channel("grip_force", "N"),))]
ENOSPC = os.strerror(errno.ENOSPC)


def _cli(capsys, *args) -> tuple[int, str]:
    """Run the CLI in this process; return the status and stderr."""
    rc = cli.main([str(a) for a in args])
    return rc, capsys.readouterr().err


def _one_line_error(err: str, *words: str) -> None:
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("hav-sim: error:"), err
    assert "internal error" not in err and "Errno" not in err, err
    for w in words:
        assert w in lines[0], (w, lines[0])


def _names(folder: Path) -> list[str]:
    return sorted(p.name for p in folder.iterdir())


def _dead_pid() -> int:
    proc = subprocess.Popen(["true"])
    proc.wait()
    return proc.pid


def _start_run(tmp_path: Path, out: Path) -> subprocess.Popen:
    """A long ``run --force`` onto ``out`` in a fresh process, once its temporary log grows."""
    text = SCENARIO.read_text().replace("duration_s = 10.0", "duration_s = 60.0")
    (tmp_path / "long.toml").write_text(text)
    proc = subprocess.Popen(
        [sys.executable, "-m", "hav_sim", "run", str(tmp_path / "long.toml"), "-o", str(out), "--force"]
        + ["--no-progress"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        cwd=tmp_path,
        env={**os.environ, "PYTHONPATH": str(ROOT)},  # this checkout's hav_sim, whatever is installed
    )
    tmp = out.parent / f".{out.name}.{proc.pid}.tmp"
    deadline = time.time() + 60
    while (not tmp.exists() or tmp.stat().st_size < 100_000) and time.time() < deadline:
        time.sleep(0.05)
    assert tmp.exists(), proc.stderr.read() if proc.poll() is not None else "no temporary log"
    return proc


# ---------------------------------------------------------------- the incomplete-log name


def test_incomplete_log_never_overwrites_a_users_file(tmp_path):
    """An interrupted --force log goes to a fresh name when <stem>.incomplete.mcap is taken."""
    path = tmp_path / "a.mcap"
    with LogWriter(path, GROUPS, sample_rate_hz=100.0, metadata={}) as w:
        w.write_block(0.0, {"/hav/force": np.ones((10, 1))})
    good = path.read_bytes()
    user = mcap_log.partial_path(path)
    user.write_bytes(b"the user's own file")
    w = LogWriter(path, GROUPS, sample_rate_hz=100.0, metadata={}, force=True)
    w.write_block(0.0, {"/hav/force": np.zeros((5, 1))})
    w.close(complete=False, reason="stopped")
    assert user.read_bytes() == b"the user's own file" and path.read_bytes() == good
    assert w.path == tmp_path / "a.incomplete-2.mcap" and not read_log(w.path).complete


def test_sigterm_during_force_run_keeps_a_users_incomplete_file(tmp_path):
    """SIGTERM during run --force: the partial log takes a fresh name; the user's file is untouched."""
    out = tmp_path / "t.mcap"
    out.write_bytes(b"an older log")
    user = tmp_path / "t.incomplete.mcap"
    user.write_bytes(b"not a log at all")
    proc = _start_run(tmp_path, out)
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 128 + signal.SIGTERM, err
    assert user.read_bytes() == b"not a log at all" and out.read_bytes() == b"an older log"
    fresh = tmp_path / "t.incomplete-2.mcap"
    assert str(fresh) in err and not read_log(fresh).complete
    assert not [n for n in _names(tmp_path) if n.startswith(".")]


# ---------------------------------------------------------------- unwritable places


def _sweep_file(tmp_path: Path) -> Path:
    path = tmp_path / "sw.toml"
    path.write_text(
        f'scenario = "{SCENARIO}"\n[grid]\n"excitation.a_hw" = [2.5]\n'
        '"simulation.duration_s" = [0.2]\n"simulation.settle_s" = [0.0]\n'
    )
    return path


@pytest.mark.parametrize(
    "args, target",
    [
        (["run", SCENARIO, *SHORT, "--no-progress", "-o", "/proc/hav-x.mcap"], "/proc/hav-x.mcap"),
        (["run", SCENARIO, *SHORT, "--no-progress", "-o", "/sys/hav/a/x.mcap"], "/sys/hav/a/x.mcap"),
        (["vpa", SCENARIO, "--compare", *SHORT, "-o", "/sys/hav-x.mcap"], "/sys/hav-x.mcap"),
        (["validate", "bent_arm", "--plot", "/sys/hav-x.png"], "/sys/hav-x.png"),
        (["fit", "missing.csv", "-o", "/proc/hav-p.toml"], "/proc/hav-p.toml"),
        (["fit", "missing.csv", "--report", "/sys/hav-rep"], "/sys/hav-rep"),
        (["fit-tool", "missing.toml", "-o", "/proc/hav-p.toml"], "/proc/hav-p.toml"),
        (["tool-spectrum", "high_speed_78N", "-o", "/sys/hav-s.toml"], "/sys/hav-s.toml"),
        (["tool-spectrum", "high_speed_78N", "--plot", "/proc/hav-s.png"], "/proc/hav-s.png"),
        (["analyze", "missing.mcap", "--report", "/proc/hav-rep"], "/proc/hav-rep"),
        (["sweep", "SWEEP", "-o", "/proc/hav-sweep"], "/proc/hav-sweep"),
    ],
)
def test_unwritable_output_is_refused_before_any_work(tmp_path, capsys, args, target):
    """/proc and /sys refuse new files even to root: one line, before the work, not an OSError."""
    args = [_sweep_file(tmp_path) if a == "SWEEP" else a for a in args]
    t0 = time.perf_counter()
    rc, err = _cli(capsys, *args)
    assert rc == 2 and time.perf_counter() - t0 < 5
    _one_line_error(err, f"cannot write {target}:")


@pytest.mark.parametrize("kind", ["folder", "link", "user file"])
def test_lock_path_in_the_way_is_one_line_and_never_written_through(tmp_path, capsys, kind):
    """A folder, a link or a user's file named like the lock: refused; the link's target untouched."""
    victim = tmp_path / "victim.txt"
    victim.write_bytes(b"precious")
    lock = tmp_path / ".a.mcap.lock"
    {"folder": lambda: lock.mkdir(), "link": lambda: lock.symlink_to(victim)}.get(
        kind, lambda: lock.write_bytes(b"my notes\n")
    )()
    before = _names(tmp_path)
    rc, err = _cli(capsys, "run", SCENARIO, *SHORT, "--no-progress", "-o", tmp_path / "a.mcap")
    assert rc == 2
    _one_line_error(err, f"cannot write {tmp_path / 'a.mcap'}:", str(lock))
    assert _names(tmp_path) == before and victim.read_bytes() == b"precious"
    if kind == "user file":
        assert lock.read_bytes() == b"my notes\n"


# ---------------------------------------------------------------- a full disk


class _FullFile(io.FileIO):
    """A file on a disk that is full after ``limit`` bytes."""

    limit = 0

    def write(self, data) -> int:
        if self.tell() + len(data) > self.limit:
            raise OSError(errno.ENOSPC, ENOSPC)
        return super().write(data)


def _full_disk_for_logs(monkeypatch, limit: int) -> None:
    """Every new MCAP log's file fills the disk at ``limit`` bytes."""
    real = builtins.open

    def fake_open(file, mode="r", *args, **kwargs):
        if mode != "xb":
            return real(file, mode, *args, **kwargs)
        raw = _FullFile(file, "x")
        raw.limit = limit
        return io.BufferedWriter(raw)

    monkeypatch.setattr(_mcap_writer, "open", fake_open, raising=False)


@pytest.fixture(scope="module")
def log_size(tmp_path_factory) -> int:
    out = tmp_path_factory.mktemp("size") / "a.mcap"
    assert cli.main(["run", str(SCENARIO), *SHORT, "--no-progress", "-o", str(out)]) == 0
    return out.stat().st_size


@pytest.mark.parametrize("where", ["attachments", "blocks", "footer"])
@pytest.mark.parametrize("force", [False, True])
def test_full_disk_during_run_leaves_nothing_behind(tmp_path, capsys, monkeypatch, log_size, where, force):
    """ENOSPC while a log is written: one line; no partial .mcap, .tmp, .lock or new folder."""
    limit = {"attachments": 100, "blocks": log_size // 2, "footer": log_size - 200}[where]
    _full_disk_for_logs(monkeypatch, limit)
    out = tmp_path / "new" / "sub" / "a.mcap"
    if force:
        out.parent.mkdir(parents=True)
        out.write_bytes(b"an older log")
    extra = ["--force"] if force else []
    rc, err = _cli(capsys, "run", SCENARIO, *SHORT, "--no-progress", "-o", out, *extra)
    assert rc == 2
    _one_line_error(err, f"output: cannot write {out}: {ENOSPC}")
    if force:
        assert _names(out.parent) == ["a.mcap"] and out.read_bytes() == b"an older log"
    else:
        assert _names(tmp_path) == []


def _full_disk_for_figures(monkeypatch) -> None:
    def fake_savefig(self, fname, *args, **kwargs):
        Path(fname).write_bytes(b"\x89PNG half a figure")
        raise OSError(errno.ENOSPC, ENOSPC)

    monkeypatch.setattr(matplotlib.figure.Figure, "savefig", fake_savefig)


def test_full_disk_while_a_plot_is_saved(tmp_path, capsys, monkeypatch):
    """validate --plot on a full disk: one line, no temporary file, no lock, no new folder."""
    _full_disk_for_figures(monkeypatch)
    out = tmp_path / "figs" / "v.png"
    rc, err = _cli(capsys, "validate", "bent_arm", "--plot", out)
    assert rc == 2
    _one_line_error(err, f"--plot: cannot write {out}: {ENOSPC}")
    assert _names(tmp_path) == []


def test_full_disk_while_a_report_is_written(tmp_path, capsys, monkeypatch, log_size):
    """analyze --report on a full disk: one line; the report folder and its hidden folder are gone."""
    log = tmp_path / "a.mcap"
    pipeline.run_scenario(scenario.load(SCENARIO).with_overrides(duration_s=0.3, settle_s=0.0), log)
    _full_disk_for_figures(monkeypatch)
    rep = tmp_path / "rep"
    rc, err = _cli(capsys, "analyze", log, "--report", rep, "--no-model")
    assert rc == 2
    _one_line_error(err, f"--report: cannot write {rep}: {ENOSPC}")
    assert _names(tmp_path) == ["a.mcap"]


def test_full_disk_while_a_text_file_is_written(tmp_path, monkeypatch):
    """Parameter and spectrum files (outputs.write_text) on a full disk: one line, nothing left."""

    def fake_write_text(self, text, *args, **kwargs):
        with builtins.open(self, "w") as f:
            f.write(text[:10])
        raise OSError(errno.ENOSPC, ENOSPC)

    monkeypatch.setattr(Path, "write_text", fake_write_text)
    out = tmp_path / "p.toml"
    with pytest.raises(HavSimError, match=f"^--output: cannot write {out}: {ENOSPC}$"):
        outputs.write_text(out, "x = 1\n" * 100, False, "--output")
    assert _names(tmp_path) == []


def test_full_disk_during_a_sweep_case(tmp_path, capsys, monkeypatch):
    """sweep on a full disk: one line naming the case log; no partial log, lock or folder left."""
    _full_disk_for_logs(monkeypatch, 100_000)
    out = tmp_path / "sw"
    rc, err = _cli(capsys, "sweep", _sweep_file(tmp_path), "-o", out)
    assert rc == 2
    err = "\n".join(line for line in err.splitlines() if not line.startswith("cases:"))  # the progress bar
    _one_line_error(err, f"output: cannot write {out / 'case_0000.mcap'}: {ENOSPC}")
    assert _names(tmp_path) == ["sw.toml"]


def test_other_file_system_errors_are_one_line(capsys, monkeypatch):
    """An OSError from any file operation is the environment, not a bug: one line, no 'internal error'."""

    def refuse(args):
        raise PermissionError(errno.EACCES, os.strerror(errno.EACCES), "/somewhere/file")

    monkeypatch.setitem(cli_entry.COMMANDS, "modes", refuse)
    rc, err = _cli(capsys, "modes", "bent_arm")
    assert rc == 2
    _one_line_error(err, "/somewhere/file: Permission denied")


# ---------------------------------------------------------------- leftovers of killed runs


def test_temporary_file_of_a_killed_force_run_is_removed_by_the_next(tmp_path, capsys):
    """kill -9 during run --force leaves .<name>.<pid>.tmp; the next writer of that output removes it."""
    out = tmp_path / "k.mcap"
    out.write_bytes(b"an older log")
    proc = _start_run(tmp_path, out)
    proc.kill()
    proc.communicate(timeout=60)
    assert f".k.mcap.{proc.pid}.tmp" in _names(tmp_path) and out.read_bytes() == b"an older log"
    rc, err = _cli(capsys, "run", SCENARIO, *SHORT, "--no-progress", "-o", out, "--force")
    assert rc == 0, err
    assert not [n for n in _names(tmp_path) if n.startswith(".")] and read_log(out).complete


def test_hidden_report_folder_of_a_dead_run_is_removed(tmp_path):
    """A report's hidden folder carries its pid; the next report into the folder removes a dead one's."""
    stale = tmp_path / f".report.{_dead_pid()}.tmp"
    stale.mkdir()
    (stale / "dpmi.png").write_bytes(b"half")
    cli_output._publish_report(tmp_path, lambda tmp: (tmp / "report.md").write_text("# report\n"))
    assert _names(tmp_path) == ["report.md"]


# ---------------------------------------------------------------- dangling links


@pytest.mark.parametrize("command", ["run", "validate"])
def test_dangling_link_output_says_so(tmp_path, capsys, command):
    """An output name that is a link to nothing: one line saying so, not 'File exists'."""
    link = tmp_path / ("a.mcap" if command == "run" else "a.png")
    target = tmp_path / "gone" / "b"
    link.symlink_to(target)
    args = ["run", SCENARIO, *SHORT, "--no-progress", "-o", link] if command == "run" else None
    args = args or ["validate", "bent_arm", "--plot", link]
    for force in ([], ["--force"]):
        rc, err = _cli(capsys, *args, *force)
        assert rc == 2
        _one_line_error(err, str(link), "symbolic link", "does not exist", "remove the link")
    assert os.readlink(link) == str(target) and _names(tmp_path) == [link.name]
