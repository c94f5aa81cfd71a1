"""A glove: a layer of material between the handle and the palm and finger contacts.

A glove file (``models_mjcf/gloves/NAME.toml``, docs/tutorials/glove.md) gives the layer's
material, either as a compressive modulus E, a loss factor eta and a thickness t, or
directly as a stiffness and a damping per unit area, and the contact area under each
contact. Over a contact of area A the layer is a spring-damper

    k = E A / t   (or k'' A),      c = eta k / (2 pi f_eta)   (or c'' A),

with ``f_eta`` the frequency at which the viscous damper dissipates what the loss factor
says (a viscous damper is what the time-domain engine steps; its loss factor grows as
f / f_eta away from that frequency), and a mass rho t A, half of which moves with the hand
side of the layer and half with the handle (that half loads only the drive).

:func:`gloved` splices the glove into a hand-arm model before it is compiled, together
with the palm adapter of ISO 10819 (a small mass with its accelerometer, between glove and
palm): each contact-tissue body that rode on the handle now rides on a body of its own that
slides along the drive axis (``palm_adapter`` under the palm, carrying the adapter's mass;
``glove_fingers`` under the fingers), the contact's tendons act on that slide instead of on
the handle, and a fixed tendon ``glove_<contact>`` of stiffness k and damping c joins it to
the handle. The model then carries, as annotations:

* ``hav:contact:<contact>`` = a site on the handle and the glove tendon (the driving point
  is now the glove's outer face);
* ``hav:output:palm_adapter_<axis>`` = the adapter's site on the drive axis (its transmissibility);
* ``hav:substructure:glove`` = the glove tendons (the power the glove itself absorbs);
* ``<numeric name="hav:glove:<contact>" data="k c A t m"/>`` = the layer, in N/m, N s/m,
  m^2, m and kg (the mass on the hand side).

``gloved(model, None)`` is the bare hand of the same test: the adapter rides on the handle.
"""

from __future__ import annotations

import copy
import math
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from pathlib import Path

from hav_sim import validate
from hav_sim.errors import HavSimError
from hav_sim.io.files import read_toml
from hav_sim.model import assembly, params, registry
from hav_sim.model._mjcf import _annotations, _find_grip, _read_xml

__all__ = [
    "ADAPTER_KG",
    "CONTACTS",
    "Glove",
    "Layer",
    "glove_names",
    "gloved",
    "gloves_dir",
    "load",
    "splice",
]

#: Palm adapter mass with its accelerometer, kg: the upper limit usually quoted for ISO 10819's adapter.
ADAPTER_KG = 0.015
#: The contacts a glove covers, in the order they are spliced.
CONTACTS = ("palm", "fingers")
_MATERIAL_KEYS = {
    "modulus_pa",
    "loss_factor",
    "loss_factor_hz",
    "stiffness_per_area_n_m3",
    "damping_per_area_ns_m3",
    "thickness_m",
    "density_kg_m3",
}
_TABLES = {"glove", "material", "contact_area_m2", "sources", "ranges"}
#: Thickness bounds: a glove layer is a few millimetres; beyond these it is a typing slip.
_THICKNESS_MAX_M = 0.05


@dataclass(frozen=True)
class Layer:
    """The glove over one contact, in SI.

    Attributes
    ----------
    contact : str
        ``"palm"`` or ``"fingers"``.
    stiffness_n_m, damping_ns_m : float
        The layer's spring and damper, N/m and N s/m.
    area_m2, thickness_m : float
        Its contact area and thickness.
    mass_kg : float
        The mass that moves with the hand side (half the layer's), kg.
    """

    contact: str
    stiffness_n_m: float
    damping_ns_m: float
    area_m2: float
    thickness_m: float
    mass_kg: float


@dataclass(frozen=True)
class Glove:
    """A glove read from its file.

    Attributes
    ----------
    name : str
        The file's stem (``gel_av``).
    description : str
        One line on what it is.
    layers : dict
        Contact -> :class:`Layer`.
    material : dict
        The material values as given (SI), for the record.
    sources : dict
        Parameter -> where its value comes from (or how it is estimated).
    path : Path or None
        The file.
    """

    name: str
    description: str
    layers: dict[str, Layer]
    material: dict = field(default_factory=dict)
    sources: dict = field(default_factory=dict)
    path: Path | None = None

    def summary(self) -> dict:
        """The glove as plain data (JSON-ready).

        Returns
        -------
        dict
            ``name``, ``description``, ``material`` and each layer's values.
        """
        return {
            "name": self.name,
            "description": self.description,
            "material": dict(self.material),
            "layers": {
                c: {
                    "stiffness_n_m": lay.stiffness_n_m,
                    "damping_ns_m": lay.damping_ns_m,
                    "area_m2": lay.area_m2,
                    "thickness_m": lay.thickness_m,
                    "mass_kg": lay.mass_kg,
                }
                for c, lay in self.layers.items()
            },
        }


def gloves_dir() -> Path:
    """The folder of the shipped gloves (``models_mjcf/gloves``).

    Returns
    -------
    Path
        The folder.
    """
    return registry.models_dir() / "gloves"


def glove_names() -> list[str]:
    """The shipped gloves, by name.

    Returns
    -------
    list of str
        File stems of ``models_mjcf/gloves/*.toml``, sorted.

    Examples
    --------
    >>> "gel_av" in glove_names() and "work_thin" in glove_names()
    True
    """
    return sorted(p.stem for p in gloves_dir().glob("*.toml"))


def load(name_or_path: str | Path) -> Glove:
    """Read a glove: a shipped name or a TOML file.

    Parameters
    ----------
    name_or_path : str or Path
        ``gel_av``, ``work_thin``, ... (:func:`glove_names`) or the path of a glove file.

    Returns
    -------
    Glove
        The glove with its layers in SI.

    Raises
    ------
    HavSimError
        For an unknown glove, or one line naming the field of a file whose value is
        missing, not finite, zero or negative where it must be positive, or unknown.

    Examples
    --------
    >>> g = load("work_thin")
    >>> round(g.layers["palm"].thickness_m * 1e3, 1)
    2.0
    """
    text = str(name_or_path)
    path = gloves_dir() / f"{text}.toml" if text in glove_names() else Path(text)
    if path.suffix.lower() != ".toml" or not path.is_file():
        raise HavSimError(
            f"glove: unknown glove {text!r} (allowed: one of {', '.join(glove_names())}, or a glove .toml file)"
        )
    table, _ = read_toml(path, "glove file")
    return from_table(table, path.stem, path)


def from_table(table: dict, name: str, path: Path | None = None) -> Glove:
    """A glove from its parsed TOML table (see :func:`load`).

    Parameters
    ----------
    table : dict
        The file's tables: ``glove``, ``material``, ``contact_area_m2``, ``sources``.
    name : str
        The glove's name.
    path : Path, optional
        The file, named in errors.

    Returns
    -------
    Glove

    Raises
    ------
    HavSimError
        One line naming the first field that is missing, unknown or out of range.
    """
    where = path.name if path is not None else name
    unknown = sorted(set(table) - _TABLES)
    if unknown:
        raise HavSimError(f"{where}: unknown table {unknown[0]!r} (allowed: {', '.join(sorted(_TABLES))})")
    mat = _table(table, "material", where)
    areas = _table(table, "contact_area_m2", where)
    bad = sorted(set(mat) - _MATERIAL_KEYS)
    if bad:
        raise HavSimError(
            f"{where}: material.{bad[0]} is not a glove field (allowed: {', '.join(sorted(_MATERIAL_KEYS))})"
        )
    thickness = validate.positive(f"{where}: material.thickness_m", mat.get("thickness_m"), "m", _THICKNESS_MAX_M)
    density = validate.positive(f"{where}: material.density_kg_m3", mat.get("density_kg_m3"), "kg/m^3")
    k_area, c_area = _per_area(mat, thickness, where)
    if "palm" not in areas or set(areas) - set(CONTACTS):
        raise HavSimError(
            f"{where}: contact_area_m2 has {', '.join(sorted(areas)) or 'nothing'} "
            f"(allowed: palm, and optionally fingers, each an area in m^2)"
        )
    layers = {}
    for contact in CONTACTS:
        if contact in areas:
            area = validate.positive(f"{where}: contact_area_m2.{contact}", areas[contact], "m^2", 0.05)
            layers[contact] = Layer(
                contact, k_area * area, c_area * area, area, thickness, 0.5 * density * thickness * area
            )
    info, sources = table.get("glove", {}), table.get("sources", {})
    if not isinstance(info, dict) or not isinstance(sources, dict):
        raise HavSimError(f"{where}: [glove] and [sources] must be tables (allowed: key = value lines under each)")
    return Glove(name, str(info.get("description", "")), layers, dict(mat), sources, path)


def _table(table: dict, key: str, where: str) -> dict:
    value = table.get(key)
    if not isinstance(value, dict):
        raise HavSimError(f"{where}: [{key}] is missing (allowed: a table; see models_mjcf/gloves/README.md)")
    return value


def _per_area(mat: dict, thickness: float, where: str) -> tuple[float, float]:
    """Stiffness and damping per unit area (N/m^3, N s/m^3), from a modulus or given directly."""
    direct = "stiffness_per_area_n_m3" in mat or "damping_per_area_ns_m3" in mat
    if direct == ("modulus_pa" in mat):
        raise HavSimError(
            f"{where}: material needs either modulus_pa, loss_factor and loss_factor_hz, or "
            "stiffness_per_area_n_m3 and damping_per_area_ns_m3 (allowed: one of the two)"
        )
    if direct:
        extra = sorted({"loss_factor", "loss_factor_hz"} & set(mat))
        if extra:
            raise HavSimError(
                f"{where}: material.{extra[0]} applies to modulus_pa only "
                "(allowed: with stiffness_per_area_n_m3 and damping_per_area_ns_m3, no loss factor)"
            )
        k = validate.positive(f"{where}: material.stiffness_per_area_n_m3", mat.get("stiffness_per_area_n_m3"), "N/m^3")
        c = validate.positive(f"{where}: material.damping_per_area_ns_m3", mat.get("damping_per_area_ns_m3"), "N s/m^3")
        return k, c
    modulus = validate.positive(f"{where}: material.modulus_pa", mat.get("modulus_pa"), "Pa")
    eta = validate.positive(f"{where}: material.loss_factor", mat.get("loss_factor"), "", 2.0)
    f_eta = validate.positive(f"{where}: material.loss_factor_hz", mat.get("loss_factor_hz"), "Hz")
    k = modulus / thickness
    return k, eta * k / (2.0 * math.pi * f_eta)


# --------------------------------------------------------------------------- the splice


def gloved(
    hand_arm: str | Path,
    glove: Glove | None,
    parameters: params.ParameterSet | None = None,
    adapter_kg: float = ADAPTER_KG,
) -> assembly.Assembly:
    """A handle-driven hand-arm model with the palm adapter and, optionally, a glove.

    Parameters
    ----------
    hand_arm : str or Path
        A model with a ``palm`` contact (and optionally ``fingers``): ``bent_arm``,
        ``extended_arm``, ``iso10068_2012_x/y/z``, or an MJCF path.
    glove : Glove or None
        The glove; None for the bare hand (the adapter then rides on the handle).
    parameters : params.ParameterSet, optional
        The hand-arm's parameters (default: the model's default file).
    adapter_kg : float, optional
        The palm adapter's mass with its accelerometer, kg.

    Returns
    -------
    Assembly
        Driven by the handle joint, named ``MODEL+GLOVE`` (``MODEL+bare``).

    Raises
    ------
    HavSimError
        If the model has no palm contact, a contact's tissue does not ride on the handle,
        or the adapter mass is not positive.

    Examples
    --------
    >>> asm = gloved("bent_arm", load("gel_av"))
    >>> asm.name, sorted(asm.annotations.substructures)[2]
    ('bent_arm+gel_av', 'glove')
    """
    adapter_kg = validate.positive("adapter_kg", adapter_kg, "kg", 0.2)
    path = registry.model_file(hand_arm)
    root = splice(_read_xml(path), glove, path.name, adapter_kg)
    # the model package's own assembly step, on the spliced tree (the same checks as handle_driven)
    asm, ps = assembly._handle_driven(path, root, parameters)
    assembly._check_stable(asm, ps)
    asm.name = f"{asm.name}+{glove.name if glove is not None else 'bare'}"
    return asm


def splice(root: ET.Element, glove: Glove | None, where: str, adapter_kg: float = ADAPTER_KG) -> ET.Element:
    """The MJCF tree of a hand-arm model with the palm adapter and the glove spliced in.

    Parameters
    ----------
    root : xml.etree.ElementTree.Element
        The model's ``<mujoco>`` element (not changed).
    glove : Glove or None
        The glove; None puts the adapter on the handle (the bare hand).
    where : str
        The model's file name, for errors.
    adapter_kg : float, optional
        The adapter's mass, kg.

    Returns
    -------
    xml.etree.ElementTree.Element
        The new tree (module docstring: bodies, tendons and annotations added).

    Raises
    ------
    HavSimError
        If the model has no ``palm`` contact or no drive axis, or a contact's site is not
        on a body that rides directly on ``grip``.
    """
    root = copy.deepcopy(root)
    ann = _annotations(root, where)
    if "palm" not in ann.contacts:
        raise HavSimError(
            f"model {where}: no hav:contact:palm (allowed: a model with palm and finger contacts: "
            "bent_arm, extended_arm, iso10068_2012_x, iso10068_2012_y, iso10068_2012_z)"
        )
    if ann.drive not in ann.axes:
        raise HavSimError(f"model {where}: no hav:axis:{ann.drive} (allowed: a model that declares its drive axis)")
    grip, _, grip_pos = _find_grip(root, where, ann.grip_joint)
    custom = root.find("custom")
    if custom is None or root.find("tendon") is None:
        raise HavSimError(
            f"model {where}: needs <custom> and <tendon> sections (allowed: a model with hav:contact tendons)"
        )
    pos = " ".join(f"{x:.17g}" for x in grip_pos)
    axis = " ".join(f"{x:.17g}" for x in ann.axes[ann.drive])
    for contact in CONTACTS:
        layer = None if glove is None else glove.layers.get(contact)
        if contact not in ann.contacts or (contact != "palm" and layer is None):
            continue
        site, tendons = ann.contacts[contact]
        tissue = _tissue_body(grip, site, where)
        mass = (adapter_kg if contact == "palm" else 0.0) + (layer.mass_kg if layer else 0.0)
        body = _carrier(contact, tissue, mass)
        if layer is None:  # the bare hand: the adapter is pressed onto the handle
            grip.append(body)
        else:
            _slide(root, grip, tissue, body, pos, axis, f"{body.get('name')}_{ann.drive}")
            _reroute(root, tendons, ann.grip_joint, f"{body.get('name')}_{ann.drive}", where)
            _layer_tendon(root, contact, ann.grip_joint, f"{body.get('name')}_{ann.drive}", layer)
            _outer_half(grip, contact, tissue.get("pos", "0 0 0"), layer.mass_kg)
            _set_text(custom, f"hav:contact:{contact}", f"{contact}_glove glove_{contact}")
            values = (layer.stiffness_n_m, layer.damping_ns_m, layer.area_m2, layer.thickness_m, layer.mass_kg)
            ET.SubElement(custom, "numeric", name=f"hav:glove:{contact}", data=" ".join(f"{v:.17g}" for v in values))
    _set_text(custom, f"hav:output:palm_adapter_{ann.drive}", f"palm_adapter {ann.drive}")
    if glove is not None:
        names = " ".join(f"glove_{c}" for c in CONTACTS if c in glove.layers and c in ann.contacts)
        _set_text(custom, "hav:substructure:glove", names)
    return root


def _tissue_body(grip: ET.Element, site: str, where: str) -> ET.Element:
    """The body under ``grip`` that carries a contact's site (it rides on the handle)."""
    for body in grip.findall("body"):
        if any(s.get("name") == site for s in body.findall("site")):
            return body
    raise HavSimError(
        f"model {where}: contact site {site!r} is not on a body directly inside 'grip' "
        "(allowed: the contact tissue rides on the handle, as in the shipped models)"
    )


def _carrier(contact: str, tissue: ET.Element, mass: float) -> ET.Element:
    """The body that carries a contact's tissue over the glove: the palm adapter, or the finger layer."""
    name = "palm_adapter" if contact == "palm" else f"glove_{contact}"
    body = ET.Element("body", name=name)
    at = tissue.get("pos", "0 0 0")
    ET.SubElement(body, "inertial", pos=at, mass=f"{mass:.17g}", diaginertia="1e-7 1e-7 1e-7")
    if contact == "palm":
        body.set("pos", at)
        body[0].set("pos", "0 0 0")
        ET.SubElement(body, "site", name="palm_adapter", size="0.005")
    return body


def _slide(root, grip, tissue, body, pos: str, axis: str, joint: str) -> None:
    """Put ``body`` in the world at the handle's position, sliding along the drive axis, carrying the tissue."""
    at = tissue.get("pos", "0 0 0")
    body.set("pos", pos)
    for el in body:
        if el.tag in ("inertial", "site"):
            el.set("pos", at)
    body.insert(0, ET.Element("joint", name=joint, type="slide", axis=axis))
    grip.remove(tissue)
    body.append(tissue)
    root.find("worldbody").append(body)


def _outer_half(grip: ET.Element, contact: str, at: str, mass: float) -> None:
    """The layer's outer half rides on the handle; its face carries the contact's site."""
    body = ET.SubElement(grip, "body", name=f"glove_{contact}_outer", pos=at)
    ET.SubElement(body, "inertial", pos="0 0 0", mass=f"{mass:.17g}", diaginertia="1e-7 1e-7 1e-7")
    ET.SubElement(body, "site", name=f"{contact}_glove", size="0.004")


def _reroute(root: ET.Element, tendons: tuple[str, ...], grip_joint: str, joint: str, where: str) -> None:
    """The contact's tendons act on the glove's inner face (``joint``) instead of the handle."""
    section = root.find("tendon")
    for name in tendons:
        el = next((t for t in section.findall("fixed") if t.get("name") == name), None) if section is not None else None
        if el is None:
            raise HavSimError(f"model {where}: contact tendon {name!r} must be a fixed tendon")
        for term in el.findall("joint"):
            if term.get("joint") == grip_joint:
                term.set("joint", joint)


def _layer_tendon(root: ET.Element, contact: str, grip_joint: str, joint: str, layer: Layer) -> None:
    section = root.find("tendon")
    el = ET.SubElement(
        section,
        "fixed",
        name=f"glove_{contact}",
        stiffness=f"{layer.stiffness_n_m:.17g}",
        damping=f"{layer.damping_ns_m:.17g}",
        springlength="0",
    )
    ET.SubElement(el, "joint", joint=joint, coef="1")
    ET.SubElement(el, "joint", joint=grip_joint, coef="-1")


def _set_text(custom: ET.Element, name: str, data: str) -> None:
    el = next((t for t in custom.findall("text") if t.get("name") == name), None)
    if el is None:
        el = ET.SubElement(custom, "text", name=name)
    el.set("data", data)
