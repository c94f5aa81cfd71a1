"""The live view (issue 27, item 5): ``run --live`` serves the log's messages over Foxglove's WebSocket protocol.

A real client on localhost (the ``websockets`` package) speaks the protocol's JSON ops
(``serverInfo``, ``advertise``, ``subscribe``, ``status``) and reads its binary message
frames (opcode 1: uint32 subscription id, uint64 log time ns, payload) while a short shaker
run is logged; what it receives is compared with the MCAP the same run wrote, and that
MCAP with the one of the same run without ``--live``.
"""

from __future__ import annotations

import asyncio
import base64
import json
import signal
import os
import re
import socket
import struct
import subprocess
import sys
import threading

import pytest
from helpers import ROOT, run_cli

from hav_sim.io import foxglove_layout, live, mcap_log

websockets = pytest.importorskip("websockets")
pytest.importorskip("foxglove")

#: What the client offers: the protocol's historical name and the one the SDK answers to.
SUBPROTOCOLS = ["foxglove.websocket.v1", "foxglove.sdk.v1"]
RUN = ["shaker_bent_arm", "--duration", "3", "--settle", "0.5", "--json"]  # long enough to be watched, not only its end
PLOT_FORCE = mcap_log.plot_topic("/hav/force")  # the handle force, one message per sample


def _mcap(path):
    """Channels (topic -> encoding, schema name, schema encoding, schema data) and messages of an MCAP file."""
    from mcap.reader import make_reader

    with open(path, "rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        channels = {
            c.topic: (
                c.message_encoding,
                summary.schemas[c.schema_id].name,
                summary.schemas[c.schema_id].encoding,
                summary.schemas[c.schema_id].data,
            )
            for c in summary.channels.values()
        }
        messages = [
            (c.topic, m.log_time, m.publish_time, m.sequence, m.data)
            for _, c, m in reader.iter_messages(log_time_order=False)
        ]
        metadata = {m.name: dict(m.metadata) for m in reader.iter_metadata()}
        attachments = [(a.name, a.media_type, a.data) for a in reader.iter_attachments()]
    return channels, messages, metadata, attachments


async def _connect(url: str):
    """Connect as soon as the server accepts (it does from the log's first message on)."""
    for _ in range(400):
        try:
            return await websockets.connect(url, subprotocols=SUBPROTOCOLS, max_size=None)
        except OSError:
            await asyncio.sleep(0.02)
    raise AssertionError(f"no server at {url}")


def _free_port() -> int:
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        return probe.getsockname()[1]


async def _watch_process(args: list[str], cwd) -> dict:
    """Run ``hav-sim run ARGS --live --port 0`` in a new process and watch it as a client until the server closes."""
    proc = await asyncio.create_subprocess_exec(
        *(sys.executable, "-m", "hav_sim", "run", *args, "--live", "--port", "0"),
        cwd=cwd,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
    )
    seen = {"ops": [], "advertised": {}, "received": {}}
    try:
        first = (await asyncio.wait_for(proc.stderr.readline(), 60)).decode()
        url = re.search(r"ws://127\.0\.0\.1:\d+", first).group(0)  # the port it was given
        await asyncio.wait_for(_client(url, seen, None), 90)
        out, err = await asyncio.wait_for(proc.communicate(), 60)
    finally:
        if proc.returncode is None:  # a failed check: no process left behind
            proc.kill()
            await proc.wait()
    seen.update(returncode=proc.returncode, stdout=out.decode(), stderr=first + err.decode())
    return seen


def _watch_here(args: list[str], stop_with=None) -> dict:
    """Run ``hav-sim run ARGS --live`` in this process and watch it from a client thread until the server closes.

    ``stop_with``: a signal sent to this process once the first poses arrived (the run is
    under way), as a user's Ctrl-C or a ``kill`` would.
    """
    port = _free_port()
    seen = {"ops": [], "advertised": {}, "received": {}, "error": None}

    def client() -> None:
        try:
            asyncio.run(asyncio.wait_for(_client(f"ws://127.0.0.1:{port}", seen, stop_with), 60))
        except BaseException as exc:  # reported by the test, not lost in the thread
            seen["error"] = repr(exc)

    thread = threading.Thread(target=client, daemon=True)
    thread.start()
    done = run_cli("run", *args, "--live", "--port", str(port))
    thread.join(30)
    assert not thread.is_alive() and seen["error"] is None, seen["error"]
    seen.update(returncode=done.returncode, stdout=done.stdout, stderr=done.stderr)
    return seen


async def _client(url: str, seen: dict, stop_with) -> None:
    """Subscribe to every advertised channel and collect the message frames until the server closes."""
    subscriptions = {}
    ws = await _connect(url)
    seen["subprotocol"] = ws.subprotocol
    try:
        async for frame in ws:
            if isinstance(frame, str):
                op = json.loads(frame)
                seen["ops"].append(op["op"])
                if op["op"] == "advertise":
                    subs = []
                    for channel in op["channels"]:
                        seen["advertised"][channel["topic"]] = channel
                        subscriptions[len(subscriptions) + 1] = channel["topic"]
                        subs.append({"id": len(subscriptions), "channelId": channel["id"]})
                    await ws.send(json.dumps({"op": "subscribe", "subscriptions": subs}))
                continue
            assert frame[0] == 1, frame[:1]  # Message Data
            sub, t_ns = struct.unpack_from("<IQ", frame, 1)
            topic = subscriptions[sub]
            seen["received"].setdefault(topic, []).append((t_ns, frame[13:]))
            if stop_with is not None and topic == "/tf":
                os.kill(os.getpid(), stop_with)
                stop_with = None
    except websockets.ConnectionClosed:
        pass  # the server stops: the end of the run and of its hold


@pytest.fixture(scope="module")
def live_run(tmp_path_factory):
    """A 3 s shaker run watched live, and the same run logged without ``--live``."""
    tmp = tmp_path_factory.mktemp("live")
    # a process of its own: a client thread here would wait for the GIL while the run steps
    seen = asyncio.run(_watch_process([*RUN, "-o", "live.mcap", "--live-hold", "0.3"], tmp))
    plain = run_cli("run", *RUN, "-o", str(tmp / "plain.mcap"))
    assert plain.returncode == 0, plain.stderr
    return seen, tmp / "live.mcap", tmp / "plain.mcap"


def test_a_client_receives_the_advertised_channels_and_the_logs_messages(live_run):
    seen, log, _ = live_run
    assert seen["returncode"] == 0, seen["stderr"]
    assert json.loads(seen["stdout"])["complete"] is True
    assert seen["subprotocol"] in SUBPROTOCOLS and seen["ops"][0] == "serverInfo"
    assert "status" not in seen["ops"], seen["stderr"]  # no refused subscription
    channels, messages, _, _ = _mcap(log)
    assert set(seen["advertised"]) == set(channels) >= {"/tf", "/scene", "/hav/force", PLOT_FORCE}
    for topic, (encoding, name, schema_encoding, schema) in channels.items():
        adv = seen["advertised"][topic]
        assert (adv["encoding"], adv["schemaName"], adv["schemaEncoding"]) == (encoding, name, schema_encoding)
        sent = base64.b64decode(adv["schema"]) if schema_encoding == "protobuf" else adv["schema"].encode()
        assert sent == schema, topic
    for topic in channels:
        logged = [(t, data) for top, t, _, _, data in messages if top == topic]
        got = sorted(set(seen["received"].get(topic, [])))
        # from its subscription on, the client has every message of the channel, as logged:
        # the same log times and bytes, up to the last (a late one first gets the latest)
        assert got and got == logged[-len(got) :], topic
    # it watched the run, not only its end: more than the latest sample
    assert len(seen["received"][PLOT_FORCE]) > 1


def test_the_log_of_a_live_run_is_the_log_without_it(live_run):
    _, log, plain = live_run
    a, b = _mcap(log), _mcap(plain)
    assert a[0] == b[0] and a[1] == b[1] and a[3] == b[3]  # channels, every message, attachments
    when = {"command", "created_utc"}  # how and when it was run
    assert {k: {kk: v for kk, v in m.items() if kk not in when} for k, m in a[2].items()} == {
        k: {kk: v for kk, v in m.items() if kk not in when} for k, m in b[2].items()
    }
    assert a[2][mcap_log.STATUS_METADATA]["complete"] == "true"


def test_a_signal_during_a_live_run_leaves_an_incomplete_log_and_stops_the_server(tmp_path):
    cut = tmp_path / "cut.mcap"
    args = ["shaker_bent_arm", "--duration", "10", "--settle", "0.5", "-o", str(cut), "--no-progress"]
    seen = _watch_here([*args, "--live-hold", "0"], stop_with=signal.SIGTERM)  # returns: the server closed
    assert seen["returncode"] == 128 + signal.SIGTERM, seen["stderr"]
    assert "marked incomplete" in seen["stderr"]
    log = mcap_log.read_log(cut)  # a valid file: its footer and status written
    status = log.metadata[mcap_log.STATUS_METADATA]
    assert log.complete is False and status["reason"] == "Terminated: stopped by SIGTERM", status
    assert 0 < float(status["end_time_s"]) < 10.0 and log.warnings == []


def test_bad_ports_and_a_missing_extra_are_one_line_errors(monkeypatch, tmp_path):
    out = str(tmp_path / "never.mcap")

    def error(*argv) -> str:
        done = run_cli("run", "shaker_bent_arm", "-o", out, *argv)
        assert done.returncode == 2 and len(done.stderr.splitlines()) == 1, done.stderr
        return done.stderr.strip()

    assert error("--live", "--port", "70000") == (
        "hav-sim: error: --port: must be an integer from 0 to 65535 (0: any free port), got 70000"
    )
    assert error("--port", "9000") == "hav-sim: error: --port: only with --live"
    assert error("--live", "--live-hold", "-1") == "hav-sim: error: --live-hold: must be a time >= 0 s, got -1.0"
    with socket.socket() as taken:
        taken.bind(("127.0.0.1", 0))
        taken.listen()
        port = taken.getsockname()[1]
        assert error("--live", "--port", str(port)).startswith(
            f"hav-sim: error: --port: cannot serve on 127.0.0.1:{port}: "
        )
    monkeypatch.setitem(sys.modules, "foxglove", None)
    assert (
        error("--live") == "hav-sim: error: --live needs the optional package foxglove-sdk: pip install 'hav-sim[live]'"
    )
    assert not (tmp_path / "never.mcap").exists()


def test_every_channel_and_message_passes_the_mirror(tmp_path):
    """LogWriter's one registration point and one message point feed the mirror the file's own bytes."""

    class Recorder:
        def __init__(self):
            self.channels, self.messages = {}, []

        def channel(self, channel_id, topic, message_encoding, schema_name, schema_encoding, schema_data, metadata):
            self.channels[channel_id] = (topic, message_encoding, schema_name, schema_encoding, schema_data)

        def message(self, channel_id, log_time_ns, data):
            self.messages.append((self.channels[channel_id][0], log_time_ns, data))

    import numpy as np

    group = mcap_log.Group("/hav/force", (mcap_log.Channel("f_z", "N", "force"),))
    recorder = Recorder()
    with mcap_log.LogWriter(
        tmp_path / "m.mcap",
        [group],
        sample_rate_hz=100.0,
        metadata={},
        frames=["a"],
        preview=[("/hav/force", "f_z")],
        mirror=recorder,
    ) as w:
        w.set_scene([{"frame_id": "a", "id": "s", "type": "sphere", "size": {"x": 1, "y": 1, "z": 1}}])
        w.write_block(0.0, {"/hav/force": np.arange(20.0).reshape(-1, 1)})
        w.write_poses(np.array([0.0, 0.1]), np.zeros((2, 1, 3)), np.tile([1.0, 0, 0, 0], (2, 1, 1)))
        w.write_event("/hav/blows", {"title": "hav_sim.Blow", "type": "object"}, 0.05, {"energy_j": 1.0})
    channels, messages, _, _ = _mcap(tmp_path / "m.mcap")
    assert {c[0]: c[1:] for c in recorder.channels.values()} == channels
    assert sorted(recorder.messages) == sorted((top, t, data) for top, t, _, _, data in messages)
    assert {top for top, _, _ in recorder.messages} >= {"/hav/force", "/scene", "/tf", "/hav/blows"}


def test_the_layout_reads_only_what_the_logs_have(live_run, tmp_path):
    from hav_sim.engine.coupled import TOOL_CHANNELS
    from hav_sim.runner.pipeline import BLOW_SCHEMA

    _, log, _ = live_run
    path = tmp_path / "layout.json"
    done = run_cli("layout", "-o", str(path), "--json")
    assert done.returncode == 0, done.stderr
    doc = json.loads(path.read_text())  # valid JSON, as written
    assert doc == foxglove_layout.layout() and json.loads(done.stdout)["path"] == str(path)
    assert run_cli("layout", "-o", str(path)).returncode == 2  # not without --force
    # every panel of the split tree and its tabs has a config, and every config a place
    placed = []

    def walk(node):
        if isinstance(node, str):
            placed.append(node)
            for tab in doc["configById"][node].get("tabs", []):
                walk(tab["layout"])
        else:
            walk(node["first"])
            walk(node["second"])

    walk(doc["layout"])
    assert sorted(placed) == sorted(doc["configById"])
    # the topics and fields: the shaker's from its log, the tool's from what its log is written from
    channels, messages, _, _ = _mcap(log)
    tool = {
        mcap_log.plot_topic("/hav/tool"): {name for name, _, _ in TOOL_CHANNELS},
        foxglove_layout.BLOWS_TOPIC: set(BLOW_SCHEMA["properties"]),
    }
    for topic, field in foxglove_layout.plotted():
        fields = tool[topic] if topic in tool else _fields(channels[topic][3])
        assert field in fields, (topic, field)
    assert foxglove_layout.topics() - set(tool) <= set(channels)
    frames = {
        t["child_frame_id"] for top, _, _, _, data in messages if top == "/tf" for t in json.loads(data)["transforms"]
    } | {"world"}
    assert doc["configById"]["3D!scene"]["followTf"] in frames
    assert {"3D!scene", "Plot!handle_acceleration", "Plot!handle_force", "Plot!blow_energy"} <= set(doc["configById"])


def _fields(descriptor_set: bytes) -> set[str]:
    from google.protobuf import descriptor_pb2

    fds = descriptor_pb2.FileDescriptorSet.FromString(descriptor_set)
    return {f.name for file in fds.file for m in file.message_type for f in m.field}


def test_the_how_to_names_the_commands():
    page = (ROOT / "docs" / "howto" / "watch-a-run-live.md").read_text()
    assert "hav-sim run shaker_bent_arm --live" in page and "hav-sim layout" in page
    assert f"ws://localhost:{live.DEFAULT_PORT}" in page


def test_a_stop_that_came_as_the_log_closed_ends_the_hold():
    """A signal during the log's close is not raised (the log stays whole), but hav-sim then ignores
    the next ones: serving on until Ctrl-C would be a server no Ctrl-C ends."""
    from hav_sim.cli import _live as live_cli

    class Held:
        url = "ws://127.0.0.1:1"

        def hold(self, seconds):
            raise AssertionError("held after a stop signal")

    from hav_sim.cli import _signals

    _signals.STOPPED.append(signal.SIGHUP)  # what the handler records
    try:
        live_cli.hold(Held(), None)
    finally:
        _signals.STOPPED.clear()
    previous = signal.signal(signal.SIGHUP, signal.SIG_IGN)  # inherited from nohup: no signal came
    try:
        with pytest.raises(AssertionError, match="held"):
            live_cli.hold(Held(), None)  # no signal came: it holds
    finally:
        signal.signal(signal.SIGHUP, previous)
