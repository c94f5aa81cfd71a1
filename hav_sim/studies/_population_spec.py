"""Population specs (TOML): which model, how its variants are drawn, on which lines, under which excitation.

A spec (docs/tutorials/population.md)::

    model = "bent_arm"            # a hand-arm model: shipped name or MJCF path (relative to the spec)
    n = 10000                     # variants
    seed = 1
    basis = "combined"            # optional: the identification basis of the force tables

    [grip_n]                      # N; then every parameter follows at_force, the force
    distribution = "normal"       # clamped to the tabulated span (10-50 N grip, 25-75 N push)
    mean = 30.0
    sd = 10.0
    [push_n]
    distribution = "uniform"
    low = 25.0
    high = 75.0
    [body_mass_kg]                # every mass x body_mass / 72.2 kg (Table 4.1)
    distribution = "normal"
    mean = 72.2
    sd = 8.0
    [hand_mass_kg]                # the hand's masses x hand_mass / 0.469 kg (Table 4.1's M_h)
    distribution = "lognormal"
    median = 0.469
    cv = 0.1
    [spread]                      # log-normal factor per parameter: its coefficient of variation
    default_cv = 0.1              # every parameter not listed
    k_1 = 0.2
    [lines]
    band_hz = [10.0, 500.0]
    points = 99                   # equally spaced lines, both edges included
    [excitation]                  # one of: psd, psd_table, scenario, tool
    psd = 1.118                   # (m/s^2)^2/Hz, flat over the lines

Distributions: ``fixed`` (``value``), ``normal`` (``mean``, ``sd``), ``lognormal`` (``median``,
``cv``), ``uniform`` (``low``, ``high``). Every table and key is checked here; a bad one is a
one-line error naming it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from hav_sim import validate
from hav_sim.errors import HavSimError
from hav_sim.io.files import read_toml

__all__ = [
    "DISTRIBUTIONS",
    "DEFAULT_PSD",
    "DEFAULT_CV",
    "MAX_VARIANTS",
    "EXCITATIONS",
    "Distribution",
    "PopulationSpec",
    "load",
    "from_dict",
    "for_model",
]

#: Kind -> its keys, in order.
DISTRIBUTIONS = {
    "fixed": ("value",),
    "normal": ("mean", "sd"),
    "lognormal": ("median", "cv"),
    "uniform": ("low", "high"),
}
#: The excitation when a spec names none: the thesis's Ch. 5 constant PSD, 1.118 (m/s^2)^2/Hz
#: (a_hw = 5.25 m/s^2 over 2.5-2500 Hz; the shipped shaker_bent_arm scenario), over the lines.
DEFAULT_PSD = 1.118
#: The spread of every parameter in a population made from a model name alone: illustrative, not measured.
DEFAULT_CV = 0.1
#: The most variants one population takes (its parameter table alone is then 2.4 GB for 25 parameters).
MAX_VARIANTS = 10_000_000
EXCITATIONS = ("psd", "psd_table", "scenario", "tool")
_KEYS = (
    "model",
    "n",
    "seed",
    "basis",
    "grip_n",
    "push_n",
    "body_mass_kg",
    "hand_mass_kg",
    "spread",
    "lines",
    "excitation",
)
_DRAWN = {"grip_n": "N", "push_n": "N", "body_mass_kg": "kg", "hand_mass_kg": "kg"}


@dataclass(frozen=True)
class Distribution:
    """One drawn quantity: ``kind`` (a key of :data:`DISTRIBUTIONS`) and its values."""

    kind: str
    values: dict

    def draw(self, rng: np.random.Generator, n: int) -> np.ndarray:
        """``n`` draws (one standard normal or uniform draw each, so the order of draws is fixed).

        Parameters
        ----------
        rng : numpy.random.Generator
            The population's generator.
        n : int
            How many.

        Returns
        -------
        ndarray, shape (n,)
            The values.
        """
        v = self.values
        if self.kind == "uniform":
            return v["low"] + (v["high"] - v["low"]) * rng.random(n)
        z = rng.standard_normal(n)
        if self.kind == "fixed":
            return np.full(n, v["value"])
        if self.kind == "normal":
            return v["mean"] + v["sd"] * z
        return v["median"] * np.exp(math.sqrt(math.log1p(v["cv"] ** 2)) * z)

    def document(self) -> dict:
        """The distribution as its spec table.

        Returns
        -------
        dict
            ``distribution`` and its values.
        """
        return {"distribution": self.kind, **self.values}


@dataclass(frozen=True)
class PopulationSpec:
    """A checked population spec (see the module docstring for every field)."""

    model: str
    n: int
    seed: int
    basis: str | None = None
    drawn: dict = field(default_factory=dict)
    spread: dict = field(default_factory=dict)
    default_cv: float = 0.0
    band_hz: tuple[float, float] = (10.0, 500.0)
    points: int = 99
    excitation: dict = field(default_factory=lambda: {"psd": DEFAULT_PSD})
    source: str = "model defaults"

    def document(self) -> dict:
        """The spec as JSON, as a report records it.

        Returns
        -------
        dict
            Its fields.
        """
        return {
            "model": self.model,
            "n": self.n,
            "seed": self.seed,
            "basis": self.basis,
            **{k: d.document() for k, d in self.drawn.items()},
            "spread": {"default_cv": self.default_cv, **self.spread},
            "lines": {"band_hz": list(self.band_hz), "points": self.points},
            "excitation": self.excitation,
            "source": self.source,
        }


def _number(where: str, value: Any, minimum: float = -math.inf, strict: bool = False) -> float:
    ok = validate.is_real(value) and math.isfinite(value) and (value > minimum if strict else value >= minimum)
    if not ok:
        bound = "" if minimum == -math.inf else f" {'>' if strict else '>='} {minimum:g}"
        raise validate.fail(where, value, f"a finite number{bound}")
    return float(value)


def _distribution(where: str, table: Any, unit: str) -> Distribution:
    if not isinstance(table, dict):
        raise validate.fail(
            where, table, f"a table with distribution = {' | '.join(DISTRIBUTIONS)} and its values ({unit})"
        )
    kind = table.get("distribution")
    if kind not in DISTRIBUTIONS:
        raise validate.fail(f"{where}.distribution", kind, ", ".join(DISTRIBUTIONS))
    keys = DISTRIBUTIONS[kind]
    for k in table:
        if k != "distribution" and k not in keys:
            raise validate.fail(f"{where}.{k}", k, f"the keys of a {kind} distribution: {', '.join(keys)}")
    values = {}
    for k in keys:
        if k not in table:
            raise HavSimError(f"{where}.{k}: missing (a {kind} distribution needs {', '.join(keys)})")
        strict = k == "median" or (unit == "kg" and k in ("mean", "value", "low"))
        values[k] = _number(f"{where}.{k}", table[k], 0.0, strict=strict)
    if kind == "uniform" and not values["low"] < values["high"]:
        raise validate.fail(f"{where}.high", values["high"], f"a number > low = {values['low']:g}")
    return Distribution(kind, values)


def _spread(table: Any) -> tuple[dict, float]:
    if not isinstance(table, dict):
        raise validate.fail("spread", table, "a table: default_cv and parameter symbol = coefficient of variation")
    out = {k: _number(f"spread.{k}", v, 0.0) for k, v in table.items()}
    for k, v in out.items():
        if v > 10.0:
            raise validate.fail(f"spread.{k}", v, "a coefficient of variation from 0 to 10")
    return {k: v for k, v in out.items() if k != "default_cv"}, out.get("default_cv", 0.0)


def _lines(table: Any) -> tuple[tuple[float, float], int]:
    if not isinstance(table, dict) or set(table) - {"band_hz", "points"}:
        raise validate.fail("lines", table, "a table with band_hz = [f1, f2] and points")
    band = table.get("band_hz", [10.0, 500.0])
    if not isinstance(band, list) or len(band) != 2:
        raise validate.fail("lines.band_hz", band, "[f1, f2] in Hz")
    lo, hi = validate.band("lines.band_hz", *band)
    return (lo, hi), validate.count("lines.points", table.get("points", 99), 2, validate.MAX_FRF_POINTS)


def _excitation(table: Any) -> dict:
    if not isinstance(table, dict) or len(table) != 1 or next(iter(table)) not in EXCITATIONS:
        raise validate.fail("excitation", table, f"a table with one of {', '.join(EXCITATIONS)}")
    ((kind, value),) = table.items()
    if kind == "psd":
        return {"psd": validate.nonnegative("excitation.psd", value, "(m/s^2)^2/Hz", validate.MAX_A_HV_M_S2**2)}
    if kind == "psd_table":
        rows = np.asarray(value, dtype=float) if isinstance(value, list) and value else np.zeros((0, 0))
        ok = rows.ndim == 2 and rows.shape[1:] == (2,) and len(rows) >= 2 and np.all(np.isfinite(rows))
        if not ok or not np.all(np.diff(rows[:, 0]) > 0) or not np.all(rows > 0):
            raise validate.fail("excitation.psd_table", value, "at least 2 rows [f_hz, G], f increasing, f > 0, G > 0")
        return {"psd_table": rows.tolist()}
    if not isinstance(value, str) or not value:
        raise validate.fail(
            f"excitation.{kind}", value, "a scenario name or file" if kind == "scenario" else "a tool preset"
        )
    return {kind: value}


def from_dict(doc: dict, where: Path | None = None) -> PopulationSpec:
    """Check a spec's table and return it as a :class:`PopulationSpec`.

    Parameters
    ----------
    doc : dict
        The parsed TOML.
    where : Path, optional
        The spec file: a relative model or scenario path is taken relative to its folder.

    Returns
    -------
    PopulationSpec

    Raises
    ------
    HavSimError
        One line naming the first bad field.

    Examples
    --------
    >>> s = from_dict({"model": "bent_arm", "n": 100, "grip_n": {"distribution": "fixed", "value": 40.0}})
    >>> s.n, s.drawn["grip_n"].values, s.points
    (100, {'value': 40.0}, 99)
    >>> from_dict({"model": "bent_arm", "n": 0})
    Traceback (most recent call last):
    ...
    hav_sim.errors.HavSimError: n: got 0 (allowed: an integer >= 1 and <= 10000000)
    """
    for k in doc:
        if k not in _KEYS:
            raise validate.fail(k, k, f"a population spec key: {', '.join(_KEYS)}")
    model = doc.get("model")
    if not isinstance(model, str) or not model:
        raise validate.fail("model", model, "a hand-arm model name or MJCF path")
    if where is not None and model.endswith(".xml") and not Path(model).is_absolute():
        model = str(where.parent / model)
    basis = doc.get("basis")
    if basis is not None and basis not in ("dpmi", "transmissibility", "combined"):
        raise validate.fail("basis", basis, "dpmi, transmissibility, combined")
    drawn = {k: _distribution(k, doc[k], unit) for k, unit in _DRAWN.items() if k in doc}
    spread, default_cv = _spread(doc.get("spread", {}))
    band, points = _lines(doc.get("lines", {}))
    exc = _excitation(doc.get("excitation", {"psd": DEFAULT_PSD}))
    if "scenario" in exc and where is not None and exc["scenario"].endswith(".toml"):
        exc = {"scenario": str(where.parent / exc["scenario"])}
    return PopulationSpec(
        model=model,
        n=validate.count("n", doc.get("n", 1000), 1, MAX_VARIANTS),
        seed=validate.seed(doc.get("seed", 1)),
        basis=basis,
        drawn=drawn,
        spread=spread,
        default_cv=default_cv,
        band_hz=band,
        points=points,
        excitation=exc,
        source=str(where) if where is not None else "dict",
    )


def load(path: str | Path) -> PopulationSpec:
    """Read and check a population spec file.

    Parameters
    ----------
    path : str or Path
        The TOML file.

    Returns
    -------
    PopulationSpec

    Raises
    ------
    HavSimError
        If the file cannot be read or a field is bad (one line naming it).
    """
    path = Path(path)
    doc, _ = read_toml(path, "population spec")
    return from_dict(doc, path)


def for_model(model: str, n: int = 1000, seed: int = 1, force_tables: bool = True) -> PopulationSpec:
    """The population made from a model name alone.

    Grip and push (for a model with force tables) normal about the reference 30 N and 50 N
    with a standard deviation of a third of the distance to the tables' ends (10 N,
    8.33 N), each parameter's log-normal spread :data:`DEFAULT_CV` (an illustrative spread,
    not a measured one), the body mass of Table 4.1, 99 lines 10-500 Hz, :data:`DEFAULT_PSD`.

    Parameters
    ----------
    model : str
        The model.
    n, seed : int, optional
        Variants and seed.
    force_tables : bool, optional
        Whether the model has force tables (False: no grip or push distribution).

    Returns
    -------
    PopulationSpec
    """
    drawn = {}
    if force_tables:
        drawn = {
            "grip_n": Distribution("normal", {"mean": 30.0, "sd": 10.0}),
            "push_n": Distribution("normal", {"mean": 50.0, "sd": 25.0 / 3.0}),
        }
    return PopulationSpec(
        model=model,
        n=validate.count("--n", n, 1, MAX_VARIANTS),
        seed=validate.seed(seed),
        drawn=drawn,
        default_cv=DEFAULT_CV,
        source=f"model defaults ({model})",
    )
