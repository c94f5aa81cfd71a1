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

This module is the public face of the log; the work is done in private modules:
``_mcap_layout`` (topics, metadata names, precisions, groups), ``_mcap_codec`` (the
protobuf wire format), ``_foxglove`` (scene, poses and preview for Foxglove's panels),
``_mcap_writer`` (:class:`LogWriter`) and ``_mcap_reader`` (:func:`read_log` and the
checks of a log against itself).
"""

from __future__ import annotations

from hav_sim.io._foxglove import FRAME_TRANSFORMS_SCHEMA, SCENE_UPDATE_SCHEMA
from hav_sim.io._mcap_codec import encode_block
from hav_sim.io._mcap_layout import (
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
    Group,
    message_name,
)
from hav_sim.io._mcap_reader import Log, read_log
from hav_sim.io._mcap_writer import MAX_INCOMPLETE_NAMES, LogWriter, final_path, interrupt, partial_path
from hav_sim.io.channels import Channel

__all__ = [
    "BLOCK_LAYOUT",
    "CHUNK_SIZE",
    "COMPRESSIONS",
    "FRAME_TRANSFORMS_SCHEMA",
    "MAX_INCOMPLETE_NAMES",
    "PACKAGE",
    "PRECISIONS",
    "PREVIEW_TOPIC",
    "RUN_METADATA",
    "SCENE_TOPIC",
    "SCENE_UPDATE_SCHEMA",
    "STATUS_METADATA",
    "TF_TOPIC",
    "Channel",
    "Group",
    "Log",
    "LogWriter",
    "encode_block",
    "final_path",
    "interrupt",
    "message_name",
    "partial_path",
    "read_log",
]
