"""Write the API notebook, docs/tutorials/notebook.ipynb, from the cells listed here.

Usage: ``python tools/make_notebook.py`` (from the checkout's root), after editing :data:`CELLS`.

The notebook is written from this list, never by hand: valid nbformat 4.5 JSON, no outputs
stored, so that it stays small and reviewable and ``tests/interface/test_notebook.py`` can
check that the committed file is what this script writes. That test runs the code cells in
order in one namespace and requires every name of ``hav_sim.__all__`` to appear, as
``hs.<name>``, in some code cell: a new API name needs a cell (or a line in one) here.
Each cell stays short (2 s runs, narrow bands): the test's budget is a few seconds.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

#: Where the notebook lives (the documentation site offers it as a download).
NOTEBOOK = Path(__file__).resolve().parents[1] / "docs" / "tutorials" / "notebook.ipynb"

#: (kind, source) of each cell, in order: "markdown" or "code".
CELLS: list[tuple[str, str]] = [
    (
        "markdown",
        """# hav-sim in a notebook

Every name of the Python API (`import hav_sim as hs`), in a few short cells: a model in the
frequency domain, its state space, a 2 s run, its log and analysis as tables, and the studies.
The test-suite runs these cells (`tests/interface/test_notebook.py`); run them from any folder
(the run writes `logs/notebook.mcap` there). `to_dataframe()` and `to_xarray()` need the
`[data]` extra: `pip install 'hav-sim[data]'`.""",
    ),
    (
        "code",
        """import numpy as np
import hav_sim as hs

print(hs.__version__, len(dir(hs)), "API names")""",
    ),
    ("markdown", "## A model in the frequency domain\n\nThe thesis's bent arm at 30 N grip and 50 N push."),
    (
        "code",
        """arm = hs.load_model("bent_arm", grip_n=30, push_n=50)
assert isinstance(arm, hs.Model)
modes = arm.modes()  # an hs.Modes list: handle clamped
assert isinstance(modes, hs.Modes)
modes.to_dataframe()[["natural_hz [Hz]", "damping_ratio [1]", "dominant_dof"]]""",
    ),
    (
        "markdown",
        """Every frequency response is an `hs.FRF`: a complex array, one value per line, with
`.magnitude`, `.phase_deg` and `.unit`. Results are `hs.Result` dicts that print briefly.""",
    ),
    (
        "code",
        """f = np.geomspace(2.5, 1000.0, 100)
frf = arm.frf(f)
assert isinstance(frf, hs.Result) and isinstance(frf["dpmi"], hs.FRF)
print(frf["dpmi"].unit, frf["dpmi"].magnitude[:3].round(1), frf["dpmi"].phase_deg[:3].round(1))
frf.to_xarray()  # frequency_hz in Hz; dpmi in N s/m, apparent_mass in kg, transmissibility_* in 1""",
    ),
    (
        "markdown",
        """M, C and K, and the state space of the same linearization: input the handle
acceleration (m/s^2), outputs the driving-point force (N) and the output sites'
accelerations (m/s^2); so H(jw) of the force is the apparent mass.""",
    ),
    (
        "code",
        """m = arm.matrices()
assert isinstance(m, hs.Matrices)
ss = arm.to_state_space()
assert isinstance(ss, hs.StateSpace)
h = ss.frequency_response(f)[:, 0, 0]  # N per m/s^2 = kg
print(ss)
print("max |H - apparent mass| / |apparent mass| =", np.max(np.abs(h / frf["apparent_mass"] - 1)))
arm.vpa(1.0).to_dataframe()  # mW per substructure under 1 (m/s^2)^2/Hz, 2.5-1000 Hz""",
    ),
    ("markdown", "## A run, its log and its analysis"),
    (
        "code",
        """path = hs.run("shaker_bent_arm", "logs/notebook.mcap", duration_s=2, settle_s=1, force=True)
log = hs.read_log(path)
assert isinstance(log, hs.Log)
log.to_dataframe()[["drive_acc_z [m/s^2]", "driving_point_force_z [N]"]].describe()""",
    ),
    (
        "code",
        """result = hs.analyze(path, (2.5, 200.0), resolution_hz=2.0)
print(repr(result))
result.to_dataframe("vpa")  # time- and frequency-domain VPA per substructure, mW""",
    ),
    ("markdown", "## Exposure, validation, identification, sensitivity and a sweep"),
    (
        "code",
        """print(hs.exposure([(result["a_hw"], 2.0), (3.0, 4.0)])["verdict"])
print(hs.validate_model("bent_arm")["bands_inside"], "of 18 ISO 10068:2012 bands")
free = ("k_w",)  # identify one stiffness against the ISO mean DPMI, the others held
fit = hs.identify("iso10068_2012", "bent_arm", starts=1, fixed=tuple(s for s in arm.parameters if s not in free))
print(fit["values"]["k_w"], fit["usable"])
print(hs.sensitivity("iso10068", band_hz=(5.0, 500.0))["insensitive"])""",
    ),
    (
        "code",
        """from pathlib import Path
from hav_sim.scenario import shipped

sweep_file = Path("logs/notebook_sweep.toml")
sweep_file.write_text(f'''scenario = "{shipped.resolve("shaker_bent_arm").as_posix()}"
[grid]
"excitation.a_hw" = [2.0, 4.0]
"simulation.duration_s" = [0.5]
"simulation.settle_s" = [0.25]
''')
table = hs.sweep(sweep_file, "logs/notebook_sweep", force=True)
table.to_dataframe("cases")""",
    ),
    ("markdown", "## A glove on the virtual ISO 10819 test"),
    (
        "code",
        """print([g["name"] for g in hs.gloves()["gloves"]])
glove = hs.glove_test("air_av")  # TR per band 25-1250 Hz, TR_M, TR_H, the verdict, VPA with and without
print(glove["verdict"])""",
    ),
    ("markdown", "## A population of hand-arms at once"),
    (
        "code",
        """crowd = hs.population("bent_arm", n=500, seed=1)  # forces, spreads; 99 lines 10-500 Hz
vpa = crowd["percentiles"]["vpa_mw"]["total"]
print(crowd["n"], "variants,", crowd["rejected"], "rejected; VPA 5-95 %:", round(vpa["p5"]), round(vpa["p95"]), "mW")
print([round(s, 2) for s in crowd["iso10068"]["share_inside"]])  # share inside the ISO range per band""",
    ),
    ("markdown", "Bad input is one line naming the field, an `hs.HavSimError`:"),
    (
        "code",
        """try:
    arm.frf([0.0])
except hs.HavSimError as error:
    print(error)""",
    ),
]


def notebook(cells: list[tuple[str, str]] = CELLS) -> dict:
    """The notebook of ``cells``, as nbformat 4.5 JSON data with no outputs.

    Parameters
    ----------
    cells : list of (str, str)
        Kind (``"markdown"`` or ``"code"``) and source of each cell.

    Returns
    -------
    dict
        The notebook document.
    """
    out = []
    for i, (kind, source) in enumerate(cells):
        cell = {"cell_type": kind, "id": f"cell-{i:02d}", "metadata": {}, "source": source.splitlines(keepends=True)}
        if kind == "code":
            cell |= {"execution_count": None, "outputs": []}
        out.append(cell)
    return {
        "cells": out,
        "metadata": {
            "kernelspec": {"display_name": "Python 3", "language": "python", "name": "python3"},
            "language_info": {"name": "python"},
        },
        "nbformat": 4,
        "nbformat_minor": 5,
    }


def text() -> str:
    """The notebook file's text: indented JSON, one trailing newline.

    Returns
    -------
    str
        What :data:`NOTEBOOK` holds.
    """
    return json.dumps(notebook(), indent=1, ensure_ascii=False) + "\n"


if __name__ == "__main__":
    NOTEBOOK.write_text(text())
    print(f"wrote {NOTEBOOK} ({len(CELLS)} cells)", file=sys.stderr)
