"""What a log holds for Foxglove's panels: the 3D scene, the frame poses and the plot preview.

``/scene`` (``foxglove.SceneUpdate``) and ``/tf`` (``foxglove.FrameTransforms``) are JSON
messages, for the 3D panel; ``/hav/preview`` holds every ``preview_decimation``-th
sample of chosen channels as one protobuf message per sample, because the plot panel
gives every array element of a block the message time.
"""

from __future__ import annotations

import json
from collections.abc import Iterator, Sequence
from typing import Any

import numpy as np

from hav_sim.errors import HavSimError
from hav_sim.io._mcap_codec import WIRE_FIXED64, tag

PRIMITIVES = {"sphere": "spheres", "cube": "cubes", "cylinder": "cylinders"}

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

_ENTITY_LISTS = ("arrows", "cubes", "spheres", "cylinders", "lines", "triangles", "texts", "models")


def json_bytes(obj: Any) -> bytes:
    """Compact UTF-8 JSON.

    Parameters
    ----------
    obj : object
        JSON-serializable values.

    Returns
    -------
    bytes
        No spaces after separators.

    Examples
    --------
    >>> json_bytes({"a": [1, 2]})
    b'{"a":[1,2]}'
    """
    return json.dumps(obj, separators=(",", ":")).encode()


def stamp(t_ns: int) -> dict[str, int]:
    """A Foxglove ``Time`` from nanoseconds.

    Parameters
    ----------
    t_ns : int
        Time, ns (>= 0).

    Returns
    -------
    dict
        ``{"sec": ..., "nsec": ...}``.

    Examples
    --------
    >>> stamp(2_000_000_005)
    {'sec': 2, 'nsec': 5}
    """
    return {"sec": t_ns // 1_000_000_000, "nsec": t_ns % 1_000_000_000}


# ---------------------------------------------------------------- /tf


def frame_transforms(t_ns: int, frames: Sequence[str], positions: Sequence, quaternions: Sequence) -> bytes:
    """One ``foxglove.FrameTransforms`` message: every frame's pose in ``world`` at ``t_ns``.

    Parameters
    ----------
    t_ns : int
        Time, ns.
    frames : sequence of str
        Child frames of ``world``.
    positions : sequence
        (x, y, z) per frame, m.
    quaternions : sequence
        (w, x, y, z) per frame.

    Returns
    -------
    bytes
        The message, JSON.
    """
    now = stamp(t_ns)
    transforms = [
        {
            "timestamp": now,
            "parent_frame_id": "world",
            "child_frame_id": frame,
            "translation": {"x": p[0], "y": p[1], "z": p[2]},
            "rotation": {"x": q[1], "y": q[2], "z": q[3], "w": q[0]},
        }
        for frame, p, q in zip(frames, positions, quaternions)
    ]
    return json_bytes({"transforms": transforms})


# ---------------------------------------------------------------- /scene


def scene_entity(prim: Any, frames: Sequence[str]) -> dict:
    """One ``foxglove.SceneEntity`` holding one primitive, locked to its frame.

    Parameters
    ----------
    prim : dict
        The primitive (see :meth:`~hav_sim.io.mcap_log.LogWriter.set_scene`).
    frames : sequence of str
        The log's frames besides ``world``.

    Returns
    -------
    dict
        The entity.

    Raises
    ------
    HavSimError
        If the primitive lacks a string ``id`` or a known ``type``, names a frame that
        is neither ``world`` nor one of ``frames``, or has a malformed pose, size or color.
    """
    if not isinstance(prim, dict) or not isinstance(prim.get("id"), str) or prim.get("type") not in PRIMITIVES:
        raise HavSimError(
            f"set_scene: each primitive needs a string 'id' and a 'type' in {', '.join(PRIMITIVES)}; got {prim!r}"
        )
    frame = prim.get("frame_id", "world")
    if frame != "world" and frame not in frames:
        raise HavSimError(f"set_scene: {prim['id']}: frame_id {frame!r} is neither 'world' nor one of frames")
    shape = _shape(prim)
    if prim["type"] == "cylinder":
        shape.update(bottom_scale=1.0, top_scale=1.0)
    entity = {
        "timestamp": stamp(0),
        "frame_id": frame,
        "id": prim["id"],
        "lifetime": {"sec": 0, "nsec": 0},
        "frame_locked": True,
        "metadata": [],
    }
    entity.update({key: [] for key in _ENTITY_LISTS})
    entity[PRIMITIVES[prim["type"]]].append(shape)
    return entity


def _shape(prim: dict) -> dict:
    """A primitive's pose, size and color, with Foxglove's defaults (identity, grey)."""
    pose = prim.get("pose", {})
    try:
        return {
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


def _components(values: dict, keys: str, default: float | None, **special: float) -> dict[str, float]:
    """Floats for ``keys`` from a dict; missing ones take ``special`` or ``default`` (None: required)."""
    out = {}
    for key in keys:
        fallback = special.get(key, default)
        out[key] = float(values[key] if fallback is None else values.get(key, fallback))
    return out


# ---------------------------------------------------------------- /hav/preview


def preview_messages(
    t0_s: float,
    columns: list[np.ndarray],
    preview: list[tuple[int, int, str]],
    first: int,
    decimation: int,
    sample_rate_hz: float,
    dtype: np.dtype,
) -> Iterator[tuple[int, bytes]]:
    """The preview messages of one block, one per ``decimation``-th sample.

    Parameters
    ----------
    t0_s : float
        Time of the block's first sample, s.
    columns : list of ndarray
        The block's groups, (nch, n) each, in the wire dtype.
    preview : list of (int, int, str)
        (group, column, name) of each preview channel.
    first : int
        The block's first sample that is due.
    decimation : int
        Every this many-th sample goes to the preview.
    sample_rate_hz : float
        The log's sample rate.
    dtype : numpy.dtype
        :func:`~hav_sim.io._mcap_codec.preview_dtype` of the preview channels.

    Yields
    ------
    t_ns : int
        The sample's time, ns.
    message : bytes
        The preview message.
    """
    n = columns[0].shape[1]
    index = np.arange(first, n, decimation)
    if index.size == 0:
        return
    records = np.empty(index.size, dtype=dtype)
    for number, (i, k, _) in enumerate(preview, start=1):
        records[f"k{number}"] = tag(number, WIRE_FIXED64)
        records[f"v{number}"] = columns[i][k, index]  # the stored values, widened exactly
    times_ns = np.rint((t0_s + index / sample_rate_hz) * 1e9).astype(np.int64).tolist()
    buffer, size = records.tobytes(), records.dtype.itemsize
    for j, t_ns in enumerate(times_ns):
        yield t_ns, buffer[j * size : (j + 1) * size]
