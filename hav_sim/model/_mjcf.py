"""The MJCF text that :mod:`hav_sim.model.assembly` works on, before compilation: reading a
file, finding its grip, merging a hand-arm tree into a holder's, renaming an axis model's
copy, and turning a tree into a specification or a compiled model with one-line errors.
"""

from __future__ import annotations

import copy
import xml.etree.ElementTree as ET
from pathlib import Path

import mujoco
import numpy as np

from hav_sim.errors import HavSimError
from hav_sim.model import annotations

_ORIENTATION_ATTRS = ("quat", "euler", "axisangle", "xyaxes", "zaxis")
_MERGED_SECTIONS = ("asset", "tendon", "sensor", "equality", "actuator", "contact", "custom")


def _read_xml(path: Path) -> ET.Element:
    try:
        return ET.parse(path).getroot()
    except ET.ParseError as exc:
        raise HavSimError(f"model {path.name}: invalid XML: {exc}") from None
    except OSError as exc:
        raise HavSimError(f"model {path}: cannot read: {exc.strerror}") from None


def _vec(el: ET.Element, attr: str = "pos") -> np.ndarray:
    return np.array([float(x) for x in el.get(attr, "0 0 0").split()])


def _find_grip(
    root: ET.Element, where: str, joint: str = annotations.GRIP_JOINT
) -> tuple[ET.Element, ET.Element, np.ndarray]:
    """The ``grip`` body, its parent and its world position (translations only); ``joint`` is its one joint."""
    world = root.find("worldbody")
    if world is None:
        raise HavSimError(f"model {where}: has no <worldbody>")
    parents = {child: parent for parent in world.iter() for child in parent}
    for body in world.iter("body"):
        if body.get("name") == annotations.GRIP_BODY:
            pos = np.zeros(3)
            node = body
            while node is not world:
                if any(node.get(a) for a in _ORIENTATION_ATTRS):
                    raise HavSimError(f"model {where}: the grip body and its parents must not be rotated")
                pos += _vec(node)
                node = parents[node]
            joints = [j.get("name") for j in body.findall("joint")]
            if joints != [joint]:
                raise HavSimError(f"model {where}: body 'grip' must have exactly one joint, {joint!r}")
            return body, parents[body], pos
    raise HavSimError(f"model {where}: no body named 'grip' (the driving point; see docs/explanation/models.md)")


def couple_xml(holder: ET.Element, hand: ET.Element, holder_name: str, hand_name: str) -> ET.Element:
    """Merge a hand-arm MJCF tree into a holder's, uniting their ``grip`` bodies.

    Parameters
    ----------
    holder, hand : xml.etree.ElementTree.Element
        Root ``<mujoco>`` elements; neither is modified.
    holder_name, hand_name : str
        Names for error messages.

    Returns
    -------
    xml.etree.ElementTree.Element
        The merged tree. The hand-arm's ``hav:param`` entries are dropped (parameters
        are applied per source model); its light and its placeholder grip's geoms too.

    Raises
    ------
    HavSimError
        If the compilers' angle units differ, a grip body is missing, rotated or misplaced,
        or an element is named in both models.
    """
    out = copy.deepcopy(holder)
    hand = copy.deepcopy(hand)
    out.set("model", f"{hand.get('model', hand_name)}+{holder.get('model', holder_name)}")
    for tag in ("compiler",):
        a, b = out.find(tag), hand.find(tag)
        if a is not None and b is not None and a.get("angle") != b.get("angle"):
            raise HavSimError(f"model {hand_name}: compiler angle units differ from {holder_name}'s")

    h_grip, h_parent, h_pos = _find_grip(out, holder_name)
    g_grip, g_parent, g_pos = _find_grip(hand, hand_name)
    if g_parent is not hand.find("worldbody"):
        raise HavSimError(f"model {hand_name}: the grip placeholder must be a child of <worldbody>")

    for child in list(g_grip):
        if child.tag in ("body", "site"):
            h_grip.append(child)
    frame = ET.SubElement(
        out.find("worldbody"), "frame", name="hand_arm", pos=" ".join(f"{x:.17g}" for x in h_pos - g_pos)
    )
    for child in list(hand.find("worldbody")):
        if child is not g_grip and child.tag != "light":
            frame.append(child)

    hand_default = hand.find("default")
    if hand_default is not None:
        out_default = out.find("default")
        if out_default is None:
            out_default = ET.SubElement(out, "default")
        for cls in hand_default.findall("default"):
            out_default.append(cls)

    for tag in _MERGED_SECTIONS:
        src = hand.find(tag)
        if src is None:
            continue
        dst = out.find(tag)
        if dst is None:
            dst = ET.SubElement(out, tag)
        have = {(el.tag, el.get("name")): el for el in dst}
        for el in src:
            if tag == "custom" and el.get("name", "").startswith("hav:param:"):
                continue
            key = (el.tag, el.get("name"))
            if key in have:
                if tag == "custom" and el.get("data") == have[key].get("data"):
                    continue
                raise HavSimError(f"model {hand_name}: {el.tag} {el.get('name')!r} also exists in {holder_name}")
            dst.append(el)
    return out


def _strip_params(root: ET.Element) -> None:
    custom = root.find("custom")
    if custom is not None:
        for el in list(custom):
            if el.get("name", "").startswith("hav:param:"):
                custom.remove(el)


def _spec_from_tree(root: ET.Element, where: str) -> mujoco.MjSpec:
    try:
        return mujoco.MjSpec.from_string(ET.tostring(root, encoding="unicode"))
    except ValueError as exc:
        raise HavSimError(f"model {where}: MuJoCo rejected it: {_mujoco_message(exc)}") from None


def _annotations(root: ET.Element, where: str) -> annotations.Annotations:
    """The annotations of a model file, from the tree already read (each file is read once)."""
    return annotations.parse(_spec_from_tree(root, where))


def _compile(spec: mujoco.MjSpec, where: str) -> mujoco.MjModel:
    try:
        return spec.compile()
    except ValueError as exc:
        raise HavSimError(f"model {where}: MuJoCo rejected it: {_mujoco_message(exc)}") from None


def _mujoco_message(exc: ValueError) -> str:
    """MuJoCo's error on one line, with the element it names (its second line)."""
    return " ".join(str(exc).split())


def _tendon_names(root: ET.Element) -> tuple[str, ...]:
    section = root.find("tendon")
    return () if section is None else tuple(el.get("name") for el in section if el.get("name"))


def _renamer(hand: ET.Element, prefix: str, own_grip: str, grip_joint: str):
    """old name -> new name for every named element and default class of an axis model."""
    names = {el.get("name") for el in hand.iter() if el.get("name") and el is not hand}
    names |= {el.get("class") for el in hand.iter("default") if el.get("class")}
    table = {n: prefix + n for n in names}
    table[own_grip] = grip_joint
    return table


_REFERENCES = ("name", "class", "childclass", "joint", "site", "body", "tendon", "material", "mesh")


def _renamed(el: ET.Element, rename: dict) -> ET.Element:
    out = copy.deepcopy(el)
    for node in out.iter():
        for attr in _REFERENCES:
            value = node.get(attr)
            if value is not None and value in rename:
                node.set(attr, rename[value])
    return out
