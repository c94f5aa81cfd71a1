"""The glove test from a notebook: :func:`glove_test` and :func:`gloves` (``hav-sim glove``)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from hav_sim.api._results import Result, caller_warnings
from hav_sim.frequency import glove as fglove
from hav_sim.model import glove as glove_model

__all__ = ["glove_report", "glove_test", "gloves"]


def gloves() -> Result:
    """The shipped gloves and their layers (``hav-sim glove --list``).

    Returns
    -------
    Result
        ``gloves``: one entry per glove (name, description, material, layers in SI).

    Examples
    --------
    >>> import hav_sim as hs
    >>> [g["name"] for g in hs.gloves()["gloves"]]
    ['air_av', 'gel_av', 'work_thin']
    """
    rows = [glove_model.load(n).summary() for n in glove_model.glove_names()]
    return Result({"gloves": rows}, "shipped gloves", [("gloves", ", ".join(r["name"] for r in rows))])


def glove_report(
    glove: str | Path, model: str | Path = fglove.DEFAULT_MODEL, psd: Any = 1.0, time_domain: bool = False
) -> dict:
    """The glove test as plain data: the frequency-domain result, and the shaker check if asked.

    Parameters
    ----------
    glove : str or Path
        A shipped glove or a glove file.
    model : str or Path, optional
        The hand-arm model.
    psd : float or callable, optional
        The handle-acceleration PSD, (m/s^2)^2/Hz (:func:`hav_sim.frequency.glove.glove_test`).
    time_domain : bool, optional
        Also run the bare and gloved models on the virtual shaker (about 1-3 s) and report
        their TR beside the exact one (``time_domain``).

    Returns
    -------
    dict
        As :meth:`hav_sim.frequency.glove.GloveTest.to_dict`, plus ``time_domain`` if asked.
    """
    doc = fglove.glove_test(glove, model, psd=psd).to_dict()
    if time_domain:
        from hav_sim.runner import glove as shaker

        doc["time_domain"] = shaker.shaker_tr(glove, model)
    return doc


@caller_warnings
def glove_test(
    glove: str | Path, model: str | Path = fglove.DEFAULT_MODEL, *, psd: Any = 1.0, time_domain: bool = False
) -> Result:
    """The virtual ISO 10819:2013 test of a glove (``hav-sim glove``).

    The palm adapter's transmissibility with and without the glove on the same hand-arm
    model, per one-third-octave band 25-1,250 Hz; TR_M, TR_H and the verdict; the VPA per
    substructure with and without the glove (docs/tutorials/glove.md).

    Parameters
    ----------
    glove : str or Path
        A shipped glove (:func:`gloves`) or a glove file.
    model : str or Path, optional
        A hand-arm model with palm (and finger) contacts; default ``bent_arm``.
    psd : float or callable, optional
        The handle-acceleration PSD, (m/s^2)^2/Hz: a flat level (default 1) or a function of f.
    time_domain : bool, optional
        Also check the TR on the virtual shaker (``time_domain`` in the result).

    Returns
    -------
    Result
        ``bands_hz``, ``tr``, ``tr_m``, ``tr_h``, ``anti_vibration``, ``verdict``,
        ``criteria``, ``vpa_w`` (``bare`` and ``gloved``), ``spectrum``, ``layers``.

    Raises
    ------
    HavSimError
        For an unknown glove or model, a glove file with a bad field, or a bad spectrum.

    Examples
    --------
    >>> import hav_sim as hs
    >>> t = hs.glove_test("air_av")
    >>> t["anti_vibration"], round(t["tr_h"], 2)
    (True, 0.51)
    """
    doc = glove_report(glove, model, psd, time_domain)
    headline = [("TR_M", f"{doc['tr_m']:.3f}"), ("TR_H", f"{doc['tr_h']:.3f}"), ("verdict", doc["verdict"])]
    return Result(doc, f"glove test of {doc['glove']} on {doc['model']}", headline)
