"""Native-speed MuJoCo callbacks: numba ``cfunc`` copies of :mod:`hav_sim.engine._tool_kernel`.

MuJoCo's Python bindings install a ctypes function pointer as a physics callback
directly, without the GIL, so a compiled callback runs at C speed inside
``mujoco.rollout``. The callback receives raw ``mjModel*`` / ``mjData*`` pointers, so it
must know where the fields it reads lie in this MuJoCo build's structs. They are taken
from the C headers the wheel ships (:mod:`hav_sim.engine._mjlayout`), checked against the
addresses the bindings expose (:func:`check_layout`), written into a copy of the kernel
template and compiled with numba's on-disk cache (:mod:`hav_sim.engine._kernel_cache`). Before the
first tool run of a process, :func:`self_test` steps a probe model through
``mujoco.rollout``, as a run does, and compares the kernel's forces and activation rates
with the same elements computed in NumPy: a MuJoCo whose rollout or layout differs from
what the kernel reads stops there, with one line naming the version, instead of
diverging later.
"""

from __future__ import annotations

import contextlib
import ctypes
from functools import lru_cache
from pathlib import Path

import mujoco
import numpy as np
from mujoco import rollout

from hav_sim.engine import _kernel_cache, _mjlayout, coupled, tool
from hav_sim.errors import HavSimError

_TEMPLATE = Path(__file__).with_name("_tool_kernel.py")
#: The fields the kernel reads, and the C type it reads each as.
DATA_FIELDS = {
    "time": "double",
    "act": "double *",
    "userdata": "double *",
    "ten_length": "double *",
    "ten_velocity": "double *",
    "qfrc_passive": "double *",
}
MODEL_FIELDS = {
    "nnumeric": "int64_t",
    "numeric_adr": "int *",
    "numeric_size": "int *",
    "numeric_data": "double *",
    "nuserdata": "int64_t",
    "na": "int64_t",
}


def _name(struct: str, field: str) -> str:
    """The template name of a struct field."""
    return f"{'OFF' if struct == 'mjData' else 'M'}_{field.upper()}"


@lru_cache(maxsize=1)
def layout() -> dict[str, int]:
    """The kernel's offsets (template names ``OFF_*`` in mjData, ``M_*`` in mjModel), from the headers.

    Returns
    -------
    dict of str to int
        Template name -> byte offset of the field in its struct.

    Raises
    ------
    HavSimError
        If a field's C type is not the one the kernel reads it as.
    """
    out = {}
    for struct, fields in (("mjData", DATA_FIELDS), ("mjModel", MODEL_FIELDS)):
        for field, (offset, ctype) in _mjlayout.struct_fields(struct, tuple(fields)).items():
            if ctype != fields[field]:
                raise HavSimError(
                    f"MuJoCo {mujoco.__version__}: {struct}.{field} is {ctype!r} where the tool kernel reads "
                    f"{fields[field]!r}; this hav-sim cannot run tools with it"
                )
            out[_name(struct, field)] = offset
    return out


def _pointers(model: mujoco.MjModel, data: mujoco.MjData) -> tuple[int, int]:
    """The raw ``mjModel*`` and ``mjData*`` that MuJoCo hands a callback."""
    seen = []
    probe = ctypes.CFUNCTYPE(None, ctypes.c_void_p, ctypes.c_void_p)(lambda m, d: seen.append((m, d)))
    mujoco.set_mjcb_passive(probe)
    try:
        mujoco.mj_forward(model, data)
    finally:
        mujoco.set_mjcb_passive(None)
    return int(seen[0][0]), int(seen[0][1])


def _read(address: int, ctype: str):
    """The word at ``address`` read as ``ctype`` (a pointer for any other type; NULL as 0)."""
    kinds = {"double": ctypes.c_double, "int64_t": ctypes.c_int64}
    return kinds.get(ctype, ctypes.c_void_p).from_address(address).value or 0


def check_layout(offsets: dict[str, int]) -> None:
    """Check each offset against the bindings: the word there is the field's value or array address.

    Every read lies inside the struct (offsets beyond its size are refused first), so a
    wrong offset is an error here, before the compiled kernel dereferences it.

    Parameters
    ----------
    offsets : dict of str to int
        Template name -> byte offset (:func:`layout`).

    Raises
    ------
    HavSimError
        One line naming the MuJoCo version and the first field that does not match.
    """
    model = mujoco.MjModel.from_xml_string(_LAYOUT_PROBE)
    data = mujoco.MjData(model)
    m_ptr, d_ptr = _pointers(model, data)
    data.time = 7.3197e5 + np.pi
    for struct, fields, ptr, obj in (("mjData", DATA_FIELDS, d_ptr, data), ("mjModel", MODEL_FIELDS, m_ptr, model)):
        size = _mjlayout.struct_size(struct)
        for field, ctype in fields.items():
            offset = offsets[_name(struct, field)]
            value = getattr(obj, field)
            want = value.ctypes.data if isinstance(value, np.ndarray) else value
            if not 0 <= offset <= size - 8 or _read(ptr + offset, ctype) != want:
                raise HavSimError(
                    f"MuJoCo {mujoco.__version__}: the tool kernel's offset {offset} for {struct}.{field} does "
                    "not hold that field in this build; hav-sim cannot run tools with it"
                )


# Distinct counts and sizes, so that no field's value can stand in for another's.
_LAYOUT_PROBE = f"""<mujoco><size nuserdata="37"/><worldbody><body><joint name="j" type="slide"/>
<inertial pos="0 0 0" mass="1" diaginertia="1 1 1"/></body></worldbody>
<tendon><fixed name="t"><joint joint="j" coef="1"/></fixed></tendon>
<actuator><general joint="j" dyntype="integrator"/>{'<motor joint="j"/>' * 10}</actuator>
<custom><numeric name="a" data="1 2 3"/><numeric name="b" data="4 5"/><numeric name="c" data="6"/></custom>
</mujoco>"""


def source(offsets: dict[str, int]) -> str:
    """The kernel template with ``offsets`` filled in.

    Parameters
    ----------
    offsets : dict of str to int
        Template name -> byte offset (:func:`layout`).

    Returns
    -------
    str
        The kernel's Python source.

    Raises
    ------
    HavSimError
        If the template lacks one of the names, or holds it more than once.
    """
    text = _TEMPLATE.read_text()
    for name, value in offsets.items():
        marker = f"\n{name} = -1\n"
        if text.count(marker) != 1:
            raise HavSimError(f"internal: kernel template lacks {name}")
        text = text.replace(marker, f"\n{name} = {value}\n")
    return text


@lru_cache(maxsize=1)
def kernel():
    """The compiled kernel module (``passive`` and ``act_dyn`` cfuncs) for this MuJoCo build, self-tested.

    Returns
    -------
    module
        The kernel, compiled (or loaded from its cache) and self-tested.

    Raises
    ------
    HavSimError
        If this MuJoCo's layout or rollout differs from what the kernel reads.
    """
    offsets = layout()
    check_layout(offsets)
    module = _kernel_cache.load(source(offsets), f"{mujoco.__version__}")
    self_test(module)
    return module


_H = 1e-4
_SELF_TEST_PROBE = f"""<mujoco><option gravity="0 0 0" timestep="{_H}" integrator="Euler"/><worldbody>
{
    "".join(
        f'<body><joint name="{j}" type="slide"/><inertial pos="0 0 0" mass="1" diaginertia="1 1 1"/></body>'
        for j in "abcdefg"
    )
}</worldbody><tendon>
<fixed name="crank"><joint joint="a" coef="1"/></fixed><fixed name="seal"><joint joint="b" coef="1"/></fixed>
<fixed name="cushion"><joint joint="c" coef="1"/></fixed><fixed name="vented"><joint joint="d" coef="1"/></fixed>
<fixed name="travel"><joint joint="e" coef="1"/></fixed>
<fixed name="gap" stiffness="1e5" springlength="0 1e9"><joint joint="f" coef="1"/></fixed>
<fixed name="dash" damping="4"><joint joint="g" coef="1"/></fixed></tendon><custom>
<numeric name="hav:crank:crank" data="0.01 0.05 2000 3"/><numeric name="hav:friction:seal" data="7 0.05"/>
<numeric name="hav:gas:cushion" data="1e-3 0.05 1e5 1.4 0.05"/>
<numeric name="hav:gas:vented" data="1e-3 0.05 1e5 1.4 0.05"/>
<text name="hav:vent:vented" data="travel 0.001"/><numeric name="hav:restitution:gap" data="0.5"/>
</custom></mujoco>"""
# Start: time, positions, velocities and the activations the kernel reads its discrete state
# from (the air charge, an idle port that was open, a contact's closing speed at onset).
_T0, _OMEGA = 0.0123, 2.0 * np.pi * 25.0
_QPOS = dict(a=0.001, c=-0.004, d=-0.002, e=0.002, f=-0.001)
_QVEL = dict(a=0.2, b=0.03, c=0.1, f=-0.5, g=0.3)
_ACT = {"charge:cushion": 0.052, "charge:vented": 0.05, "port:vented": 1.0, "v_in:gap": 2.0}


def _probe():
    spec = mujoco.MjSpec.from_string(_SELF_TEST_PROBE)
    coupled.add_accumulators(spec, spec.copy().compile())
    model = spec.compile()
    acts, first = coupled.accumulators(model)
    return model, tool.elements(model), acts, first


def _expected(els) -> dict[str, float]:
    """One explicit-Euler step of the probe, with the elements' forces from NumPy (tool.*)."""
    el = {e.tendon: e for e in els if e.kind != "vent"}
    r, l, k, c = el["crank"].params
    s, ds = tool.crank_offset(_OMEGA * _T0, r, l)
    f_crank = k * (s - _QPOS["a"]) + c * (ds * _OMEGA - _QVEL["a"])
    f_seal, slip = el["seal"].params
    area, length0, p0, n, _ = el["cushion"].params
    f_gas = float(tool.gas_force(_QPOS["c"], area, length0, p0, n, charge=_ACT["charge:cushion"]))
    _, k_gap, chi, lo = el["gap"].params
    depth, v = lo - _QPOS["f"], _QVEL["f"]
    # the contact's hysteretic part: its whole force less its spring
    f_gap = float(tool.contact_force(depth, v, _ACT["v_in:gap"], k_gap, chi)) - k_gap * depth
    return {
        "qvel:a (time, the crank's configuration)": _QVEL["a"] + _H * f_crank,
        "act:motor_work (the crank's power, act_dyn)": _H * f_crank * ds * _OMEGA,
        "qvel:b (tendon velocity, the friction's configuration)": _QVEL["b"] - _H * f_seal * np.tanh(_QVEL["b"] / slip),
        "qvel:c (tendon length, the air charge activation)": _QVEL["c"] + _H * f_gas,
        "act:loss:vented_vent (the idle port's state, from act)": 0.0,
        "act:charge:vented (the vented air charge)": length0 + _QPOS["d"],
        "qvel:f (the contact's closing speed, from act)": v + _H * (k_gap * depth + f_gap),
        "act:loss:gap (the contact's loss rate)": -_H * f_gap * v,
        "act:loss:dash (a tendon damper's loss rate)": _H * 4.0 * _QVEL["g"] ** 2,
    }


def self_test(module, edit=None) -> None:
    """Step the probe model once through ``mujoco.rollout`` with ``module`` installed and check it.

    Parameters
    ----------
    module : module
        A compiled kernel (:func:`kernel` returns the self-tested one).
    edit : callable, optional
        Applied to the program before it is written into the probe model (a test plants a
        wrong configuration value with it).

    Raises
    ------
    HavSimError
        One line naming the MuJoCo version and the first quantity that differs.
    """
    model, els, acts, first = _probe()
    program = tool.program(model, els, _OMEGA, acts, first)
    tool.write_program(model, edit(program.copy()) if edit else program)
    data = mujoco.MjData(model)
    data.time = _T0
    joint = {mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_JOINT, j): j for j in range(model.njnt)}
    for name, value in _QPOS.items():
        data.qpos[model.jnt_qposadr[joint[name]]] = value
    for name, value in _QVEL.items():
        data.qvel[model.jnt_dofadr[joint[name]]] = value
    for name, value in _ACT.items():
        data.act[acts[name]] = value
    spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
    start = np.empty(mujoco.mj_stateSize(model, spec))
    mujoco.mj_getState(model, data, start, spec)
    with _installed_module(module):
        states, _ = rollout.rollout(model, data, start[None], nstep=1)
    got = _split(model, states[0, 0], acts)
    for what, want in _expected(els).items():
        value = got[what.split(" (")[0]]
        if not abs(value - want) <= 1e-9 * abs(want) + 1e-12:
            raise HavSimError(
                f"tool kernel self-test failed on MuJoCo {mujoco.__version__}: {what} is {value:.9g} where the "
                f"elements give {want:.9g}; hav-sim cannot run tools with this build"
            )


def _split(model: mujoco.MjModel, state: np.ndarray, acts: dict[str, int]) -> dict[str, float]:
    qvel = state[1 + model.nq : 1 + model.nq + model.nv]
    act = state[1 + model.nq + model.nv :]
    out = {f"act:{name}": float(act[i]) for name, i in acts.items()}
    for j in range(model.njnt):
        out[f"qvel:{mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_JOINT, j)}"] = float(qvel[model.jnt_dofadr[j]])
    return out


@contextlib.contextmanager
def _installed_module(module):
    mujoco.set_mjcb_passive(module.passive.ctypes)
    mujoco.set_mjcb_act_dyn(module.act_dyn.ctypes)
    try:
        yield module
    finally:
        mujoco.set_mjcb_passive(None)
        mujoco.set_mjcb_act_dyn(None)


@contextlib.contextmanager
def installed():
    """Install the tool kernel as MuJoCo's passive-force and actuator-dynamics callbacks.

    Yields
    ------
    module
        The kernel, installed until the ``with`` block ends (then both callbacks are cleared).

    Raises
    ------
    HavSimError
        If this MuJoCo's layout or rollout differs from what the kernel reads.
    """
    with _installed_module(kernel()) as module:
        yield module
