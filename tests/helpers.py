"""Shared helpers of the tests: import them with ``from helpers import ...``.

``reference_equations`` and ``reference_iso2012`` (beside this file) are the independent
implementations of the dissertation's and the standard's equations; they import neither
hav_sim nor mujoco. ``conftest.py`` keeps only pytest's hooks and fixtures.
"""

from __future__ import annotations

import contextlib
import io
import os
import subprocess
import sys
from pathlib import Path

import numpy as np

from hav_sim.model import params, registry

ROOT = Path(__file__).resolve().parent.parent


# MuJoCo coordinate (joint) -> thesis coordinate, per model.
BENT_DOFS = {
    "finger_z": "z_f",
    "palm_z": "z_p",
    "forearm_z": "z_fa",
    "upper_arm_z": "z_ua",
    "upper_arm_pitch": "theta_ua",
    "trunk_pitch": "theta_b",
}
EXTENDED_DOFS = {
    "finger_z": "z_f",
    "palm_z": "z_p",
    "forearm_z": "z_fa",
    "forearm_pitch": "theta_fa",
    "upper_arm_z": "z_ua",
    "upper_arm_pitch": "theta_ua",
    "trunk_pitch": "theta_b",
}


def parameter_files(model: str) -> list[Path]:
    """Every shipped parameter file of a model."""
    return sorted(registry.params_dir(registry.model_file(model)).glob("*.toml"))


def si_values(path: Path) -> dict[str, float]:
    return params.load(path).si()


def run_cli(*args: str, fresh: bool = False) -> subprocess.CompletedProcess:
    """Run the CLI as a user would, from the checkout, capturing status, stdout and stderr.

    In this process by default (``cli.main``, the console script's own entry point; starting
    an interpreter per call cost the suite minutes). ``fresh=True`` starts ``python -m
    hav_sim`` instead, for what only a new process shows: output written by C libraries
    straight to the file descriptors, import-time behaviour, exit codes set by the shell.
    """
    if fresh:
        return subprocess.run([sys.executable, "-m", "hav_sim", *args], capture_output=True, text=True, cwd=ROOT)
    from hav_sim import cli

    out, err, here = io.StringIO(), io.StringIO(), os.getcwd()
    os.chdir(ROOT)
    try:
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            try:
                rc = cli.main(list(args))
            except SystemExit as exc:  # argparse: --help, usage errors
                rc = exc.code if isinstance(exc.code, int) else int(exc.code is not None)
    finally:
        os.chdir(here)
    return subprocess.CompletedProcess(["hav-sim", *args], rc, out.getvalue(), err.getvalue())


def mini_scenario(duration_s: float = 0.5, settle_s: float = 0.25, extra: str = "") -> str:
    """Scenario TOML of a short bent-arm run under 2.5-500 Hz random excitation at a_hw 5 m/s^2.

    ``extra`` (more tables, such as a ``[log]``) is appended as it stands.
    """
    return (
        'name = "mini"\n[model]\nhand_arm = "bent_arm"\n'
        '[excitation]\ntype = "random"\nband_hz = [2.5, 500.0]\na_hw = 5.0\n'
        f"[simulation]\nduration_s = {duration_s!r}\nsettle_s = {settle_s!r}\n{extra}"
    )


def assert_rel(actual, desired, rtol: float, what: str = "") -> None:
    """Relative agreement measured against the largest entry (matrices with zeros)."""
    actual, desired = np.asarray(actual), np.asarray(desired)
    scale = np.max(np.abs(desired))
    err = np.max(np.abs(actual - desired)) / scale
    assert err <= rtol, f"{what}: relative error {err:.3g} > {rtol:g}"
