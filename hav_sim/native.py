"""Native-speed MuJoCo callbacks: numba ``cfunc`` copies of :mod:`hav_sim._tool_kernel`.

MuJoCo's Python bindings install a ctypes function pointer as a physics callback
directly, without the GIL, so a compiled callback runs at C speed inside
``mujoco.rollout``. The callback receives raw ``mjModel*`` / ``mjData*`` pointers; the
byte offsets of the ``mjData`` fields it reads differ between MuJoCo builds, so they are
measured here, once per process, on a probe model (each field is the pointer whose value
is the address of the array the bindings expose), written into a copy of the kernel
template and compiled with numba's on-disk cache. A new MuJoCo build gets its own copy,
named by a hash of the offsets and the template, so a cache can never hold code compiled
for other offsets.
"""

from __future__ import annotations

import contextlib
import ctypes
import fcntl
import hashlib
import importlib.util
import os
import re
import sys
import tempfile
from functools import lru_cache
from pathlib import Path

import mujoco
import numpy as np

from hav_sim.errors import HavSimError

_TEMPLATE = Path(__file__).with_name("_tool_kernel.py")
_FIELDS = ("act", "userdata", "ten_length", "ten_velocity", "qfrc_passive")
_PROBE = """<mujoco><size nuserdata="3"/><worldbody><body><joint name="j" type="slide"/>
<inertial pos="0 0 0" mass="1" diaginertia="1 1 1"/></body></worldbody>
<tendon><fixed name="t"><joint joint="j" coef="1"/></fixed></tendon>
<actuator><general joint="j" dyntype="integrator"/></actuator></mujoco>"""


def _data_pointer(model: mujoco.MjModel, data: mujoco.MjData) -> int:
    """The raw ``mjData*`` that MuJoCo hands a callback for ``data``."""
    seen = []
    probe = ctypes.CFUNCTYPE(None, ctypes.c_void_p, ctypes.c_void_p)(lambda m, d: seen.append(d))
    mujoco.set_mjcb_passive(probe)
    try:
        mujoco.mj_forward(model, data)
    finally:
        mujoco.set_mjcb_passive(None)
    return int(seen[0])


@lru_cache(maxsize=1)
def offsets() -> dict[str, int]:
    """Byte offsets in ``mjData`` of ``time`` and of the array pointers the kernel reads.

    The struct is scanned a small chunk at a time and the scan stops at the last field
    found: every field lies inside the struct, so no read goes more than one chunk past
    a field, never beyond the struct's end into memory that may not be mapped.
    """
    model = mujoco.MjModel.from_xml_string(_PROBE)
    data = mujoco.MjData(model)
    base = _data_pointer(model, data)
    data.time = 7.3197e5 + np.pi
    targets = {f"OFF_{name.upper()}": getattr(data, name).ctypes.data for name in _FIELDS}
    time_bits = int(np.array(data.time).view(np.uint64))
    hits: dict[str, list[int]] = {name: [] for name in targets}
    time_at = None
    chunk = 32  # words
    for start in range(0, (1 << 20) // 8, chunk):
        words = np.ctypeslib.as_array((ctypes.c_uint64 * chunk).from_address(base + 8 * start))
        for name, address in targets.items():
            hits[name] += [8 * (start + int(i)) for i in np.flatnonzero(words == address)]
        if time_at is None and np.any(words == time_bits):
            time_at = 8 * (start + int(np.flatnonzero(words == time_bits)[0]))
        # A zero-size array just before shares a field's pointer; ours (non-empty) is the
        # last of them, and the next field differs, so one more chunk settles each.
        if time_at is not None and all(hits.values()) and start * 8 > max(h[-1] for h in hits.values()) + 64:
            break
    else:
        raise HavSimError("internal: cannot locate the mjData fields the tool kernel needs in this MuJoCo build")
    return {"OFF_TIME": int(time_at), **{name: int(h[-1]) for name, h in hits.items()}}


def _cache_dir() -> Path:
    root = os.environ.get("HAV_SIM_CACHE") or os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    folder = Path(root) / "hav-sim" / "kernels"
    try:
        folder.mkdir(parents=True, exist_ok=True)
        return folder
    except OSError:
        folder = Path(tempfile.gettempdir()) / f"hav-sim-kernels-{os.getuid() if hasattr(os, 'getuid') else 0}"
        folder.mkdir(parents=True, exist_ok=True)
        return folder


@lru_cache(maxsize=1)
def kernel():
    """The compiled kernel module (``passive`` and ``act_dyn`` cfuncs) for this MuJoCo build."""
    offs = offsets()
    text = _TEMPLATE.read_text()
    for name, value in offs.items():
        text, n = re.subn(rf"(?m)^{name} = -1$", f"{name} = {value}", text)
        if n != 1:
            raise HavSimError(f"internal: kernel template lacks {name}")
    key = hashlib.sha256(f"{mujoco.__version__}\n{text}".encode()).hexdigest()[:16]
    folder = _cache_dir()
    path = folder / f"hav_sim_kernel_{key}.py"
    # Processes that start together (a sweep's workers, a parallel test run) would compile
    # and write numba's cache files at once, and one could load another's half-written
    # file: one at a time, under an exclusive lock.
    with open(folder / f"hav_sim_kernel_{key}.lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        if not path.exists():
            tmp = path.with_suffix(f".{os.getpid()}.tmp")
            tmp.write_text(text)
            os.replace(tmp, path)
        spec = importlib.util.spec_from_file_location(f"hav_sim_kernel_{key}", path)
        module = importlib.util.module_from_spec(spec)
        sys.modules[spec.name] = module
        spec.loader.exec_module(module)
    return module


@contextlib.contextmanager
def installed():
    """Install the tool kernel as MuJoCo's passive-force and actuator-dynamics callbacks."""
    k = kernel()
    mujoco.set_mjcb_passive(k.passive.ctypes)
    mujoco.set_mjcb_act_dyn(k.act_dyn.ctypes)
    try:
        yield k
    finally:
        mujoco.set_mjcb_passive(None)
        mujoco.set_mjcb_act_dyn(None)
