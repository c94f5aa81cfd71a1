"""Hand-arm parameter sets at any grip and push force (params.at_force).

References: the tabulated sets themselves (Tables 4.10-4.13, read from their files), the
closed forms of log-linear interpolation (a midpoint is the geometric mean of its
neighbours; off both lines the separable set is p(g, 50) p(30, f) / p(30, 50)), and the
end-to-end slope of a line for extrapolation.
"""

from __future__ import annotations

import doctest
import json
import math
import warnings

import pytest

from helpers import ROOT
from hav_sim import cli, scenario
from hav_sim.io import mcap_log
from hav_sim.model import params
from hav_sim.runner import pipeline
from hav_sim.errors import HavSimError, HavSimWarning

#: Every model and basis with force tables.
TABLES = [("bent_arm", b) for b in params.BASES] + [("extended_arm", "combined")]


@pytest.fixture(scope="module")
def tables():
    return {(m, b): params.force_table(m, b) for m, b in TABLES}


def _points(table):
    """Every tabulated (grip, push, set) of a force table."""
    return [(g, params.REFERENCE_PUSH_N, ps) for g, ps in table.grip] + [
        (params.REFERENCE_GRIP_N, f, ps) for f, ps in table.push
    ]


def test_the_tables_are_the_thesis_lines(tables):
    for (model, basis), t in tables.items():
        assert [g for g, _ in t.grip] == [10.0, 30.0, 50.0], (model, basis)
        assert [f for f, _ in t.push] == [25.0, 50.0, 75.0], (model, basis)
        assert t.reference.basis == basis and t.reference.grip_n == 30.0 and t.reference.push_n == 50.0
    assert tables["bent_arm", "combined"].reference.path.name == "table_4_4_combined_after.toml"
    assert tables["extended_arm", "combined"].reference.path.name == "table_4_7_combined.toml"


def test_tabulated_points_equal_the_tables(tables):
    """The interpolation formula itself (no shortcut) gives every tabulated value to 1e-12."""
    checked = 0
    for t in tables.values():
        for g, f, tabulated in _points(t):
            got = params.interpolate(t, g, f).si()
            want = tabulated.si()
            assert set(got) == set(want)
            for k, v in want.items():
                assert abs(got[k] - v) <= 1e-12 * abs(v), (tabulated.path.name, k)
                checked += 1
            # at_force returns the tabulated set itself there, as select() does
            assert params.at_force(t.model, g, f, basis=t.reference.basis).path == tabulated.path
    # bent arm: 3 bases x 6 points (the reference on both lines) x 25 symbols; extended arm: 6 x 27
    assert checked == 3 * 6 * 25 + 6 * 27


def test_midpoints_lie_between_their_neighbours(tables):
    """Every parameter, every segment of both lines: between the neighbours, at their geometric mean."""
    for t in tables.values():
        for axis, line in (("grip", t.grip), ("push", t.push)):
            for (x0, p0), (x1, p1) in zip(line, line[1:]):
                x = 0.5 * (x0 + x1)
                g, f = (x, params.REFERENCE_PUSH_N) if axis == "grip" else (params.REFERENCE_GRIP_N, x)
                with warnings.catch_warnings():
                    warnings.simplefilter("error")  # inside the span: no warning
                    mid = params.at_force(t.model, g, f, basis=t.reference.basis)
                assert mid.derived and mid.source["derivation"]["kind"] == "interpolated"
                a, b = p0.si(), p1.si()
                for k, v in mid.si().items():
                    lo, hi = sorted((a[k], b[k]))
                    assert lo * (1 - 1e-12) <= v <= hi * (1 + 1e-12), (t.model, axis, x, k)
                    assert v == pytest.approx(math.sqrt(a[k] * b[k]), rel=1e-12)


def test_off_both_lines_the_effects_multiply(tables):
    t = tables["bent_arm", "combined"]
    both = params.at_force("bent_arm", 40.0, 62.5).si()
    g, f, ref = (params.at_force("bent_arm", 40.0, 50.0).si(), params.at_force("bent_arm", 30.0, 62.5).si(), t)
    for k, v in both.items():
        assert v == pytest.approx(g[k] * f[k] / ref.reference.si()[k], rel=1e-12)


def test_beyond_the_span_warns_once_in_one_line_and_follows_the_end_to_end_slope(tables):
    t = tables["bent_arm", "combined"]
    with pytest.warns(HavSimWarning) as seen:
        ps = params.at_force("bent_arm", 30.0, 118.0)
    assert len(seen) == 1
    text = str(seen[0].message)
    assert "\n" not in text and "push_n 118 N" in text and "25-75 N" in text and "log-linearly" in text
    assert ps.source["derivation"]["kind"] == "extrapolated" and ps.source["derivation"]["push_n"]["extrapolated"]
    p25, p75 = t.push[0][1].si(), t.push[-1][1].si()
    for k, v in ps.si().items():
        slope = (math.log(p75[k]) - math.log(p25[k])) / 50.0
        assert math.log(v) == pytest.approx(math.log(p75[k]) + slope * 43.0, abs=1e-12)
    with pytest.warns(HavSimWarning, match="grip_n 5 N is outside the tabulated span 10-50 N"):
        params.at_force("bent_arm", 5.0, 50.0)
    # continuous at the edge of the span
    with pytest.warns(HavSimWarning):
        edge = params.at_force("bent_arm", 30.0, 75.0 + 1e-9).si()
    assert all(edge[k] == pytest.approx(v, rel=1e-9) for k, v in p75.items())


def test_cli_accepts_any_force_and_warns_in_one_line(capsys):
    assert cli.main(["modes", "bent_arm", "--push", "118", "--json"]) == 0
    out, err = capsys.readouterr()
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("hav-sim: warning: push_n 118 N is outside the tabulated span")
    assert json.loads(out)["parameters"]["hand_arm"]["file"] == "bent_arm_combined_g30_p118.toml"


@pytest.mark.parametrize(
    "call, words",
    [
        (lambda: params.at_force("bent_arm", -1.0, 50.0), "grip_n: got -1.0 (allowed: a finite number >= 0 N)"),
        (lambda: params.at_force("bent_arm", 30.0, float("nan")), "push_n: got nan"),
        (lambda: params.at_force("bent_arm", 30.0, float("inf")), "push_n: got inf"),
        (lambda: params.at_force("extended_arm", 40.0, basis="dpmi"), "no parameter sets at other grip forces"),
        (lambda: params.at_force("bent_arm", 40.0, stage="before_sensitivity"), "table_4_4_combined_before"),
        (lambda: params.at_force("iso10068", 40.0), "no parameter set for iso10068"),
    ],
)
def test_bad_forces_are_one_line_errors(call, words):
    with pytest.raises(HavSimError) as info:
        call()
    assert words in str(info.value) and "\n" not in str(info.value)


def test_bad_forces_in_scenarios_and_cli_are_one_line(capsys):
    text = (ROOT / "scenarios" / "shaker_bent_arm.toml").read_text()
    for bad, words in (("nan", "model.grip_n: got nan"), ("-3.0", "model.grip_n: must be >= 0")):
        with pytest.raises(HavSimError, match=words):
            scenario.parse(text.replace("grip_n = 30.0", f"grip_n = {bad}"))
    assert cli.main(["frf", "bent_arm", "--push", "inf", "--json"]) == 2
    out, err = capsys.readouterr()
    assert out == "" and err.startswith("hav-sim: error: --push: got 'inf' (allowed: a finite number)")


def test_to_toml_reads_back_exactly(tmp_path):
    ps = params.at_force("extended_arm", 20.0, 40.0)
    path = tmp_path / "x.toml"
    path.write_text(params.to_toml(ps))
    back = params.load(path)
    assert back.si() == ps.si() and back.grip_n == 20.0 and back.push_n == 40.0
    assert back.source["derivation"] == ps.source["derivation"]


def test_the_log_records_the_interpolated_set(tmp_path):
    text = (ROOT / "scenarios" / "shaker_bent_arm.toml").read_text().replace("grip_n = 30.0", "grip_n = 40.0")
    scn = scenario.parse(text, ROOT / "scenarios" / "shaker_bent_arm.toml").with_overrides(duration_s=0.3, settle_s=0.1)
    out = tmp_path / "g40.mcap"
    pipeline.run_scenario(scn, out)
    log = mcap_log.read_log(out)
    recorded = json.loads(log.metadata["hav_sim.run"]["parameters"])["hand_arm"]
    want = params.at_force("bent_arm", 40.0, 50.0)
    assert recorded["values_si"] == pytest.approx(want.si(), rel=1e-15)
    how = recorded["source"]["derivation"]
    assert how["kind"] == "interpolated" and how["method"] == params.FORCE_METHOD
    assert how["grip_n"]["files"] == [
        "table_4_12_g10_p50.toml",
        "table_4_4_combined_after.toml",
        "table_4_12_g50_p50.toml",
    ]
    # the attachment is a parameter file that reproduces the set
    (tmp_path / "attached.toml").write_bytes(log.attachments["params/hand_arm/bent_arm_combined_g40_p50.toml"])
    assert params.load(tmp_path / "attached.toml").si() == want.si()


def test_a_tool_scenario_takes_the_hand_arm_at_the_tool_push():
    text = (ROOT / "scenarios" / "chipping_hammer_coupled_low_speed_118N.toml").read_text()
    with pytest.warns(HavSimWarning, match="push_n 118 N"):
        at_push = pipeline.hand_parameters(scenario.parse(text))
    assert at_push.push_n == 118.0 and at_push.grip_n == 30.0
    pinned = pipeline.hand_parameters(scenario.parse(text.replace('drive = "tool"', 'drive = "tool"\npush_n = 50.0')))
    assert pinned.path.name == "table_4_4_combined_after.toml"
    iso = scenario.parse(text.replace('hand_arm = "bent_arm"', 'hand_arm = "iso10068"'))
    assert pipeline.hand_parameters(iso).path.name == "iso10068_1998.toml"  # one set, no force tables


def test_doctests():
    result = doctest.testmod(params, optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE)
    assert result.failed == 0 and result.attempted >= 10
