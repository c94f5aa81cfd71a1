"""Sensor logs of a virtual shaker run, as MCAP files for Foxglove and numpy.

Layout of a log (one JSON message per sample would cost more than the simulation;
protobuf blocks of packed values cost little and decode in Foxglove):

- one topic per sensor :class:`Group` (e.g. ``/hav/acceleration``): one protobuf
  message per :meth:`LogWriter.write_block` call, ``double t0_s = 1; double dt_s = 2;``
  and one packed ``repeated float`` (or ``double``) per channel, field numbers from 3.
  The channel metadata carries ``units``, ``descriptions`` (JSON), ``sample_rate_hz``
  and ``layout = "block"``.
- ``/hav/preview``: Foxglove's plot panel gives every array element the message time,
  so blocks do not plot as waveforms; every ``preview_decimation``-th sample of chosen
  channels is also written as one message per sample, one ``double`` per channel.
- ``/tf`` (``foxglove.FrameTransforms``) and ``/scene`` (``foxglove.SceneUpdate``), JSON,
  for Foxglove's 3D panel.
- metadata ``hav_sim.run`` (the run configuration, at start), attachments (at start),
  and metadata ``hav_sim.status`` (at close: complete or not, why, how many samples).

Times are simulation seconds from 0, as ``round(t * 1e9)`` nanoseconds. :func:`read_log`
reads the blocks back bit-exactly; a truncated file (killed process, cut copy) is read
up to its last complete chunk, with a warning.
"""

from __future__ import annotations

import contextlib
import os
import functools
import io
import json
import math
import re
import struct
import warnings
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, BinaryIO
from collections.abc import Iterable

import numpy as np
import zstandard
from google.protobuf import descriptor_pb2
from google.protobuf.message import DecodeError
from mcap.exceptions import McapError
from mcap.reader import make_reader
from mcap.data_stream import ReadDataStream
from mcap.records import Attachment, Channel as McapChannel, Chunk, Message, MessageIndex, Metadata, Schema
from mcap.stream_reader import StreamReader, get_chunk_data_stream
from mcap.writer import CompressionType, IndexType, Writer

from hav_sim import __version__, validate
from hav_sim.io import outputs
from hav_sim.io.channels import Channel
from hav_sim.errors import HavSimError

PREVIEW_TOPIC = "/hav/preview"
TF_TOPIC = "/tf"
SCENE_TOPIC = "/scene"
RUN_METADATA = "hav_sim.run"
STATUS_METADATA = "hav_sim.status"
BLOCK_LAYOUT = "block"
PACKAGE = "hav_sim"

# About 1 MB per chunk (the mcap default): big enough for zstd to work well, small
# enough that a killed run loses at most about a second of a 20-channel 10 kHz log.
CHUNK_SIZE = 1024 * 1024

# Chunk compression. lz4 decompresses about 3x faster than zstd; simulated float data
# barely compresses with either (zstd saves ~20 %), so lz4 is the default for speed.
COMPRESSIONS = {"lz4": CompressionType.LZ4, "zstd": CompressionType.ZSTD, "none": CompressionType.NONE}

_FieldType = descriptor_pb2.FieldDescriptorProto
PRECISIONS = {"float32": ("<f4", _FieldType.TYPE_FLOAT), "float64": ("<f8", _FieldType.TYPE_DOUBLE)}
_WIRE_DTYPES = {_FieldType.TYPE_FLOAT: np.dtype("<f4"), _FieldType.TYPE_DOUBLE: np.dtype("<f8")}

_NAME = re.compile(r"[a-z][a-z0-9_]*\Z")
_TOPIC = re.compile(r"(/[a-z][a-z0-9_]*)+\Z")
_RESERVED_TOPICS = (PREVIEW_TOPIC, TF_TOPIC, SCENE_TOPIC)
_HEADER_FIELDS = ("t0_s", "dt_s")  # field numbers 1 and 2; channels start at 3
_PRIMITIVES = {"sphere": "spheres", "cube": "cubes", "cylinder": "cylinders"}
_MAGIC = b"\x89MCAP0\r\n"

# What a cut or damaged file raises inside the mcap reader or our decoder.
_CORRUPT = (McapError, struct.error, ValueError, KeyError, IndexError, EOFError, zstandard.ZstdError, DecodeError)

_WIRE_VARINT, _WIRE_FIXED64, _WIRE_LEN, _WIRE_FIXED32 = 0, 1, 2, 5


@dataclass(frozen=True)
class Group:
    """Channels sampled together and logged on one topic.

    Parameters
    ----------
    topic : str
        e.g. ``"/hav/acceleration"``; its last part names the protobuf message
        (``hav_sim.AccelerationBlock``).
    channels : tuple of Channel
    """

    topic: str
    channels: tuple[Channel, ...]


# ---------------------------------------------------------------- protobuf wire format


def _varint(value: int) -> bytes:
    """Encode a non-negative integer as a protobuf base-128 varint."""
    out = bytearray()
    while value > 0x7F:
        out.append((value & 0x7F) | 0x80)
        value >>= 7
    out.append(value)
    return bytes(out)


def _tag(number: int, wire_type: int) -> bytes:
    """Encode a field key (field number and wire type)."""
    return _varint((number << 3) | wire_type)


def _double_field(number: int, value: float) -> bytes:
    """Encode a proto3 ``double`` field.

    Proto3 fields without presence are omitted when all their bits are zero (so -0.0
    is written); doing the same keeps the message byte-identical to the runtime's.
    """
    raw = struct.pack("<d", value)
    return b"" if raw == bytes(8) else _tag(number, _WIRE_FIXED64) + raw


def _packed_header(number: int, n_bytes: int) -> bytes:
    """Key and length of a packed repeated field of ``n_bytes`` bytes."""
    return _tag(number, _WIRE_LEN) + _varint(n_bytes)


def encode_block(t0_s: float, dt_s: float, columns: np.ndarray) -> bytes:
    """Serialize one block message straight from numpy.

    Parameters
    ----------
    t0_s, dt_s : float
        Time of the first sample and sample interval, s.
    columns : ndarray, shape (nch, n)
        Samples per channel, C-contiguous in the wire dtype (``<f4`` or ``<f8``).

    Returns
    -------
    bytes
        The message, byte-identical to the protobuf runtime's serialization.
    """
    parts = [_double_field(1, t0_s), _double_field(2, dt_s)]
    n_bytes = columns.shape[1] * columns.itemsize
    if n_bytes:  # the runtime omits empty repeated fields
        for k, column in enumerate(columns):
            parts.append(_packed_header(3 + k, n_bytes))
            parts.append(column.tobytes())
    return b"".join(parts)


def _wire_fields(data: bytes) -> dict[int, list[tuple[int, int, int]]]:
    """Split a protobuf message into fields.

    Returns
    -------
    dict
        field number -> list of (wire type, start, end) byte ranges of the payloads.
    """
    fields: dict[int, list[tuple[int, int, int]]] = {}
    pos, size = 0, len(data)
    while pos < size:
        key, pos = _read_varint(data, pos)
        number, wire = key >> 3, key & 7
        if wire == _WIRE_VARINT:
            start = pos
            _, pos = _read_varint(data, pos)
        elif wire == _WIRE_FIXED64:
            start, pos = pos, pos + 8
        elif wire == _WIRE_LEN:
            length, start = _read_varint(data, pos)
            pos = start + length
        elif wire == _WIRE_FIXED32:
            start, pos = pos, pos + 4
        else:
            raise ValueError(f"unsupported protobuf wire type {wire}")
        if pos > size:
            raise ValueError("protobuf field runs past the end of the message")
        fields.setdefault(number, []).append((wire, start, pos))
    return fields


def _read_varint(data: bytes, pos: int) -> tuple[int, int]:
    """Decode the varint at ``pos``; return it and the position after it."""
    value, shift = 0, 0
    while True:
        byte = data[pos]  # IndexError on a cut message, caught as corruption
        pos += 1
        value |= (byte & 0x7F) << shift
        if byte < 0x80:
            return value, pos
        shift += 7


# ---------------------------------------------------------------- descriptors


def message_name(topic: str) -> str:
    """Protobuf message name of a block topic: ``/hav/acceleration`` -> ``AccelerationBlock``."""
    tail = topic.rsplit("/", 1)[-1]
    return "".join(part.capitalize() for part in tail.split("_")) + "Block"


def _block_descriptor(name: str, channels: Iterable[Channel], field_type: int) -> descriptor_pb2.DescriptorProto:
    """The ``DescriptorProto`` of a block message (proto3: repeated scalars are packed)."""
    msg = descriptor_pb2.DescriptorProto(name=name)
    for number, header in enumerate(_HEADER_FIELDS, start=1):
        msg.field.add(name=header, number=number, type=_FieldType.TYPE_DOUBLE, label=_FieldType.LABEL_OPTIONAL)
    for number, channel in enumerate(channels, start=3):
        msg.field.add(name=channel.name, number=number, type=field_type, label=_FieldType.LABEL_REPEATED)
    return msg


def _preview_descriptor(names: Iterable[str]) -> descriptor_pb2.DescriptorProto:
    """The ``DescriptorProto`` of a preview message, one ``double`` per channel from 1.

    The file is proto2: its ``optional`` fields have presence and are written even when
    0.0, so every preview message has the same size and the same layout (see
    :func:`_preview_dtype`), and still equals the runtime's serialization.
    """
    msg = descriptor_pb2.DescriptorProto(name="Preview")
    for number, name in enumerate(names, start=1):
        msg.field.add(name=name, number=number, type=_FieldType.TYPE_DOUBLE, label=_FieldType.LABEL_OPTIONAL)
    return msg


def _file_descriptor_set(message: descriptor_pb2.DescriptorProto, syntax: str) -> bytes:
    """A binary FileDescriptorSet holding one file with one message (Foxglove's schema data)."""
    fds = descriptor_pb2.FileDescriptorSet()
    fd = fds.file.add(name=f"{PACKAGE}/{_snake(message.name)}.proto", package=PACKAGE, syntax=syntax)
    fd.message_type.add().CopyFrom(message)
    return fds.SerializeToString()


def _snake(camel: str) -> str:
    """``AccelerationBlock`` -> ``acceleration_block``."""
    return re.sub(r"(?<!^)(?=[A-Z])", "_", camel).lower()


def _preview_dtype(n_fields: int) -> np.dtype:
    """Structured dtype of one preview message: (key byte(s), ``<f8``) per field.

    Packed (no padding), so ``array.tobytes()`` is the concatenation of the messages.
    """
    fields = []
    for number in range(1, n_fields + 1):
        fields.append((f"k{number}", f"S{len(_tag(number, _WIRE_FIXED64))}"))
        fields.append((f"v{number}", "<f8"))
    return np.dtype(fields)


# ---------------------------------------------------------------- Foxglove JSON schemas

_NUMBER = {"type": "number"}
_TIME = {
    "type": "object",
    "properties": {
        "sec": {"type": "integer", "minimum": 0},
        "nsec": {"type": "integer", "minimum": 0, "maximum": 999999999},
    },
}
_DURATION = {
    "type": "object",
    "properties": {"sec": {"type": "integer"}, "nsec": {"type": "integer", "minimum": 0, "maximum": 999999999}},
}
_VECTOR3 = {"type": "object", "properties": {k: _NUMBER for k in "xyz"}}
_QUATERNION = {"type": "object", "properties": {k: _NUMBER for k in "xyzw"}}
_COLOR = {"type": "object", "properties": {k: _NUMBER for k in "rgba"}}
_POSE = {"type": "object", "properties": {"position": _VECTOR3, "orientation": _QUATERNION}}
_PRIMITIVE = {"type": "object", "properties": {"pose": _POSE, "size": _VECTOR3, "color": _COLOR}}
_CYLINDER = {
    "type": "object",
    "properties": {**_PRIMITIVE["properties"], "bottom_scale": _NUMBER, "top_scale": _NUMBER},
}
_ANY_ARRAY = {"type": "array", "items": {"type": "object"}}

FRAME_TRANSFORMS_SCHEMA = {
    "title": "foxglove.FrameTransforms",
    "type": "object",
    "properties": {
        "transforms": {
            "type": "array",
            "items": {
                "type": "object",
                "properties": {
                    "timestamp": _TIME,
                    "parent_frame_id": {"type": "string"},
                    "child_frame_id": {"type": "string"},
                    "translation": _VECTOR3,
                    "rotation": _QUATERNION,
                },
            },
        }
    },
}

SCENE_UPDATE_SCHEMA = {
    "title": "foxglove.SceneUpdate",
    "type": "object",
    "properties": {
        "deletions": {
            "type": "array",
            "items": {
                "type": "object",
                "properties": {"timestamp": _TIME, "type": {"type": "integer"}, "id": {"type": "string"}},
            },
        },
        "entities": {
            "type": "array",
            "items": {
                "type": "object",
                "properties": {
                    "timestamp": _TIME,
                    "frame_id": {"type": "string"},
                    "id": {"type": "string"},
                    "lifetime": _DURATION,
                    "frame_locked": {"type": "boolean"},
                    "metadata": {
                        "type": "array",
                        "items": {
                            "type": "object",
                            "properties": {"key": {"type": "string"}, "value": {"type": "string"}},
                        },
                    },
                    "arrows": _ANY_ARRAY,
                    "cubes": {"type": "array", "items": _PRIMITIVE},
                    "spheres": {"type": "array", "items": _PRIMITIVE},
                    "cylinders": {"type": "array", "items": _CYLINDER},
                    "lines": _ANY_ARRAY,
                    "triangles": _ANY_ARRAY,
                    "texts": _ANY_ARRAY,
                    "models": _ANY_ARRAY,
                },
            },
        },
    },
}


def _json_bytes(obj: Any) -> bytes:
    """Compact UTF-8 JSON."""
    return json.dumps(obj, separators=(",", ":")).encode()


def _stamp(t_ns: int) -> dict[str, int]:
    """A Foxglove ``Time`` from nanoseconds."""
    return {"sec": t_ns // 1_000_000_000, "nsec": t_ns % 1_000_000_000}


def _ns(t_s: float) -> int:
    """Simulation seconds -> MCAP nanoseconds, ``round(t * 1e9)``."""
    return round(t_s * 1e9)


# ---------------------------------------------------------------- argument checks


def _check_groups(groups: Any) -> tuple[Group, ...]:
    """Validate the groups: topics and channel names well-formed and unique."""
    groups = tuple(groups)
    if not groups:
        raise HavSimError("groups: at least one Group is required")
    topics, names, messages = set(), set(), {}
    for group in groups:
        if not isinstance(group, Group):
            raise HavSimError(f"groups: expected Group, got {type(group).__name__}")
        _check_topic(group.topic, topics)
        name = message_name(group.topic)
        if name in messages:
            raise HavSimError(f"groups: topics {messages[name]} and {group.topic} both map to message {PACKAGE}.{name}")
        messages[name] = group.topic
        if not group.channels:
            raise HavSimError(f"groups: {group.topic} has no channels")
        for channel in group.channels:
            _check_channel(channel, group.topic, names)
    return groups


def _check_topic(topic: Any, seen: set[str]) -> None:
    """A block topic: ``/word/word``, not reserved, not seen before."""
    if not isinstance(topic, str) or not _TOPIC.match(topic):
        raise HavSimError(f"groups: topic {topic!r} must look like '/hav/acceleration' (lower-case snake_case parts)")
    if topic in _RESERVED_TOPICS:
        raise HavSimError(f"groups: topic {topic} is reserved (reserved: {', '.join(_RESERVED_TOPICS)})")
    if topic in seen:
        raise HavSimError(f"groups: duplicate topic {topic}")
    seen.add(topic)


def _check_channel(channel: Any, topic: str, seen: set[str]) -> None:
    """A channel: snake_case name, unique over all groups, string unit and description."""
    if not isinstance(channel, Channel):
        raise HavSimError(f"groups: {topic}: expected Channel, got {type(channel).__name__}")
    if not isinstance(channel.name, str) or not _NAME.match(channel.name):
        raise HavSimError(f"groups: {topic}: channel name {channel.name!r} must be snake_case")
    if channel.name in _HEADER_FIELDS:
        raise HavSimError(f"groups: {topic}: channel name {channel.name} is reserved ({', '.join(_HEADER_FIELDS)})")
    if channel.name in seen:
        raise HavSimError(f"groups: duplicate channel name {channel.name} (names must be unique across groups)")
    if not isinstance(channel.unit, str) or not isinstance(channel.description, str):
        raise HavSimError(f"groups: {topic}: channel {channel.name}: unit and description must be strings")
    seen.add(channel.name)


def _check_str_dict(what: str, data: Any) -> dict[str, str]:
    """A dict of str -> str (MCAP metadata)."""
    if not isinstance(data, dict) or not all(isinstance(k, str) and isinstance(v, str) for k, v in data.items()):
        raise HavSimError(f"{what}: must be a dict of str to str")
    return dict(data)


def _check_attachments(attachments: Any) -> list[tuple[str, str, bytes]]:
    """(name, media_type, data) triples with unique names."""
    out, names = [], set()
    for item in attachments:
        if (
            not isinstance(item, tuple)
            or len(item) != 3
            or not isinstance(item[0], str)
            or not item[0]
            or not isinstance(item[1], str)
            or not isinstance(item[2], (bytes, bytearray, memoryview))
        ):
            raise HavSimError("attachments: each must be (name, media_type, data bytes)")
        if item[0] in names:
            raise HavSimError(f"attachments: duplicate name {item[0]}")
        names.add(item[0])
        out.append((item[0], item[1], bytes(item[2])))
    return out


def _check_positive(what: str, value: Any) -> float:
    """A finite positive number."""
    try:
        value = float(value)
    except (TypeError, ValueError):
        raise HavSimError(f"{what}: must be a number, got {value!r}") from None
    if not math.isfinite(value) or value <= 0.0:
        raise HavSimError(f"{what}: must be finite and > 0, got {value}")
    return value


def _check_time(what: str, t_s: Any) -> float:
    """A finite time >= 0 (MCAP timestamps are unsigned)."""
    try:
        t_s = float(t_s)
    except (TypeError, ValueError):
        raise HavSimError(f"{what}: must be a number, got {t_s!r}") from None
    if not math.isfinite(t_s) or t_s < 0.0:
        raise HavSimError(f"{what}: must be finite and >= 0, got {t_s}")
    return t_s


def _check_frames(frames: Any) -> tuple[str, ...]:
    """Child frame names for /tf: unique, non-empty, not 'world'."""
    frames = tuple(frames)
    for frame in frames:
        if not isinstance(frame, str) or not frame or frame == "world":
            raise HavSimError(f"frames: {frame!r} is not a valid child frame name (non-empty, not 'world')")
    if len(set(frames)) != len(frames):
        raise HavSimError("frames: duplicate frame names")
    return frames


def _one_line(exc: BaseException) -> str:
    """``Type: message`` on one line, for the status record."""
    text = " ".join(str(exc).split())
    return f"{type(exc).__name__}: {text}" if text else type(exc).__name__


def _float_array(what: str, value: Any, shape: tuple[int | None, ...]) -> np.ndarray:
    """A real float64 array of the given shape (None: any length)."""
    arr = np.asarray(value)
    if arr.dtype.kind not in "biuf":
        raise HavSimError(f"{what}: must be real numbers, got dtype {arr.dtype}")
    if arr.ndim != len(shape) or any(s is not None and s != a for s, a in zip(shape, arr.shape)):
        want = "(" + ", ".join("n" if s is None else str(s) for s in shape) + ")"
        raise HavSimError(f"{what}: shape must be {want}, got {arr.shape}")
    return arr


# ---------------------------------------------------------------- writer


class _Deferral:
    """An interrupt that arrives while a record is half written waits until it is whole.

    Raising inside the MCAP writer (between a chunk's bytes and its index) would leave
    a footer that indexes records that are not there; doctor rejects such a file.
    """

    depth = 0
    pending: BaseException | None = None


def interrupt(exc: BaseException) -> None:
    """Raise ``exc`` now, or as soon as the log record being written is complete (signal handlers)."""
    if _Deferral.depth:
        _Deferral.pending = exc
        return
    raise exc


def _whole_records(method):
    """Run a LogWriter method with interrupts deferred to its end, and write failures as one line."""

    @functools.wraps(method)
    def wrapper(self, *args, **kwargs):
        _Deferral.depth += 1
        try:
            return method(self, *args, **kwargs)
        except OSError as exc:  # a full disk, an I/O error: every writing method passes here
            raise self._fail(exc) from None
        finally:
            _Deferral.depth -= 1
            if _Deferral.depth == 0 and _Deferral.pending is not None:
                exc, _Deferral.pending = _Deferral.pending, None
                if method.__name__ != "close":  # closing already ends the run
                    raise exc

    return wrapper


class LogWriter:
    """Write a run's sensor log to an MCAP file.

    Parameters
    ----------
    path : str or Path
        Output file; its folder is created.
    groups : sequence of Group
        Sensor groups, one topic each. Channel names are unique across groups.
    sample_rate_hz : float
        Sample rate of every group.
    precision : {"float32", "float64"}
        Stored precision of the samples (float32 halves the file).
    metadata : dict of str to str
        Run configuration, written as metadata ``hav_sim.run``.
    attachments : sequence of (name, media_type, data)
        Files to embed, e.g. the model XML.
    preview : sequence of (topic, channel)
        Channels also written per sample on ``/hav/preview``, for Foxglove's plot panel.
    preview_decimation : int
        Every this many-th sample goes to the preview.
    frames : sequence of str
        Child frames of ``world`` on ``/tf`` (see :meth:`write_poses`).
    force : bool
        Overwrite an existing file.

    Notes
    -----
    Use as a context manager: on an exception (KeyboardInterrupt included) the file is
    still finalized, with status ``complete = "false"`` and the exception as reason.
    An incomplete log that would replace an existing file goes to the first free name
    of ``<stem>.incomplete<suffix>``, ``<stem>.incomplete-2<suffix>``, ... (see
    :func:`partial_path`), never over a file. A write the file system refuses (a full
    disk) removes the file and raises :class:`hav_sim.io.outputs.OutputError`, one line.
    """

    def __init__(
        self,
        path,
        groups,
        *,
        sample_rate_hz: float,
        precision: str = "float32",
        metadata: dict[str, str],
        attachments=(),
        preview=(),
        preview_decimation: int = 10,
        frames=(),
        force: bool = False,
        compression: str = "lz4",
    ):
        self.path = Path(path)
        self._requested = self.path
        if compression not in COMPRESSIONS:
            raise HavSimError(f"compression: must be one of {', '.join(COMPRESSIONS)}, got {compression!r}")
        self.compression = COMPRESSIONS[compression]
        self.groups = _check_groups(groups)
        self.sample_rate_hz = _check_positive("sample_rate_hz", sample_rate_hz)
        if precision not in PRECISIONS:
            raise HavSimError(f"precision: must be one of {', '.join(PRECISIONS)}, got {precision!r}")
        self.precision = precision
        self._wire_dtype = np.dtype(PRECISIONS[precision][0])
        run = _check_str_dict("metadata", metadata)
        files = _check_attachments(attachments)
        self._preview = self._check_preview(preview)
        if isinstance(preview_decimation, bool) or not isinstance(preview_decimation, int) or preview_decimation < 1:
            raise HavSimError(f"preview_decimation: must be an integer >= 1, got {preview_decimation!r}")
        self.preview_decimation = preview_decimation
        self.frames = _check_frames(frames)
        self._samples = 0
        self._end_time_s: float | None = None
        self._scene_written = False
        self._closed = True  # until the file is open, close() has nothing to do
        self._file = self._open(force)
        try:
            self._writer = self._start(run, files)
            self._channel_ids = self._register_channels()
        except OSError as exc:  # the attachments may already fill the disk
            raise self._fail(exc) from None
        except BaseException:
            self._file.close()  # nothing useful was written; do not keep the handle
            os.unlink(self._tmp)
            self._lock.release(failed=True)
            raise
        self._closed = False
        self._sequence = dict.fromkeys(self._channel_ids.values(), 0)

    # -- setup

    def _check_preview(self, preview: Any) -> list[tuple[int, int, str]]:
        """(group index, column, channel name) of each preview channel."""
        columns = {(g.topic, c.name): (i, k) for i, g in enumerate(self.groups) for k, c in enumerate(g.channels)}
        out = []
        for item in preview:
            if not isinstance(item, tuple) or len(item) != 2 or item not in columns:
                raise HavSimError(f"preview: {item!r} is not a (topic, channel) pair of the groups")
            if any(name == item[1] for _, _, name in out):
                raise HavSimError(f"preview: duplicate channel {item[1]}")
            out.append((*columns[item], item[1]))
        return out

    def _open(self, force: bool) -> BinaryIO:
        """Lock the output and open the file to write.

        A new log is written in place, so even a SIGKILL leaves a readable prefix under
        its name. A log that replaces an existing one (``force``) is written under a
        temporary name and renamed at close, so the old one survives until then.
        """
        outputs.check_target(self.path, force)
        self._force = force
        self._lock = outputs.OutputLock(self.path).acquire()
        self._tmp = outputs.temporary(self.path) if self.path.exists() else self.path
        try:
            return open(self._tmp, "xb")
        except OSError as exc:
            self._lock.release(failed=True)
            raise outputs.cannot_write("output", self.path, exc) from None

    def _fail(self, exc: OSError) -> outputs.OutputError:
        """After a failed write: remove the file, unlock, and return the one-line error.

        A log the disk could not hold lacks its footer and maybe a block: keeping it would
        leave a partial file behind under a name the user sees, so it goes, with its
        temporary name, its lock and the folders this writer created.
        """
        self._closed = True
        with contextlib.suppress(OSError):
            self._file.close()  # a buffered flush may fail again; the descriptor is closed anyway
        with contextlib.suppress(FileNotFoundError):
            os.unlink(self._tmp)  # our own: the temporary name, or a new log written in place
        self._lock.release(failed=True)
        return outputs.cannot_write("output", self._requested, exc)

    def _place(self, complete: bool) -> None:
        """Move the closed temporary file to its final name, and unlock.

        An incomplete log (interrupted, or a diverged run) does not replace an existing
        file: it goes to the first free name of ``path``, ``partial_path(path, 1)``,
        ``partial_path(path, 2)``, ..., so the previous good log survives and no file this
        run did not create (a user's ``<stem>.incomplete.mcap``) is overwritten.
        """
        try:
            if self._tmp == self.path:
                pass  # written in place
            elif complete:
                outputs.commit(self._tmp, self.path, self._force)
            else:
                self.path = outputs.claim(self._tmp, _incomplete_names(self.path))
            _FINAL[self._requested] = self.path
        finally:
            self._lock.release()

    def _start(self, run: dict[str, str], files: list[tuple[str, str, bytes]]) -> Writer:
        """Start the MCAP writer and write the run metadata and the attachments."""
        # mcap-python writes a summary offset for the attachment index even when it is
        # empty, which doctor reports as SUMMARY_OFFSET_WITHOUT_GROUP: index attachments
        # only when there are some. The metadata group always exists (run and status).
        index = IndexType.ALL if files else IndexType.CHUNK | IndexType.MESSAGE | IndexType.METADATA
        writer = Writer(self._file, chunk_size=CHUNK_SIZE, compression=self.compression, index_types=index)
        writer.start(profile="", library=f"hav-sim/{__version__}")
        writer.add_metadata(RUN_METADATA, run)
        for name, media_type, data in files:
            writer.add_attachment(create_time=0, log_time=0, name=name, media_type=media_type, data=data)
        return writer

    def _register_channels(self) -> dict[str, int]:
        """Register schemas and channels: block topics, preview and /tf."""
        field_type = PRECISIONS[self.precision][1]
        ids = {}
        for group in self.groups:
            msg = _block_descriptor(message_name(group.topic), group.channels, field_type)
            ids[group.topic] = self._protobuf_channel(
                group.topic,
                msg,
                "proto3",
                {
                    "units": json.dumps({c.name: c.unit for c in group.channels}),
                    "descriptions": json.dumps({c.name: c.description for c in group.channels}),
                    "sample_rate_hz": repr(self.sample_rate_hz),
                    "layout": BLOCK_LAYOUT,
                    "precision": self.precision,
                },
            )
        if self._preview:
            names = [name for _, _, name in self._preview]
            units = {name: self.groups[i].channels[k].unit for i, k, name in self._preview}
            ids[PREVIEW_TOPIC] = self._protobuf_channel(
                PREVIEW_TOPIC,
                _preview_descriptor(names),
                "proto2",
                {
                    "units": json.dumps(units),
                    "layout": "sample",
                    "sample_rate_hz": repr(self.sample_rate_hz / self.preview_decimation),
                },
            )
            self._preview_dtype = _preview_dtype(len(names))
        if self.frames:
            ids[TF_TOPIC] = self._json_channel(TF_TOPIC, FRAME_TRANSFORMS_SCHEMA)
        return ids  # /scene is registered by set_scene: no empty channel in logs without one

    def _protobuf_channel(
        self, topic: str, msg: descriptor_pb2.DescriptorProto, syntax: str, metadata: dict[str, str]
    ) -> int:
        """Register a protobuf schema (binary FileDescriptorSet) and its channel."""
        schema_id = self._writer.register_schema(
            name=f"{PACKAGE}.{msg.name}", encoding="protobuf", data=_file_descriptor_set(msg, syntax)
        )
        return self._writer.register_channel(
            topic=topic, message_encoding="protobuf", schema_id=schema_id, metadata=metadata
        )

    def _json_channel(self, topic: str, schema: dict) -> int:
        """Register a Foxglove JSON schema and its channel."""
        schema_id = self._writer.register_schema(name=schema["title"], encoding="jsonschema", data=_json_bytes(schema))
        return self._writer.register_channel(topic=topic, message_encoding="json", schema_id=schema_id)

    # -- writing

    def _add(self, topic: str, t_ns: int, data: bytes) -> None:
        """Add one message with log and publish time ``t_ns``."""
        channel_id = self._channel_ids[topic]
        self._sequence[channel_id] += 1
        self._writer.add_message(
            channel_id=channel_id, log_time=t_ns, data=data, publish_time=t_ns, sequence=self._sequence[channel_id]
        )

    def _check_open(self) -> None:
        """Refuse writes after close (the summary is already written)."""
        if self._closed:
            raise HavSimError(f"log: {self.path} is closed")

    @_whole_records
    def write_block(self, t0_s: float, blocks: dict[str, np.ndarray]) -> None:
        """Write one block of samples per group: one message per topic.

        Parameters
        ----------
        t0_s : float
            Time of the first sample, s (>= 0). Sample ``i`` is at ``t0_s + i / sample_rate_hz``.
        blocks : dict of str to ndarray
            For every group's topic, an array (n, nch) of samples, the same n for all.
            A block of n = 0 writes nothing.
        """
        self._check_open()
        t0_s = _check_time("write_block: t0_s", t0_s)
        columns = self._block_columns(blocks)
        n = columns[0].shape[1]
        if n == 0:
            return
        t_ns = _ns(t0_s)
        dt_s = 1.0 / self.sample_rate_hz
        for group, cols in zip(self.groups, columns):
            self._add(group.topic, t_ns, encode_block(t0_s, dt_s, cols))
        if self._preview:
            self._write_preview(t0_s, columns)
        self._samples += n
        end = t0_s + (n - 1) / self.sample_rate_hz
        self._end_time_s = end if self._end_time_s is None else max(self._end_time_s, end)

    def _block_columns(self, blocks: Any) -> list[np.ndarray]:
        """Each group's block as (nch, n), C-contiguous, in the wire dtype."""
        if not isinstance(blocks, dict) or set(blocks) != {g.topic for g in self.groups}:
            got = sorted(blocks) if isinstance(blocks, dict) else type(blocks).__name__
            raise HavSimError(
                f"write_block: blocks must have exactly the topics {', '.join(g.topic for g in self.groups)}; got {got}"
            )
        columns = []
        for group in self.groups:
            arr = _float_array(f"write_block: {group.topic}", blocks[group.topic], (None, len(group.channels)))
            # One transposing cast: each channel's samples become one contiguous run of
            # little-endian floats, the payload of its packed field.
            columns.append(np.ascontiguousarray(arr.T, dtype=self._wire_dtype))
        lengths = {c.shape[1] for c in columns}
        if len(lengths) > 1:
            raise HavSimError(f"write_block: all topics need the same number of samples, got {sorted(lengths)}")
        return columns

    def _write_preview(self, t0_s: float, columns: list[np.ndarray]) -> None:
        """Write every ``preview_decimation``-th sample of the preview channels, one message each.

        The decimation counts samples from the start of the log, so the preview stays
        evenly spaced whatever the block length.
        """
        n = columns[0].shape[1]
        first = -self._samples % self.preview_decimation
        index = np.arange(first, n, self.preview_decimation)
        if index.size == 0:
            return
        records = np.empty(index.size, dtype=self._preview_dtype)
        for number, (i, k, _) in enumerate(self._preview, start=1):
            records[f"k{number}"] = _tag(number, _WIRE_FIXED64)
            records[f"v{number}"] = columns[i][k, index]  # the stored values, widened exactly
        times_ns = np.rint((t0_s + index / self.sample_rate_hz) * 1e9).astype(np.int64).tolist()
        buffer, size = records.tobytes(), records.dtype.itemsize
        for j, t_ns in enumerate(times_ns):
            self._add(PREVIEW_TOPIC, t_ns, buffer[j * size : (j + 1) * size])

    @_whole_records
    def write_poses(self, t_s: np.ndarray, positions: np.ndarray, quaternions: np.ndarray) -> None:
        """Write frame poses on ``/tf``, one ``foxglove.FrameTransforms`` per time.

        Parameters
        ----------
        t_s : ndarray, shape (n,)
            Times, s (>= 0).
        positions : ndarray, shape (n, nframes, 3)
            Frame origins in ``world``, m (already amplified for display by the caller).
        quaternions : ndarray, shape (n, nframes, 4)
            Frame orientations, w x y z.
        """
        self._check_open()
        if not self.frames:
            raise HavSimError("write_poses: no frames were given to LogWriter(frames=...)")
        nf = len(self.frames)
        t = _float_array("write_poses: t_s", t_s, (None,)).astype(np.float64)
        pos = _float_array("write_poses: positions", positions, (t.size, nf, 3)).astype(np.float64)
        quat = _float_array("write_poses: quaternions", quaternions, (t.size, nf, 4)).astype(np.float64)
        if t.size and (not np.all(np.isfinite(t)) or t.min() < 0.0):
            raise HavSimError("write_poses: t_s must be finite and >= 0")
        for t_ns, p_row, q_row in zip(np.rint(t * 1e9).astype(np.int64).tolist(), pos.tolist(), quat.tolist()):
            stamp = _stamp(t_ns)
            transforms = [
                {
                    "timestamp": stamp,
                    "parent_frame_id": "world",
                    "child_frame_id": frame,
                    "translation": {"x": p[0], "y": p[1], "z": p[2]},
                    "rotation": {"x": q[1], "y": q[2], "z": q[3], "w": q[0]},
                }
                for frame, p, q in zip(self.frames, p_row, q_row)
            ]
            self._add(TF_TOPIC, t_ns, _json_bytes({"transforms": transforms}))

    @_whole_records
    def write_event(self, topic: str, schema: dict, t_s: float, record: dict) -> None:
        """One JSON message on an event topic (e.g. ``/hav/blows``), registered on first use.

        Parameters
        ----------
        topic : str
        schema : dict
            JSON schema of the records (with a ``title``), used when the topic is new.
        t_s : float
            Log time of the event.
        record : dict
            JSON-serializable values; units belong in the schema's descriptions.
        """
        self._check_open()
        t_ns = _ns(_check_time("write_event: t_s", t_s))
        if topic not in self._channel_ids:
            _check_topic(topic, set(self._channel_ids))
            self._channel_ids[topic] = self._json_channel(topic, schema)
            self._sequence[self._channel_ids[topic]] = 0
        self._add(topic, t_ns, _json_bytes(record))

    @_whole_records
    def add_metadata(self, name: str, data: dict[str, str]) -> None:
        """A further metadata record (results known only at the end of a run)."""
        self._check_open()
        self._writer.add_metadata(name, _check_str_dict(f"metadata {name}", data))

    @_whole_records
    def set_scene(self, primitives: list[dict]) -> None:
        """Write the static scene once, at t = 0, as a ``foxglove.SceneUpdate`` on ``/scene``.

        Parameters
        ----------
        primitives : list of dict
            One entity each: ``{"frame_id", "id", "type": "sphere"|"cube"|"cylinder",
            "pose": {"position": {x,y,z}, "orientation": {x,y,z,w}}, "size": {x,y,z},
            "color": {r,g,b,a}}``; pose and color are optional (identity, grey).
        """
        self._check_open()
        if self._scene_written:
            raise HavSimError("set_scene: the scene is already written (once per log)")
        entities, ids = [], set()
        for prim in primitives:
            entity = self._scene_entity(prim)
            if entity["id"] in ids:
                raise HavSimError(f"set_scene: duplicate id {entity['id']}")
            ids.add(entity["id"])
            entities.append(entity)
        self._channel_ids[SCENE_TOPIC] = self._json_channel(SCENE_TOPIC, SCENE_UPDATE_SCHEMA)
        self._sequence[self._channel_ids[SCENE_TOPIC]] = 0
        self._add(SCENE_TOPIC, 0, _json_bytes({"deletions": [], "entities": entities}))
        self._scene_written = True

    def _scene_entity(self, prim: Any) -> dict:
        """One ``foxglove.SceneEntity`` holding one primitive, locked to its frame."""
        if not isinstance(prim, dict) or not isinstance(prim.get("id"), str) or prim.get("type") not in _PRIMITIVES:
            raise HavSimError(
                f"set_scene: each primitive needs a string 'id' and a 'type' in {', '.join(_PRIMITIVES)}; got {prim!r}"
            )
        frame = prim.get("frame_id", "world")
        if frame != "world" and frame not in self.frames:
            raise HavSimError(f"set_scene: {prim['id']}: frame_id {frame!r} is neither 'world' nor one of frames")
        pose = prim.get("pose", {})
        try:
            shape = {
                "pose": {
                    "position": _components(pose.get("position", {}), "xyz", 0.0),
                    "orientation": _components(pose.get("orientation", {}), "xyzw", 0.0, w=1.0),
                },
                "size": _components(prim["size"], "xyz", None),
                "color": _components(prim.get("color", {}), "rgba", 0.6, a=1.0),
            }
        except (KeyError, TypeError, ValueError, AttributeError):
            raise HavSimError(
                f"set_scene: {prim['id']}: pose, size and color must be dicts of numbers (size needs x, y, z)"
            ) from None
        if prim["type"] == "cylinder":
            shape.update(bottom_scale=1.0, top_scale=1.0)
        entity = {
            "timestamp": _stamp(0),
            "frame_id": frame,
            "id": prim["id"],
            "lifetime": {"sec": 0, "nsec": 0},
            "frame_locked": True,
            "metadata": [],
        }
        entity.update(
            {key: [] for key in ("arrows", "cubes", "spheres", "cylinders", "lines", "triangles", "texts", "models")}
        )
        entity[_PRIMITIVES[prim["type"]]].append(shape)
        return entity

    # -- closing

    @_whole_records
    def close(self, complete: bool = True, reason: str = "") -> None:
        """Write the ``hav_sim.status`` metadata and the summary, and close the file.

        Parameters
        ----------
        complete : bool
            Whether the run finished.
        reason : str
            Why not, on one line.
        """
        if self._closed:
            return
        self._closed = True
        status = {
            "complete": "true" if complete else "false",
            "reason": " ".join(str(reason).split()),
            "samples": str(self._samples),
            "end_time_s": "" if self._end_time_s is None else repr(self._end_time_s),
        }
        try:
            self._writer.add_metadata(STATUS_METADATA, status)
            self._writer.finish()
            self._file.close()  # the last flush: a full disk may show only here
        except OSError:
            raise  # not placed: _whole_records removes the file
        except BaseException:
            self._file.close()
            self._place(complete)
            raise
        self._place(complete)

    def __enter__(self) -> LogWriter:
        """Return the writer itself."""
        return self

    def __exit__(self, exc_type, exc, tb) -> bool:
        """Close; on an exception, as incomplete with the exception as reason, and re-raise."""
        if exc is None:
            self.close()
        else:
            self.close(complete=False, reason=_one_line(exc))
        return False  # re-raise


_FINAL: dict[Path, Path] = {}  # requested output -> where its last writer left the file


#: How many incomplete names of one output are tried (``.incomplete``, ``.incomplete-2``, ...).
MAX_INCOMPLETE_NAMES = 1000


def partial_path(path: str | Path, number: int = 1) -> Path:
    """An incomplete log's name when ``path`` is taken: ``<stem>.incomplete<suffix>``, then ``.incomplete-2``, ..."""
    path = Path(path)
    tail = "" if number == 1 else f"-{number}"
    return path.with_name(f"{path.stem}.incomplete{tail}{path.suffix}")


def _incomplete_names(path: Path) -> Iterable[Path]:
    """Where an incomplete log may go, in order: ``path`` itself if free, then its partial names."""
    yield path
    for number in range(1, MAX_INCOMPLETE_NAMES + 1):
        yield partial_path(path, number)


def final_path(path: str | Path) -> Path:
    """Where the last LogWriter of ``path`` in this process left its file (``path`` itself if none)."""
    return _FINAL.get(Path(path), Path(path))


def _components(values: dict, keys: str, default: float | None, **special: float) -> dict[str, float]:
    """Floats for ``keys`` from a dict; missing ones take ``special`` or ``default`` (None: required)."""
    out = {}
    for key in keys:
        fallback = special.get(key, default)
        out[key] = float(values[key] if fallback is None else values.get(key, fallback))
    return out


# ---------------------------------------------------------------- reader


@dataclass
class Log:
    """A sensor log read back into numpy.

    Attributes
    ----------
    channels : dict of str to ndarray
        Samples per channel name, float64 (float32-stored values widened exactly).
    units : dict of str to str
    time_s : dict of str to ndarray
        Sample times per channel (channels of one topic share one array).
    sample_rate_hz : float
    metadata : dict of str to dict
        Metadata records by name, ``hav_sim.run`` and ``hav_sim.status`` included.
    attachments : dict of str to bytes
    complete : bool
        From ``hav_sim.status``; False when it is absent (a truncated file).
    warnings : list of str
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
        # An edited rate or unit table is named by _check_topic, not taken for damage here.
        self.rate_text = channel.metadata.get("sample_rate_hz", "")
        self.sample_rate_hz = _lenient_float(self.rate_text)
        units = json.loads(channel.metadata.get("units", "{}"))
        self.units: dict[str, str] = units if isinstance(units, dict) else {}
        self.fields = self._fields(schema)  # field number -> (channel name, dtype)
        self.t0: list[float] = []
        self.dt: list[float] = []  # each block's own sample interval (field 2)
        self.parts: list[list[np.ndarray]] = []

    def _fields(self, schema: Schema) -> dict[int, tuple[str, np.dtype]]:
        """Channel fields of the block message named by the schema."""
        fds = descriptor_pb2.FileDescriptorSet.FromString(schema.data)
        package, _, name = schema.name.rpartition(".")
        for fd in fds.file:
            for msg in fd.message_type:
                if fd.package == package and msg.name == name:
                    return {
                        f.number: (f.name, _WIRE_DTYPES[f.type])
                        for f in msg.field
                        if f.label == _FieldType.LABEL_REPEATED and f.type in _WIRE_DTYPES
                    }
        raise ValueError(f"schema {schema.name} of {self.topic} has no message {name}")

    def add(self, data: bytes) -> None:
        """Decode one block message: packed fields straight into numpy views."""
        wire = _wire_fields(data)
        t0, dt = (struct.unpack_from("<d", data, wire[k][-1][1])[0] if k in wire else 0.0 for k in (1, 2))
        arrays = []
        for number, (_, dtype) in self.fields.items():
            spans = [data[start:end] for w, start, end in wire.get(number, ()) if w == _WIRE_LEN]
            # A packed field may legally come in several pieces; ours come in one.
            arrays.append(np.frombuffer(b"".join(spans) if len(spans) != 1 else spans[0], dtype=dtype))
        if len({a.size for a in arrays}) > 1:
            raise ValueError(f"a message on {self.topic} has channels of unequal length")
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


_EDITED = "the log was edited or damaged"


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
