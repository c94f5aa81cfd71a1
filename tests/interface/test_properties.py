"""Property-based tests (hypothesis): the validators never crash and never pass a non-finite value.

For any input, the scenario validator, the parameter-file reader, the exposure calculator
and the MCAP reader either return a result with finite numbers or raise HavSimError.
"""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest
import tomli_w
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st

from helpers import ROOT
from hav_sim import scenario, validate
from hav_sim.model import params
from hav_sim.spectral import weighting
from hav_sim.errors import HavSimError
from hav_sim.io.mcap_log import Channel, Group, LogWriter, read_log

SETTINGS = settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
BASE = (ROOT / "scenarios" / "shaker_bent_arm.toml").read_text()

numbers = st.one_of(st.floats(allow_nan=True, allow_infinity=True), st.integers(-(10**30), 10**30))
values = st.one_of(numbers, st.booleans(), st.text(max_size=12), st.lists(st.floats(), max_size=3))


def _set(text: str, table: str, key: str, value) -> str:
    """The scenario text with ``[table] key`` replaced (or added) by ``value``."""
    rendered = tomli_w.dumps({"v": value}).partition("=")[2].strip()
    lines, out, inside, done = text.splitlines(), [], False, False
    for line in lines:
        if line.startswith("["):
            if inside and not done:
                out.append(f"{key} = {rendered}")
                done = True
            inside = line.strip() == f"[{table}]"
        if inside and line.split("=")[0].strip() == key:
            line, done = f"{key} = {rendered}", True
        out.append(line)
    if inside and not done:
        out.append(f"{key} = {rendered}")
    return "\n".join(out) + "\n"


SIM_KEYS = ("duration_s", "settle_s", "seed", "timestep_s", "output_rate_hz")
LOG_KEYS = ("block_s", "plot_rate_hz", "pose_rate_hz", "pose_amplification")


@SETTINGS
@given(
    table_key=st.sampled_from(
        [("simulation", k) for k in SIM_KEYS]
        + [("log", k) for k in LOG_KEYS]
        + [("model", "grip_n"), ("excitation", "a_hw"), ("excitation", "seed")]
    ),
    value=values,
)
# Found by this test: a rate so small that the output rate over it overflows to inf.
@example(table_key=("log", "plot_rate_hz"), value=2.2e-308)
@example(table_key=("log", "pose_rate_hz"), value=2.2e-308)
@example(table_key=("log", "block_s"), value=1e308)
def test_scenario_validator_accepts_only_finite_bounded_values(table_key, value):
    table, key = table_key
    try:
        text = _set(BASE, table, key, value)
    except (TypeError, ValueError):  # tomli_w cannot write NaN in a list etc.: not a TOML file
        return
    try:
        scn = scenario.parse(text)
    except HavSimError as exc:
        assert "\n" not in str(exc)
        return
    sim = scn.simulation
    for x in (sim.duration_s, sim.settle_s, sim.output_rate_hz, scn.log.pose_amplification):
        assert math.isfinite(x)
    assert 0 < sim.duration_s <= validate.MAX_DURATION_S and 0 <= sim.settle_s < sim.duration_s
    assert sim.duration_s * sim.output_rate_hz * validate.BYTES_PER_OUTPUT_SAMPLE <= validate.MAX_MEMORY_BYTES
    assert sim.timestep_s == "auto" or validate.MIN_TIMESTEP_S <= sim.timestep_s


selection = st.fixed_dictionaries(
    {"model": st.one_of(st.just("bent_arm"), values)},
    optional={
        "basis": st.one_of(st.sampled_from(params.BASES), values),
        "stage": st.one_of(st.sampled_from(params.STAGES), values),
        "grip_n": values,
        "push_n": values,
        "default": values,
        "inherits": values,
    },
)
quantities = st.one_of(
    st.builds(lambda x, u: f"{x} {u}", numbers, st.sampled_from(list(params.UNITS) + ["furlong"])), values
)


@SETTINGS
@given(
    doc=st.fixed_dictionaries(
        {"selection": selection},
        optional={
            "source": st.one_of(st.dictionaries(st.text(max_size=5), st.text(max_size=5), max_size=2), values),
            "parameters": st.dictionaries(st.sampled_from(["m_f", "k_1", "c_1"]), quantities, max_size=3),
        },
    )
)
def test_parameter_file_reader_never_crashes(tmp_path, doc):
    try:
        text = tomli_w.dumps(doc)
    except (TypeError, ValueError):
        return
    (tmp_path / "p.toml").write_text(text)
    try:
        ps = params.load(tmp_path / "p.toml")
    except HavSimError as exc:
        assert "\n" not in str(exc)
        return
    assert isinstance(ps.default, bool) and ps.stage in (None, *params.STAGES)
    assert all(math.isfinite(q.value) for q in ps.values.values())
    for x in (ps.grip_n, ps.push_n):
        assert x is None or (math.isfinite(x) and x >= 0)


@SETTINGS
@given(tasks=st.lists(st.tuples(numbers, numbers), max_size=4))
def test_exposure_is_finite_or_refused(tasks):
    try:
        a8 = weighting.daily_exposure(tasks)
    except HavSimError as exc:
        assert "\n" not in str(exc)
        return
    assert math.isfinite(a8) and a8 >= 0
    assert a8 == pytest.approx(math.sqrt(sum(a * a * h / 8 for a, h in tasks)), rel=1e-12, abs=1e-300)
    assert weighting.eu_verdict(a8)


@pytest.fixture(scope="module")
def small_log(tmp_path_factory) -> bytes:
    path = tmp_path_factory.mktemp("prop") / "log.mcap"
    groups = [
        Group("/hav/force", (Channel("grip_force", "N"), Channel("push_force", "N"))),
        Group("/hav/acceleration", (Channel("grip_acc_z", "m/s^2"),)),
    ]
    rng = np.random.default_rng(0)
    with LogWriter(
        path,
        groups,
        sample_rate_hz=1000.0,
        metadata={"a": "b"},
        preview=[("/hav/force", "grip_force")],
        compression="none",
    ) as w:
        for j in range(4):
            w.write_block(
                0.1 * j,
                {"/hav/force": rng.standard_normal((100, 2)), "/hav/acceleration": rng.standard_normal((100, 1))},
            )
    return path.read_bytes()


@SETTINGS
@given(data=st.data())
def test_mcap_reader_survives_any_damage(tmp_path, small_log, data):
    raw = bytearray(small_log)
    cut = data.draw(st.integers(0, len(raw)))
    for _ in range(data.draw(st.integers(0, 4))):
        i = data.draw(st.integers(0, len(raw) - 1))
        raw[i] = data.draw(st.integers(0, 255))
    path = tmp_path / "damaged.mcap"
    path.write_bytes(bytes(raw[:cut]))
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            log = read_log(path)
    except HavSimError as exc:
        assert "\n" not in str(exc)
        return
    assert len({v.size for v in log.channels.values()}) <= 1 or not log.complete
    for name, v in log.channels.items():
        assert v.size == log.time_s[name].size
