"""The layout of a sensor log: its topics, metadata names, precisions and sensor groups.

What the writer and the reader of :mod:`hav_sim.io.mcap_log` must agree on lives here,
once: the reserved topics, the metadata record names, the channel ``layout`` marker,
the stored precisions and their protobuf field types, and the rules a :class:`Group`
of channels follows (topic and channel names, one protobuf message per topic). The
checks of the writer's other arguments (metadata, attachments, times, frames, sample
arrays) are here too, each failing in one line that names the argument.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass
from typing import Any

import numpy as np
from google.protobuf import descriptor_pb2
from mcap.writer import CompressionType

from hav_sim.errors import HavSimError
from hav_sim.io.channels import Channel

PREVIEW_TOPIC = "/hav/preview"
TF_TOPIC = "/tf"
SCENE_TOPIC = "/scene"
RUN_METADATA = "hav_sim.run"
STATUS_METADATA = "hav_sim.status"
BLOCK_LAYOUT = "block"
PACKAGE = "hav_sim"
# The plottable topics, /hav/plot/<group> (one message per decimated sample).
PLOT_PREFIX = "/hav/plot"
SAMPLE_LAYOUT = "sample"
# How block topics store their samples: "block" (layout 1: packed floats, what every log
# before layout 2 holds) or "shuffled" (layout 2: a byte-shuffled bytes field per channel,
# each with its dtype in the channel metadata "dtypes"). Channel metadata
# "layout_version" says which ("1" when absent).
BLOCK_ENCODINGS = ("block", "shuffled")

# About 1 MB per chunk (the mcap default): big enough for zstd to work well, small
# enough that a killed run loses at most about a second of a 20-channel 10 kHz log.
CHUNK_SIZE = 1024 * 1024

# Chunk compression. Interleaved float data barely compresses with either (zstd saves
# ~20 %); byte-shuffled blocks (layout 2) and the per-sample topics compress well with
# zstd (see docs/explanation/mcap-schema.md). LogWriter's default stays lz4 for speed.
COMPRESSIONS = {"lz4": CompressionType.LZ4, "zstd": CompressionType.ZSTD, "none": CompressionType.NONE}

FieldType = descriptor_pb2.FieldDescriptorProto
PRECISIONS = {"float32": ("<f4", FieldType.TYPE_FLOAT), "float64": ("<f8", FieldType.TYPE_DOUBLE)}

RESERVED_TOPICS = (PREVIEW_TOPIC, TF_TOPIC, SCENE_TOPIC)
HEADER_FIELDS = ("t0_s", "dt_s")  # field numbers 1 and 2; channels start at 3

_NAME = re.compile(r"[a-z][a-z0-9_]*\Z")
_TOPIC = re.compile(r"(/[a-z][a-z0-9_]*)+\Z")


@dataclass(frozen=True)
class Group:
    """Channels sampled together and logged on one topic.

    Parameters
    ----------
    topic : str
        e.g. ``"/hav/acceleration"``; its last part names the protobuf message
        (``hav_sim.AccelerationBlock``).
    channels : tuple of Channel
        The group's channels, in the order of their protobuf fields (from 3).
    """

    topic: str
    channels: tuple[Channel, ...]


def message_name(topic: str) -> str:
    """Protobuf message name of a block topic.

    Parameters
    ----------
    topic : str
        A block topic, e.g. ``"/hav/acceleration"``.

    Returns
    -------
    str
        Its last part in CamelCase, followed by ``Block``.

    Examples
    --------
    >>> message_name("/hav/acceleration")
    'AccelerationBlock'
    >>> message_name("/hav/hand_force")
    'HandForceBlock'
    """
    tail = topic.rsplit("/", 1)[-1]
    return "".join(part.capitalize() for part in tail.split("_")) + "Block"


def plot_topic(topic: str) -> str:
    """The plottable topic of a block topic: ``/hav/plot/<its last part>``.

    Parameters
    ----------
    topic : str
        A block topic.

    Returns
    -------
    str
        Its plot topic.

    Examples
    --------
    >>> plot_topic("/hav/acceleration")
    '/hav/plot/acceleration'
    """
    return f"{PLOT_PREFIX}/{topic.rsplit('/', 1)[-1]}"


def ns(t_s: float) -> int:
    """Simulation seconds -> MCAP nanoseconds, ``round(t * 1e9)``.

    Parameters
    ----------
    t_s : float
        Time, s (>= 0).

    Returns
    -------
    int
        Time, ns.

    Examples
    --------
    >>> ns(0.0015)
    1500000
    """
    return round(t_s * 1e9)


def check_groups(groups: Any) -> tuple[Group, ...]:
    """Validate the groups: topics and channel names well-formed and unique.

    Parameters
    ----------
    groups : iterable of Group
        The log's sensor groups.

    Returns
    -------
    tuple of Group
        The same groups.

    Raises
    ------
    HavSimError
        If there is no group, an item is not a :class:`Group`, a topic or channel name
        is malformed, reserved or repeated, two topics map to one message, or a group
        has no channels.
    """
    groups = tuple(groups)
    if not groups:
        raise HavSimError("groups: at least one Group is required")
    topics, names, messages = set(), set(), {}
    for group in groups:
        if not isinstance(group, Group):
            raise HavSimError(f"groups: expected Group, got {type(group).__name__}")
        check_topic(group.topic, topics)
        name = message_name(group.topic)
        if name in messages:
            raise HavSimError(f"groups: topics {messages[name]} and {group.topic} both map to message {PACKAGE}.{name}")
        messages[name] = group.topic
        if not group.channels:
            raise HavSimError(f"groups: {group.topic} has no channels")
        for channel in group.channels:
            _check_channel(channel, group.topic, names)
    return groups


def check_topic(topic: Any, seen: set[str]) -> None:
    """Check a new topic: ``/word/word``, not reserved, not seen before.

    Parameters
    ----------
    topic : str
        The topic.
    seen : set of str
        The topics already taken; ``topic`` is added.

    Raises
    ------
    HavSimError
        If the topic is malformed, reserved or in ``seen``.
    """
    if not isinstance(topic, str) or not _TOPIC.match(topic):
        raise HavSimError(f"groups: topic {topic!r} must look like '/hav/acceleration' (lower-case snake_case parts)")
    if topic in RESERVED_TOPICS or topic.startswith(PLOT_PREFIX + "/") or topic == PLOT_PREFIX:
        raise HavSimError(
            f"groups: topic {topic} is reserved (reserved: {', '.join(RESERVED_TOPICS)}, {PLOT_PREFIX}/...)"
        )
    if topic in seen:
        raise HavSimError(f"groups: duplicate topic {topic}")
    seen.add(topic)


def _check_channel(channel: Any, topic: str, seen: set[str]) -> None:
    """A channel: snake_case name, unique over all groups, string unit and description."""
    if not isinstance(channel, Channel):
        raise HavSimError(f"groups: {topic}: expected Channel, got {type(channel).__name__}")
    if not isinstance(channel.name, str) or not _NAME.match(channel.name):
        raise HavSimError(f"groups: {topic}: channel name {channel.name!r} must be snake_case")
    if channel.name in HEADER_FIELDS:
        raise HavSimError(f"groups: {topic}: channel name {channel.name} is reserved ({', '.join(HEADER_FIELDS)})")
    if channel.name in seen:
        raise HavSimError(f"groups: duplicate channel name {channel.name} (names must be unique across groups)")
    if not isinstance(channel.unit, str) or not isinstance(channel.description, str):
        raise HavSimError(f"groups: {topic}: channel {channel.name}: unit and description must be strings")
    seen.add(channel.name)


# ---------------------------------------------------------------- the writer's other arguments


def check_str_dict(what: str, data: Any) -> dict[str, str]:
    """Check MCAP metadata: a dict of str to str.

    Parameters
    ----------
    what : str
        The argument, for the error.
    data : dict of str to str
        The metadata.

    Returns
    -------
    dict of str to str
        A copy.

    Raises
    ------
    HavSimError
        If ``data`` is not a dict of str to str.
    """
    if not isinstance(data, dict) or not all(isinstance(k, str) and isinstance(v, str) for k, v in data.items()):
        raise HavSimError(f"{what}: must be a dict of str to str")
    return dict(data)


def check_attachments(attachments: Any) -> list[tuple[str, str, bytes]]:
    """Check attachments: (name, media_type, data) triples with unique names.

    Parameters
    ----------
    attachments : iterable of (str, str, bytes-like)
        Name (non-empty), media type and contents of each file.

    Returns
    -------
    list of (str, str, bytes)
        The same, with the contents as bytes.

    Raises
    ------
    HavSimError
        If an item is not such a triple, or a name repeats.
    """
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


def check_positive(what: str, value: Any) -> float:
    """Check a finite positive number.

    Parameters
    ----------
    what : str
        The argument, for the error.
    value : float
        The number.

    Returns
    -------
    float
        The number, as a float.

    Raises
    ------
    HavSimError
        If ``value`` is not a number, not finite, or not > 0.
    """
    try:
        value = float(value)
    except (TypeError, ValueError):
        raise HavSimError(f"{what}: must be a number, got {value!r}") from None
    if not math.isfinite(value) or value <= 0.0:
        raise HavSimError(f"{what}: must be finite and > 0, got {value}")
    return value


def check_time(what: str, t_s: Any) -> float:
    """Check a finite time >= 0 (MCAP timestamps are unsigned).

    Parameters
    ----------
    what : str
        The argument, for the error.
    t_s : float
        The time, s.

    Returns
    -------
    float
        The time, as a float.

    Raises
    ------
    HavSimError
        If ``t_s`` is not a number, not finite, or < 0.
    """
    try:
        t_s = float(t_s)
    except (TypeError, ValueError):
        raise HavSimError(f"{what}: must be a number, got {t_s!r}") from None
    if not math.isfinite(t_s) or t_s < 0.0:
        raise HavSimError(f"{what}: must be finite and >= 0, got {t_s}")
    return t_s


def check_frames(frames: Any) -> tuple[str, ...]:
    """Check the child frame names for /tf: unique, non-empty, not 'world'.

    Parameters
    ----------
    frames : iterable of str
        The names.

    Returns
    -------
    tuple of str
        The same names.

    Raises
    ------
    HavSimError
        If a name is not a non-empty str, is ``world``, or repeats.
    """
    frames = tuple(frames)
    for frame in frames:
        if not isinstance(frame, str) or not frame or frame == "world":
            raise HavSimError(f"frames: {frame!r} is not a valid child frame name (non-empty, not 'world')")
    if len(set(frames)) != len(frames):
        raise HavSimError("frames: duplicate frame names")
    return frames


def float_array(what: str, value: Any, shape: tuple[int | None, ...]) -> np.ndarray:
    """Check an array of real numbers and its shape.

    Parameters
    ----------
    what : str
        The argument, for the error.
    value : array_like
        The values.
    shape : tuple of int or None
        The shape it must have (None: any length).

    Returns
    -------
    ndarray
        ``numpy.asarray(value)``, not converted.

    Raises
    ------
    HavSimError
        If the values are not real numbers (bool, int or float) or the shape differs.
    """
    arr = np.asarray(value)
    if arr.dtype.kind not in "biuf":
        raise HavSimError(f"{what}: must be real numbers, got dtype {arr.dtype}")
    if arr.ndim != len(shape) or any(s is not None and s != a for s, a in zip(shape, arr.shape)):
        want = "(" + ", ".join("n" if s is None else str(s) for s in shape) + ")"
        raise HavSimError(f"{what}: shape must be {want}, got {arr.shape}")
    return arr
