"""The freeze of a calibration spec (hav-sim fit-tool --freeze): a frozen spec that changed,
or whose held-out conditions share a push with calibrated ones, is refused before any run,
and the calibrated set records the freeze. No real calibration: the runs are replaced."""

from __future__ import annotations

import datetime as dt
import hashlib
import re
import tomllib

import numpy as np
import pytest

from hav_sim import cli
from hav_sim.errors import HavSimError
from hav_sim.model import registry
from hav_sim.studies import tool_fit

PARAMS = registry.model_file("chipping_hammer").parent / "params"
CHANGED = r"spec changed after the freeze on {}.*; held-out conditions are no longer held out"


def _spec(tmp_path, edit=lambda text: text, name="fit.toml"):
    """The shipped spec, copied (its start file absolute), a two-trial budget, ``edit`` applied."""
    text = tool_fit.spec_file().read_text()
    text = text.replace('start = "params/sds_max.toml"', f'start = "{PARAMS / "sds_max.toml"}"')
    text = re.sub(r"^max_evaluations = \d+$", "max_evaluations = 2", text, flags=re.M)
    path = tmp_path / name
    path.write_text(edit(text))
    return path


@pytest.fixture
def no_runs(monkeypatch):
    """Every coupled run replaced by a fixed one; the calls are counted."""
    calls = []

    def fake(args):
        condition, centres = args[0], args[-1]
        calls.append(condition.name)
        stats = {"energy_j_mean": 5.0, "impact_velocity_m_s_mean": 9.0, "blows_per_revolution": 1.0}
        return tool_fit.ConditionRun(condition, 5.0, 5.0, 5.0, centres, np.ones(centres.size), stats)

    monkeypatch.setattr(tool_fit, "_run_task", fake)
    return calls


def test_freeze_records_hash_time_and_history(tmp_path):
    path = _spec(tmp_path)
    out = tool_fit.freeze_spec(path, ["start from the 12-parameter fit", "friction added"], now="2026-01-02T03:04:05Z")
    assert out == tmp_path / "fit.freeze.toml"
    doc = tomllib.loads(out.read_text())
    assert doc["spec_sha256"] == hashlib.sha256(path.read_bytes()).hexdigest()
    assert doc["start_sha256"] == hashlib.sha256((PARAMS / "sds_max.toml").read_bytes()).hexdigest()
    model = registry.model_file("chipping_hammer")
    assert doc["model_sha256"] == hashlib.sha256(model.read_bytes()).hexdigest()
    assert doc["frozen_utc"] == "2026-01-02T03:04:05Z"
    assert doc["selection_history"] == ["start from the 12-parameter fit", "friction added"]
    spec = tool_fit.load_spec(path)
    assert spec.freeze is not None and spec.freeze.spec_sha256 == doc["spec_sha256"]
    tool_fit.check_frozen(spec)  # unchanged: accepted
    # the time is now in UTC when not given
    tool_fit.freeze_spec(_spec(tmp_path, name="other.toml"))
    stamp = tomllib.loads((tmp_path / "other.freeze.toml").read_text())["frozen_utc"]
    when = dt.datetime.strptime(stamp, "%Y-%m-%dT%H:%M:%SZ").replace(tzinfo=dt.UTC)
    assert abs((dt.datetime.now(dt.UTC) - when).total_seconds()) < 60


def test_a_changed_frozen_spec_is_refused(tmp_path, no_runs):
    path = _spec(tmp_path)
    tool_fit.freeze_spec(path, now="2026-01-02T03:04:05Z")
    spec = tool_fit.load_spec(path)
    path.write_text(path.read_text().replace('upper = "36 mm"', 'upper = "38 mm"'))  # a bound widened
    with pytest.raises(HavSimError, match=CHANGED.format("2026-01-02T03:04:05Z")) as err:
        tool_fit.fit_tool(spec, workers=1)
    assert "\n" not in str(err.value) and no_runs == []
    # loading it again (the freeze read anew) is refused as well, and a comment is a change too
    with pytest.raises(HavSimError, match="spec changed after the freeze"):
        tool_fit.check_frozen(tool_fit.load_spec(path))
    # freezing it again needs --force, and the history says what it replaced
    with pytest.raises(HavSimError, match="changed after the freeze on 2026-01-02T03:04:05Z; freezing it again"):
        tool_fit.freeze_spec(path)
    tool_fit.freeze_spec(path, ["bound widened"], force=True, now="2026-02-01T00:00:00Z")
    frozen = tool_fit.read_freeze(path)
    assert frozen.frozen_utc == "2026-02-01T00:00:00Z"
    assert frozen.selection_history[0].startswith("2026-02-01T00:00:00Z: re-frozen; replaces the freeze of 2026-01-02")
    assert frozen.selection_history[1] == "bound widened"
    tool_fit.check_frozen(tool_fit.load_spec(path))


def test_a_changed_start_file_or_overridden_choice_is_refused(tmp_path):
    start = tmp_path / "start.toml"
    start.write_text((PARAMS / "sds_max.toml").read_text())
    path = _spec(tmp_path, lambda t: t.replace(str(PARAMS / "sds_max.toml"), str(start)))
    tool_fit.freeze_spec(path, now="2026-01-02T03:04:05Z")
    for kwargs in ({"subset": "L_charge"}, {"max_evaluations": 5}, {"bounds": {"L_charge": ("22 mm", "40 mm")}}):
        with pytest.raises(HavSimError, match="frozen on 2026-01-02T03:04:05Z: --.* would change its choices"):
            tool_fit.check_frozen(tool_fit.load_spec(path, **kwargs))
    start.write_text(start.read_text() + "\n# edited\n")
    with pytest.raises(HavSimError, match=r"start file changed after the freeze on 2026-01-02T03:04:05Z"):
        tool_fit.check_frozen(tool_fit.load_spec(path))


def test_a_held_out_condition_at_a_calibrated_push_is_refused(tmp_path, no_runs):
    # predicting the other speed at 78 N: that push is what the calibration saw
    path = _spec(
        tmp_path,
        lambda t: t.replace('calibrate = ["low_speed_78N", "high_speed_78N"]', 'calibrate = ["low_speed_78N"]').replace(
            'predict = ["low_speed_118N"', 'predict = ["high_speed_78N", "low_speed_118N"'
        ),
    )
    message = r"calibration condition 'low_speed_78N' and held-out condition 'high_speed_78N' share the push 78 N"
    with pytest.raises(HavSimError, match=message):
        tool_fit.freeze_spec(path)
    assert not tool_fit.freeze_file(path).exists()
    with pytest.raises(HavSimError, match=message) as err:
        tool_fit.fit_tool(tool_fit.load_spec(path), workers=1)  # frozen or not
    assert "\n" not in str(err.value) and no_runs == []
    # the shipped spec keeps its pushes apart
    tool_fit.check_held_out(tool_fit.load_spec())


def test_the_calibrated_set_records_the_freeze(tmp_path, no_runs):
    path = _spec(tmp_path)
    tool_fit.freeze_spec(path, ["the 118 N conditions never run before this"], now="2026-01-02T03:04:05Z")
    result = tool_fit.fit_tool(tool_fit.load_spec(path), workers=1)
    assert result.evaluations == 2 and set(no_runs) == {"low_speed_78N", "high_speed_78N"}
    out = tool_fit.write_calibrated(result, tmp_path / "calibrated.toml", "hav-sim fit-tool fit.toml")
    text = out.read_text()
    assert text.startswith("# Calibrated by hav-sim fit-tool")
    freeze = tomllib.loads(text)["source"]["calibration"]["spec_freeze"]
    assert freeze["frozen"] is True
    assert freeze["spec_sha256"] == hashlib.sha256(path.read_bytes()).hexdigest()
    assert freeze["frozen_utc"] == "2026-01-02T03:04:05Z"
    assert freeze["selection_history"] == ["the 118 N conditions never run before this"]
    # an unfrozen spec's set says so, with the spec's hash
    other = _spec(tmp_path, name="unfrozen.toml")
    result = tool_fit.fit_tool(tool_fit.load_spec(other), workers=1)
    freeze = tomllib.loads(tool_fit.calibrated_text(result, "cmd"))["source"]["calibration"]["spec_freeze"]
    assert freeze == {"frozen": False, "spec_sha256": hashlib.sha256(other.read_bytes()).hexdigest()}


def test_cli_freeze_and_refusal(tmp_path, capsys, no_runs):
    path = _spec(tmp_path)
    assert cli.main(["fit-tool", "--freeze", str(path), "--history", "bounds from the review"]) == 0
    assert "froze" in capsys.readouterr().out
    assert tool_fit.read_freeze(path).selection_history == ("bounds from the review",)
    path.write_text(path.read_text() + "\n# a late note\n")
    assert cli.main(["fit-tool", str(path), "--workers", "1"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "spec changed after the freeze on" in err and no_runs == []
    assert cli.main(["fit-tool", "--freeze"]) == 2
    assert "--freeze: give the calibration spec" in capsys.readouterr().err
    # the shipped spec is not frozen
    assert tool_fit.read_freeze(tool_fit.spec_file()) is None
