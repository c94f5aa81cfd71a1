"""Reading a sensor log back into numpy, and checking it against itself.

A finished file is read through its summary: the chunks' message indexes point at the
block messages, so the one-message-per-sample topics (preview, poses) are never parsed.
A file without a summary (a killed run, a cut copy) is read front to back up to its
first damaged record, with a warning. Then the log must agree with itself (sample
rates, block times, units, the closing record's counts) before it is assembled.
"""

from __future__ import annotations

import io
import json
import math
import struct
import warnings
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, BinaryIO

import numpy as np
import zstandard
from google.protobuf.message import DecodeError
from mcap.data_stream import ReadDataStream
from mcap.exceptions import McapError
from mcap.reader import make_reader
from mcap.records import Attachment, Chunk, Message, MessageIndex, Metadata, Schema
from mcap.records import Channel as McapChannel
from mcap.stream_reader import StreamReader, get_chunk_data_stream

from hav_sim import validate
from hav_sim.errors import HavSimError
from hav_sim.io._mcap_codec import block_fields, decode_block
from hav_sim.io._mcap_layout import BLOCK_LAYOUT, RUN_METADATA, STATUS_METADATA

_MAGIC = b"\x89MCAP0\r\n"

# What a cut or damaged file raises inside the mcap reader or our decoder.
_CORRUPT = (McapError, struct.error, ValueError, KeyError, IndexError, EOFError, zstandard.ZstdError, DecodeError)

_EDITED = "the log was edited or damaged"


@dataclass
class Log:
    """A sensor log read back into numpy (what :func:`read_log` returns).

    Parameters
    ----------
    channels : dict of str to ndarray
        Samples per channel name, float64 (float32-stored values widened exactly).
    units : dict of str to str
        SI unit per channel name.
    time_s : dict of str to ndarray
        Sample times per channel, s (channels of one topic share one array).
    sample_rate_hz : float
        Sample rate, Hz (the lowest, if topics differ).
    metadata : dict of str to dict
        Metadata records by name, ``hav_sim.run`` and ``hav_sim.status`` included.
    attachments : dict of str to bytes
        Embedded files by name (e.g. the model XML).
    complete : bool
        From ``hav_sim.status``; False when it is absent (a truncated file).
    warnings : list of str
        What reading found wrong (a cut file, no status record, mixed rates).
    """

    channels: dict[str, np.ndarray]
    units: dict[str, str]
    time_s: dict[str, np.ndarray]
    sample_rate_hz: float
    metadata: dict[str, dict[str, str]]
    attachments: dict[str, bytes]
    complete: bool
    warnings: list[str] = field(default_factory=list)


class _BlockTopic:
    """Decodes and reassembles the block messages of one channel (topic)."""

    def __init__(self, channel: McapChannel, schema: Schema):
        self.topic = channel.topic
        # An edited rate or unit table is named by _check_contents, not taken for damage here.
        self.rate_text = channel.metadata.get("sample_rate_hz", "")
        self.sample_rate_hz = _lenient_float(self.rate_text)
        units = json.loads(channel.metadata.get("units", "{}"))
        self.units: dict[str, str] = units if isinstance(units, dict) else {}
        # Layout 2 (channel metadata layout_version = "2") stores each channel byte-shuffled
        # in a bytes field, its dtype in "dtypes"; layout 1 (older logs) packs the floats.
        dtypes = json.loads(channel.metadata.get("dtypes", "{}"))
        dtypes = dtypes if isinstance(dtypes, dict) else {}
        self.fields = block_fields(schema.name, schema.data, self.topic, dtypes)  # number -> (name, dtype)
        self.shuffled = frozenset(k for k, (name, _) in self.fields.items() if name in dtypes)
        self.t0: list[float] = []
        self.dt: list[float] = []  # each block's own sample interval (field 2)
        self.parts: list[list[np.ndarray]] = []

    def add(self, data: bytes) -> None:
        """Decode one block message: packed fields straight into numpy views."""
        t0, dt, arrays = decode_block(data, self.fields, self.topic, self.shuffled)
        self.t0.append(t0)
        self.dt.append(dt)
        self.parts.append(arrays)

    def sizes(self) -> np.ndarray:
        """Samples per block, in the order the blocks were read."""
        return np.array([p[0].size if p else 0 for p in self.parts], dtype=np.int64)

    def assemble(self, keep=None) -> tuple[dict[str, np.ndarray], np.ndarray]:
        """Channels in time order (float64) and their sample times (``keep``: name filter)."""
        order = np.argsort(np.asarray(self.t0), kind="stable")
        names = [name for name, _ in self.fields.values()]
        if order.size == 0:
            return {name: np.empty(0) for name in names}, np.empty(0)
        parts = [self.parts[j] for j in order]
        times = np.concatenate([self.t0[j] + np.arange(p[0].size) / self.sample_rate_hz for j, p in zip(order, parts)])
        channels = {
            name: np.concatenate([p[k] for p in parts], dtype=np.float64)
            for k, name in enumerate(names)
            if keep is None or keep(name)
        }
        return channels, times


class _Contents:
    """What a pass over the file collected."""

    def __init__(self):
        self.blocks: dict[int, _BlockTopic] = {}
        self.metadata: dict[str, dict[str, str]] = {}
        self.attachments: dict[str, bytes] = {}
        self.damage: str | None = None  # where and how the sequential read stopped

    def message(self, schema: Schema | None, channel: McapChannel, message: Message) -> None:
        """Decode a message if it is on a block topic."""
        topic = self.blocks.get(channel.id)
        if topic is None and _is_block_channel(schema, channel):
            topic = self.blocks[channel.id] = _BlockTopic(channel, schema)
        if topic is not None:
            topic.add(message.data)


def _is_block_channel(schema: Schema | None, channel: McapChannel) -> bool:
    """A hav-sim block topic: protobuf with ``layout = block`` metadata."""
    return (
        schema is not None
        and schema.encoding == "protobuf"
        and channel.message_encoding == "protobuf"
        and channel.metadata.get("layout") == BLOCK_LAYOUT
    )


def _ends_with_magic(f: BinaryIO) -> bool:
    """Whether the file ends in the MCAP magic (a finished file does)."""
    f.seek(0, 2)
    if f.tell() < 2 * len(_MAGIC):
        return False
    f.seek(-len(_MAGIC), 2)
    return f.read(len(_MAGIC)) == _MAGIC


def _read_indexed(f: BinaryIO) -> _Contents | None:
    """Read a finished file through its summary; None if it has none or is damaged."""
    contents = _Contents()
    f.seek(0)
    try:
        # Chunk CRCs are checked (a few % of the read time), so a damaged chunk makes
        # the sequential reader take over instead of being decoded as data.
        reader = make_reader(f, validate_crcs=True)
        summary = reader.get_summary()
        if summary is None or not summary.chunk_indexes:
            return None
        topics = [c.topic for c in summary.channels.values() if _is_block_channel(summary.schemas.get(c.schema_id), c)]
        for meta in reader.iter_metadata():
            contents.metadata[meta.name] = dict(meta.metadata)
        for att in reader.iter_attachments():
            contents.attachments[att.name] = bytes(att.data)
        if topics and all(ci.message_index_offsets for ci in summary.chunk_indexes):
            _read_block_messages(f, summary, contents)
        elif topics:
            for schema, channel, message in reader.iter_messages(topics=topics, log_time_order=False):
                contents.message(schema, channel, message)
    except _CORRUPT:
        return None  # the sequential reader will find where the damage is
    return contents


def _read_block_messages(f: BinaryIO, summary, contents: _Contents) -> None:
    """Decode the block messages through the chunks' message indexes.

    The preview and pose topics hold most of the records (one message per sample);
    the mcap reader would parse every one of them. The message indexes give the offset
    of each block message in its decompressed chunk, so only those are touched.
    """
    wanted = {cid: c for cid, c in summary.channels.items() if _is_block_channel(summary.schemas.get(c.schema_id), c)}
    for cid, channel in wanted.items():
        contents.blocks.setdefault(cid, _BlockTopic(channel, summary.schemas.get(channel.schema_id)))
    for ci in summary.chunk_indexes:
        offsets = [(cid, off) for cid, off in ci.message_index_offsets.items() if cid in wanted]
        if not offsets:
            continue
        chunk = Chunk.read(ReadDataStream(io.BytesIO(_record_body(f, ci.chunk_start_offset))))
        data, _ = get_chunk_data_stream(chunk, validate_crc=True)
        raw = data.read(chunk.uncompressed_size)
        for cid, off in offsets:
            index = MessageIndex.read(ReadDataStream(io.BytesIO(_record_body(f, off))))
            topic = contents.blocks[cid]
            for _, moff in index.records:
                # Message record: opcode (1), length (8), channel (2), sequence (4),
                # log time (8), publish time (8), then the payload.
                length = struct.unpack_from("<Q", raw, moff + 1)[0]
                topic.add(raw[moff + 31 : moff + 9 + length])


def _record_body(f: BinaryIO, offset: int) -> bytes:
    """The body of the record at ``offset`` (after its opcode and length)."""
    f.seek(offset + 1)
    (length,) = struct.unpack("<Q", f.read(8))
    end = f.seek(0, 2)
    if length > end - offset - 9:  # checked before reading: a damaged length can claim exabytes
        raise EOFError("record runs past the end of the file")
    f.seek(offset + 9)
    return f.read(length)


class _Bounded:
    """A file whose reads never ask for more than what is left of it.

    A damaged record length can claim exabytes; the mcap reader would allocate that much
    before finding out. Capped, the read comes back short and the record reads as cut.
    """

    def __init__(self, f: BinaryIO):
        self._f = f
        self._size = f.seek(0, 2)
        f.seek(0)

    def read(self, n: int = -1) -> bytes:
        left = self._size - self._f.tell()
        return self._f.read(left if n is None or n < 0 else min(n, left))

    def __getattr__(self, name: str):
        return getattr(self._f, name)


def _read_stream(f: BinaryIO, path: Path) -> _Contents:
    """Read the file front to back, up to the first damaged record (the cut)."""
    contents = _Contents()
    schemas: dict[int, Schema] = {}
    channels: dict[int, McapChannel] = {}
    f.seek(0)
    good = 0  # end of the last record read whole; a chunk yields its records once read whole
    try:
        # Chunk CRCs are checked, so a damaged chunk is not decoded as data.
        for record in StreamReader(_Bounded(f), validate_crcs=True).records:
            if isinstance(record, Schema):
                schemas[record.id] = record
            elif isinstance(record, McapChannel):
                channels[record.id] = record
            elif isinstance(record, Message):
                channel = channels[record.channel_id]
                contents.message(schemas.get(channel.schema_id), channel, record)
            elif isinstance(record, Metadata):
                contents.metadata[record.name] = dict(record.metadata)
            elif isinstance(record, Attachment):
                contents.attachments[record.name] = bytes(record.data)
            good = f.tell()
    except _CORRUPT as exc:
        contents.damage = f"truncated or damaged after byte {good} of {path.stat().st_size} ({type(exc).__name__})"
    return contents


def _lenient_float(text: Any) -> float:
    """``float(text)``, or NaN for what is not a number (the checks then name it)."""
    try:
        return float(text)
    except (TypeError, ValueError):
        return math.nan


def _channel_filter(channels: Any):
    """``read_log``'s ``channels``: None, a predicate, or channel names (a str is one name).

    Returns the predicate to assemble with and the set of names asked for (None for a predicate).
    """
    if channels is None or callable(channels):
        return channels, None
    try:
        names = (channels,) if isinstance(channels, str) else tuple(channels)
    except TypeError:
        names = None
    if names is None or not all(isinstance(n, str) for n in names):
        raise validate.fail("channels", channels, "channel names, e.g. ['grip_acc_z'], or a predicate name -> bool")
    wanted = frozenset(names)
    return wanted.__contains__, wanted


def _check_blocks(path: Path, topic: _BlockTopic) -> None:
    """Refuse blocks that do not tile the topic's time axis at its sample rate.

    Sample times are t0 + i / fs: a NaN start, another dt_s, or a block that leaves a gap
    or overlaps the one before (dropped, doubled, shifted) would put samples at wrong times
    and move every spectrum; the comparisons are written so that NaN fails them.
    """
    where, fs = f"input: {path}: {topic.topic}", topic.sample_rate_hz
    if not (math.isfinite(fs) and fs > 0):
        raise HavSimError(f"{where}: sample_rate_hz is {topic.rate_text!r} (allowed: a finite rate > 0 Hz; {_EDITED})")
    t0, dt, n = np.asarray(topic.t0, dtype=float), np.asarray(topic.dt, dtype=float), topic.sizes()
    bad = ~(np.isfinite(t0) & (t0 >= 0))
    if bad.any():
        j = int(np.argmax(bad))
        raise HavSimError(f"{where}: block {j + 1} starts at t = {t0[j]} s (allowed: a finite time >= 0; {_EDITED})")
    bad = ~(np.abs(dt * fs - 1.0) <= validate.SAMPLE_RATE_RTOL)
    if bad.any():
        j = int(np.argmax(bad))
        rate = f" ({1 / dt[j]:.6g} Hz)" if dt[j] > 0 else ""
        raise HavSimError(
            f"{where}: sample_rate_hz says {fs:.6g} Hz, but the block at t = {t0[j]:.6g} s has samples "
            f"{dt[j]:.6g} s apart{rate} ({_EDITED})"
        )
    order = np.argsort(t0, kind="stable")
    start, end = t0[order], t0[order] + n[order] / fs
    step = (start[1:] - end[:-1]) * fs  # sample periods between a block's end and the next start
    bad = ~(np.abs(step) <= validate.BLOCK_TIME_TOLERANCE)
    if bad.any():
        j = int(np.argmax(bad))
        s, d = start[j + 1], step[j] / fs
        what = (
            f"a gap of {d:.6g} s before the block at t = {s:.6g} s (a dropped or shifted block)"
            if d > 0
            else f"the block at t = {s:.6g} s overlaps the block before it by {-d:.6g} s (a doubled or shifted block)"
        )
        raise HavSimError(f"{where}: {what}; {_EDITED}")


def _check_units(path: Path, topic: _BlockTopic) -> None:
    """Refuse a channel whose unit is not the SI unit hav-sim logs its quantity in."""
    for name, _ in topic.fields.values():
        unit, allowed = topic.units.get(name, ""), validate.log_units(name)
        if allowed and unit not in allowed:
            raise HavSimError(
                f"input: {path}: channel {name} has unit {validate.show(unit)} (allowed: {' or '.join(allowed)}, "
                f"the SI unit hav-sim logs it in; {_EDITED})"
            )


def _check_status(path: Path, topics: list[_BlockTopic], status: dict[str, str] | None) -> None:
    """The closing record's sample count and end time against what the blocks hold."""
    if not status or not status.get("samples"):
        return
    samples, end = _lenient_float(status["samples"]), _lenient_float(status.get("end_time_s") or "nan")
    for topic in topics:
        n = topic.sizes()
        last = max((t + (k - 1) / topic.sample_rate_hz for t, k in zip(topic.t0, n) if k), default=math.nan)
        if int(n.sum()) != samples:
            raise HavSimError(
                f"input: {path}: {STATUS_METADATA} records {status['samples']} samples per channel, but "
                f"{topic.topic} holds {int(n.sum())} (a block was added or removed; {_EDITED})"
            )
        if math.isfinite(end) and not abs(end - last) * topic.sample_rate_hz <= validate.BLOCK_TIME_TOLERANCE:
            raise HavSimError(
                f"input: {path}: {STATUS_METADATA} records the last sample at t = {end:.6g} s, but "
                f"{topic.topic} ends at t = {last:.6g} s ({_EDITED})"
            )


def _check_contents(path: Path, contents: _Contents) -> None:
    """Refuse a log that contradicts itself: rates, block times, units, status counts, the run's rate."""
    topics = sorted(contents.blocks.values(), key=lambda b: b.topic)
    run = contents.metadata.get(RUN_METADATA)
    for topic in topics:
        _check_blocks(path, topic)
        if run is not None:  # the unit table describes hav-sim's run logs, not any LogWriter's
            _check_units(path, topic)
    # Every write_block call writes one block per topic at one t0: all topics start together.
    first = min((min(b.t0) for b in topics if b.t0), default=0.0)
    for b in topics:
        if b.t0 and not abs(min(b.t0) - first) * b.sample_rate_hz <= validate.BLOCK_TIME_TOLERANCE:
            raise HavSimError(
                f"input: {path}: {b.topic} starts at t = {min(b.t0):.6g} s, another topic at {first:.6g} s ({_EDITED})"
            )
    if contents.damage is None:  # a cut file's status may count blocks the cut lost
        _check_status(path, topics, contents.metadata.get(STATUS_METADATA))
    if run is None or "output_rate_hz" not in run:
        return
    rate = _lenient_float(run["output_rate_hz"])
    for topic in topics:
        if not abs(rate / topic.sample_rate_hz - 1.0) <= validate.SAMPLE_RATE_RTOL:
            raise HavSimError(
                f"input: {path}: {RUN_METADATA} output_rate_hz is {validate.show(run['output_rate_hz'])} Hz, but "
                f"{topic.topic} is sampled at {topic.sample_rate_hz:.6g} Hz ({_EDITED})"
            )


def read_log(path, channels=None) -> Log:
    """Read a sensor log written by :class:`LogWriter`, and check it against itself.

    Parameters
    ----------
    path : str or Path
        The ``.mcap`` file.
    channels : iterable of str or callable, optional
        Channel names to assemble (a str is one name), or a predicate ``channels(name)
        -> bool`` (default: all). Fewer channels read faster.

    Returns
    -------
    Log
        A truncated or damaged file gives the data of its complete chunks, ``complete =
        False`` and a warning (also issued with :func:`warnings.warn`).

    Raises
    ------
    HavSimError
        If the file is missing, is not MCAP, or has no hav-sim block topics; if a named
        channel is not in it; or if the log contradicts itself (an edited or damaged
        log): a sample rate that is not its blocks' (``dt_s``, the run's
        ``output_rate_hz``), a block start that is not finite, a gap or an overlap
        between blocks (a dropped, doubled or shifted block), a unit that is not the
        channel's SI unit, or a ``hav_sim.status`` sample count or end time that the
        blocks do not hold.
    """
    keep, wanted = _channel_filter(channels)
    path = Path(path)
    if not path.is_file():
        raise HavSimError(f"input: {path} does not exist or is not a file")
    with open(path, "rb") as f:
        if f.read(len(_MAGIC)) != _MAGIC:
            raise HavSimError(f"input: {path} is not an MCAP file")
        contents = _read_indexed(f) if _ends_with_magic(f) else None
        if contents is None:
            contents = _read_stream(f, path)
    return _assemble(path, contents, keep, wanted)


def _assemble(path: Path, contents: _Contents, keep=None, wanted: frozenset | None = None) -> Log:
    """Turn the collected messages into a :class:`Log` (``wanted``: names that must exist)."""
    if not contents.blocks:
        why = f" (it is {contents.damage})" if contents.damage else ""
        raise HavSimError(f"input: {path} has no hav-sim block topics{why}")
    _check_contents(path, contents)
    present = {name for b in contents.blocks.values() for name, _ in b.fields.values()}
    if wanted and not wanted <= present:
        raise HavSimError(
            f"channels: {path} has no channel {', '.join(sorted(wanted - present))} "
            f"(it has: {', '.join(sorted(present))})"
        )
    log = Log(
        channels={},
        units={},
        time_s={},
        sample_rate_hz=0.0,
        metadata=contents.metadata,
        attachments=contents.attachments,
        complete=False,
        warnings=[],
    )
    rates = set()
    for topic in sorted(contents.blocks.values(), key=lambda b: b.topic):
        channels, times = topic.assemble(keep)
        for name, values in channels.items():
            log.channels[name] = values
            log.time_s[name] = times
            log.units[name] = topic.units.get(name, "")
        rates.add(topic.sample_rate_hz)
    log.sample_rate_hz = min(rates)
    _common_extent(log)
    if len(rates) > 1:
        log.warnings.append(f"input: {path}: topics have different sample rates {sorted(rates)}")
    status = contents.metadata.get(STATUS_METADATA)
    # A damaged file is never complete, even when the status record survived the cut.
    log.complete = contents.damage is None and status is not None and status.get("complete") == "true"
    if contents.damage:
        log.warnings.append(f"input: {path} is {contents.damage}; read the complete chunks before it ({_extent(log)})")
    elif status is None:
        log.warnings.append(f"input: {path} has no {STATUS_METADATA} record; the run may not have finished")
    for message in log.warnings:
        warnings.warn(message, stacklevel=3)  # point at read_log's caller
    return log


def _common_extent(log: Log) -> None:
    """Cut every channel to the samples all topics hold (a cut file ends topics at different chunks)."""
    starts = {float(t[0]) if t.size else 0.0 for t in log.time_s.values()}
    n = min((v.size for v in log.channels.values()), default=0)  # a predicate may keep no channel
    if len(starts) == 1 and any(v.size != n for v in log.channels.values()):
        for name in log.channels:
            log.channels[name], log.time_s[name] = log.channels[name][:n], log.time_s[name][:n]


def _extent(log: Log) -> str:
    """How much was read: samples per channel and the last sample time."""
    times = next(iter(log.time_s.values()), np.empty(0))
    if times.size == 0:
        return "no samples"
    return f"{times.size} samples per channel, to t = {times[-1]:.6g} s"
