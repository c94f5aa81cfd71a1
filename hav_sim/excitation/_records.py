"""Reading acceleration records: CSV (time column first), WAV (soundfile) and TDMS (npTDMS).

Each reader returns the samples, the file's sample rate (None where the file gives
none) and the channel it read, as :func:`hav_sim.excitation.signals.from_record` names it.
Every failure is one :class:`hav_sim.errors.HavSimError` line naming the file.
"""

from __future__ import annotations

import csv
from pathlib import Path
from typing import Any

import numpy as np

from hav_sim.errors import HavSimError
from hav_sim.validate import is_real as _is_real
from hav_sim.validate import optional as _optional
from hav_sim.validate import show as _show

RECORD_SUFFIXES = (".csv", ".wav", ".tdms")
MIN_RECORD_SAMPLES = 16
UNIFORM_TIME_RTOL = 1e-6  # CSV time column: allowed jitter of the step, relative


def _read_csv(path: Path, channel: Any) -> tuple[np.ndarray, float, str]:
    """Samples, sample rate and column name of a CSV with a time column first."""
    if channel is not None and not isinstance(channel, str):
        raise HavSimError(f"channel: got {_show(channel)} for a CSV file (allowed: a column name)")
    try:
        with path.open(newline="") as fh:
            rows = [r for r in csv.reader(fh) if r and any(c.strip() for c in r)]
    except (OSError, UnicodeDecodeError, csv.Error) as exc:
        reason = " ".join(str(exc).replace(str(path), path.name).split())
        raise HavSimError(f"path: cannot read {path.name}: {reason} (allowed: a UTF-8 CSV file)") from None
    if not rows:
        raise HavSimError(f"path: {path.name} is empty (allowed: a header row, then time and acceleration columns)")
    header = [h.strip() for h in rows[0]]
    if all(_parses_as_number(h) for h in header):
        raise HavSimError(f"path: first row of {path.name} is data (allowed: a header row of column names first)")
    if len(header) < 2:
        raise HavSimError(f"path: {path.name} has {len(header)} column (allowed: time, then acceleration columns)")
    name = header[1] if channel is None else channel
    if name not in header[1:]:
        raise HavSimError(f"channel: no column {name!r} in {path.name} (allowed: {', '.join(header[1:])})")
    j = header.index(name, 1)
    time = _csv_column(rows[1:], 0, header[0], path)
    data = _csv_column(rows[1:], j, name, path)
    if time.size < MIN_RECORD_SAMPLES:
        raise HavSimError(f"path: {path.name} has {time.size} samples (allowed: at least {MIN_RECORD_SAMPLES})")
    step = (time[-1] - time[0]) / (time.size - 1)
    if not step > 0 or np.max(np.abs(np.diff(time) - step)) > UNIFORM_TIME_RTOL * step:
        raise HavSimError(
            f"path: time column {header[0]!r} of {path.name} is not uniform "
            f"(allowed: increasing, equal steps to {UNIFORM_TIME_RTOL:g} relative)"
        )
    return data, 1.0 / step, name


def _parses_as_number(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


def _csv_column(rows: list[list[str]], j: int, name: str, path: Path) -> np.ndarray:
    values = np.empty(len(rows))
    for i, row in enumerate(rows):
        try:
            values[i] = float(row[j])
        except (IndexError, ValueError):
            cell = row[j] if j < len(row) else "(missing)"
            raise HavSimError(
                f"path: non-numeric value {_show(cell)} in column {name!r}, data row {i + 1} of {path.name} "
                f"(allowed: numbers)"
            ) from None
    if not np.all(np.isfinite(values)):
        raise HavSimError(f"path: non-finite values in column {name!r} of {path.name} (allowed: finite numbers)")
    return values


def _read_wav(path: Path, channel: Any) -> tuple[np.ndarray, float, int]:
    soundfile = _optional("soundfile", f"path: reading {path.name}")
    try:
        data, fs = soundfile.read(str(path), dtype="float64", always_2d=True)
    except Exception as exc:  # soundfile raises several types for unreadable files
        reason = " ".join(str(exc).replace(str(path), path.name).split())
        raise HavSimError(f"path: cannot read {path.name}: {reason} (allowed: a WAV file soundfile can read)") from None
    n_channels = data.shape[1]
    if channel is None and n_channels > 1:
        raise HavSimError(f"channel: {path.name} has {n_channels} channels (allowed: an index 0..{n_channels - 1})")
    index = 0 if channel is None else channel
    if not isinstance(index, (int, np.integer)) or isinstance(index, bool) or not 0 <= index < n_channels:
        raise HavSimError(f"channel: got {_show(channel)} for {path.name} (allowed: an index 0..{n_channels - 1})")
    return data[:, int(index)], float(fs), int(index)


def _read_tdms(path: Path, channel: Any) -> tuple[np.ndarray, float | None, str]:
    nptdms = _optional("nptdms", f"path: reading {path.name}")
    try:
        tdms = nptdms.TdmsFile.read(str(path))
        names = {f"{g.name}/{c.name}": c for g in tdms.groups() for c in g.channels()}
    except Exception as exc:  # npTDMS raises several types for unreadable files
        reason = " ".join(str(exc).replace(str(path), path.name).split())
        raise HavSimError(f"path: cannot read {path.name}: {reason} (allowed: a TDMS file npTDMS can read)") from None
    if not names:
        raise HavSimError(f"path: {path.name} holds no channels (allowed: a TDMS file with a numeric channel)")
    listed = ", ".join(list(names)[:10]) + (", ..." if len(names) > 10 else "")
    if channel is None:
        if len(names) != 1:
            raise HavSimError(f"channel: {path.name} has {len(names)} channels (allowed: one of {listed})")
        channel = next(iter(names))
    if not isinstance(channel, str) or channel not in names:
        raise HavSimError(f"channel: got {_show(channel)} for {path.name} (allowed: 'group/channel', one of {listed})")
    ch = names[channel]
    try:
        data = np.asarray(ch[:], dtype=float)
    except (TypeError, ValueError):
        raise HavSimError(f"path: channel {channel!r} of {path.name} is not numeric (allowed: numbers)") from None
    if not np.all(np.isfinite(data)):
        raise HavSimError(f"path: non-finite values in channel {channel!r} of {path.name} (allowed: finite numbers)")
    increment = ch.properties.get("wf_increment")
    fs = None
    if increment is not None:
        if not _is_real(increment) or not float(increment) > 0:
            raise HavSimError(f"path: wf_increment {_show(increment)} of {channel!r} (allowed: a time step > 0 s)")
        fs = 1.0 / float(increment)
    return data, fs, channel


def _record_path(path: Any) -> Path:
    if not isinstance(path, (str, Path)):
        raise HavSimError(f"path: got {_show(path)} (allowed: a file path, {', '.join(RECORD_SUFFIXES)})")
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix not in RECORD_SUFFIXES:
        raise HavSimError(
            f"path: unknown file type {path.suffix or '(none)'!r} (allowed: {', '.join(RECORD_SUFFIXES)})"
        )
    if not path.is_file():
        raise HavSimError(f"path: no such file {str(path)!r} (allowed: an existing {suffix} file)")
    return path


def _record_rate(file_rate: float | None, given: float | None, path: Path) -> float:
    if file_rate is None and given is None:
        raise HavSimError(f"sample_rate_hz: {path.name} gives no sample rate (allowed: a rate > 0 Hz)")
    if file_rate is not None and given is not None and abs(given - file_rate) > UNIFORM_TIME_RTOL * file_rate:
        raise HavSimError(
            f"sample_rate_hz: got {given:g} Hz but {path.name} says {file_rate:.10g} Hz (allowed: omit it or agree)"
        )
    return file_rate if file_rate is not None else given
