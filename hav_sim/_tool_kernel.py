"""Compiled MuJoCo callbacks for the tool elements (template; see :mod:`hav_sim.native`).

This file is not imported as it stands: :mod:`hav_sim.native` copies it with the
``OFF_*`` field offsets of this MuJoCo build's ``mjData`` filled in, and numba compiles
and caches the copy. Each callback reads its whole configuration from the program that
:func:`hav_sim.tool.program` writes into ``mjData.userdata``, so one compiled copy
serves every tool model.

``passive(m, d)`` (``mjcb_passive``) adds the gas, crank, contact and friction forces at every
RK4 stage and writes each element's power into the program's rate slots;
``act_dyn(m, d, id)`` (``mjcb_act_dyn``) returns those powers as the activation rates of
the model's user-dynamics accumulator actuators, so that MuJoCo's RK4 integrates the
motor work and every dissipation with the stage weights of the state itself. Discrete
state (the idle port, the closing speed at each contact onset, the air charge) changes
only at a step's first stage, where it becomes part of the state that the step starts
from.
"""

import math

from numba import cfunc, njit, types
from numba.extending import intrinsic

from hav_sim.tool import KERNEL_CONTACT as CONTACT
from hav_sim.tool import KERNEL_CRANK as CRANK
from hav_sim.tool import KERNEL_FRICTION as FRICTION
from hav_sim.tool import KERNEL_GAS as GAS
from hav_sim.tool import KERNEL_HEADER
from hav_sim.tool import KERNEL_MAGIC as MAGIC
from hav_sim.tool import KERNEL_COLLAPSED, KERNEL_STAGE

OFF_TIME = -1
OFF_ACT = -1
OFF_USERDATA = -1
OFF_TEN_LENGTH = -1
OFF_TEN_VELOCITY = -1
OFF_QFRC_PASSIVE = -1

# Program header (indices into userdata); hav_sim.tool.program writes the same layout.
H_MAGIC, H_STAGE, H_OMEGA, H_COLLAPSED, H_NREC, H_RATES, H_ACT0, H_MINVOL, H_MINV = range(KERNEL_HEADER)
assert (H_STAGE, H_COLLAPSED) == (KERNEL_STAGE, KERNEL_COLLAPSED)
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


@njit(cache=True)
def _apply(ud, j, qfrc, f):
    """Add force ``f`` along a fixed tendon whose terms (count, then dof/coef pairs) start at ud[j]."""
    for t in range(int(ud[j])):
        qfrc[int(ud[j + 1 + 2 * t])] += f * ud[j + 2 + 2 * t]


@njit(cache=True)
def _gas(ud, i, L, act, first, time):
    """Polytropic cushion: [GAS, len, tid, area, L0, p0, n, travel, open_above, charge_act,
    vent_loss_act, vent_open, nterms, terms...]."""
    area, length0, p0, n = ud[i + 3], ud[i + 4], ud[i + 5], ud[i + 6]
    travel, charge = int(ud[i + 7]), int(ud[i + 9])
    length = length0 + L[int(ud[i + 2])]
    if travel >= 0:
        # The port is decided once a step and held for it: a switch inside a step
        # would break RK4's smoothness assumption.
        if first:
            is_open = L[travel] > ud[i + 8]
            if is_open and ud[i + 11] == 0.0:
                ratio = act[charge] / length
                act[int(ud[i + 10])] += (
                    area * p0 * (act[charge] * (ratio ** (n - 1.0) - 1.0) / (n - 1.0) + length - act[charge])
                )
            ud[i + 11] = 1.0 if is_open else 0.0
        if ud[i + 11] != 0.0:
            if first:
                act[charge] = length
            return 0.0
    if length < ud[H_MINVOL] * length0:
        if ud[H_COLLAPSED] < 0.0:
            ud[H_COLLAPSED] = time
        length = ud[H_MINVOL] * length0
    return area * p0 * ((act[charge] / length) ** n - 1.0)


@njit(cache=True)
def _crank(ud, i, L, Ld, rates, time):
    """Slider-crank drive: [CRANK, len, tid, r, l, k, c, work_slot, loss_slot, nterms, terms...]."""
    omega = ud[H_OMEGA]
    r, l, k, c = ud[i + 3], ud[i + 4], ud[i + 5], ud[i + 6]
    tid = int(ud[i + 2])
    sin, cos = math.sin(omega * time), math.cos(omega * time)
    root = math.sqrt(l * l - r * r * sin * sin)
    s = r * (1.0 - cos) + root - l
    ds = r * sin * (1.0 - r * cos / root) * omega
    rate = ds - Ld[tid]
    f = k * (s - L[tid]) + c * rate
    ud[rates + int(ud[i + 7])] = f * ds
    ud[rates + int(ud[i + 8])] = c * rate * rate
    return f


@njit(cache=True)
def _contact(ud, i, L, Ld, act, rates, first):
    """Restitution contact: [CONTACT, len, tid, k, chi, lo, v_in, v_in_act, loss_slot, nterms, terms...].

    v_in = 0 marks an open contact (a closing speed is at least MIN_CLOSING_SPEED).
    """
    tid = int(ud[i + 2])
    k, chi, lo = ud[i + 3], ud[i + 4], ud[i + 5]
    depth = lo - L[tid]
    loss = rates + int(ud[i + 8])
    if depth <= 0.0:
        if first:
            ud[i + 6] = 0.0
            act[int(ud[i + 7])] = 0.0
        ud[loss] = 0.0
        return 0.0
    v = Ld[tid]
    if ud[i + 6] == 0.0:
        ud[i + 6] = max(-v, ud[H_MINV])
    # Spring k d (MuJoCo's dead-band tendon) plus this: the total never pulls.
    f = -k * depth * chi * v / ud[i + 6]
    if f < -k * depth:
        f = -k * depth
    ud[loss] = -f * v
    if first:
        act[int(ud[i + 7])] = ud[i + 6]
    return f


@njit(cache=True)
def _friction(ud, i, Ld, rates):
    """Regularized dry friction: [FRICTION, len, tid, force, slip, loss_slot, nterms, terms...]."""
    v = Ld[int(ud[i + 2])]
    f = -ud[i + 3] * math.tanh(v / ud[i + 4])
    ud[rates + int(ud[i + 5])] = -f * v
    return f


@cfunc(types.void(types.intp, types.intp), cache=True, nopython=True)
def passive(m, d):
    if _word(d + OFF_USERDATA) == 0:
        return
    ud = _f64(_word(d + OFF_USERDATA))
    if ud[H_MAGIC] != MAGIC:
        return
    L = _f64(_word(d + OFF_TEN_LENGTH))
    Ld = _f64(_word(d + OFF_TEN_VELOCITY))
    qfrc = _f64(_word(d + OFF_QFRC_PASSIVE))
    act = _f64(_word(d + OFF_ACT))
    time = _f64(d + OFF_TIME)[0]
    first = ud[H_STAGE] == 0.0
    ud[H_STAGE] = (ud[H_STAGE] + 1.0) % 4.0
    rates = int(ud[H_RATES])
    i = H_PROG
    for _ in range(int(ud[H_NREC])):
        kind = int(ud[i])
        if kind == GAS:
            f = _gas(ud, i, L, act, first, time)
            _apply(ud, i + 12, qfrc, f)
        elif kind == CRANK:
            f = _crank(ud, i, L, Ld, rates, time)
            _apply(ud, i + 9, qfrc, f)
        elif kind == CONTACT:
            f = _contact(ud, i, L, Ld, act, rates, first)
            _apply(ud, i + 9, qfrc, f)
        elif kind == FRICTION:
            f = _friction(ud, i, Ld, rates)
            _apply(ud, i + 6, qfrc, f)
        else:
            c = ud[i + 3]
            v = Ld[int(ud[i + 2])]
            ud[rates + int(ud[i + 4])] = c * v * v
        i += int(ud[i + 1])


@cfunc(types.float64(types.intp, types.intp, types.int32), cache=True, nopython=True)
def act_dyn(m, d, actuator):
    if _word(d + OFF_USERDATA) == 0:
        return 0.0
    ud = _f64(_word(d + OFF_USERDATA))
    if ud[H_MAGIC] != MAGIC:
        return 0.0
    return ud[int(ud[H_RATES]) + actuator - int(ud[H_ACT0])]
