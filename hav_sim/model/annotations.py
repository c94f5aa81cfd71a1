"""The ``hav:`` annotations that make an MJCF file a hav-sim model.

MJCF has no notion of a driving point, a transmissibility output or an anatomical
substructure, so a model declares them in its ``<custom>`` section (docs/explanation/models.md, "Adding
your own model"):

``<numeric name="hav:axis:z" data="1 0 0"/>``
    World direction of the z_h (``hav:axis:y``: y_h, ``hav:axis:x``: x_h) measurement axis.
``<text name="hav:drive" data="z"/>``
    The axis along which the handle moves and the driving-point impedance is measured:
    ``x``, ``y`` or ``z`` (default ``z``, the single-axis shaker's). The model must
    declare that axis's direction, and its handle joint is ``grip_<axis>``.
``<text name="hav:contact:NAME" data="SITE TENDON ..."/>``
    A driving point: the site on the contact-tissue body that rides on ``grip``, then
    the tendons that load the handle through it (for the finger- and palm-side DPMI).
``<text name="hav:output:NAME" data="SITE z|y"/>``
    A motion output (transmissibility): a site and a measurement axis.
``<text name="hav:force:NAME" data="TENDON"/>``
    A force output: the tension of a link tendon (e.g. the handle's support sensors).
``<text name="hav:substructure:NAME" data="TENDON ..."/>``
    The dampers whose dissipated power is that substructure's VPA (Eq. 5.1).
``<text name="hav:param:SYMBOL" data="body NAME mass; tendon NAME stiffness|damping"/>``
    Also ``numeric NAME INDEX QUANTITY``: one value of a custom numeric (the tool
    elements of :mod:`hav_sim.engine.tool`), with the quantity its unit must have.
    Where a parameter-file symbol goes in the model.
``<text name="hav:negative" data="TENDON ..."/>``
    Tendons whose stiffness or damping may be negative (a deliberately unstable
    model); every other tendon's must be >= 0.
``<text name="hav:moving_frame" data="JOINT ..."/>``
    Slide joints that the time-domain simulation steps relative to the drive (the
    shaker's moving frame) rather than in absolute coordinates: bodies tied to the
    drive by very stiff links, such as the handle on its force sensors.

A hand-arm model also has a body ``grip`` with one slide joint, ``grip_<drive axis>``
(``grip_z`` for every z_h model): the handle.
A handle driven along all three basicentric axes (a tri-axial assembly,
:func:`hav_sim.model.assembly.triaxial_driven`) has the slides ``grip_x``, ``grip_y`` and ``grip_z`` on that body.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass, field

import mujoco
import numpy as np

from hav_sim.errors import HavSimError


def _mujoco_warning(message: str) -> None:
    # MuJoCo's default handler prints to stdout and appends to MUJOCO_LOG.TXT in the
    # working folder; a library must do neither. Python's warnings carry it instead,
    # and the CLI prints those as one line. A bad acceleration is not passed on: the
    # simulation stops on it with its own error, naming the joint and the time.
    if str(message).startswith("Nan, Inf or huge value in QACC"):
        return
    warnings.warn(f"MuJoCo: {' '.join(str(message).split())}", RuntimeWarning, stacklevel=2)


mujoco.set_mju_user_warning(_mujoco_warning)

GRIP_BODY = "grip"
AXES = ("x", "y", "z")
DEFAULT_DRIVE = "z"
#: The handle joint of a model that drives z_h (every model without ``hav:drive``).
GRIP_JOINT = "grip_z"
#: The handle slide along each basicentric axis (a tri-axial handle has all three).
GRIP_JOINTS = {"x": "grip_x", "y": "grip_y", "z": GRIP_JOINT}
#: Tool annotations, read by :mod:`hav_sim.engine.coupled` (the impact contact and striker joint,
#: the workpiece contact).
TOOL_TEXTS = ("hav:blow", "hav:workpiece")  # and hav:vent:TENDON (hav_sim.engine.tool)


@dataclass(frozen=True)
class Target:
    """One model element a parameter sets: ``kind`` is 'body', 'tendon' or 'numeric'.

    For a numeric, ``attribute`` is the value's index and ``quantity`` its kind of unit.
    """

    kind: str
    name: str
    attribute: str
    quantity: str = ""


@dataclass
class Annotations:
    """The parsed ``hav:`` entries of one model (see module docstring)."""

    axes: dict[str, np.ndarray] = field(default_factory=dict)
    contacts: dict[str, tuple[str, tuple[str, ...]]] = field(default_factory=dict)
    outputs: dict[str, tuple[str, str]] = field(default_factory=dict)
    forces: dict[str, str] = field(default_factory=dict)
    substructures: dict[str, tuple[str, ...]] = field(default_factory=dict)
    params: dict[str, tuple[Target, ...]] = field(default_factory=dict)
    moving_frame: tuple[str, ...] = ()
    negative_allowed: tuple[str, ...] = ()
    drive: str = DEFAULT_DRIVE

    @property
    def grip_joint(self) -> str:
        """The handle's slide joint: ``grip_<drive axis>``."""
        return GRIP_JOINTS[self.drive]


def _words(name: str, data: str, low: int, high: int | None = None) -> list[str]:
    words = data.split()
    if len(words) < low or (high is not None and len(words) > high):
        raise HavSimError(f"model custom text {name!r}: malformed data {data!r}")
    return words


def _drive(data: str) -> str:
    words = data.split()
    if len(words) != 1 or words[0] not in AXES:
        raise HavSimError(f"model custom text 'hav:drive': got {data!r} (allowed: one of {', '.join(AXES)})")
    return words[0]


def parse(spec: mujoco.MjSpec) -> Annotations:
    """Read the ``hav:`` annotations of a model specification.

    Parameters
    ----------
    spec : mujoco.MjSpec
        The model specification.

    Returns
    -------
    Annotations
        Its drive, axes, contacts, forces, substructures, outputs and parameter map.

    Raises
    ------
    HavSimError
        If an annotation is malformed.
    """
    ann = Annotations()
    for num in spec.numerics:
        if num.name.startswith("hav:axis:"):
            axis = num.name.split(":", 2)[2]
            vec = np.asarray(list(num.data), dtype=float)
            if vec.shape != (3,) or not np.isclose(np.linalg.norm(vec), 1.0):
                raise HavSimError(f"model numeric {num.name!r}: must be a unit 3-vector")
            ann.axes[axis] = vec
    for text in spec.texts:
        if not text.name.startswith("hav:"):
            continue
        if text.name == "hav:moving_frame":
            ann.moving_frame += tuple(text.data.split())
            continue
        if text.name == "hav:negative":
            ann.negative_allowed += tuple(text.data.split())
            continue
        if text.name == "hav:drive":
            ann.drive = _drive(text.data)
            continue
        if text.name in TOOL_TEXTS or text.name.startswith("hav:vent:"):
            continue
        parts = text.name.split(":", 2)
        if len(parts) != 3:
            raise HavSimError(f"model custom text {text.name!r}: expected 'hav:KIND:NAME'")
        _, kind, key = parts
        data = text.data
        if kind == "contact":
            words = _words(text.name, data, 2)
            ann.contacts[key] = (words[0], tuple(words[1:]))
        elif kind == "output":
            site, axis = _words(text.name, data, 2, 2)
            if axis not in AXES:
                raise HavSimError(f"model custom text {text.name!r}: axis must be one of {AXES}")
            ann.outputs[key] = (site, axis)
        elif kind == "force":
            ann.forces[key] = _words(text.name, data, 1, 1)[0]
        elif kind == "substructure":
            ann.substructures[key] = tuple(_words(text.name, data, 1))
        elif kind == "param":
            targets = []
            for clause in data.split(";"):
                words = _words(text.name, clause, 3, 4)
                if words[0] == "numeric" and len(words) == 4 and words[2].isdigit():
                    targets.append(Target(words[0], words[1], words[2], words[3]))
                    continue
                if (
                    len(words) != 3
                    or words[0] not in ("body", "tendon")
                    or words[2] not in ("mass", "stiffness", "damping")
                ):
                    raise HavSimError(
                        f"model custom text {text.name!r}: each clause must be 'body NAME mass', "
                        "'tendon NAME stiffness|damping' or 'numeric NAME INDEX QUANTITY'"
                    )
                targets.append(Target(*words))
            ann.params[key] = tuple(targets)
        else:
            raise HavSimError(
                f"model custom text {text.name!r}: unknown kind {kind!r}; "
                "allowed: contact, output, force, substructure, param, and hav:drive, hav:moving_frame, hav:negative"
            )
    return ann


# ---- the same annotations read back from a compiled model (tool elements and tool texts)


def model_text(model: mujoco.MjModel, name: str) -> str | None:
    """The data of custom text ``name`` of a compiled model, or None.

    Parameters
    ----------
    model : mujoco.MjModel
        A compiled model.
    name : str
        The custom text's full name (``"hav:drive"``).

    Returns
    -------
    str or None
        Its data.
    """
    tid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_TEXT, name)
    if tid < 0:
        return None
    adr, size = model.text_adr[tid], model.text_size[tid]
    return bytes(model.text_data[adr : adr + size]).split(b"\0")[0].decode()


def model_numeric(model: mujoco.MjModel, name: str) -> tuple[float, ...] | None:
    """The values of custom numeric ``name`` of a compiled model, or None.

    Parameters
    ----------
    model : mujoco.MjModel
        A compiled model.
    name : str
        The custom numeric's full name.

    Returns
    -------
    tuple of float or None
        Its values.
    """
    nid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_NUMERIC, name)
    if nid < 0:
        return None
    adr, size = model.numeric_adr[nid], model.numeric_size[nid]
    return tuple(float(v) for v in model.numeric_data[adr : adr + size])


def model_numerics(model: mujoco.MjModel, kind: str) -> dict[str, tuple[float, ...]]:
    """Every ``hav:KIND:NAME`` numeric of a compiled model: NAME -> values, in model order.

    Parameters
    ----------
    model : mujoco.MjModel
        A compiled model.
    kind : str
        The KIND of ``hav:KIND:NAME`` (``"restitution"``).

    Returns
    -------
    dict
        NAME -> values.
    """
    prefix = f"hav:{kind}:"
    names = (mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_NUMERIC, i) for i in range(model.nnumeric))
    return {n[len(prefix) :]: model_numeric(model, n) for n in names if n.startswith(prefix)}


def model_texts(model: mujoco.MjModel, kind: str) -> dict[str, str]:
    """Every ``hav:KIND:NAME`` text of a compiled model: NAME -> data, in model order.

    Parameters
    ----------
    model : mujoco.MjModel
        A compiled model.
    kind : str
        The KIND of ``hav:KIND:NAME``.

    Returns
    -------
    dict
        NAME -> data.
    """
    prefix = f"hav:{kind}:"
    names = (mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_TEXT, i) for i in range(model.ntext))
    return {n[len(prefix) :]: model_text(model, n) for n in names if n.startswith(prefix)}
