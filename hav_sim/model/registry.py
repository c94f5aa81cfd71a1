"""Where the MJCF models and their parameter files live.

A model is a folder ``models_mjcf/<name>/`` holding ``<name>.xml`` and a ``params/``
folder of parameter files (see :mod:`hav_sim.model.params`). A user model is any MJCF file
that follows the conventions in the docs/explanation/models.md; its parameter
files, if any, sit in a ``params/`` folder beside it.

``models_mjcf/`` is the top-level folder of the checkout; an installed wheel carries it
as the package data ``hav_sim/models_mjcf``.
"""

from __future__ import annotations

import os
import xml.etree.ElementTree as ET
from importlib import resources
from pathlib import Path

from hav_sim.errors import HavSimError

#: ISO 10068:2012 Annex C Model 2, one model per axis (``hav:drive`` x, y, z).
ISO2012_MODELS = ("iso10068_2012_x", "iso10068_2012_y", "iso10068_2012_z")
#: Hand-arm models shipped with hav-sim.
HAND_ARM_MODELS = ("iso10068", "bent_arm", "extended_arm", *ISO2012_MODELS)
#: Holders a hand-arm model can be coupled to.
HOLDER_MODELS = ("shaker_fixture",)
#: Tool models (free-running, held by a hand-arm model at their handle).
TOOL_MODELS = ("chipping_hammer", "chipping_hammer_physical")


def models_dir() -> Path:
    """Folder of the shipped models (``$HAV_SIM_MODELS`` overrides it).

    Returns
    -------
    Path
        The folder.
    """
    env = os.environ.get("HAV_SIM_MODELS")
    if env:
        return Path(env)
    packaged = resources.files("hav_sim") / "models_mjcf"
    # MuJoCo reads models by file name, so only a folder on disk will do (not a zip entry)
    if isinstance(packaged, Path) and packaged.is_dir():
        return packaged
    return Path(__file__).resolve().parents[2] / "models_mjcf"


def model_file(name_or_path: str | os.PathLike) -> Path:
    """Resolve a shipped model name or a path to an MJCF file.

    Parameters
    ----------
    name_or_path : str or path-like
        A shipped model name or the path of an MJCF file.

    Returns
    -------
    Path
        The MJCF file.

    Raises
    ------
    HavSimError
        If the name is neither a shipped model nor an existing ``.xml`` file.
    """
    text = str(name_or_path)
    shipped = HAND_ARM_MODELS + HOLDER_MODELS + TOOL_MODELS
    if text in shipped:
        return models_dir() / text / f"{text}.xml"
    path = Path(text)
    if path.suffix.lower() == ".xml" and path.is_file():
        _check_mjcf(path)
        return path.resolve()
    raise HavSimError(
        f"model: unknown model {text!r}; choose one of {', '.join(shipped)} "
        "or give the path of an existing MJCF .xml file"
    )


def _check_mjcf(path: Path) -> None:
    """A user model file must be MJCF (root element ``<mujoco>``), checked from its first element only.

    Said here, before anything looks for the model's ``params/`` folder or compiles it, so
    that a text file given as a model is named as what it is.
    """
    try:
        with open(path, "rb") as f:
            if not f.read(4096).lstrip(b"\xef\xbb\xbf \t\r\n").startswith(b"<"):
                raise HavSimError(f"model {path.name}: not an MJCF file (not XML; allowed: an MJCF model, <mujoco>)")
            f.seek(0)
            _, root = next(ET.iterparse(f, events=("start",)))
    except ET.ParseError as exc:
        raise HavSimError(f"model {path.name}: invalid XML: {exc}") from None
    except StopIteration:
        raise HavSimError(f"model {path.name}: not an MJCF file (no element; allowed: <mujoco>)") from None
    except OSError as exc:
        raise HavSimError(f"model {path.name}: cannot read it: {exc.strerror}") from None
    if root.tag != "mujoco":
        raise HavSimError(
            f"model {path.name}: not an MJCF file (its root element is <{root.tag}>; allowed: an MJCF model, <mujoco>)"
        )


def params_dir(model_xml: Path) -> Path:
    """The ``params/`` folder that belongs to a model file.

    Parameters
    ----------
    model_xml : Path
        The model's MJCF file.

    Returns
    -------
    Path
        Its ``params/`` folder (which may not exist).
    """
    return model_xml.parent / "params"


def anthropometry_file() -> Path:
    """Table 4.1 anthropometry (segment masses and lengths).

    Returns
    -------
    Path
        The file.
    """
    return models_dir() / "anthropometry" / "table_4_1.toml"
