"""Robustness, round 3 (issue #24): logs checked against themselves, and the analysis traps.

One short handle-driven log (random excitation, 1.5 s, a 1 s window) and one multisine
log are made once; each test edits a copy record by record (:func:`tamper`) and expects
a one-line refusal, or a warning that says what differs.
"""

from __future__ import annotations

import json
import math

import pytest
from google.protobuf import descriptor_pb2, descriptor_pool, message_factory
from mcap.reader import make_reader
from mcap.writer import CompressionType, Writer

import hav_sim as hs
from helpers import ROOT
from hav_sim import analysis, cli, scenario
from hav_sim.analysis import report
from hav_sim.io import mcap_log
from hav_sim.runner import pipeline
from hav_sim.errors import HavSimError

BASE = (ROOT / "scenarios" / "shaker_bent_arm.toml").read_text()
SHORT = BASE.replace("duration_s = 10.0", "duration_s = 1.5").replace("settle_s = 2.0", "settle_s = 0.5")
MULTISINE = SHORT.replace('type = "random"', 'type = "multisine"\nresolution_hz = 1.0')


@pytest.fixture(scope="module")
def logs(tmp_path_factory):
    """The two logs: ``random`` (the README default, shortened) and ``multisine`` (deterministic)."""
    tmp = tmp_path_factory.mktemp("r3logs")
    out = {}
    for name, text in (("random", SHORT), ("multisine", MULTISINE)):
        (tmp / f"{name}.toml").write_text(text)
        out[name] = tmp / f"{name}.mcap"
        pipeline.run_scenario(scenario.load(tmp / f"{name}.toml"), out[name])
    return out


def _message_class(schema):
    pool = descriptor_pool.DescriptorPool()
    for fd in descriptor_pb2.FileDescriptorSet.FromString(schema.data).file:
        pool.Add(fd)
    return message_factory.GetMessageClass(pool.FindMessageTypeByName(schema.name))


def tamper(src, dst, *, block=None, channel=None, meta=None):
    """Copy a log record by record, editing on the way.

    ``block(i, msg) -> list of msgs`` edits the i-th block message of every block topic
    (a protobuf message: ``t0_s``, ``dt_s``, channels); ``channel(topic, metadata)`` and
    ``meta(name, metadata)`` return the edited channel and metadata records.
    """
    with open(src, "rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        records = [(m.name, dict(m.metadata)) for m in reader.iter_metadata()]
        files = [(a.name, a.media_type, bytes(a.data)) for a in reader.iter_attachments()]
        messages = list(reader.iter_messages(log_time_order=False))
    with open(dst, "wb") as out:
        w = Writer(out, compression=CompressionType.NONE)
        w.start(profile="", library="tamper")
        sids = {i: w.register_schema(name=s.name, encoding=s.encoding, data=s.data) for i, s in summary.schemas.items()}
        cids = {}
        for i, c in summary.channels.items():
            md = channel(c.topic, dict(c.metadata)) if channel else dict(c.metadata)
            cids[i] = w.register_channel(
                topic=c.topic, message_encoding=c.message_encoding, schema_id=sids[c.schema_id], metadata=md
            )
        for name, md in records:
            w.add_metadata(name, meta(name, md) if meta else md)
        for name, media_type, data in files:
            w.add_attachment(create_time=0, log_time=0, name=name, media_type=media_type, data=data)
        seen: dict[str, int] = {}
        for schema, c, m in messages:
            datas = [m.data]
            if block is not None and c.metadata.get("layout") == "block":
                seen[c.topic] = seen.get(c.topic, -1) + 1
                msg = _message_class(schema).FromString(m.data)
                datas = [x.SerializeToString() for x in block(seen[c.topic], msg)]
            for data in datas:
                w.add_message(
                    channel_id=cids[c.id], log_time=m.log_time, data=data, publish_time=m.publish_time, sequence=0
                )
        w.finish()
    return dst


def _one_line(exc) -> str:
    text = str(exc.value)
    assert "\n" not in text and text
    return text


def _cli(capsys, *args):
    rc = cli.main(list(args))
    out, err = capsys.readouterr()
    return rc, out, err


# ---------------------------------------------------------------- 1: read_log(channels=[...])


def test_read_log_takes_a_list_of_channel_names(logs):
    """The documented ``hs.read_log(log, channels=[...])`` raised TypeError: 'list' object is not callable."""
    log = hs.read_log(logs["random"], channels=["grip_acc_z", "drive_acc_z"])
    assert set(log.channels) == {"grip_acc_z", "drive_acc_z"} == set(log.units) == set(log.time_s)
    assert set(mcap_log.read_log(logs["random"], channels=("grip_acc_z",)).channels) == {"grip_acc_z"}
    assert set(hs.read_log(logs["random"], channels=lambda n: n == "grip_vel_z").channels) == {"grip_vel_z"}
    with pytest.raises(HavSimError) as exc:
        hs.read_log(logs["random"], channels=["grip_acc_z", "no_such_channel"])
    text = _one_line(exc)
    assert "no_such_channel" in text and "grip_acc_z" in text and "drive_acc_z" in text
    with pytest.raises(HavSimError, match="channels"):
        hs.read_log(logs["random"], channels=[3])


# ---------------------------------------------------------------- 2: logs checked against themselves


def test_edited_channel_sample_rate_is_refused(logs, tmp_path):
    """An edited sample_rate_hz gave a_hw 7.83 instead of 5.25 with only a generic warning."""

    def faster(topic, md):
        return {**md, "sample_rate_hz": "15000.0"} if md.get("layout") == "block" else md

    bad = tamper(logs["random"], tmp_path / "rate.mcap", channel=faster)
    with pytest.raises(HavSimError) as exc:
        analysis.analyze(bad)
    text = _one_line(exc)
    assert "sample_rate_hz" in text and "15000" in text and "10000" in text


def test_run_output_rate_that_differs_from_the_blocks_is_refused(logs, tmp_path):
    def edit(name, md):
        return {**md, "output_rate_hz": "20000.0"} if name == "hav_sim.run" else md

    bad = tamper(logs["random"], tmp_path / "run_rate.mcap", meta=edit)
    with pytest.raises(HavSimError) as exc:
        mcap_log.read_log(bad)
    assert "output_rate_hz" in _one_line(exc) and "20000" in str(exc.value)


def _shift(i, m):
    if i == 1:
        m.t0_s += 0.1
    return [m]


def _nan(i, m):
    if i == 1:
        m.t0_s = math.nan
    return [m]


@pytest.mark.parametrize(
    "edit, words",
    [
        (lambda i, m: [m, m] if i == 1 else [m], ("/hav/acceleration", "overlaps", "t = 0.5 s")),
        (lambda i, m: [] if i == 1 else [m], ("/hav/acceleration", "gap", "t = 1 s")),
        (_shift, ("/hav/acceleration", "gap", "t = 0.6 s")),
        (_nan, ("/hav/acceleration", "block 2", "nan")),
        (lambda i, m: [] if i == 2 else [m], ("hav_sim.status", "15000", "10000")),
    ],
    ids=["duplicated", "dropped", "shifted", "nan-time", "dropped-last"],
)
def test_edited_blocks_are_named(logs, tmp_path, edit, words):
    """A duplicated, dropped or shifted block moved a_hw by 5-6 % unnamed; a NaN start time was accepted."""
    bad = tamper(logs["random"], tmp_path / "blocks.mcap", block=edit)
    with pytest.raises(HavSimError) as exc:
        analysis.analyze(bad, model=False)
    text = _one_line(exc)
    for w in words:
        assert w in text, (w, text)


def test_unit_edited_to_g_is_refused(logs, tmp_path):
    def in_g(topic, md):
        if topic != "/hav/acceleration":
            return md
        return {**md, "units": json.dumps({**json.loads(md["units"]), "grip_acc_z": "g"})}

    bad = tamper(logs["random"], tmp_path / "g.mcap", channel=in_g)
    with pytest.raises(HavSimError) as exc:
        mcap_log.read_log(bad)
    text = _one_line(exc)
    assert "grip_acc_z" in text and "'g'" in text and "m/s^2" in text


@pytest.mark.parametrize("value", ["NaN", "Infinity", '"soft"', "-1.0"])
def test_non_finite_damper_metadata_is_one_line_error(logs, tmp_path, value):
    """A log whose dampers metadata held NaN gave an internal error."""

    def edit(name, md):
        if name != "hav_sim.run":
            return md
        return {**md, "dampers": md["dampers"].replace("103.14", value, 1)}

    bad = tamper(logs["random"], tmp_path / "dampers.mcap", meta=edit)
    with pytest.raises(HavSimError) as exc:
        analysis.analyze(bad, model=False)
    assert "dampers" in _one_line(exc) and "finger_pad" in str(exc.value)


def test_damper_metadata_against_the_attached_model_is_named(logs, tmp_path):
    """An edited damping coefficient moved the VPA with only a generic domain warning; the attached model says which."""

    def edit(name, md):
        return {**md, "dampers": md["dampers"].replace("103.14", "206.28", 1)} if name == "hav_sim.run" else md

    r = analysis.analyze(tamper(logs["random"], tmp_path / "doubled.mcap", meta=edit))
    named = [w for w in r["warnings"] if "dampers metadata" in w]
    assert len(named) == 1 and "finger_pad" in named[0] and "206.28" in named[0] and "103.14" in named[0]
    assert not any("dampers metadata" in w for w in analysis.analyze(logs["random"])["warnings"])


# ---------------------------------------------------------------- 3, 4: options that do not suit the log


def test_cancellation_on_a_handle_driven_log_is_refused(logs):
    """--cancel-mass / --bare on a handle-driven log were silently accepted."""
    with pytest.raises(HavSimError) as exc:
        analysis.analyze(logs["random"], cancel_mass_kg=0.72, model=False)
    assert "--cancel-mass" in _one_line(exc) and "handle-driven" in str(exc.value)
    with pytest.raises(HavSimError) as exc:
        analysis.analyze(logs["random"], bare_path=logs["multisine"], model=False)
    assert "--bare" in _one_line(exc) and "handle-driven" in str(exc.value)


def test_resolution_advice_names_the_allowed_range(logs, capsys):
    """--resolution 6000 advised 'at least 1 Hz'."""
    rc, _, err = _cli(capsys, "analyze", str(logs["random"]), "--resolution", "6000", "--no-model")
    assert rc == 2 and len(err.strip().splitlines()) == 1
    assert "at least 1 Hz" not in err and "1 to 1250 Hz" in err, err


# ---------------------------------------------------------------- 5: coherence and uncertainty that rest on nothing


def test_one_welch_segment_gives_no_coherence_and_a_warning(logs):
    """A 1 s window at 1 Hz is one Welch segment: coherence was identically 1, with no warning."""
    r = analysis.analyze(logs["random"], estimator="welch", model=False)
    assert r["frf"]["estimator"]["segments"] == 1
    assert r["frf"]["dpmi"].get("coherence") is None
    few = [w for w in r["warnings"] if "Welch segment" in w]
    assert len(few) == 1 and "fewer than 8" in few[0] and "\n" not in few[0]
    r = analysis.analyze(logs["random"], estimator="welch", resolution_hz=5.0, model=False)
    assert r["frf"]["estimator"]["segments"] >= 8 and not any("Welch segment" in w for w in r["warnings"])


def test_deterministic_excitation_has_no_uncertainty(logs, capsys):
    """A multisine's VPA table printed '±0.000': the uncertainty is not estimated, it is n/a (JSON null)."""
    r = analysis.analyze(logs["multisine"], model=False)
    assert set(r["vpa_time_uncertainty_mw"].values()) == {None}
    table = report.vpa_table(r)
    assert "± n/a" in table and "0.000" not in table.replace(f"{r['vpa_time_mw']['total']:.3f}", "")
    assert "n/a" in report.vpa_text(r)
    rc, out, _ = _cli(capsys, "analyze", str(logs["multisine"]), "--no-model")
    assert rc == 0 and "n/a" in out and " 0.000 " not in out
    rc, out, _ = _cli(capsys, "analyze", str(logs["multisine"]), "--no-model", "--json")
    assert rc == 0 and set(json.loads(out)["vpa_time_uncertainty_mw"].values()) == {None}
    random = analysis.analyze(logs["random"], model=False)["vpa_time_uncertainty_mw"]
    assert all(v > 0 for v in random.values())  # a random excitation still states its 1 sigma
