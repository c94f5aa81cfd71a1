"""Sensor logs of a virtual shaker run, as MCAP files for Foxglove and numpy.

Layout of a log (one JSON message per sample would cost more than the simulation;
protobuf blocks of packed values cost little and decode in Foxglove):

- one topic per sensor :class:`Group` (e.g. ``/hav/acceleration``): one protobuf
  message per :meth:`LogWriter.write_block` call, ``double t0_s = 1; double dt_s = 2;``
  and one field per channel, field numbers from 3: a packed ``repeated float`` (or
  ``double``) in layout 1, a byte-shuffled ``bytes`` field in layout 2 (``layout =
  "shuffled"``, dtype per channel in the metadata ``dtypes``). The channel metadata
  carries ``units``, ``descriptions`` (JSON), ``sample_rate_hz`` and ``layout = "block"``.
- ``/hav/plot/<group>`` (``plot_rate_hz``): Foxglove's plot panel gives every array
  element the message time, so blocks do not plot as waveforms; every group is also
  written anti-alias filtered and decimated, one message per sample, one ``float`` per
  channel (:mod:`hav_sim.io._plot` states the filter).
- ``/hav/preview`` (``preview``): every ``preview_decimation``-th sample of chosen
  channels, unfiltered, one ``double`` per channel (what logs before layout 2 hold).
- ``/tf`` (``foxglove.FrameTransforms``) and ``/scene`` (``foxglove.SceneUpdate``), JSON,
  for Foxglove's 3D panel.
- metadata ``hav_sim.run`` (the run configuration, at start), attachments (at start),
  and metadata ``hav_sim.status`` (at close: complete or not, why, how many samples).

Times are simulation seconds from 0, as ``round(t * 1e9)`` nanoseconds; messages are
written in log-time order. :func:`read_log` reads both layouts, the blocks bit-exactly as
stored; a truncated file (killed process, cut copy) is read
up to its last complete chunk, with a warning.

This module is the public face of the log; the work is done in private modules:
``_mcap_layout`` (topics, metadata names, precisions, groups), ``_mcap_codec`` (the
protobuf wire format), ``_foxglove`` (scene, poses and preview for Foxglove's panels),
``_mcap_writer`` (:class:`LogWriter`) and ``_mcap_reader`` (:func:`read_log` and the
checks of a log against itself).
"""

from __future__ import annotations

from hav_sim.io._foxglove import FRAME_TRANSFORMS_SCHEMA, SCENE_UPDATE_SCHEMA
from hav_sim.io._mcap_codec import encode_block, round_mantissa
from hav_sim.io._mcap_layout import (
    BLOCK_LAYOUT,
    CHUNK_SIZE,
    COMPRESSIONS,
    PACKAGE,
    PRECISIONS,
    PLOT_PREFIX,
    PREVIEW_TOPIC,
    RUN_METADATA,
    SCENE_TOPIC,
    STATUS_METADATA,
    TF_TOPIC,
    Group,
    message_name,
    plot_topic,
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
    "PLOT_PREFIX",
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
    "plot_topic",
    "read_log",
    "round_mantissa",
]
