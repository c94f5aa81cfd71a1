"""The compiled tool kernel: its layout from MuJoCo's headers, its self-test, and its cache.

Every check here must be able to fail: a wrong offset or configuration value is planted
and must be refused with one line, and a damaged cache must heal to the same result.
"""

import ctypes
import os
import stat
import tempfile
import warnings

import mujoco
import numpy as np
import pytest

from hav_sim import scenario
from hav_sim.engine import _kernel_cache, _mjlayout, native, tool
from hav_sim.runner import pipeline
from hav_sim.errors import HavSimError, HavSimWarning

HAMMER = "scenarios/chipping_hammer_coupled_high_speed_78N.toml"


@pytest.fixture
def cache(tmp_path, monkeypatch):
    """A fresh cache root for this test, and a fresh kernel on the next tool run."""
    monkeypatch.setenv(_kernel_cache.CACHE_ENV, str(tmp_path / "cache"))
    _kernel_cache.folder_in_use.cache_clear()
    native.kernel.cache_clear()
    yield tmp_path / "cache" / "hav-sim" / "kernels"
    _kernel_cache.folder_in_use.cache_clear()
    native.kernel.cache_clear()


# --- the layout ------------------------------------------------------------------------


def test_preprocessor_keeps_the_live_branches_and_substitutes_constants():
    text = "#ifndef GUARD\n#define GUARD\n#define mjNX 3\n#ifdef mjUSESINGLE\nfloat x;\n#else\ndouble x;\n#endif\n"
    text += "int v[mjNX]; // mjNX\n#endif\n"
    constants: dict[str, str] = {}
    out = _mjlayout._preprocess(text, set(), constants)
    assert constants == {"mjNX": "3"}
    assert "double x;" in out and "float x;" not in out and "int v[mjNX];" in out
    with pytest.raises(HavSimError, match="unexpected preprocessor directive #if"):
        _mjlayout._preprocess("#if X > 1\n#endif\n", set(), {})


def test_header_offsets_are_the_addresses_the_bindings_expose():
    # independent reference: the bindings' array addresses, read through the raw mjData*
    model = mujoco.MjModel.from_xml_string(native._LAYOUT_PROBE)
    data = mujoco.MjData(model)
    _, d_ptr = native._pointers(model, data)
    offsets = native.layout()
    for field in ("act", "userdata", "ten_length", "ten_velocity", "qfrc_passive"):
        word = ctypes.c_void_p.from_address(d_ptr + offsets[f"OFF_{field.upper()}"]).value
        assert word == getattr(data, field).ctypes.data, field
    assert _mjlayout.struct_size("mjData") > offsets["OFF_QFRC_PASSIVE"]
    native.check_layout(offsets)


@pytest.mark.parametrize("name", sorted(native.layout()))
def test_a_wrong_offset_is_refused_before_compiling(name):
    for wrong in (native.layout()[name] + 8, 10**9):
        with pytest.raises(HavSimError, match=rf"^MuJoCo {mujoco.__version__}: the tool kernel's offset") as err:
            native.check_layout({**native.layout(), name: wrong})
        assert "\n" not in str(err.value)


def test_a_field_of_another_type_is_refused(monkeypatch):
    monkeypatch.setitem(native.DATA_FIELDS, "time", "float")
    native.layout.cache_clear()
    try:
        with pytest.raises(HavSimError, match=r"mjData.time is 'double' where the tool kernel reads 'float'"):
            native.layout()
    finally:
        native.layout.cache_clear()


# --- the self-test ---------------------------------------------------------------------


def test_the_kernel_passes_its_self_test_through_rollout():
    native.self_test(native.kernel())  # the reference: the elements' forces from NumPy


def _record(program, kind):
    i = tool.KERNEL_HEADER
    for _ in range(int(program[3])):
        if program[i] == kind:
            return i
        i += int(program[i + 1])
    raise AssertionError(kind)


def _set(kind, k, value):
    """Plant ``value`` (or a factor of the value there, if callable) at word ``k`` of a record."""

    def edit(p):
        i = (_record(p, kind) if kind else 0) + k
        p[i] = value(p[i]) if callable(value) else value

    return edit


# one configuration value the kernel reads, per element and from the header
PLANTED = {
    "magic": _set(None, 0, 1.0),
    "crank speed": _set(None, 2, lambda v: v * 1.001),
    "rate slots": _set(None, 4, lambda v: v + 1),
    "first actuator": _set(None, 5, lambda v: v + 1),
    "crank radius": _set(tool.KERNEL_CRANK, 3, lambda v: v * 1.01),
    "friction force": _set(tool.KERNEL_FRICTION, 3, 6.0),
    "gas p0": _set(tool.KERNEL_GAS, 5, 1.01e5),
    "an activation index": _set(tool.KERNEL_GAS, 9, 99),
    "contact stiffness": _set(tool.KERNEL_CONTACT, 3, 2e5),
    "damper": _set(tool.KERNEL_DAMPER, 3, 5.0),
}


@pytest.mark.parametrize("what", sorted(PLANTED))
def test_a_wrong_configuration_value_fails_the_self_test(what):
    with pytest.raises(HavSimError, match=rf"^tool kernel self-test failed on MuJoCo {mujoco.__version__}: ") as err:
        native.self_test(native.kernel(), edit=lambda p: (PLANTED[what](p), p)[1])
    assert "\n" not in str(err.value)


@pytest.mark.parametrize(
    ("name", "stand_in"),
    [("OFF_TEN_LENGTH", "OFF_TEN_VELOCITY"), ("OFF_TIME", "energy"), ("M_NUMERIC_ADR", "M_NUMERIC_SIZE")],
)
def test_a_kernel_compiled_with_a_wrong_offset_fails_the_self_test(cache, name, stand_in):
    # a field that lies inside the struct and holds a value of the same kind, so that the
    # layout check is bypassed here and only the self-test can see it
    offsets = native.layout()
    wrong = offsets[stand_in] if stand_in in offsets else _mjlayout.struct_fields("mjData", (stand_in,))[stand_in][0]
    module = _kernel_cache.load(native.source({**offsets, name: wrong}), mujoco.__version__)
    with pytest.raises(HavSimError, match="tool kernel self-test failed on MuJoCo"):
        native.self_test(module)


# --- the cache -------------------------------------------------------------------------


def _a_hw(tmp_path) -> float:
    native.kernel.cache_clear()
    scn = scenario.load(HAMMER).with_overrides(duration_s=0.3, settle_s=0.1)
    out = tmp_path / f"run-{len(list(tmp_path.glob('run-*')))}.mcap"
    return pipeline.run_scenario(scn, out, force=True).a_hw


def _files(folder, pattern):
    found = sorted(folder.glob(pattern))
    assert found, pattern
    return found


def _truncate(folder):
    path = _files(folder, "hav_sim_kernel_*.py")[0]
    path.write_text(path.read_text()[:700])


def _garble(folder):
    rng = np.random.default_rng(5)
    for path in _files(folder, "__pycache__/*.nb[ic]"):
        path.write_bytes(rng.bytes(path.stat().st_size))


def _garble_behind_the_manifest(folder):
    # the digests record the garbled bytes, so only the import itself can fail
    _garble(folder)
    for manifest in _files(folder, "*.files"):
        name = manifest.name.removesuffix(".files")
        manifest.write_text(__import__("json").dumps(_kernel_cache._digests(folder, name)))


def _edit_offset(folder):
    path = _files(folder, "hav_sim_kernel_*.py")[0]
    text = path.read_text()
    value = native.layout()["OFF_TEN_VELOCITY"]
    assert f"\nOFF_TEN_VELOCITY = {value}\n" in text
    path.write_text(text.replace(f"\nOFF_TEN_VELOCITY = {value}\n", f"\nOFF_TEN_VELOCITY = {value - 8}\n"))


@pytest.mark.parametrize("damage", [_truncate, _garble, _garble_behind_the_manifest, _edit_offset])
def test_a_damaged_cache_heals_to_the_same_result(cache, tmp_path, damage):
    before = _a_hw(tmp_path)
    assert before > 1.0
    damage(cache)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # healing is silent: nothing of numba's leaks
        warnings.filterwarnings("ignore", message="push_n 78 N is outside", category=HavSimWarning)
        after = _a_hw(tmp_path)
    assert after == before


@pytest.mark.parametrize("where", ["a file", "/proc"])  # /proc: a read-only file system, even to root
def test_an_unusable_cache_folder_falls_back_to_a_private_one(cache, tmp_path, monkeypatch, where):
    before = _a_hw(tmp_path)
    blocker = tmp_path / "not-a-folder"
    blocker.write_text("")
    root = blocker if where == "a file" else "/proc/hav-sim-test"
    monkeypatch.setenv(_kernel_cache.CACHE_ENV, str(root))
    monkeypatch.setattr(tempfile, "tempdir", str(tmp_path))
    _kernel_cache.folder_in_use.cache_clear()
    try:
        with pytest.warns(HavSimWarning, match=r"kernel cache .* is not usable") as caught:
            folder = _kernel_cache.folder_in_use()
        assert len(caught) == 1 and "\n" not in str(caught[0].message)
        assert folder == tmp_path / f"hav-sim-kernels-{os.getuid()}"
        assert stat.S_IMODE(folder.stat().st_mode) == 0o700
        assert _a_hw(tmp_path) == before
    finally:
        _kernel_cache.folder_in_use.cache_clear()
        native.kernel.cache_clear()


@pytest.mark.parametrize("trap", ["open to others", "a link"])
def test_a_private_folder_that_others_could_write_is_not_used(tmp_path, monkeypatch, trap):
    shared = tmp_path / f"hav-sim-kernels-{os.getuid()}"
    if trap == "open to others":
        shared.mkdir()
        shared.chmod(0o777)
    else:
        (tmp_path / "elsewhere").mkdir(mode=0o700)
        shared.symlink_to(tmp_path / "elsewhere")
    (tmp_path / "blocker").write_text("")
    monkeypatch.setenv(_kernel_cache.CACHE_ENV, str(tmp_path / "blocker"))
    monkeypatch.setattr(tempfile, "tempdir", str(tmp_path))
    _kernel_cache.folder_in_use.cache_clear()
    try:
        with pytest.warns(HavSimWarning, match="not a folder of mode 0700 owned by this user"):
            folder = _kernel_cache.folder_in_use()
        assert folder.parent == tmp_path and folder != shared and folder.name.startswith("hav-sim-kernels-")
        assert stat.S_IMODE(folder.stat().st_mode) == 0o700
    finally:
        _kernel_cache.folder_in_use.cache_clear()


def test_a_tool_run_that_diverges_names_what_grew(tmp_path):
    scn = scenario.load(HAMMER).with_overrides(duration_s=0.3, settle_s=0.1, timestep_s=1e-4)
    grew = r"simulation diverged at t = 0\.1\d* s: the acceleration of joint \w+ "
    with pytest.raises(HavSimError, match=grew) as err:
        pipeline.run_scenario(scn, tmp_path / "d.mcap")
    assert f"self-test on MuJoCo {mujoco.__version__}" in str(err.value)
