"""The coupled chipping hammer: the high-speed same-physics conditions and a too-small push.

Beside tests/validation/test_coupled_hammer.py (whose runs they do not need) so that a second worker
runs them at the same time.
"""

import json

import pytest

from hav_sim.io import mcap_log
from test_coupled_hammer import _recorded_run, _run, check_recorded_engine


@pytest.mark.parametrize("condition", ["high_speed_78N", "high_speed_118N"])
def test_same_physics_as_the_recorded_engine(tmp_path_factory, condition):
    """High speed: a run as the baseline recorded it (the low-speed ones share test_coupled_hammer's)."""
    check_recorded_engine(_recorded_run(tmp_path_factory, condition), condition)


def test_too_small_push_is_reported(tmp_path_factory):
    # 1.5 s in all: the idle port, the retainer and the irregular blows show from the first turns
    run = _run(
        tmp_path_factory, "chipping_hammer_coupled_high_speed_78N", duration_s=1.0, settle_s=0.5, tool={"push_n": 10.0}
    )
    assert any(
        "push force 10 N is too small" in w or "jumps off the workpiece" in w or "irregular" in w
        for w in run["result"]["warnings"]
    )
    # the hand-arm set at the tool's push (the scenarios' default), extrapolated below 25 N
    hand = json.loads(mcap_log.read_log(run["path"]).metadata["hav_sim.run"]["parameters"])["hand_arm"]
    assert hand["file"].endswith("bent_arm_combined_g30_p10.toml")
    assert hand["source"]["derivation"]["push_n"]["extrapolated"] is True
