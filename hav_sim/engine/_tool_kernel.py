"""Compiled MuJoCo callbacks for the tool elements (template; see :mod:`hav_sim.engine.native`).

This file is not imported as it stands: :mod:`hav_sim.engine.native` copies it with the byte
offsets of the ``mjData`` (``OFF_*``) and ``mjModel`` (``M_*``) fields it reads filled in,
as this MuJoCo build's C headers lay them out, and numba compiles and caches the copy.

Where each thing lives, and why:

- **The configuration** (the program that :func:`hav_sim.engine.tool.program` writes: header,
  one record per element) is the model's custom numeric :data:`hav_sim.engine.tool.KERNEL_NUMERIC`,
  found by its first value (:data:`hav_sim.engine.tool.KERNEL_MAGIC`). No engine call changes a
  compiled model, whereas ``mujoco.rollout`` may reset ``mjData.userdata`` (4.2 zeroes it
  at every call). One compiled copy serves every tool model.
- **Scratch** (the RK4 stage counter, each element's power, the discrete state as this
  step sees it) is ``mjData.userdata``, laid out as the program is; it starts at zero in
  every rollout, on every MuJoCo version (the stepper zeroes it too).
- **Discrete state that outlives a step** (each idle port's open flag, each contact's
  closing speed at onset, the air charge) is also kept in activations, the state that
  rollout restores and returns: the first callback of a rollout loads it from there.

``passive(m, d)`` (``mjcb_passive``) adds the gas, crank, contact and friction forces at every
RK4 stage and writes each element's power into the program's rate slots;
``act_dyn(m, d, id)`` (``mjcb_act_dyn``) returns those powers as the activation rates of
the model's user-dynamics accumulator actuators, so that MuJoCo's RK4 integrates the
motor work and every dissipation with the stage weights of the state itself. Discrete
state changes only at a step's first stage, where it becomes part of the state that the
step starts from.
"""

import math

from numba import cfunc, njit, types
from numba.extending import intrinsic

from hav_sim.engine.tool import KERNEL_CONTACT as CONTACT
from hav_sim.engine.tool import KERNEL_CRANK as CRANK
from hav_sim.engine.tool import KERNEL_DAMPER as DAMPER
from hav_sim.engine.tool import KERNEL_FRICTION as FRICTION
from hav_sim.engine.tool import KERNEL_GAS as GAS
from hav_sim.engine.tool import KERNEL_HEADER
from hav_sim.engine.tool import KERNEL_MAGIC as MAGIC
from hav_sim.engine.tool import KERNEL_COLLAPSED_COUNT, KERNEL_COLLAPSED_TIME, KERNEL_LOADED, KERNEL_STAGE

OFF_TIME = -1
OFF_ACT = -1
OFF_USERDATA = -1
OFF_TEN_LENGTH = -1
OFF_TEN_VELOCITY = -1
OFF_QFRC_PASSIVE = -1
M_NNUMERIC = -1
M_NUMERIC_ADR = -1
M_NUMERIC_SIZE = -1
M_NUMERIC_DATA = -1
M_NUSERDATA = -1
M_NA = -1

# Program header; hav_sim.engine.tool.program writes the same layout. The last four are scratch.
(H_MAGIC, H_LEN, H_OMEGA, H_NREC, H_RATES, H_ACT0, H_MINVOL, H_MINV,
 H_STAGE, H_LOADED, H_NCOLLAPSED, H_TCOLLAPSED) = range(KERNEL_HEADER)  # fmt: skip
assert (H_STAGE, H_LOADED, H_NCOLLAPSED, H_TCOLLAPSED) == (
    KERNEL_STAGE,
    KERNEL_LOADED,
    KERNEL_COLLAPSED_COUNT,
    KERNEL_COLLAPSED_TIME,
)
H_PROG = KERNEL_HEADER


@intrinsic
def _f64(typingctx, addr):
    sig = types.CPointer(types.float64)(types.intp)

    def codegen(context, builder, signature, args):
        return builder.inttoptr(args[0], context.get_value_type(types.CPointer(types.float64)))

    return sig, codegen


@intrinsic
def _word(typingctx, addr):
    sig = types.intp(types.intp)

    def codegen(context, builder, signature, args):
        ptr = builder.inttoptr(args[0], context.get_value_type(types.CPointer(types.intp)))
        return builder.load(ptr)

    return sig, codegen


@intrinsic
def _i32(typingctx, addr):
    sig = types.CPointer(types.int32)(types.intp)

    def codegen(context, builder, signature, args):
        return builder.inttoptr(args[0], context.get_value_type(types.CPointer(types.int32)))

    return sig, codegen


@njit(cache=True)
def _program(m):
    """Address of the tool program among the model's custom numerics (0: none)."""
    adr, size = _i32(_word(m + M_NUMERIC_ADR)), _i32(_word(m + M_NUMERIC_SIZE))
    data = _word(m + M_NUMERIC_DATA)
    for k in range(_word(m + M_NNUMERIC)):
        p = data + 8 * adr[k]
        if size[k] >= KERNEL_HEADER and _f64(p)[H_MAGIC] == MAGIC:
            return p
    return 0


@njit(cache=True)
def _scratch(m, d, prog):
    """Address of the kernel's scratch (``mjData.userdata``; 0 if it is missing or short)."""
    if _word(m + M_NUSERDATA) < prog[H_LEN] or not H_PROG <= prog[H_RATES] <= prog[H_LEN]:
        return 0
    return _word(d + OFF_USERDATA)


@njit(cache=True)
def _fits(prog, na):
    """Whether every index the program holds lies in its arrays: records inside the program,
    rate slots below its end, activations below ``na``. The kernel writes through them."""
    i, slots = H_PROG, prog[H_LEN] - prog[H_RATES]
    for _ in range(int(prog[H_NREC])):
        kind, n = int(prog[i]), int(prog[i + 1])
        if n < 3 or i + n > prog[H_RATES]:
            return False
        acts, rate = (i + 9, i + 10, i + 11), (-1, -1)
        if kind == CRANK:
            acts, rate = (-1, -1, -1), (i + 7, i + 8)
        elif kind == CONTACT:
            acts, rate = (i + 7, -1, -1), (i + 8, -1)
        elif kind == FRICTION:
            acts, rate = (-1, -1, -1), (i + 5, -1)
        elif kind == DAMPER:
            acts, rate = (-1, -1, -1), (i + 4, -1)
        for j in acts:
            if j >= 0 and not -1 <= prog[j] < na:
                return False
        for j in rate:
            if j >= 0 and not 0 <= prog[j] < slots:
                return False
        i += n
    return i == prog[H_RATES]


@njit(cache=True)
def _load(prog, ud, act, na):
    """At a rollout's first callback: check the program (1: accepted, 2: refused; the run
    reports it) and load the discrete state from the activations that hold it."""
    if not _fits(prog, na):
        ud[H_LOADED] = 2.0
        return
    i = H_PROG
    for _ in range(int(prog[H_NREC])):
        kind = int(prog[i])
        if kind == GAS and prog[i + 7] >= 0.0:
            ud[i + 12] = act[int(prog[i + 11])]
        elif kind == CONTACT:
            ud[i + 6] = act[int(prog[i + 7])]
        i += int(prog[i + 1])
    ud[H_LOADED] = 1.0


@njit(cache=True)
def _apply(p, j, qfrc, f):
    """Add force ``f`` along a fixed tendon whose terms (count, then dof/coef pairs) start at p[j]."""
    for t in range(int(p[j])):
        qfrc[int(p[j + 1 + 2 * t])] += f * p[j + 2 + 2 * t]


@njit(cache=True)
def _gas(p, ud, i, L, act, first, time):
    """Polytropic cushion: [GAS, len, tid, area, L0, p0, n, travel, open_above, charge_act,
    vent_loss_act, port_act, (open), nterms, terms...]."""
    area, length0, p0, n = p[i + 3], p[i + 4], p[i + 5], p[i + 6]
    travel, charge = int(p[i + 7]), int(p[i + 9])
    length = length0 + L[int(p[i + 2])]
    if travel >= 0:
        # The port is decided once a step and held for it: a switch inside a step
        # would break RK4's smoothness assumption.
        if first:
            is_open = L[travel] > p[i + 8]
            if is_open and ud[i + 12] == 0.0:
                ratio = act[charge] / length
                act[int(p[i + 10])] += (
                    area * p0 * (act[charge] * (ratio ** (n - 1.0) - 1.0) / (n - 1.0) + length - act[charge])
                )
            ud[i + 12] = 1.0 if is_open else 0.0
            act[int(p[i + 11])] = ud[i + 12]
        if ud[i + 12] != 0.0:
            if first:
                act[charge] = length
            return 0.0
    if length < p[H_MINVOL] * length0:
        if ud[H_NCOLLAPSED] == 0.0:
            ud[H_TCOLLAPSED] = time
        ud[H_NCOLLAPSED] += 1.0
        length = p[H_MINVOL] * length0
    return area * p0 * ((act[charge] / length) ** n - 1.0)


@njit(cache=True)
def _crank(p, ud, i, L, Ld, rates, time):
    """Slider-crank drive: [CRANK, len, tid, r, l, k, c, work_slot, loss_slot, nterms, terms...]."""
    omega = p[H_OMEGA]
    r, l, k, c = p[i + 3], p[i + 4], p[i + 5], p[i + 6]
    tid = int(p[i + 2])
    sin, cos = math.sin(omega * time), math.cos(omega * time)
    root = math.sqrt(l * l - r * r * sin * sin)
    s = r * (1.0 - cos) + root - l
    ds = r * sin * (1.0 - r * cos / root) * omega
    rate = ds - Ld[tid]
    f = k * (s - L[tid]) + c * rate
    ud[rates + int(p[i + 7])] = f * ds
    ud[rates + int(p[i + 8])] = c * rate * rate
    return f


@njit(cache=True)
def _contact(p, ud, i, L, Ld, act, rates, first):
    """Restitution contact: [CONTACT, len, tid, k, chi, lo, (v_in), v_in_act, loss_slot, nterms, terms...].

    v_in = 0 marks an open contact (a closing speed is at least MIN_CLOSING_SPEED).
    """
    tid = int(p[i + 2])
    k, chi, lo = p[i + 3], p[i + 4], p[i + 5]
    depth = lo - L[tid]
    loss = rates + int(p[i + 8])
    if depth <= 0.0:
        if first:
            ud[i + 6] = 0.0
            act[int(p[i + 7])] = 0.0
        ud[loss] = 0.0
        return 0.0
    v = Ld[tid]
    if ud[i + 6] == 0.0:
        ud[i + 6] = max(-v, p[H_MINV])
    # Spring k d (MuJoCo's dead-band tendon) plus this: the total never pulls.
    f = -k * depth * chi * v / ud[i + 6]
    if f < -k * depth:
        f = -k * depth
    ud[loss] = -f * v
    if first:
        act[int(p[i + 7])] = ud[i + 6]
    return f


@njit(cache=True)
def _friction(p, ud, i, Ld, rates):
    """Regularized dry friction: [FRICTION, len, tid, force, slip, loss_slot, nterms, terms...]."""
    v = Ld[int(p[i + 2])]
    f = -p[i + 3] * math.tanh(v / p[i + 4])
    ud[rates + int(p[i + 5])] = -f * v
    return f


@njit(cache=True)
def _elements(p, ud, d, first):
    """Each record's force on its tendon's dofs, and its power into the rate slots."""
    L = _f64(_word(d + OFF_TEN_LENGTH))
    Ld = _f64(_word(d + OFF_TEN_VELOCITY))
    qfrc = _f64(_word(d + OFF_QFRC_PASSIVE))
    act = _f64(_word(d + OFF_ACT))
    time = _f64(d + OFF_TIME)[0]
    rates = int(p[H_RATES])
    i = H_PROG
    for _ in range(int(p[H_NREC])):
        kind = int(p[i])
        if kind == GAS:
            _apply(p, i + 13, qfrc, _gas(p, ud, i, L, act, first, time))
        elif kind == CRANK:
            _apply(p, i + 9, qfrc, _crank(p, ud, i, L, Ld, rates, time))
        elif kind == CONTACT:
            _apply(p, i + 9, qfrc, _contact(p, ud, i, L, Ld, act, rates, first))
        elif kind == FRICTION:
            _apply(p, i + 6, qfrc, _friction(p, ud, i, Ld, rates))
        else:
            v = Ld[int(p[i + 2])]
            ud[rates + int(p[i + 4])] = p[i + 3] * v * v
        i += int(p[i + 1])


@cfunc(types.void(types.intp, types.intp), cache=True, nopython=True)
def passive(m, d):
    at = _program(m)
    if at == 0:
        return
    p = _f64(at)
    scratch = _scratch(m, d, p)
    if scratch == 0:
        return
    ud = _f64(scratch)
    if ud[H_LOADED] == 0.0:
        _load(p, ud, _f64(_word(d + OFF_ACT)), _word(m + M_NA))
    if ud[H_LOADED] != 1.0:
        return
    first = ud[H_STAGE] == 0.0
    ud[H_STAGE] = (ud[H_STAGE] + 1.0) % 4.0
    _elements(p, ud, d, first)


@cfunc(types.float64(types.intp, types.intp, types.int32), cache=True, nopython=True)
def act_dyn(m, d, actuator):
    at = _program(m)
    if at == 0:
        return 0.0
    p = _f64(at)
    scratch = _scratch(m, d, p)
    if scratch == 0:
        return 0.0
    ud = _f64(scratch)
    k = int(p[H_RATES]) + actuator - int(p[H_ACT0])
    if ud[H_LOADED] != 1.0 or not p[H_RATES] <= k < p[H_LEN]:
        return 0.0
    return ud[k]
