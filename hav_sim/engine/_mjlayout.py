"""Byte offsets of ``mjModel`` and ``mjData`` fields, from the C headers the MuJoCo wheel ships.

The compiled tool kernel (:mod:`hav_sim.engine.native`) receives raw ``mjModel*`` and ``mjData*``
pointers, so it must know where each field it reads lies in the structs of the MuJoCo
build it runs with; fields are added between releases (4.2 added four to ``mjData``),
which moves the ones after them. The wheel carries its own headers
(``mujoco/include/mujoco``), the one authoritative statement of the layout, and cffi lays
their structs out by the platform's C rules. The headers need only a little of the C
preprocessor: include guards, ``#ifndef mjUSESINGLE`` (hav-sim needs double precision) and
integer ``#define`` constants used as array sizes, which :func:`_preprocess` handles.
"""

from __future__ import annotations

import re
from functools import lru_cache
from pathlib import Path

import mujoco

from hav_sim.errors import HavSimError

_HEADERS = ("mjtype.h", "mjmodel.h", "mjdata.h")
_DIRECTIVE = re.compile(r"#\s*(\w+)\s*(\S*)\s*(.*)")


def _preprocess(text: str, defined: set[str], constants: dict[str, str]) -> str:
    """The header's declarations under its conditionals; integer defines go into ``constants``."""
    out, live = [], [True]
    for line in text.splitlines():
        m = _DIRECTIVE.match(line.split("//")[0].strip())
        if not m:
            if all(live):
                out.append(line)
            continue
        word, name, rest = m.groups()
        if word in ("ifdef", "ifndef"):
            live.append((name in defined) == (word == "ifdef"))
        elif word == "else":
            live[-1] = not live[-1]
        elif word == "endif":
            live.pop()
        elif word == "define" and all(live):
            defined.add(name)
            if re.fullmatch(r"\d+", rest.strip()):
                constants[name] = rest.strip()
        elif word not in ("include", "define", "pragma"):
            raise HavSimError(f"internal: unexpected preprocessor directive #{word} in MuJoCo's headers")
    return "\n".join(out)


@lru_cache(maxsize=1)
def _ffi():
    import cffi

    folder = Path(mujoco.__file__).parent / "include" / "mujoco"
    if not all((folder / h).is_file() for h in _HEADERS):
        raise HavSimError(
            f"MuJoCo {mujoco.__version__} ships no C headers in {folder}; the tool kernel needs them "
            "for the mjData layout (reinstall the mujoco wheel)"
        )
    defined: set[str] = set()
    constants: dict[str, str] = {}
    source = "\n".join(_preprocess((folder / h).read_text(), defined, constants) for h in _HEADERS)
    for name, value in constants.items():
        source = re.sub(rf"\b{name}\b", value, source)
    ffi = cffi.FFI()
    try:
        ffi.cdef(source)
    except Exception as exc:  # cffi's parse errors have no common base class
        raise HavSimError(
            f"internal: cannot parse the C headers of MuJoCo {mujoco.__version__} ({type(exc).__name__}: "
            f"{str(exc).splitlines()[0] if str(exc) else ''})"
        ) from None
    return ffi


def struct_fields(struct: str, fields: tuple[str, ...]) -> dict[str, tuple[int, str]]:
    """Byte offset and C type of each of ``fields`` in MuJoCo's C struct ``struct``.

    Parameters
    ----------
    struct : str
        The struct's typedef name in ``mjmodel.h`` / ``mjdata.h`` (``"mjData"``, ``"mjModel"``).
    fields : tuple of str
        Field names.

    Returns
    -------
    dict
        Field name -> (offset in bytes from the start of the struct, C type as cffi names it,
        e.g. ``"double *"`` or ``"int64_t"``).

    Raises
    ------
    HavSimError
        If the installed MuJoCo ships no headers, or its struct lacks a field.

    Examples
    --------
    >>> offset, ctype = struct_fields("mjData", ("time",))["time"]
    >>> ctype
    'double'
    """
    ffi = _ffi()
    members = dict(ffi.typeof(struct).fields)
    missing = [name for name in fields if name not in members]
    if missing:
        raise HavSimError(f"internal: MuJoCo {mujoco.__version__}'s {struct} has no field {missing[0]!r}")
    return {name: (int(members[name].offset), members[name].type.cname) for name in fields}


def struct_size(struct: str) -> int:
    """Size in bytes of MuJoCo's C struct ``struct``, by the same headers."""
    return int(_ffi().sizeof(struct))
