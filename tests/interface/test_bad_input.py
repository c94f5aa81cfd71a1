"""Bad input: one-line errors that name the field and what is allowed; never a traceback."""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest

from helpers import run_cli
from hav_sim.model import assembly, params
from hav_sim.errors import HavSimError

BASE = """[source]
table = "mine"
[selection]
model = "bent_arm"
[parameters]
m_f = "0.11 kg"
m_tf = "0.02 kg"
m_p = "0.47 kg"
m_tp = "0.03 kg"
m_fa = "1.09 kg"
m_ua = "1.73 kg"
m_b = "29.51 kg"
c_1 = "103.14 N*s/m"
c_2 = "33.68 N*s/m"
c_3 = "2.09 N*s/m"
c_w = "147.86 N*s/m"
c_e = "103.99 N*s/m"
c_s = "28.90 N*s/m"
C_e = "2.24 N*m*s/rad"
C_s = "2.52 N*m*s/rad"
C_b = "53.49 N*m*s/rad"
k_1 = "94714 N/m"
k_2 = "53750 N/m"
k_3 = "6478 N/m"
k_w = "14155 N/m"
k_e = "2763.6 N/m"
k_s = "4467 N/m"
K_e = "537.1 N*m/rad"
K_s = "605.3 N*m/rad"
K_b = "1353.3 N*m/rad"
"""


def _write(tmp_path: Path, text: str) -> Path:
    path = tmp_path / "mine.toml"
    path.write_text(text)
    return path


def _error(tmp_path, text) -> str:
    with pytest.raises(HavSimError) as exc:
        assembly.handle_driven("bent_arm", params.load(_write(tmp_path, text)))
    msg = str(exc.value)
    assert "\n" not in msg
    return msg


def test_user_file_equal_to_default_works(tmp_path):
    asm = assembly.handle_driven("bent_arm", params.load(_write(tmp_path, BASE)))
    assert asm.values["hand_arm"]["k_1"] == 94714.0


@pytest.mark.parametrize(
    "edit, field, words",
    [
        (lambda s: s.replace('k_e = "2763.6 N/m"\n', ""), "k_e", "missing"),
        (lambda s: s.replace('"0.11 kg"', '"-0.11 kg"'), "m_f", "positive"),
        (lambda s: s.replace('"94714 N/m"', '"0 N/m"'), "k_1", "positive"),
        (lambda s: s.replace('"103.14 N*s/m"', '"-1 N*s/m"'), "c_1", "positive"),
        (lambda s: s.replace('"94714 N/m"', '"94714"'), "k_1", "unit"),
        (lambda s: s.replace('"94714 N/m"', "94714.0"), "k_1", "string"),
        (lambda s: s.replace('"94714 N/m"', '"lots N/m"'), "k_1", "not a number"),
        (lambda s: s.replace('"94714 N/m"', '"94714 furlong"'), "k_1", "unknown unit"),
        (lambda s: s.replace('"94714 N/m"', '"94714 N*m/rad"'), "k_1", "needs a stiffness"),
        (lambda s: s.replace('"537.1 N*m/rad"', '"537.1 N/m"'), "K_e", "rotational stiffness"),
        (lambda s: s.replace('"0.11 kg"', '"0.11 N/m"'), "m_f", "mass"),
        (lambda s: s + 'z_9 = "1 kg"\n', "z_9", "not a parameter"),
        (lambda s: s.replace("[selection]", "[selection]\nbogus = 1"), "bogus", "unknown selection"),
        (lambda s: s.replace('model = "bent_arm"', ""), "selection.model", "missing"),
        (lambda s: s + "[extra]\n", "extra", "unknown section"),
        (lambda s: s.replace("[parameters]", "[parameters"), "invalid TOML", "TOML"),
    ],
)
def test_parameter_file_errors(tmp_path, edit, field, words):
    msg = _error(tmp_path, edit(BASE))
    assert field in msg and words in msg, msg


def test_inherits_loop(tmp_path):
    (tmp_path / "a.toml").write_text('[selection]\nmodel = "bent_arm"\ninherits = "b.toml"\n')
    (tmp_path / "b.toml").write_text('[selection]\nmodel = "bent_arm"\ninherits = "a.toml"\n')
    with pytest.raises(HavSimError, match="loop"):
        params.load(tmp_path / "a.toml")


@pytest.mark.parametrize(
    "args, words",
    [
        (["modes", "no_such_model"], ["unknown model", "bent_arm", "extended_arm", "iso10068"]),
        (["modes", "bent_arm", "--grip", "-20"], ["--grip", "got -20.0", ">= 0 N"]),
        (["modes", "extended_arm", "--basis", "dpmi", "--grip", "20"], ["grip_n", "no parameter sets at other grip"]),
        (["modes", "bent_arm", "--fit", "magic"], ["--fit", "invalid choice"]),
        (["modes", "iso10068", "--grip", "50"], ["iso10068", "valid"]),
        (["modes", "bent_arm", "--params", "missing.toml"], ["missing.toml", "does not exist"]),
        (["frf", "bent_arm", "--band", "100", "10"], ["--band", "got [100.0, 10.0]"]),
        (["handle", "--fn", "-5"], ["--fn", "positive"]),
        (["handle", "--preset", "wooden"], ["--preset", "instrumented_40mm"]),
        (["bogus"], ["invalid choice"]),
    ],
)
def test_cli_errors_are_one_line(args, words):
    res = run_cli(*args)
    assert res.returncode == 2
    assert res.stdout == ""
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1, res.stderr
    assert lines[0].startswith("hav-sim: error: ")
    for w in words:
        assert w in lines[0], lines[0]


def test_user_model_folder(tmp_path):
    """A user's own MJCF model with a params/ folder works through the CLI."""
    src = Path(__file__).resolve().parents[2] / "models_mjcf" / "bent_arm"
    shutil.copy(src / "bent_arm.xml", tmp_path / "my_arm.xml")
    (tmp_path / "params").mkdir()
    (tmp_path / "params" / "mine.toml").write_text(
        BASE.replace('model = "bent_arm"', 'model = "my_arm"\ndefault = true')
    )
    res = run_cli("modes", str(tmp_path / "my_arm.xml"), "--json")
    assert res.returncode == 0, res.stderr
    assert '"file": "mine.toml"' in res.stdout


def test_malformed_model_file(tmp_path):
    bad = tmp_path / "broken.xml"
    bad.write_text("<mujoco><worldbody><body name='grip'>")
    res = run_cli("modes", str(bad))
    assert res.returncode == 2 and "invalid XML" in res.stderr and len(res.stderr.strip().splitlines()) == 1
    nogrip = tmp_path / "nogrip.xml"
    nogrip.write_text(
        "<mujoco><worldbody><body name='x'><joint type='slide'/><geom size='.1'/></body></worldbody></mujoco>"
    )
    res = run_cli("modes", str(nogrip))
    assert res.returncode == 2 and "grip" in res.stderr
