"""Sizes bounded before anything is allocated or forked: workers, cases, hand forces, tool
parameters, stepping memory."""

from __future__ import annotations

from collections.abc import Callable

from typing import Any

import numpy as np

from hav_sim.errors import HavSimError
from hav_sim.validate._core import MAX_MEMORY_BYTES, MAX_STEPS, fail, nonnegative, positive

# --- robustness round 3: sweeps and workers ---
#: Worker processes (sweep, fit-tool): never more than this, whatever the machine.
MAX_WORKERS = 64
#: Worker processes per usable CPU core: a case is one single-threaded MuJoCo rollout, so
#: more than a few per core only adds memory and switching, never speed.
WORKERS_PER_CORE = 4
#: Memory set aside per worker process: the interpreter with MuJoCo, numpy and scipy
#: (about 140 MB) and one case's arrays (about 375 MB peak for a 10 s coupled-tool run).
WORKER_MEMORY_BYTES = 512 * 2**20
#: Cases in one sweep. Each case is validated before anything runs (about 7 ms each: 12
#: minutes at this bound), writes a log and a row, and is one line of results.csv; a grid
#: larger than this is a typo (a list of 1e4 values in two keys) rather than a study.
MAX_SWEEP_CASES = 100_000
#: How long a sweep tries to reach a Dask scheduler, s.
MAX_SCHEDULER_TIMEOUT_S = 3600.0


def _usable_cores() -> int:
    import os

    try:
        return len(os.sched_getaffinity(0))  # the cores this process may run on (a container's cpuset)
    except (AttributeError, OSError):
        return os.cpu_count() or 1


def _available_memory() -> int | None:
    """Bytes of memory available to new processes (Linux MemAvailable), or None if unknown."""
    try:
        with open("/proc/meminfo") as f:
            for line in f:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        pass
    return None


def max_workers() -> tuple[int, str]:
    """The most worker processes this machine takes, and the rule in words.

    ``min(MAX_WORKERS, WORKERS_PER_CORE x usable cores, available memory //
    WORKER_MEMORY_BYTES)``, and at least 1; the memory term is left out where the
    available memory cannot be read (not Linux).
    """
    cores = _usable_cores()
    terms = [(MAX_WORKERS, f"{MAX_WORKERS}"), (WORKERS_PER_CORE * cores, f"{WORKERS_PER_CORE} per core x {cores}")]
    free = _available_memory()
    if free is not None:
        per = f"{WORKER_MEMORY_BYTES >> 20} MiB"
        terms.append((free // WORKER_MEMORY_BYTES, f"{free / 2**30:.3g} GiB available / {per}"))
    top = max(1, min(n for n, _ in terms))
    return top, f"at most min({', '.join(why for _, why in terms)}) = {top} on this machine"


def workers(field: str, value: Any) -> int:
    """A number of worker processes, bounded by :func:`max_workers` before any is forked.

    Parameters
    ----------
    field : str
        The field, for the error message (``--workers``).
    value : Any
        The number of workers: an integer, not a boolean.

    Returns
    -------
    int
        The number as a Python int.

    Raises
    ------
    HavSimError
        ``"<field>: got <value> (allowed: an integer >= 1, at most min(...) = N on this machine)"``.
    """
    top, rule = max_workers()
    if not isinstance(value, (int, np.integer)) or isinstance(value, (bool, np.bool_)) or not 1 <= value <= top:
        raise fail(field, value, f"an integer >= 1, {rule}")
    return int(value)


def sweep_cases(field: str, n: int) -> int:
    """A sweep's number of cases, checked before the cases are expanded (a grid's product).

    Parameters
    ----------
    field : str
        The field, for the error message.
    n : int
        The number of cases the sweep would expand to.

    Returns
    -------
    int
        ``n``, unchanged.

    Raises
    ------
    HavSimError
        If ``n`` exceeds :data:`MAX_SWEEP_CASES`.
    """
    if n > MAX_SWEEP_CASES:
        raise HavSimError(
            f"{field}: {n:.4g} cases (allowed: at most {MAX_SWEEP_CASES} cases in one sweep; each is "
            "validated, run and logged: split the study into several sweeps or use fewer values)"
        )
    return n


def scheduler_timeout(value: Any) -> float:
    """``--scheduler-timeout``: a positive finite number of seconds, at most an hour.

    Parameters
    ----------
    value : Any
        The timeout, s.

    Returns
    -------
    float
        The timeout, s.

    Raises
    ------
    HavSimError
        If the value is not a positive finite number <= :data:`MAX_SCHEDULER_TIMEOUT_S`.
    """
    return positive("--scheduler-timeout", value, "s", MAX_SCHEDULER_TIMEOUT_S)


# --- robustness round 3: outputs ---


# --- robustness round 3: sizes and forces ---
#: Hand forces, N, and why each ends where it does. The thesis identified the hand-arm at
#: 10-50 N grip and 25-75 N push (Tables 4.10-4.13); beyond that the sets are extrapolated.
#: Grip: the maximum voluntary grip force of adults on a hand dynamometer is about 400-600 N
#: (the strongest men); a grip held on a vibrating handle cannot exceed it.
MAX_GRIP_N = 600.0
#: Push (feed) force: an operator leaning on a tool pushes with at most about his body's
#: weight; 500 N is a 51 kg operator's whole weight and several times the 50-150 N feed
#: forces of ISO 28927 tests and the thesis's 78 and 118 N.
MAX_PUSH_N = 500.0
HAND_FORCES = {
    "grip_n": (MAX_GRIP_N, "the maximum voluntary grip force of adults"),
    "push_n": (MAX_PUSH_N, "about an operator's body weight leaning on the tool"),
}


def hand_force(field: str, value: Any, which: str) -> float:
    """A grip (``which="grip_n"``) or push (``"push_n"``) force, N, within :data:`HAND_FORCES`.

    Parameters
    ----------
    field : str
        The field, for the error message.
    value : Any
        The force, N.
    which : {"grip_n", "push_n"}
        Which force it is; picks the upper bound and its reason.

    Returns
    -------
    float
        The force, N.

    Raises
    ------
    HavSimError
        If the force is not a finite number, is negative, or exceeds its bound.

    Examples
    --------
    >>> hand_force("grip_n", 30, "grip_n")
    30.0
    """
    top, why = HAND_FORCES[which]
    x = nonnegative(field, value, "N")
    if x > top:
        raise fail(field, value, f"0 to {top:g} N, {why}")
    return x


#: Physical ranges of the percussive-tool parameters (the chipping hammer's symbols, which a
#: tool model following its conventions shares), SI: symbol -> (lower, upper, why). These are
#: what a hand-held tool can have, far wider than the calibration's bounds (fit_tool.toml);
#: outside them the tool is not hand-held, and the auto timestep would need more memory
#: than a run may take (an unbounded seal force or stiffness, a striker of no mass).
TOOL_RANGES: dict[str, tuple[float, float, str]] = {
    "m_housing": (0.5, 40.0, "from a 1 kg chisel hammer's housing to a 40 kg breaker's"),
    "m_handle": (0.02, 10.0, "a handle alone up to a motor housing moulded to it"),
    "m_piston": (0.005, 2.0, "a light aluminium piston to a breaker's steel one"),
    "m_striker": (0.01, 5.0, "10 g (a riveting hammer's striker) to 5 kg (a heavy breaker's)"),
    "m_chisel": (0.05, 10.0, "a short chisel to a breaker's long steel"),
    "m_anvil": (0.1, 100.0, "the absorber's anvil (ISO 28927-10 Annex C)"),
    "k_mount": (1e3, 1e9, "an elastomer isolator at a few Hz to a bolted steel joint"),
    "c_mount": (0.1, 1e5, "an undamped to a heavily damped handle mount"),
    "k_impact": (1e6, 1e10, "the axial stiffness of steel parts in contact, EA/L"),
    "k_tip": (1e6, 1e10, "the axial stiffness of steel parts in contact, EA/L"),
    "k_buffer": (1e2, 1e8, "an elastomer ring to a metal stop"),
    "k_retainer": (1e3, 1e9, "an elastomer ring to a metal stop"),
    "k_absorber": (1e3, 1e8, "an energy absorber's column (ISO 28927-10 Annex C)"),
    "c_absorber": (1.0, 1e5, "a lightly to a heavily damped absorber"),
    "A_piston": (1e-4, 1e-2, "a cylinder bore of 11 to 113 mm"),
    "L_cushion": (5e-3, 0.5, "an air cushion 5 mm to 0.5 m long"),
    "p_0": (5e4, 2e5, "ambient air pressure, 0.5 bar (high altitude) to 2 bar"),
    "n_gas": (1.0, 5.0 / 3.0, "n_gas runs from isothermal to adiabatic monatomic gas; others are not physical"),
    "L_charge": (1e-3, 0.5, "an air charge of 1 mm to 0.5 m of cushion at 1 atm"),
    "r_crank": (2e-3, 0.1, "a crank radius of 2 to 100 mm"),
    "l_rod": (5e-3, 0.5, "a connecting rod of 5 to 500 mm"),
    "k_drive": (1e4, 1e9, "a drive train from a soft coupling to solid steel"),
    "c_drive": (0.1, 1e5, "an undamped to a heavily damped drive train"),
    "e_impact": (0.05, 1.0, "a coefficient of restitution, the contact law's floor to elastic"),
    "e_tip": (0.05, 1.0, "a coefficient of restitution, the contact law's floor to elastic"),
    "e_buffer": (0.05, 1.0, "a coefficient of restitution, the contact law's floor to elastic"),
    "e_retainer": (0.05, 1.0, "a coefficient of restitution, the contact law's floor to elastic"),
    "F_seal": (0.0, 200.0, "none to a squeezed O-ring, about 1 N per mm of a 60 mm bore's circumference"),
    "F_guide": (0.0, MAX_PUSH_N, "none to the whole feed force, which reaches the chisel through the guide"),
}


def tool_parameter(field: str, symbol: str, value_si: float, unit: str) -> None:
    """A tool parameter (SI value) inside its :data:`TOOL_RANGES` range; other symbols pass.

    Parameters
    ----------
    field : str
        The field, for the error message.
    symbol : str
        The parameter's symbol (``m_striker``, ``k_impact``).
    value_si : float
        Its value in SI units.
    unit : str
        Its SI unit, for the error message; empty for a dimensionless parameter.

    Returns
    -------
    None

    Raises
    ------
    HavSimError
        If the symbol has a range and the value lies outside it.
    """
    if symbol not in TOOL_RANGES:
        return
    lo, hi, why = TOOL_RANGES[symbol]
    if not lo <= value_si <= hi:
        raise HavSimError(
            f"{field}: {value_si:g}{unit and ' ' + unit} is outside its physical range "
            f"(allowed: {lo:g} to {hi:g}{unit and ' ' + unit}, {why})"
        )


def stepping(
    n_steps: float, block_steps: float, bytes_per_step: float, grid_bytes: float, cause: str | Callable[[], str]
) -> None:
    """Bound a run's steps, one block's stepping memory and the drive grid, before any is allocated.

    Parameters
    ----------
    n_steps : float
        Integration steps of the whole run.
    block_steps : float
        Steps held in memory at once (one block).
    bytes_per_step : float
        Bytes one step of a block takes.
    grid_bytes : float
        Bytes the drive grid takes.
    cause : str or callable
        What sets the timestep (a parameter, a force, ``simulation.timestep_s``); the error
        message starts with it. A callable is called only when a bound is exceeded (finding
        the cause may cost more than the check).

    Returns
    -------
    None

    Raises
    ------
    HavSimError
        If the steps exceed :data:`MAX_STEPS` or a block or the grid needs more than
        :data:`MAX_MEMORY_BYTES`.
    """
    block = block_steps * bytes_per_step
    if n_steps <= MAX_STEPS and block <= MAX_MEMORY_BYTES and grid_bytes <= MAX_MEMORY_BYTES:
        return
    cause = cause() if callable(cause) else cause
    raise HavSimError(
        f"{cause}: {n_steps:.3g} steps need about {max(block, grid_bytes) / 2**30:.3g} GiB "
        f"(allowed: at most {MAX_STEPS:.3g} steps and {MAX_MEMORY_BYTES / 2**30:g} GiB; "
        "a value that makes the timestep this small is outside what the model is for, or shorten duration_s)"
    )
