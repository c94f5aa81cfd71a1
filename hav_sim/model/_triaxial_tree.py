"""The tree of a tri-axial assembly (:func:`hav_sim.model.assembly.triaxial_driven`): the handle
with one slide per basicentric axis, and each axis model's copy renamed, rotated onto its axis
and merged into it.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from dataclasses import replace

import mujoco
import numpy as np

from hav_sim.errors import HavSimError
from hav_sim.model import annotations
from hav_sim.model._mjcf import _find_grip, _renamed, _renamer, _vec

# ---------------------------------------------------------------- tri-axial handle

#: The basicentric axes of a tri-axial handle.
TRIAXIAL_AXES = annotations.AXES
#: Their world directions (hav-sim's frame: z_h = +X along the forearm, y_h = -Z along the
#: handle, x_h = y_h x z_h = -Y), so that (x_h, y_h, z_h) is right-handed.
TRIAXIAL_DIRECTIONS = {"x": (0.0, -1.0, 0.0), "y": (0.0, 0.0, -1.0), "z": (1.0, 0.0, 0.0)}
_AXIS_SECTIONS = ("compiler", "option", "size", "visual", "statistic", "default", "worldbody", "tendon", "custom")


def _handle_body(world: ET.Element, pos: np.ndarray, custom: ET.Element) -> ET.Element:
    """The tri-axial handle: body ``grip`` with one slide per basicentric axis, and the axes' annotations."""
    body = ET.SubElement(world, "body", name=annotations.GRIP_BODY, pos=" ".join(f"{x:.17g}" for x in pos))
    for a in TRIAXIAL_AXES:
        direction = " ".join(f"{x:g}" for x in TRIAXIAL_DIRECTIONS[a])
        ET.SubElement(body, "joint", name=annotations.GRIP_JOINTS[a], type="slide", axis=direction)
        ET.SubElement(custom, "numeric", name=f"hav:axis:{a}", data=direction)
    ET.SubElement(
        body, "geom", name="handle_visual", type="cylinder", size="0.02 0.06", contype="0", conaffinity="0",
        group="1", rgba="0.5 0.5 0.55 1",
    )  # fmt: skip
    return body


def axis_map(drive: str, a: str) -> dict[str, str]:
    """Where a model's own axes go when a model that drives ``drive`` is set on axis ``a``.

    Its drive axis goes onto a and the other two follow in cyclic order (x -> y -> z -> x),
    so that the placement is a rotation.

    Parameters
    ----------
    drive : {"x", "y", "z"}
        The model's own drive axis.
    a : {"x", "y", "z"}
        The handle axis it is set on.

    Returns
    -------
    dict
        The model's axis -> the handle's axis.

    Examples
    --------
    >>> axis_map("z", "x")
    {'x': 'y', 'y': 'z', 'z': 'x'}
    >>> axis_map("x", "x")
    {'x': 'x', 'y': 'y', 'z': 'z'}
    """
    shift = TRIAXIAL_AXES.index(a) - TRIAXIAL_AXES.index(drive)
    return {k: TRIAXIAL_AXES[(i + shift) % 3] for i, k in enumerate(TRIAXIAL_AXES)}


def _rotation(a: str, ann: annotations.Annotations, where: str) -> np.ndarray:
    """R taking an axis model's own (x_h, y_h, z_h) onto the handle's axes for axis a."""
    z = ann.axes.get("z", np.array(TRIAXIAL_DIRECTIONS["z"]))
    y = ann.axes.get("y", np.array(TRIAXIAL_DIRECTIONS["y"]))
    if abs(float(y @ z)) > 1e-9 or ann.drive not in ann.axes:
        raise HavSimError(
            f"model {where}: needs hav:axis:{ann.drive} (its drive axis) and perpendicular hav:axis:y and z "
            "to be set on a tri-axial axis"
        )
    source = np.column_stack([np.cross(y, z), y, z])
    turn = axis_map(ann.drive, a)
    target = np.column_stack([TRIAXIAL_DIRECTIONS[turn[k]] for k in TRIAXIAL_AXES])
    return target @ source.T


def _place_axis(a, hand, where, ann, handle, world, default, tendon, custom) -> None:
    """Copy an axis model into the tri-axial tree: renamed, rotated onto axis a, its grip merged into the handle."""
    extra = sorted({el.tag for el in hand} - set(_AXIS_SECTIONS))
    if extra:
        raise HavSimError(f"model {where}: <{extra[0]}> is not supported in a tri-axial axis model")
    g_grip, g_parent, g_pos = _find_grip(hand, where, ann.grip_joint)
    if g_parent is not hand.find("worldbody"):
        raise HavSimError(f"model {where}: the grip placeholder must be a child of <worldbody>")
    R = _rotation(a, ann, where)
    quat = np.zeros(4)
    mujoco.mju_mat2Quat(quat, R.ravel())
    q = " ".join(f"{x:.17g}" for x in quat)
    rename = _renamer(hand, f"{a}_", ann.grip_joint, annotations.GRIP_JOINTS[a])
    on_grip = ET.SubElement(handle, "frame", quat=q)
    for child in g_grip:
        if child.tag in ("body", "site", "frame"):
            on_grip.append(_renamed(child, rename))
    pos = _vec(handle) - R @ g_pos
    frame = ET.SubElement(world, "frame", name=f"{a}_hand_arm", pos=" ".join(f"{x:.17g}" for x in pos), quat=q)
    for child in hand.find("worldbody"):
        if child is not g_grip and child.tag != "light":
            frame.append(_renamed(child, rename))
    for cls in hand.find("default") if hand.find("default") is not None else ():
        if cls.tag == "default":
            default.append(_renamed(cls, rename))
    for el in hand.find("tendon") if hand.find("tendon") is not None else ():
        if el.tag != "fixed":
            raise HavSimError(f"model {where}: tendon {el.get('name')!r} must be a fixed tendon")
        tendon.append(_renamed(el, rename))
    _axis_annotations(a, hand, where, rename, custom, axis_map(ann.drive, a))


def _axis_annotations(a: str, hand: ET.Element, where: str, rename: dict, custom: ET.Element, turn: dict) -> None:
    """The axis model's hav: annotations, renamed, with its output axes turned with it."""
    section = hand.find("custom")
    for el in section if section is not None else ():
        name, data = el.get("name", ""), el.get("data", "")
        skip = name.startswith("hav:param:") or name == "hav:drive" or not name.startswith("hav:")
        if el.tag == "numeric" or skip:
            if el.tag == "numeric" and not name.startswith("hav:axis:"):
                raise HavSimError(f"model {where}: custom numeric {name!r} is not supported in a tri-axial axis model")
            continue
        kind, key = (name.split(":", 2) + [""])[1:3]
        words = [rename.get(w, w) for w in data.split()]
        if kind == "output" and len(words) == 2:
            own = data.split()[1]
            axis = turn.get(own, own)
            base = key[: -len(own) - 1] if key.endswith("_" + own) else key
            ET.SubElement(custom, "text", name=f"hav:output:{a}_{base}_{axis}", data=f"{words[0]} {axis}")
        elif kind in ("contact", "force", "substructure"):
            ET.SubElement(custom, "text", name=f"hav:{kind}:{a}_{key}", data=" ".join(words))
        elif name in ("hav:negative", "hav:moving_frame"):
            # one entry of each for the whole assembly: the axes' lists joined
            joined = next((e for e in custom if e.get("name") == name), None)
            if joined is None:
                joined = ET.SubElement(custom, "text", name=name, data="")
            joined.set("data", " ".join(joined.get("data").split() + words))
        else:
            raise HavSimError(f"model {where}: custom text {name!r} is not supported in a tri-axial axis model")


def _prefixed_params(ann: annotations.Annotations, prefix: str) -> annotations.Annotations:
    """The parameter map of an axis model, pointed at its renamed copy."""
    targets = {s: tuple(replace(t, name=prefix + t.name) for t in ts) for s, ts in ann.params.items()}
    return annotations.Annotations(params=targets)
