"""The Python API (hav_sim.api): its doctests, and its results against independent routes."""

from __future__ import annotations

import doctest
import json

import numpy as np
import pytest

import hav_sim as hs
from hav_sim import api, cli
from hav_sim.analysis import report
from hav_sim.errors import HavSimError


@pytest.mark.parametrize("module", [api, report])
def test_doctests(module):
    result = doctest.testmod(module, optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE)
    assert result.failed == 0
    assert result.attempted >= (15 if module is api else 3)


def test_package_exports_the_api():
    assert set(api.__all__) <= set(hs.__all__)
    assert hs.load_model is api.load_model and hs.run is api.run
    with pytest.raises(AttributeError):
        hs.no_such_name  # noqa: B018


def test_modes_and_frf_match_the_cli_json(capsys):
    arm = hs.load_model("extended_arm", grip_n=30, push_n=25)
    assert cli.main(["modes", "extended_arm", "--grip", "30", "--push", "25", "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert [m.natural_hz for m in arm.modes()] == pytest.approx([m["natural_hz"] for m in doc["modes"]], rel=1e-12)
    assert cli.main(["frf", "extended_arm", "--grip", "30", "--push", "25", "--json", "--points", "7"]) == 0
    doc = json.loads(capsys.readouterr().out)
    r = arm.frf(doc["frequency_hz"])
    assert np.abs(r["dpmi"]) == pytest.approx(doc["dpmi"]["magnitude"], rel=1e-12)
    for name, curve in doc["transmissibility"].items():
        assert np.degrees(np.angle(r["transmissibility"][name])) == pytest.approx(curve["phase_deg"], abs=1e-9)


def test_vpa_total_is_the_driving_point_power():
    # Eq. 1.3: the power through the handle, Re[DPMI] G / w^2 integrated over the band,
    # is what the dampers absorb; integrate it here on a fine grid (trapezoid rule)
    arm = hs.load_model("bent_arm")
    table = [[2.5, 0.5], [40.0, 2.0], [400.0, 1.0]]
    got = arm.vpa(table, band_hz=(2.5, 400.0))
    f = np.geomspace(2.5, 400.0, 40001)
    g = np.exp(np.interp(np.log(f), np.log([2.5, 40.0, 400.0]), np.log([0.5, 2.0, 1.0])))
    density = np.real(arm.frf(f)["dpmi"]) * g / (2 * np.pi * f) ** 2
    want = 1e3 * np.sum((density[1:] + density[:-1]) / 2 * np.diff(f))
    assert got["total"] == pytest.approx(want, rel=1e-5)
    assert set(got) == set(arm.assembly.annotations.substructures) | {"total"}


def test_matrices_are_copies_of_the_compiled_model():
    arm = hs.load_model("bent_arm")
    m = arm.matrices()
    m.K[:] = 0.0
    assert np.any(arm.matrices().K != 0.0)
    assert m.dof_names[m.driven] == "grip_z"


@pytest.mark.parametrize(
    "call, field",
    [
        (lambda: hs.load_model("bent_arm", grip_n=-31), "grip_n"),
        (lambda: hs.load_model("extended_arm", fit="dpmi", grip_n=31), "grip_n"),
        (lambda: hs.load_model("no_such_model"), "model"),
        (lambda: hs.load_model("bent_arm", fit="dpmi", parameters="x.toml"), "parameters"),
        (lambda: hs.load_model("bent_arm").frf([0.0, 1.0]), "frequency_hz"),
        (lambda: hs.load_model("bent_arm").frf("ten"), "frequency_hz"),
        (lambda: hs.load_model("bent_arm").vpa(-1.0), "psd"),
        (lambda: hs.load_model("bent_arm").vpa([[10.0, 1.0]]), "psd"),
        (lambda: hs.load_model("bent_arm").vpa(1.0, band_hz=(10.0, 5.0)), "band_hz"),
        (lambda: hs.run("scenarios/shaker_bent_arm.toml", seconds=1), "run"),
    ],
)
def test_bad_input_is_one_line_naming_the_field(call, field):
    with pytest.raises(HavSimError) as info:
        call()
    text = str(info.value)
    assert "\n" not in text and field in text


def test_run_refuses_to_overwrite(tmp_path):
    out = tmp_path / "exists.mcap"
    out.write_bytes(b"")
    with pytest.raises(HavSimError, match="output"):
        hs.run("scenarios/shaker_bent_arm.toml", out, duration_s=0.2, settle_s=0.1)
    assert out.read_bytes() == b""
