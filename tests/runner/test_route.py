"""A run resolves each model file once: the route from scenario to stepped model goes one way."""

from __future__ import annotations

import collections
import xml.etree.ElementTree as ET
from pathlib import Path

import mujoco
import pytest

from helpers import ROOT
from hav_sim import scenario
from hav_sim.runner import pipeline


@pytest.mark.parametrize("name", ["chipping_hammer_coupled_high_speed_78N", "shaker_bent_arm"])
def test_build_reads_each_model_file_once(monkeypatch, name):
    reads = collections.Counter()
    parse, from_file = ET.parse, mujoco.MjSpec.from_file
    monkeypatch.setattr(ET, "parse", lambda src, *a, **k: (reads.update([Path(str(src)).name]), parse(src, *a, **k))[1])
    monkeypatch.setattr(
        mujoco.MjSpec,
        "from_file",
        staticmethod(lambda p, *a, **k: (reads.update([Path(p).name]), from_file(p, *a, **k))[1]),
    )
    scn = scenario.load(ROOT / "scenarios" / f"{name}.toml")
    prep = pipeline.build(scn)
    assert reads and all(n == 1 for n in reads.values()), dict(reads)
    assert prep.driven.model.opt.timestep > 0
