"""Writing a sensor log: :class:`LogWriter`, whole records under interrupts, safe final names.

A log is written through :mod:`hav_sim.io.outputs` (a lock per output, no overwrite
without force, a temporary name when it replaces a file); an interrupt that arrives
while a record is half written waits until the record is whole (:func:`interrupt`);
an incomplete log never replaces a file (:func:`partial_path`).
"""

from __future__ import annotations

import contextlib
import contextvars
import functools
import heapq
import json
import os
from pathlib import Path
from typing import Any, BinaryIO

import numpy as np
from google.protobuf import descriptor_pb2
from mcap.writer import IndexType, Writer

from hav_sim import __version__
from hav_sim.errors import HavSimError
from hav_sim.io import outputs
from hav_sim.io._closing import Closing
from hav_sim.io._foxglove import (
    FRAME_TRANSFORMS_SCHEMA,
    SCENE_UPDATE_SCHEMA,
    frame_transforms,
    json_bytes,
    preview_messages,
    scene_entity,
)
from hav_sim.io._mcap_codec import (
    block_descriptor,
    encode_block,
    encode_shuffled_block,
    file_descriptor_set,
    preview_descriptor,
    preview_dtype,
    round_mantissa,
    shuffled_descriptor,
)
from hav_sim.io._mcap_layout import (
    BLOCK_ENCODINGS,
    BLOCK_LAYOUT,
    CHUNK_SIZE,
    COMPRESSIONS,
    PACKAGE,
    PRECISIONS,
    PREVIEW_TOPIC,
    RUN_METADATA,
    SCENE_TOPIC,
    STATUS_METADATA,
    TF_TOPIC,
    check_attachments,
    check_frames,
    check_groups,
    check_positive,
    check_str_dict,
    check_time,
    check_topic,
    float_array,
    message_name,
    ns,
)
from hav_sim.io._mcap_names import FINAL_PATHS, MAX_INCOMPLETE_NAMES, final_path, incomplete_names, partial_path
from hav_sim.io._plot import PlotStreams

__all__ = ["MAX_INCOMPLETE_NAMES", "MIRROR", "LogWriter", "final_path", "interrupt", "partial_path"]


def _one_line(exc: BaseException) -> str:
    """``Type: message`` on one line, for the status record."""
    text = " ".join(str(exc).split())
    return f"{type(exc).__name__}: {text}" if text else type(exc).__name__


# ---------------------------------------------------------------- whole records


class _Deferral:
    """An interrupt that arrives while a record is half written waits until it is whole.

    Raising inside the MCAP writer (between a chunk's bytes and its index) would leave
    a footer that indexes records that are not there; doctor rejects such a file.
    """

    depth = 0
    pending: BaseException | None = None


def interrupt(exc: BaseException) -> None:
    """Raise ``exc`` now, or as soon as the log record being written is complete.

    For signal handlers: a SIGINT or SIGTERM during :meth:`LogWriter.write_block` is
    raised when the block is whole, so the log stays readable.

    Parameters
    ----------
    exc : BaseException
        What to raise, e.g. ``KeyboardInterrupt()``.

    Raises
    ------
    BaseException
        ``exc``, at once when no record is being written.
    """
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


# ---------------------------------------------------------------- the writer

#: The sink that every LogWriter opened in this context (without ``mirror=``) also sends its
#: channels and messages to, e.g. ``hav_sim.io.live``'s server during ``hav-sim run --live``.
MIRROR: contextvars.ContextVar = contextvars.ContextVar("hav_sim_log_mirror", default=None)


class LogWriter(Closing):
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
    compression : {"lz4", "zstd", "none"}
        Chunk compression.
    plot_rate_hz : float, optional
        Also write every group, anti-alias filtered and decimated to this rate, as one
        message per sample on ``/hav/plot/<group>`` (:mod:`hav_sim.io._plot`); it must
        divide ``sample_rate_hz`` by a whole number from 1 to 100. None: no plot topics.
    layout : {"block", "shuffled"}
        How block topics store samples: packed floats (layout 1), or a byte-shuffled
        ``bytes`` field per channel (layout 2, about 20 % smaller float64 under zstd, and
        it allows ``channel_precision`` and ``mantissa_bits``).
    channel_precision : dict of str to str, optional
        Layout 2: per channel, a precision other than ``precision``.
    mantissa_bits : int, optional
        Layout 2: float64 channels keep this many explicit mantissa bits, 1 to 52
        (relative error <= 2**-(bits + 1)); None or 52: exact.
    mirror : object, optional
        Also given every channel and message as it is written: ``mirror.channel(channel_id,
        topic, message_encoding, schema_name, schema_encoding, schema_data, metadata)`` and
        ``mirror.message(channel_id, log_time_ns, data)``, the same bytes as the file's
        (a live view, :mod:`hav_sim.io.live`). Default: :data:`MIRROR`'s value, usually None.

    Raises
    ------
    HavSimError
        If an argument is malformed (groups, rate, precision, compression, metadata,
        attachments, preview, frames), or the output exists without ``force``, lies
        where no file can be created, or is being written by another process.
    hav_sim.io.outputs.OutputError
        If the file cannot be created or written.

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
        plot_rate_hz: float | None = None,
        layout: str = "block",
        channel_precision: dict[str, str] | None = None,
        mantissa_bits: int | None = None,
        mirror=None,
    ):
        self.path = Path(path)
        self._requested = self.path
        if compression not in COMPRESSIONS:
            raise HavSimError(f"compression: must be one of {', '.join(COMPRESSIONS)}, got {compression!r}")
        self.compression = COMPRESSIONS[compression]
        self.groups = check_groups(groups)
        self.sample_rate_hz = check_positive("sample_rate_hz", sample_rate_hz)
        if precision not in PRECISIONS:
            raise HavSimError(f"precision: must be one of {', '.join(PRECISIONS)}, got {precision!r}")
        self.precision = precision
        self._wire_dtype = np.dtype(PRECISIONS[precision][0])
        run = check_str_dict("metadata", metadata)
        files = check_attachments(attachments)
        self._preview = self._check_preview(preview)
        if isinstance(preview_decimation, bool) or not isinstance(preview_decimation, int) or preview_decimation < 1:
            raise HavSimError(f"preview_decimation: must be an integer >= 1, got {preview_decimation!r}")
        self.preview_decimation = preview_decimation
        self.frames = check_frames(frames)
        self._dtypes = self._check_layout(layout, channel_precision, mantissa_bits)
        self._plot = (
            None
            if plot_rate_hz is None
            else PlotStreams(self.groups, self.sample_rate_hz, check_positive("plot_rate_hz", plot_rate_hz))
        )
        self._pending: list[tuple[int, int, str, bytes]] = []  # heap: (log time, order, topic, message)
        self._order = 0
        self._samples = 0
        self._end_time_s: float | None = None
        self._scene_written = False
        self._closed = True  # until the file is open, close() has nothing to do
        self._mirror = mirror if mirror is not None else MIRROR.get()
        self._file = self._open(force)
        self._begin(run, files)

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

    def _check_layout(self, layout: Any, channel_precision: Any, mantissa_bits: Any) -> list[list[str]]:
        """The stored dtype of each group's channels; layout, per-channel precision and rounding checked."""
        if layout not in BLOCK_ENCODINGS:
            raise HavSimError(f"layout: must be one of {', '.join(BLOCK_ENCODINGS)}, got {layout!r}")
        self.layout = layout
        overrides = dict(channel_precision or {})
        names = {c.name for g in self.groups for c in g.channels}
        bad = [k for k, v in overrides.items() if k not in names or v not in PRECISIONS]
        if bad or (overrides and layout != "shuffled"):
            raise HavSimError(
                f"channel_precision: needs layout 'shuffled' and maps channels of the groups to "
                f"{' or '.join(PRECISIONS)}; got {sorted(bad) or sorted(overrides)}"
            )
        bits = 52 if mantissa_bits is None else mantissa_bits
        if (
            isinstance(bits, bool)
            or not isinstance(bits, int)
            or not 1 <= bits <= 52
            or (bits < 52 and layout != "shuffled")
        ):
            raise HavSimError(
                f"mantissa_bits: must be an integer from 1 to 52 with layout 'shuffled', got {mantissa_bits!r}"
            )
        self.mantissa_bits = bits
        return [[PRECISIONS[overrides.get(c.name, self.precision)][0] for c in g.channels] for g in self.groups]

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

    def _begin(self, run: dict[str, str], files: list[tuple[str, str, bytes]]) -> None:
        """Write the header records into the open file; on a failure, leave nothing behind."""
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
                self.path = outputs.claim(self._tmp, incomplete_names(self.path))
            FINAL_PATHS[self._requested] = self.path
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
        for group, dtypes in zip(self.groups, self._dtypes):
            meta = {
                "units": json.dumps({c.name: c.unit for c in group.channels}),
                "descriptions": json.dumps({c.name: c.description for c in group.channels}),
                "sample_rate_hz": repr(self.sample_rate_hz),
                "layout": BLOCK_LAYOUT,
                "precision": self.precision,
            }
            if self.layout == "shuffled":
                msg = shuffled_descriptor(message_name(group.topic), group.channels)
                meta["layout_version"] = "2"
                meta["dtypes"] = json.dumps({c.name: d for c, d in zip(group.channels, dtypes)})
                meta["mantissa_bits"] = str(self.mantissa_bits)
            else:
                msg = block_descriptor(message_name(group.topic), group.channels, field_type)
            ids[group.topic] = self._protobuf_channel(group.topic, msg, "proto3", meta)
        for topic, msg, meta in self._plot.channels() if self._plot else ():
            ids[topic] = self._protobuf_channel(topic, msg, "proto2", meta)
        if self._preview:
            ids[PREVIEW_TOPIC] = self._register_preview()
        if self.frames:
            ids[TF_TOPIC] = self._json_channel(TF_TOPIC, FRAME_TRANSFORMS_SCHEMA)
        return ids  # /scene is registered by set_scene: no empty channel in logs without one

    def _register_preview(self) -> int:
        """Register the preview topic, one ``double`` per preview channel."""
        names = [name for _, _, name in self._preview]
        units = {name: self.groups[i].channels[k].unit for i, k, name in self._preview}
        self._preview_dtype = preview_dtype(len(names))
        return self._protobuf_channel(
            PREVIEW_TOPIC,
            preview_descriptor(names),
            "proto2",
            {
                "units": json.dumps(units),
                "layout": "sample",
                "sample_rate_hz": repr(self.sample_rate_hz / self.preview_decimation),
            },
        )

    def _protobuf_channel(
        self, topic: str, msg: descriptor_pb2.DescriptorProto, syntax: str, metadata: dict[str, str]
    ) -> int:
        """Register a protobuf schema (binary FileDescriptorSet) and its channel."""
        schema = (f"{PACKAGE}.{msg.name}", "protobuf", file_descriptor_set(msg, syntax))
        return self._register(topic, "protobuf", schema, metadata)

    def _json_channel(self, topic: str, schema: dict) -> int:
        """Register a Foxglove JSON schema and its channel."""
        return self._register(topic, "json", (schema["title"], "jsonschema", json_bytes(schema)), {})

    def _register(self, topic: str, message_encoding: str, schema: tuple, metadata: dict[str, str]) -> int:
        """Register a schema ``(name, encoding, data)`` and its channel; each channel passes here, and to the mirror."""
        schema_id = self._writer.register_schema(name=schema[0], encoding=schema[1], data=schema[2])
        channel_id = self._writer.register_channel(
            topic=topic, message_encoding=message_encoding, schema_id=schema_id, metadata=metadata
        )
        if self._mirror is not None:
            self._mirror.channel(channel_id, topic, message_encoding, *schema, metadata)
        return channel_id

    # -- writing

    def _add(self, topic: str, t_ns: int, data: bytes) -> None:
        """Add one message with log and publish time ``t_ns``: every message passes here, and to the mirror."""
        channel_id = self._channel_ids[topic]
        self._sequence[channel_id] += 1
        self._writer.add_message(
            channel_id=channel_id, log_time=t_ns, data=data, publish_time=t_ns, sequence=self._sequence[channel_id]
        )
        if self._mirror is not None:
            self._mirror.message(channel_id, t_ns, data)

    def _queue(self, topic: str, t_ns: int, data: bytes) -> None:
        """Hold a message until every earlier one is known (see :meth:`_flush`)."""
        self._order += 1
        heapq.heappush(self._pending, (t_ns, self._order, topic, data))

    def _flush(self, before_ns: int | None = None) -> None:
        """Write the held messages earlier than ``before_ns`` (None: all), in log-time order.

        A block's messages (stamped at its start) and its per-sample messages (plot, poses,
        events) arrive in separate calls; held until the next block, they go to the file in
        time order, so a reader or doctor sees log times that never decrease.
        """
        while self._pending and (before_ns is None or self._pending[0][0] < before_ns):
            t_ns, _, topic, data = heapq.heappop(self._pending)
            self._add(topic, t_ns, data)

    def _check_open(self) -> None:
        """Refuse writes after close (the summary is already written)."""
        if self._closed:
            raise HavSimError(f"log: {self.path} is closed")

    @_whole_records
    def write_block(self, t0_s: float, blocks: dict[str, np.ndarray]) -> None:
        """Write one block of samples per group: one message per topic (and its plot samples).

        The messages are held until the next block (or :meth:`close`) and then written
        with those of :meth:`write_poses` and :meth:`write_event` in log-time order.

        Parameters
        ----------
        t0_s : float
            Time of the first sample, s (>= 0). Sample ``i`` is at ``t0_s + i / sample_rate_hz``.
        blocks : dict of str to ndarray
            For every group's topic, an array (n, nch) of samples, the same n for all.
            A block of n = 0 writes nothing.

        Raises
        ------
        HavSimError
            If the log is closed, ``t0_s`` is not a finite time >= 0, or the blocks do
            not match the groups (topics, shapes, real numbers, one length).
        hav_sim.io.outputs.OutputError
            If the file system refuses the write (the file is removed).
        """
        self._check_open()
        t0_s = check_time("write_block: t0_s", t0_s)
        columns = self._block_columns(blocks)
        n = columns[0].shape[1]
        if n == 0:
            return
        t_ns = ns(t0_s)
        dt_s = 1.0 / self.sample_rate_hz
        stored = self._stored(columns)
        new = [(t_ns, g.topic, self._encode(t0_s, dt_s, cols)) for g, cols in zip(self.groups, stored)]
        if self._preview:
            new += self._preview_messages(t0_s, stored)
        if self._plot:
            new += self._plot.push(columns)
        self._flush(min(t for t, _, _ in new))  # nothing still to come is earlier than these
        for t, topic, data in new:
            self._queue(topic, t, data)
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
            arr = float_array(f"write_block: {group.topic}", blocks[group.topic], (None, len(group.channels)))
            columns.append(np.ascontiguousarray(arr.T, dtype=np.float64))
        lengths = {c.shape[1] for c in columns}
        if len(lengths) > 1:
            raise HavSimError(f"write_block: all topics need the same number of samples, got {sorted(lengths)}")
        return columns

    def _stored(self, columns: list[np.ndarray]) -> list:
        """Each group's samples as stored: (nch, n) in the wire dtype (layout 1), or a list of
        per-channel arrays in their dtypes, float64 rounded to ``mantissa_bits`` (layout 2)."""
        if self.layout == "block":
            # One cast per group: each channel's samples become one contiguous run of
            # little-endian floats, the payload of its packed field.
            return [np.ascontiguousarray(c, dtype=self._wire_dtype) for c in columns]
        return [
            [round_mantissa(row, self.mantissa_bits) if d == "<f8" else row.astype(d) for row, d in zip(c, dtypes)]
            for c, dtypes in zip(columns, self._dtypes)
        ]

    def _encode(self, t0_s: float, dt_s: float, cols) -> bytes:
        """One block message in the log's layout."""
        if self.layout == "block":
            return encode_block(t0_s, dt_s, cols)
        return encode_shuffled_block(t0_s, dt_s, cols)

    def _preview_messages(self, t0_s: float, stored: list) -> list[tuple[int, str, bytes]]:
        """Every ``preview_decimation``-th sample of the preview channels, one message each (unfiltered).

        The decimation counts samples from the start of the log, so the preview stays
        evenly spaced whatever the block length.
        """
        first = -self._samples % self.preview_decimation
        columns = [np.asarray(c, dtype=np.float64) if isinstance(c, list) else c for c in stored]
        return [
            (t_ns, PREVIEW_TOPIC, data)
            for t_ns, data in preview_messages(
                t0_s, columns, self._preview, first, self.preview_decimation, self.sample_rate_hz, self._preview_dtype
            )
        ]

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

        Raises
        ------
        HavSimError
            If the log is closed or has no frames, an array has the wrong shape or is
            not real, or a time is not finite and >= 0.
        hav_sim.io.outputs.OutputError
            If the file system refuses the write (the file is removed).
        """
        self._check_open()
        if not self.frames:
            raise HavSimError("write_poses: no frames were given to LogWriter(frames=...)")
        nf = len(self.frames)
        t = float_array("write_poses: t_s", t_s, (None,)).astype(np.float64)
        pos = float_array("write_poses: positions", positions, (t.size, nf, 3)).astype(np.float64)
        quat = float_array("write_poses: quaternions", quaternions, (t.size, nf, 4)).astype(np.float64)
        if t.size and (not np.all(np.isfinite(t)) or t.min() < 0.0):
            raise HavSimError("write_poses: t_s must be finite and >= 0")
        for t_ns, p_row, q_row in zip(np.rint(t * 1e9).astype(np.int64).tolist(), pos.tolist(), quat.tolist()):
            self._queue(TF_TOPIC, t_ns, frame_transforms(t_ns, self.frames, p_row, q_row))

    @_whole_records
    def write_event(self, topic: str, schema: dict, t_s: float, record: dict) -> None:
        """One JSON message on an event topic (e.g. ``/hav/blows``), registered on first use.

        Parameters
        ----------
        topic : str
            The event topic, ``/word/word`` and not a topic of the log's groups.
        schema : dict
            JSON schema of the records (with a ``title``), used when the topic is new.
        t_s : float
            Log time of the event.
        record : dict
            JSON-serializable values; units belong in the schema's descriptions.

        Raises
        ------
        HavSimError
            If the log is closed, ``t_s`` is not a finite time >= 0, or a new topic is
            malformed, reserved or a block topic.
        hav_sim.io.outputs.OutputError
            If the file system refuses the write (the file is removed).
        """
        self._check_open()
        t_ns = ns(check_time("write_event: t_s", t_s))
        if topic not in self._channel_ids:
            check_topic(topic, set(self._channel_ids))
            self._channel_ids[topic] = self._json_channel(topic, schema)
            self._sequence[self._channel_ids[topic]] = 0
        self._queue(topic, t_ns, json_bytes(record))

    @_whole_records
    def add_metadata(self, name: str, data: dict[str, str]) -> None:
        """A further metadata record (results known only at the end of a run).

        Parameters
        ----------
        name : str
            The record's name, e.g. ``"hav_sim.results"``.
        data : dict of str to str
            Its values.

        Raises
        ------
        HavSimError
            If the log is closed or ``data`` is not a dict of str to str.
        hav_sim.io.outputs.OutputError
            If the file system refuses the write (the file is removed).
        """
        self._check_open()
        self._writer.add_metadata(name, check_str_dict(f"metadata {name}", data))

    @_whole_records
    def set_scene(self, primitives: list[dict]) -> None:
        """Write the static scene once, at t = 0, as a ``foxglove.SceneUpdate`` on ``/scene``.

        Parameters
        ----------
        primitives : list of dict
            One entity each: ``{"frame_id", "id", "type": "sphere"|"cube"|"cylinder",
            "pose": {"position": {x,y,z}, "orientation": {x,y,z,w}}, "size": {x,y,z},
            "color": {r,g,b,a}}``; pose and color are optional (identity, grey).

        Raises
        ------
        HavSimError
            If the log is closed, the scene is already written, an id repeats, or a
            primitive is malformed or names an unknown frame.
        hav_sim.io.outputs.OutputError
            If the file system refuses the write (the file is removed).
        """
        self._check_open()
        if self._scene_written:
            raise HavSimError("set_scene: the scene is already written (once per log)")
        entities, ids = [], set()
        for prim in primitives:
            entity = scene_entity(prim, self.frames)
            if entity["id"] in ids:
                raise HavSimError(f"set_scene: duplicate id {entity['id']}")
            ids.add(entity["id"])
            entities.append(entity)
        self._channel_ids[SCENE_TOPIC] = self._json_channel(SCENE_TOPIC, SCENE_UPDATE_SCHEMA)
        self._sequence[self._channel_ids[SCENE_TOPIC]] = 0
        self._queue(SCENE_TOPIC, 0, json_bytes({"deletions": [], "entities": entities}))
        self._scene_written = True

    # -- closing

    @_whole_records
    def close(self, complete: bool = True, reason: str = "") -> None:
        """Write the ``hav_sim.status`` metadata and the summary, and close the file.

        A second call does nothing.

        Parameters
        ----------
        complete : bool
            Whether the run finished.
        reason : str
            Why not, on one line.

        Raises
        ------
        HavSimError
            If, without ``force``, a file appeared under the output's name meanwhile.
        hav_sim.io.outputs.OutputError
            If the file system refuses the last writes, or every incomplete name is
            taken (the file is removed).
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
            for t_ns, topic, data in self._plot.finish() if self._plot else ():
                self._queue(topic, t_ns, data)
            self._flush()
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

    def __exit__(self, exc_type, exc, tb) -> bool:
        """Close; on an exception, as incomplete with the exception as reason, and re-raise.

        Parameters and return as ``Closing.__exit__``.
        """
        if exc is None:
            self.close()
        else:
            self.close(complete=False, reason=_one_line(exc))
        return False  # re-raise
