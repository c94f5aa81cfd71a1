"""MCAP sensor logs (hav_sim.io.mcap_log): bit-exact round trip, wire format, validity, damage."""

from __future__ import annotations

import json
import subprocess
import sys
import textwrap
import warnings
from pathlib import Path

import numpy as np
import pytest
from google.protobuf import descriptor_pb2, descriptor_pool, message_factory
from mcap.reader import make_reader

from hav_sim.errors import HavSimError
from hav_sim.io.mcap_log import PREVIEW_TOPIC, SCENE_TOPIC, TF_TOPIC, Channel, Group, LogWriter, read_log

FS = 1000.0
BLOCK = 100
N_BLOCKS = 12
GROUPS = (
    Group("/hav/acceleration", (Channel("wrist_acc_z", "m/s^2", "wrist, along z_h"), Channel("elbow_acc_z", "m/s^2"))),
    Group("/hav/force", (Channel("grip_force", "N", "handle force"),)),
    Group("/hav/power", (Channel("palm_power", "W"), Channel("palm_energy", "J"), Channel("palm_vel", "m/s"))),
)
FRAMES = ("hand", "forearm")
PREVIEW = (("/hav/acceleration", "wrist_acc_z"), ("/hav/force", "grip_force"))
METADATA = {"model": "bent_arm", "scenario": "sine 80 Hz", "seed": "3"}
ATTACHMENTS = [
    ("bent_arm.xml", "application/xml", b"<mujoco model='bent_arm'/>"),
    ("run.json", "application/json", b'{"a": 1}'),
]
SCENE = [
    {"frame_id": "hand", "id": "hand_ball", "type": "sphere", "size": {"x": 0.08, "y": 0.08, "z": 0.08}},
    {
        "frame_id": "forearm",
        "id": "forearm_rod",
        "type": "cylinder",
        "size": {"x": 0.06, "y": 0.06, "z": 0.3},
        "pose": {
            "position": {"x": 0.15, "y": 0, "z": 0},
            "orientation": {"x": 0, "y": 0.7071068, "z": 0, "w": 0.7071068},
        },
        "color": {"r": 0.9, "g": 0.4, "b": 0.2, "a": 1.0},
    },
    {"id": "handle", "type": "cube", "size": {"x": 0.04, "y": 0.12, "z": 0.04}},
]
PYMCAP_CLI = Path(sys.executable).with_name("pymcap-cli")


def make_data(n: int = BLOCK * N_BLOCKS, seed: int = 0) -> dict[str, np.ndarray]:
    """Random samples per topic, (n, nch), with values that float32 must round."""
    rng = np.random.default_rng(seed)
    return {g.topic: rng.standard_normal((n, len(g.channels))) * 10.0 ** rng.integers(-3, 4) for g in GROUPS}


def write_log(
    path: Path,
    data: dict[str, np.ndarray],
    *,
    precision: str = "float32",
    poses: bool = True,
    scene: bool = True,
    attachments=ATTACHMENTS,
    block: int = BLOCK,
    **kwargs,
) -> None:
    """A log with blocks, preview, poses and scene."""
    n = next(iter(data.values())).shape[0]
    with LogWriter(
        path,
        GROUPS,
        sample_rate_hz=FS,
        precision=precision,
        metadata=METADATA,
        attachments=attachments,
        preview=PREVIEW,
        preview_decimation=10,
        frames=FRAMES if poses else (),
        **kwargs,
    ) as log:
        if scene:
            log.set_scene(SCENE)
        for start in range(0, n, block):
            log.write_block(start / FS, {topic: arr[start : start + block] for topic, arr in data.items()})
            if poses:
                write_some_poses(log, start, min(block, n - start))


def write_some_poses(log: LogWriter, start: int, n: int) -> None:
    """Poses of the frames every 10th sample of a block."""
    idx = np.arange(start, start + n, 10)
    t = idx / FS
    pos = np.stack(
        [np.c_[0.001 * np.sin(t), np.zeros_like(t), np.zeros_like(t)] + [0.3 * k, 0, 0] for k in range(len(FRAMES))],
        axis=1,
    )
    quat = np.zeros((t.size, len(FRAMES), 4))
    quat[..., 0] = 1.0
    log.write_poses(t, pos, quat)


def expected(data: dict[str, np.ndarray], precision: str) -> dict[str, np.ndarray]:
    """What the reader must return per channel: the stored values, widened."""
    out = {}
    for group in GROUPS:
        for k, channel in enumerate(group.channels):
            out[channel.name] = data[group.topic][:, k].astype(precision).astype(np.float64)
    return out


def block_times(n: int, block: int = BLOCK) -> np.ndarray:
    """Sample times as the writer defines them: t0 + i / fs within each block."""
    return np.concatenate([start / FS + np.arange(min(block, n - start)) / FS for start in range(0, n, block)])


def raw_messages(path: Path, topic: str):
    """(schema, message) of one topic, in file order."""
    with open(path, "rb") as f:
        return [(s, m) for s, _, m in make_reader(f).iter_messages(topics=[topic], log_time_order=False)]


def message_class(schema):
    """A dynamic protobuf class from an MCAP schema (binary FileDescriptorSet)."""
    pool = descriptor_pool.DescriptorPool()
    for fd in descriptor_pb2.FileDescriptorSet.FromString(schema.data).file:
        pool.Add(fd)
    return message_factory.GetMessageClass(pool.FindMessageTypeByName(schema.name))


# ---------------------------------------------------------------- round trip


@pytest.mark.parametrize("precision", ["float64", "float32"])
def test_round_trip_bit_exact(tmp_path, precision):
    data = make_data()
    path = tmp_path / "run" / "log.mcap"  # the folder is created
    write_log(path, data, precision=precision)
    log = read_log(path)
    want = expected(data, precision)
    assert set(log.channels) == set(want)
    for name, values in want.items():
        assert log.channels[name].dtype == np.float64
        assert np.array_equal(log.channels[name], values), name  # bit-exact
        assert np.array_equal(log.time_s[name], block_times(values.size))
    if precision == "float32":
        assert np.array_equal(log.channels["grip_force"], np.float32(data["/hav/force"][:, 0]))
        assert not np.array_equal(log.channels["grip_force"], data["/hav/force"][:, 0])
    assert log.units == {c.name: c.unit for g in GROUPS for c in g.channels}
    assert log.sample_rate_hz == FS
    assert log.metadata["hav_sim.run"] == METADATA
    assert log.metadata["hav_sim.status"] == {
        "complete": "true",
        "reason": "",
        "samples": str(BLOCK * N_BLOCKS),
        "end_time_s": repr((BLOCK * N_BLOCKS - 1) / FS),
    }
    assert log.attachments == {name: blob for name, _, blob in ATTACHMENTS}
    assert log.complete and log.warnings == []


def test_blocks_out_of_order_and_odd_times_are_reassembled(tmp_path):
    data = make_data(n=300)
    path = tmp_path / "log.mcap"
    t0 = 1.234567  # off the 1/FS grid: sample times are t0 + i / fs
    with LogWriter(path, GROUPS, sample_rate_hz=FS, precision="float64", metadata={}) as log:
        for start in (200, 0, 100):  # written out of time order
            log.write_block(t0 + start / FS, {t: a[start : start + 100] for t, a in data.items()})
    back = read_log(path)
    assert np.array_equal(back.channels["palm_vel"], data["/hav/power"][:, 2])
    times = np.concatenate([t0 + s / FS + np.arange(100) / FS for s in (0, 100, 200)])
    assert np.array_equal(back.time_s["palm_vel"], times)


def test_channel_metadata_and_schema(tmp_path):
    path = tmp_path / "log.mcap"
    write_log(path, make_data(n=200))
    with open(path, "rb") as f:
        summary = make_reader(f).get_summary()
    by_topic = {c.topic: c for c in summary.channels.values()}
    assert set(by_topic) == {g.topic for g in GROUPS} | {PREVIEW_TOPIC, TF_TOPIC, SCENE_TOPIC}
    acc = by_topic["/hav/acceleration"]
    assert acc.message_encoding == "protobuf"
    assert json.loads(acc.metadata["units"]) == {"wrist_acc_z": "m/s^2", "elbow_acc_z": "m/s^2"}
    assert json.loads(acc.metadata["descriptions"])["wrist_acc_z"] == "wrist, along z_h"
    assert float(acc.metadata["sample_rate_hz"]) == FS and acc.metadata["layout"] == "block"
    schema = summary.schemas[acc.schema_id]
    assert (schema.name, schema.encoding) == ("hav_sim.AccelerationBlock", "protobuf")
    (fd,) = descriptor_pb2.FileDescriptorSet.FromString(schema.data).file
    assert (fd.package, fd.syntax) == ("hav_sim", "proto3")
    fields = [(f.name, f.number, f.type, f.label) for f in fd.message_type[0].field]
    assert fields == [
        ("t0_s", 1, 1, 1),
        ("dt_s", 2, 1, 1),  # double, optional
        ("wrist_acc_z", 3, 2, 3),
        ("elbow_acc_z", 4, 2, 3),
    ]  # float, repeated
    assert all(f.is_packed for f in message_class(schema).DESCRIPTOR.fields[2:])
    for topic in (TF_TOPIC, SCENE_TOPIC):
        assert by_topic[topic].message_encoding == "json"
        assert summary.schemas[by_topic[topic].schema_id].encoding == "jsonschema"


# ---------------------------------------------------------------- wire format


@pytest.mark.parametrize("precision", ["float64", "float32"])
def test_packed_encoding_equals_protobuf_runtime(tmp_path, precision):
    data = make_data(n=250)
    data["/hav/force"][:3, 0] = [0.0, -0.0, np.inf]  # zeros and non-finite values too
    path = tmp_path / "log.mcap"
    # t0 = 0 is the proto3 default, which the runtime omits: covered by the first block.
    write_log(path, data, precision=precision, poses=False, scene=False, block=100)
    for group in GROUPS:
        messages = raw_messages(path, group.topic)
        assert len(messages) == 3  # one message per topic per write_block
        cls = message_class(messages[0][0])
        for j, (_, msg) in enumerate(messages):
            block = data[group.topic][100 * j : 100 * (j + 1)]
            ref = cls(t0_s=100 * j / FS, dt_s=1.0 / FS)
            for k, channel in enumerate(group.channels):
                getattr(ref, channel.name).extend(block[:, k].astype(precision).tolist())
            assert msg.data == ref.SerializeToString(), (group.topic, j)
            parsed = cls.FromString(msg.data)
            assert parsed.t0_s == 100 * j / FS
            assert msg.log_time == msg.publish_time == round(100 * j / FS * 1e9)


def test_preview_messages_per_sample(tmp_path):
    data = make_data(n=250)
    path = tmp_path / "log.mcap"
    write_log(path, data, precision="float32", poses=False, scene=False, block=64)  # blocks not multiples of 10
    messages = raw_messages(path, PREVIEW_TOPIC)
    cls = message_class(messages[0][0])
    assert [f.name for f in cls.DESCRIPTOR.fields] == ["wrist_acc_z", "grip_force"]
    index = np.arange(0, 250, 10)
    assert [m.log_time for _, m in messages] == [round(i / FS * 1e9) for i in index]
    assert len({len(m.data) for _, m in messages}) == 1  # fixed size
    want = expected(data, "float32")
    for i, (_, msg) in zip(index, messages):
        ref = cls(wrist_acc_z=want["wrist_acc_z"][i], grip_force=want["grip_force"][i])
        assert msg.data == ref.SerializeToString()


def test_two_byte_field_tags(tmp_path):
    # Field numbers >= 16 take two key bytes, in blocks (channels 14+) and in the preview.
    group = Group("/hav/many", tuple(Channel(f"ch{k:02d}", "N") for k in range(20)))
    path = tmp_path / "log.mcap"
    x = np.random.default_rng(2).standard_normal((50, 20))
    with LogWriter(
        path,
        [group],
        sample_rate_hz=FS,
        metadata={},
        preview_decimation=7,
        preview=[(group.topic, c.name) for c in group.channels],
    ) as log:
        log.write_block(0.5, {group.topic: x})
    ((schema, msg),) = raw_messages(path, group.topic)
    values = {f"ch{k:02d}": np.float32(x[:, k]).tolist() for k in range(20)}
    ref = message_class(schema)(t0_s=0.5, dt_s=1 / FS, **values)
    assert msg.data == ref.SerializeToString()
    previews = raw_messages(path, PREVIEW_TOPIC)
    cls = message_class(previews[0][0])
    for i, (_, pmsg) in zip(range(0, 50, 7), previews):
        assert pmsg.data == cls(**{f"ch{k:02d}": float(np.float32(x[i, k])) for k in range(20)}).SerializeToString()
    assert np.array_equal(read_log(path).channels["ch19"], np.float32(x[:, 19]))


def test_poses_and_scene_are_foxglove_json(tmp_path):
    path = tmp_path / "log.mcap"
    write_log(path, make_data(n=100))
    (_, tf), *_ = raw_messages(path, TF_TOPIC)
    doc = json.loads(tf.data)
    assert [t["child_frame_id"] for t in doc["transforms"]] == list(FRAMES)
    first = doc["transforms"][0]
    assert first["parent_frame_id"] == "world" and first["timestamp"] == {"sec": 0, "nsec": 0}
    assert first["rotation"] == {"x": 0.0, "y": 0.0, "z": 0.0, "w": 1.0}  # wxyz in, xyzw out
    assert set(first["translation"]) == {"x", "y", "z"}
    ((_, scene),) = raw_messages(path, SCENE_TOPIC)
    assert scene.log_time == 0
    entities = json.loads(scene.data)["entities"]
    assert [e["id"] for e in entities] == ["hand_ball", "forearm_rod", "handle"]
    assert len(entities[0]["spheres"]) == 1 and len(entities[1]["cylinders"]) == 1 and len(entities[2]["cubes"]) == 1
    assert entities[2]["frame_id"] == "world"
    assert entities[0]["spheres"][0]["pose"]["orientation"] == {"x": 0.0, "y": 0.0, "z": 0.0, "w": 1.0}


# ---------------------------------------------------------------- validity


def run_doctor(path: Path) -> dict:
    """pymcap-cli doctor's JSON summary line; asserts exit status 0."""
    res = subprocess.run(
        [str(PYMCAP_CLI), "doctor", "--format", "jsonl", str(path)], capture_output=True, text=True, timeout=120
    )
    assert res.returncode == 0, res.stdout + res.stderr
    lines = [json.loads(line) for line in res.stdout.splitlines() if line.startswith("{")]
    findings = [line for line in lines if line["type"] == "finding" and line["severity"] != "info"]
    assert findings == []
    return lines[-1]


@pytest.mark.parametrize("attachments", [ATTACHMENTS, ()])
def test_pymcap_cli_doctor_and_info(tmp_path, attachments):
    path = tmp_path / "log.mcap"
    write_log(path, make_data(n=400), attachments=attachments)
    summary = run_doctor(path)
    assert summary["type"] == "summary" and summary["errors"] == 0 and summary["warnings"] == 0
    res = subprocess.run([str(PYMCAP_CLI), "info", str(path)], capture_output=True, text=True, timeout=120)
    assert res.returncode == 0, res.stderr
    for topic in (g.topic for g in GROUPS):
        assert topic in res.stdout


# ---------------------------------------------------------------- interrupted runs


def test_exception_inside_with_finalizes_the_file(tmp_path):
    data = make_data(n=300)
    path = tmp_path / "log.mcap"
    with pytest.raises(RuntimeError, match="solver diverged"):
        with LogWriter(path, GROUPS, sample_rate_hz=FS, metadata=METADATA) as log:
            for start in (0, 100):
                log.write_block(start / FS, {t: a[start : start + 100] for t, a in data.items()})
            raise RuntimeError("solver diverged\nat t = 0.2 s")
    with open(path, "rb") as f:  # finished: the indexed reader works
        assert make_reader(f).get_summary() is not None
    back = read_log(path)
    assert not back.complete and back.warnings == []
    assert back.metadata["hav_sim.status"]["complete"] == "false"
    assert back.metadata["hav_sim.status"]["reason"] == "RuntimeError: solver diverged at t = 0.2 s"
    assert back.metadata["hav_sim.status"]["samples"] == "200"
    assert np.array_equal(back.channels["wrist_acc_z"], expected(data, "float32")["wrist_acc_z"][:200])
    run_doctor(path)


def test_keyboard_interrupt_finalizes_the_file(tmp_path):
    path = tmp_path / "log.mcap"
    with pytest.raises(KeyboardInterrupt):
        with LogWriter(path, GROUPS, sample_rate_hz=FS, metadata={}) as log:
            log.write_block(0.0, {t: a[:50] for t, a in make_data(n=50).items()})
            raise KeyboardInterrupt
    back = read_log(path)
    assert not back.complete
    assert back.metadata["hav_sim.status"]["reason"] == "KeyboardInterrupt"


@pytest.mark.parametrize("damage", ["cut", "zeroed"])
def test_truncated_or_damaged_file_reads_complete_chunks(tmp_path, damage):
    data = make_data(n=60_000)  # float64 noise: about 3.4 MB, a few 1 MB chunks
    path = tmp_path / "log.mcap"
    write_log(path, data, precision="float64", block=1000)
    whole = bytearray(path.read_bytes())
    at = int(0.6 * len(whole))
    bad = tmp_path / "bad.mcap"
    if damage == "cut":  # a copy cut short at 60 % of its bytes
        bad.write_bytes(whole[:at])
    else:  # the footer is intact but a chunk is not: its CRC catches it
        whole[at : at + 16] = bytes(16)
        bad.write_bytes(whole)
    with pytest.warns(UserWarning, match="truncated or damaged"):
        back = read_log(bad)
    assert not back.complete
    assert len(back.warnings) == 1 and "\n" not in back.warnings[0]
    assert back.metadata["hav_sim.run"] == METADATA  # written before the data
    assert back.attachments == {name: blob for name, _, blob in ATTACHMENTS}
    want = expected(data, "float64")
    n = back.channels["wrist_acc_z"].size
    assert 0.3 * want["wrist_acc_z"].size < n < 0.6 * want["wrist_acc_z"].size
    for name, values in want.items():
        assert np.array_equal(back.channels[name], values[:n]), name  # a prefix, bit-exact
        assert np.array_equal(back.time_s[name], block_times(n, block=1000))


def test_cut_in_the_summary_is_not_complete(tmp_path):
    # The status record is in the data section and survives a cut in the summary, but a
    # damaged file is never reported complete.
    data = make_data(n=200)
    path = tmp_path / "log.mcap"
    write_log(path, data)
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(path.read_bytes()[:-10])
    with pytest.warns(UserWarning, match="truncated or damaged"):
        back = read_log(cut)
    assert back.metadata["hav_sim.status"]["complete"] == "true" and not back.complete
    assert np.array_equal(back.channels["palm_energy"], expected(data, "float32")["palm_energy"])


def test_killed_process_leaves_a_readable_prefix(tmp_path):
    path = tmp_path / "log.mcap"
    script = textwrap.dedent(f"""
        import os, numpy as np
        from hav_sim.io.mcap_log import Channel, Group, LogWriter
        g = [Group("/hav/force", (Channel("grip_force", "N"), Channel("push_force", "N")))]
        log = LogWriter({str(path)!r}, g, sample_rate_hz=10000.0, precision="float64", metadata={{}})
        x = np.random.default_rng(1).standard_normal((1000, 2))
        for j in range(300):
            log.write_block(j * 0.1, {{"/hav/force": x}})
        os._exit(9)  # like SIGKILL: no close, no flush of Python's buffers
    """)
    subprocess.run([sys.executable, "-c", script], check=False, timeout=120)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        back = read_log(path)
    assert not back.complete and len(back.warnings) == 1 and caught
    n = back.channels["grip_force"].size
    assert n > 0 and n % 1000 == 0
    x = np.random.default_rng(1).standard_normal((1000, 2))
    assert np.array_equal(back.channels["push_force"], np.tile(x[:, 1], n // 1000))


# ---------------------------------------------------------------- bad input


def test_not_mcap_is_an_error(tmp_path):
    path = tmp_path / "notes.mcap"
    path.write_text("hello, not an MCAP file\n" * 10)
    with pytest.raises(HavSimError, match="not an MCAP file"):
        read_log(path)
    empty = tmp_path / "empty.mcap"
    empty.write_bytes(b"")
    with pytest.raises(HavSimError, match="not an MCAP file"):
        read_log(empty)
    with pytest.raises(HavSimError, match="does not exist"):
        read_log(tmp_path / "missing.mcap")


def test_mcap_without_block_topics_is_an_error(tmp_path):
    from mcap.writer import Writer

    path = tmp_path / "other.mcap"
    with open(path, "wb") as f:
        w = Writer(f)
        w.start()
        channel = w.register_channel("/chatter", "json", 0)
        w.add_message(channel, 0, b"{}", 0)
        w.finish()
    with pytest.raises(HavSimError, match="no hav-sim block topics") as err:
        read_log(path)
    assert "\n" not in str(err.value)


def test_existing_file_needs_force(tmp_path):
    path = tmp_path / "log.mcap"
    path.write_bytes(b"precious")
    with pytest.raises(HavSimError, match=r"exists; use --force to overwrite"):
        LogWriter(path, GROUPS, sample_rate_hz=FS, metadata={})
    assert path.read_bytes() == b"precious"
    write_log(path, make_data(n=100), force=True)
    assert read_log(path).complete


@pytest.mark.parametrize(
    "groups, match",
    [
        ((Group("/hav/a", (Channel("x", "N"),)), Group("/hav/b", (Channel("x", "N"),))), "duplicate channel name x"),
        ((Group("/hav/a", (Channel("x", "N"), Channel("x", "N"))),), "duplicate channel name x"),
        ((Group("/hav/a", (Channel("Wrist Acc", "N"),)),), "snake_case"),
        ((Group("/hav/a", (Channel("t0_s", "s"),)),), "reserved"),
        ((Group("/hav/a", (Channel("x", "N"),)), Group("/hav/a", (Channel("y", "N"),))), "duplicate topic"),
        ((Group("/hav/preview", (Channel("x", "N"),)),), "reserved"),
        ((Group("hav", (Channel("x", "N"),)),), "topic"),
        ((Group("/hav/a", ()),), "no channels"),
    ],
)
def test_bad_groups(tmp_path, groups, match):
    with pytest.raises(HavSimError, match=match) as err:
        LogWriter(tmp_path / "log.mcap", groups, sample_rate_hz=FS, metadata={})
    assert "\n" not in str(err.value)
    assert not (tmp_path / "log.mcap").exists()  # nothing is created for bad arguments


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"precision": "float16"}, "precision"),
        ({"sample_rate_hz": 0.0}, "sample_rate_hz"),
        ({"metadata": {"a": 1}}, "metadata"),
        ({"preview": [("/hav/force", "nope")]}, "preview"),
        ({"preview_decimation": 0}, "preview_decimation"),
        ({"attachments": [("a.txt", "text/plain", "not bytes")]}, "attachments"),
        ({"frames": ["world"]}, "frames"),
    ],
)
def test_bad_writer_arguments(tmp_path, kwargs, match):
    args = {"sample_rate_hz": FS, "metadata": {}, **kwargs}
    with pytest.raises(HavSimError, match=match):
        LogWriter(tmp_path / "log.mcap", GROUPS, **args)


def test_bad_blocks_poses_and_scene(tmp_path):
    path = tmp_path / "log.mcap"
    data = make_data(n=10)
    with LogWriter(path, GROUPS, sample_rate_hz=FS, metadata={}, frames=FRAMES) as log:
        with pytest.raises(HavSimError, match="exactly the topics"):
            log.write_block(0.0, {"/hav/force": data["/hav/force"]})
        with pytest.raises(HavSimError, match=r"shape must be \(n, 3\)"):
            log.write_block(0.0, {**data, "/hav/power": data["/hav/power"][:, :2]})
        with pytest.raises(HavSimError, match="same number of samples"):
            log.write_block(0.0, {**data, "/hav/force": data["/hav/force"][:5]})
        with pytest.raises(HavSimError, match="t0_s"):
            log.write_block(-1.0, data)
        with pytest.raises(HavSimError, match="positions"):
            log.write_poses(np.zeros(2), np.zeros((2, 3, 3)), np.zeros((2, 2, 4)))
        with pytest.raises(HavSimError, match="type"):
            log.set_scene([{"id": "x", "type": "torus", "size": {"x": 1, "y": 1, "z": 1}}])
        with pytest.raises(HavSimError, match="frame_id"):
            log.set_scene([{"id": "x", "type": "cube", "frame_id": "elbow", "size": {"x": 1, "y": 1, "z": 1}}])
        log.write_block(0.0, data)
    with pytest.raises(HavSimError, match="closed"):
        log.write_block(0.1, data)
    assert read_log(path).complete  # the rejected calls left the log intact
