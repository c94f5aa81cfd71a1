"""One validation layer: finite numbers, documented upper bounds, safe names, bounded reads.

Every check raises :class:`HavSimError` worded ``"<field>: got <value> (allowed: <what>)"``.
The bounds are stated in the README ("Limits and safety"); they are checked before
anything is allocated, so a request for terabytes fails at once instead of in the
allocator or the OOM killer.
"""

from __future__ import annotations

import math
import re
from pathlib import Path
from typing import Any

import numpy as np

from hav_sim.errors import HavSimError

MAX_DURATION_S = 3600.0  # simulated time of one run
MIN_TIMESTEP_S = 1e-7
MAX_OUTPUT_RATE_HZ = 1e6
MAX_STEPS = 2_000_000_000  # integration steps of one run (duration / timestep)
#: Peak memory per output sample: the excitation and its derived signals are held at the
#: output rate for the whole run (about 16 float64 arrays).
BYTES_PER_OUTPUT_SAMPLE = 128
MAX_MEMORY_BYTES = 4 * 2**30
MAX_FRF_POINTS = 100_000
MAX_TEXT_FILE_BYTES = 8 * 2**20  # scenario, sweep, parameter and target text files
MAX_NAME_CHARS = 100
MAX_A_HV_M_S2 = 1e4
MIN_HANDLE_FN_HZ = 1.0
MAX_HANDLE_FN_HZ = 1e5
MAX_EXPOSURE_HOURS = 24.0

_NAME = re.compile(r"[A-Za-z0-9][A-Za-z0-9._+-]*")


def show(value: Any) -> str:
    """A short one-line rendering of a bad value (numpy reprs span lines)."""
    text = " ".join(repr(value).split())
    return text if len(text) <= 60 else text[:57] + "..."


def is_real(value: Any) -> bool:
    """A real number, not a boolean (True m/s^2 is a typo, not a number)."""
    return isinstance(value, (int, float, np.integer, np.floating)) and not isinstance(value, (bool, np.bool_))


def fail(name: str, value: Any, allowed: str) -> HavSimError:
    """The one wording of a rejected value."""
    return HavSimError(f"{name}: got {show(value)} (allowed: {allowed})")


def finite(name: str, value: Any, allowed: str = "a finite number") -> float:
    try:
        ok = is_real(value) and math.isfinite(float(value))
    except OverflowError:  # an int beyond float's range, 10**400
        ok = False
    if not ok:
        raise fail(name, value, allowed)
    return float(value)


def positive(name: str, value: Any, unit: str = "", maximum: float | None = None) -> float:
    allowed = f"a positive finite number{' of ' + unit if unit else ''}"
    if maximum is not None:
        allowed += f" and <= {maximum:g}{' ' + unit if unit else ''}"
    x = finite(name, value, allowed)
    if x <= 0 or (maximum is not None and x > maximum):
        raise fail(name, value, allowed)
    return x


def nonnegative(name: str, value: Any, unit: str = "", maximum: float | None = None) -> float:
    allowed = f"a finite number >= 0{' ' + unit if unit else ''}"
    if maximum is not None:
        allowed += f" and <= {maximum:g}{' ' + unit if unit else ''}"
    x = finite(name, value, allowed)
    if x < 0 or (maximum is not None and x > maximum):
        raise fail(name, value, allowed)
    return x


def count(name: str, value: Any, minimum: int, maximum: int | None = None) -> int:
    allowed = f"an integer >= {minimum}" + (f" and <= {maximum}" if maximum is not None else "")
    if (
        not isinstance(value, (int, np.integer))
        or isinstance(value, (bool, np.bool_))
        or value < minimum
        or (maximum is not None and value > maximum)
    ):
        raise fail(name, value, allowed)
    return int(value)


def seed(value: Any) -> int:
    """A random seed: an integer >= 0."""
    return count("seed", value, 0)


def run_size(duration_s: float, output_rate_hz: float, timestep_s: float | None, where: str) -> None:
    """Bound a run's step count and memory before anything is allocated.

    ``timestep_s`` is None while it is still "auto"; call again once it is chosen.
    """
    samples = duration_s * output_rate_hz
    need = samples * BYTES_PER_OUTPUT_SAMPLE
    if need > MAX_MEMORY_BYTES:
        raise HavSimError(
            f"{where}.duration_s, output_rate_hz: {duration_s:g} s at {output_rate_hz:g} Hz needs about "
            f"{need / 2**30:.3g} GiB (allowed: at most {MAX_MEMORY_BYTES / 2**30:g} GiB, i.e. duration_s * "
            f"output_rate_hz <= {MAX_MEMORY_BYTES // BYTES_PER_OUTPUT_SAMPLE:d} samples)"
        )
    if timestep_s is not None and duration_s / timestep_s > MAX_STEPS:
        raise HavSimError(
            f"{where}.timestep_s: {timestep_s:g} s over {duration_s:g} s is {duration_s / timestep_s:.3g} steps "
            f"(allowed: at most {MAX_STEPS:.3g} steps; shorten duration_s or lengthen the timestep)"
        )


def grid_memory(n_steps: int, dt_s: float, need_bytes: float) -> None:
    """Bound the drive motion held on the integration grid (``n_steps`` steps of ``dt_s``)."""
    if n_steps > MAX_STEPS or need_bytes > MAX_MEMORY_BYTES:
        raise HavSimError(
            f"simulation.timestep_s: {n_steps:.3g} steps of {dt_s:.3g} s need about {need_bytes / 2**30:.3g} GiB "
            f"for the drive motion (allowed: at most {MAX_STEPS:.3g} steps and {MAX_MEMORY_BYTES / 2**30:g} GiB; "
            "a very stiff model makes the auto timestep tiny: check its stiffness values, or shorten duration_s)"
        )


def name(field: str, value: Any) -> str:
    """A name used in file names: letters, digits and ._+- only, so it cannot leave its folder."""
    if not isinstance(value, str) or len(value) > MAX_NAME_CHARS or not _NAME.fullmatch(value):
        raise fail(
            field,
            value,
            f"1 to {MAX_NAME_CHARS} letters, digits and . _ + - , starting with a "
            "letter or digit (it names the output file)",
        )
    return value


def output_path(field: str, path: str | Path) -> Path:
    """An output path given on the command line: non-empty, no control characters."""
    text = str(path)
    if not text.strip() or any(ord(c) < 32 or ord(c) == 127 for c in text):
        raise fail(field, text, "a non-empty path without control characters")
    return Path(text)


def read_text(path: str | Path, what: str, limit: int = MAX_TEXT_FILE_BYTES) -> str:
    """A UTF-8 text file, read no further than ``limit`` bytes (``/dev/zero`` never ends).

    Raises
    ------
    HavSimError
        If the file is missing, unreadable, too large, or not UTF-8 text.
    """
    path = Path(path)
    try:
        with open(path, "rb") as f:
            data = f.read(limit + 1)
    except FileNotFoundError:
        raise HavSimError(f"{what}: file {str(path)!r} does not exist") from None
    except IsADirectoryError:
        raise HavSimError(f"{what}: {str(path)!r} is a folder, not a file") from None
    except OSError as exc:
        raise HavSimError(f"{what}: cannot read {str(path)!r}: {exc.strerror}") from None
    if len(data) > limit:
        raise HavSimError(
            f"{what}: {str(path)!r} is larger than {limit / 2**20:g} MiB (allowed: a text file "
            f"of at most {limit / 2**20:g} MiB)"
        )
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise HavSimError(f"{what}: {str(path)!r} is not UTF-8 text (byte {exc.start}); save it as UTF-8") from None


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
    """A sweep's number of cases, checked before the cases are expanded (a grid's product)."""
    if n > MAX_SWEEP_CASES:
        raise HavSimError(
            f"{field}: {n:.4g} cases (allowed: at most {MAX_SWEEP_CASES} cases in one sweep; each is "
            "validated, run and logged: split the study into several sweeps or use fewer values)"
        )
    return n


def scheduler_timeout(value: Any) -> float:
    """``--scheduler-timeout``: a positive finite number of seconds, at most an hour."""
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
    """A grip (``which="grip_n"``) or push (``"push_n"``) force, N, within :data:`HAND_FORCES`."""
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
    """A tool parameter (SI value) inside its :data:`TOOL_RANGES` range; other symbols pass."""
    if symbol not in TOOL_RANGES:
        return
    lo, hi, why = TOOL_RANGES[symbol]
    if not lo <= value_si <= hi:
        raise HavSimError(
            f"{field}: {value_si:g}{unit and ' ' + unit} is outside its physical range "
            f"(allowed: {lo:g} to {hi:g}{unit and ' ' + unit}, {why})"
        )


def stepping(n_steps: float, block_steps: float, bytes_per_step: float, grid_bytes: float, cause: str) -> None:
    """Bound a run's steps, one block's stepping memory and the drive grid, before any is allocated.

    ``cause`` names what sets the timestep (a parameter, a force, ``simulation.timestep_s``).
    """
    block = block_steps * bytes_per_step
    if n_steps <= MAX_STEPS and block <= MAX_MEMORY_BYTES and grid_bytes <= MAX_MEMORY_BYTES:
        return
    raise HavSimError(
        f"{cause}: {n_steps:.3g} steps need about {max(block, grid_bytes) / 2**30:.3g} GiB "
        f"(allowed: at most {MAX_STEPS:.3g} steps and {MAX_MEMORY_BYTES / 2**30:g} GiB; "
        "a value that makes the timestep this small is outside what the model is for, or shorten duration_s)"
    )


# --- robustness round 3: logs ---

#: A block may start this many sample periods off the end of the block before it (float
#: rounding of t0 + n / fs is ~1e-12 of a period; a dropped, doubled or shifted block is
#: at least one sample off).
BLOCK_TIME_TOLERANCE = 1e-3
#: The blocks' dt_s and the channel's sample_rate_hz agree to rounding (the writer stores 1 / fs).
SAMPLE_RATE_RTOL = 1e-9
#: The SI unit hav-sim logs each quantity in, by the suffix of the channel name
#: (hav_sim.engine.simulate.channel_groups, hav_sim.engine.coupled.TOOL_CHANNELS): the analysis takes
#: every value as SI, so a unit edited to ``g`` would be read as m/s^2.
LOG_UNITS = (
    (re.compile(r".+_acc_[xyz]"), ("m/s^2",)),
    (re.compile(r".+_vel_[xyz]"), ("m/s",)),
    (re.compile(r".+_disp_[xyz]"), ("m",)),
    (re.compile(r".+_force_[xyz]"), ("N",)),
    (re.compile(r".+_rel_vel"), ("m/s", "rad/s")),  # a rotational damper's stretch rate is rad/s
    (re.compile(r".+_(power|w)"), ("W",)),
    (re.compile(r".+_j"), ("J",)),
    (re.compile(r".+_n"), ("N",)),
    (re.compile(r".+_m_s"), ("m/s",)),
    (re.compile(r".+_m"), ("m",)),
    (re.compile(r".+_pa"), ("Pa",)),
)
#: Fewer Welch segments (or periods) than this leave coherence biased towards 1 (exactly 1
#: for one segment) and say next to nothing about an FRF's scatter.
MIN_SEGMENTS = 8


def log_units(channel: str) -> tuple[str, ...]:
    """The SI units a hav-sim channel of this name is logged in; ``()`` for a name hav-sim does not define.

    Examples
    --------
    >>> log_units("grip_acc_z"), log_units("elbow_rot_rel_vel"), log_units("temperature")
    (('m/s^2',), ('m/s', 'rad/s'), ())
    """
    for pattern, units in LOG_UNITS:
        if pattern.fullmatch(channel):
            return units
    return ()


# --- robustness round 3: fits, spectra and plots ---
#: Starts of one ``hav-sim fit``: each is a full least-squares run (up to 600 residual
#: evaluations, about a second on the bent arm), so 1000 is already a long afternoon.
MAX_FIT_STARTS = 1000
#: Frequency rows of a fit target: the most ``hav-sim frf --points`` writes.
MAX_TARGET_ROWS = MAX_FRF_POINTS
#: Peak bytes of the fit's analytic Jacobian per frequency, fitted parameter and dof^2:
#: dD = dK - w^2 dM + i w dC is complex with real temporaries of the same shape.
BYTES_PER_FIT_TERM = 64
#: Measured characteristic (damped) frequencies given to ``fit``: at most this many, Hz.
MAX_CHARACTERISTIC = 100
MAX_CHARACTERISTIC_HZ = 1e4
#: A VPA target, mW: 100 W is about a resting adult's whole metabolic rate and ~70 times
#: the largest total the thesis measured (1464 mW, Table 5.6, high speed, 78 N); a hand-arm
#: system absorbing more would be burnt, not vibrated.
MAX_VPA_MW = 1e5
#: Lines of an identified tool spectrum (multiples of half the blow rate up to the band's
#: top): 20 000 lines up to 1000 Hz is a blow rate of 0.1 Hz, far below any percussive tool.
MAX_SPECTRUM_LINES = 20_000
#: Exit status of ``hav-sim validate --strict`` when a band lies outside the ISO range
#: (1 is an internal error, 2 bad input).
EXIT_OUTSIDE_RANGE = 3


def pairs(text: str | None, what: str) -> dict[str, float]:
    """``KEY=NUMBER,...`` as a dict: finite numbers, each key once (no silent "last one wins").

    Raises
    ------
    HavSimError
        On an item that is not KEY=NUMBER, an empty key, a non-finite number or a repeated key.
    """
    out: dict[str, float] = {}
    for item in (text or "").split(","):
        if not item.strip():
            continue
        key, sep, value = (s.strip() for s in item.partition("="))
        try:
            number = float(value)
        except ValueError:
            number = None
        if not sep or not key or number is None:
            raise fail(what, item, "KEY=NUMBER items separated by commas")
        if key in out:
            raise HavSimError(f"{what}: key {key!r} given twice (allowed: each key once)")
        out[key] = finite(f"{what}: {key}", number)
    return out


def frequencies(what: str, values: Any, maximum: float, most: int) -> tuple[float, ...]:
    """Distinct positive finite frequencies (Hz), at most ``most`` of them, each <= ``maximum``."""
    try:
        values = tuple(values)
    except TypeError:
        raise fail(what, values, "a list of frequencies in Hz") from None
    if len(values) > most:
        raise fail(what, f"{len(values)} frequencies", f"at most {most}")
    out = tuple(positive(what, f, "Hz", maximum) for f in values)
    if len(set(out)) != len(out):
        twice = next(f for f in out if out.count(f) > 1)
        raise HavSimError(f"{what}: {twice:g} Hz given twice (allowed: each frequency once)")
    return out


def fit_memory(n_freq: int, n_params: int, n_dof: int) -> None:
    """Bound the fit's Jacobian (frequencies x parameters x dof^2) before it is allocated."""
    need = float(n_freq) * n_params * n_dof**2 * BYTES_PER_FIT_TERM
    if need > MAX_MEMORY_BYTES:
        most = int(MAX_MEMORY_BYTES // (n_params * n_dof**2 * BYTES_PER_FIT_TERM))
        raise HavSimError(
            f"targets: {n_freq} frequencies x {n_params} parameters of a {n_dof}-dof model need about "
            f"{need / 2**30:.3g} GiB (allowed: at most {MAX_MEMORY_BYTES / 2**30:g} GiB, i.e. {most} "
            "frequencies for this model; thin the target or fix some parameters with --fixed)"
        )


def checked_psd(psd: Any, what: str = "psd"):
    """``psd(f)`` wrapped so every value it returns is checked finite and >= 0, shaped like ``f``.

    A negative PSD would give negative absorbed power and a NaN one a NaN result, both
    silently; the wrapper names the first bad value and its frequency instead.
    """
    if not callable(psd):
        raise fail(what, psd, "a function of frequency (Hz) returning (m/s^2)^2/Hz")

    def checked(f: np.ndarray) -> np.ndarray:
        value = psd(f)
        try:
            g = np.broadcast_to(np.asarray(value, dtype=float), np.shape(f))
        except (TypeError, ValueError):
            raise HavSimError(
                f"{what}: returned {show(value)} for {np.size(f)} frequencies "
                "(allowed: one number per frequency, in (m/s^2)^2/Hz)"
            ) from None
        bad = ~np.isfinite(g) | (g < 0)
        if np.any(bad):
            i = np.flatnonzero(bad.ravel())[0]
            raise HavSimError(
                f"{what}: returned {g.ravel()[i]:g} at {np.ravel(f)[i]:g} Hz "
                "(allowed: finite values >= 0 in (m/s^2)^2/Hz)"
            )
        return g

    return checked


# --- robustness round 3: scenarios, API and properties ---

#: Highest frequency an FRF, a VPA band or an API frequency may ask for: above the
#: Nyquist frequency of the highest output rate, and far below where w^2 overflows.
MAX_FREQUENCY_HZ = 1e6
#: Lowest such frequency: the line spacing of a 1000 s window, below every body mode
#: (and above where 1 / w overflows).
MIN_FREQUENCY_HZ = 1e-3
#: Output samples a run must hold after its settle time: the fewest ``analyze`` takes.
MIN_WINDOW_SAMPLES = 64


def band(field: str, lo: Any, hi: Any) -> tuple[float, float]:
    """A frequency band, Hz: finite, MIN_FREQUENCY_HZ <= lo < hi <= MAX_FREQUENCY_HZ."""
    allowed = f"{MIN_FREQUENCY_HZ:g} <= f1 < f2 <= {MAX_FREQUENCY_HZ:g} Hz"
    f1, f2 = finite(field, lo, allowed), finite(field, hi, allowed)
    if not MIN_FREQUENCY_HZ <= f1 < f2 <= MAX_FREQUENCY_HZ:
        raise fail(field, [lo, hi], allowed)
    return f1, f2


def is_integer(value: Any) -> bool:
    """An integer, numpy's included, not a boolean."""
    return isinstance(value, (int, np.integer)) and not isinstance(value, (bool, np.bool_))


def plain(value: Any) -> Any:
    """A numpy scalar as the Python value it holds (``np.float32(1)`` -> ``1.0``); anything else as it is."""
    if isinstance(value, np.bool_):
        return bool(value)
    if is_integer(value):
        return int(value)
    if is_real(value):
        return float(value)
    return value


def path_argument(field: str, value: Any) -> Path:
    """A path given to the API: a non-empty ``str`` or ``os.PathLike`` without NUL characters."""
    import os

    text = os.fspath(value) if isinstance(value, (str, os.PathLike)) else None
    if not isinstance(text, str) or not text.strip() or "\0" in text:
        raise fail(field, value, "a file path (str or pathlib.Path)")
    return Path(text)


def flag(field: str, value: Any) -> bool:
    """A yes/no argument: ``True`` or ``False`` (``"no"`` is truthy, so strings are refused)."""
    if not isinstance(value, (bool, np.bool_)):
        raise fail(field, value, "True or False")
    return bool(value)
