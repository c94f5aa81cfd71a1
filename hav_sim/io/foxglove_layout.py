"""A Foxglove layout for hav-sim logs and live views: the 3D scene beside plots of the handle, the arm and the tool.

Foxglove (desktop or web) imports it under Layouts, Import from file; it opens the same
way on a recorded log (``hav-sim run`` writes one) and on a live run (``hav-sim run
--live``). It is written in Foxglove's layout format (``configById``: one config per panel;
``layout``: the split tree) with plots of the per-sample topics ``/hav/plot/<group>`` and
of the tool's blows, and Foxglove's 3D panel on the scene and the body frames.
"""

from __future__ import annotations

import json

from hav_sim.io._mcap_layout import SCENE_TOPIC, TF_TOPIC, plot_topic

__all__ = ["BLOWS_TOPIC", "DEFAULT_NAME", "FOLLOWED_FRAME", "layout", "layout_json", "plotted", "topics"]

#: The default file ``hav-sim layout`` writes.
DEFAULT_NAME = "hav-sim-layout.json"
#: The frame the 3D panel's camera follows: the root of every log's frames on ``/tf``.
FOLLOWED_FRAME = "world"
#: The free-running tool's per-blow topic (JSON ``hav_sim.Blow``, written by the runner).
BLOWS_TOPIC = "/hav/blows"

# The plottable per-sample topics of the sensor groups (one message per decimated sample).
_DRIVE, _ACCELERATION, _FORCE, _ENERGY, _TOOL = (
    plot_topic(f"/hav/{group}") for group in ("drive", "acceleration", "force", "energy", "tool")
)
#: Each plot: its panel id, title (with the unit) and the (topic, field, label) series.
_PLOTS = {
    "Plot!handle_acceleration": (
        "Handle acceleration, m/s²",
        [
            (_DRIVE, "drive_acc_z", "handle (drive) a_z"),
            (_ACCELERATION, "grip_acc_z", "gripped surface a_z"),
        ],
    ),
    "Plot!handle_force": (
        "Handle force on the hand, N",
        [
            (_FORCE, "driving_point_force_z", "driving point F_z"),
            (_FORCE, "fingers_force_z", "fingers F_z"),
            (_FORCE, "palm_force_z", "palm F_z"),
        ],
    ),
    "Plot!arm_acceleration": (
        "Arm acceleration, m/s²",
        [(_ACCELERATION, f"{site}_acc_z", f"{site} a_z") for site in ("wrist", "elbow1", "elbow2", "shoulder")],
    ),
    "Plot!energy": (
        "Energy ledger, J",
        [
            (_ENERGY, "energy_in_j", "energy in"),
            (_ENERGY, "stored_energy_j", "stored"),
            (_ENERGY, "energy_residual_j", "residual"),
        ],
    ),
    "Plot!blow_energy": (
        "Blow energy (one point per blow), J",
        [(BLOWS_TOPIC, "energy_j", "blow energy")],
    ),
    "Plot!tool_force": (
        "Tool forces, N",
        [
            (_TOOL, "impact_force_n", "striker-chisel impact"),
            (_TOOL, "tip_force_n", "chisel tip"),
            (_TOOL, "buffer_force_n", "nose buffer"),
        ],
    ),
}
#: The tabs beside the 3D panel: a title and the panels, one above the other.
_TABS = (
    ("Handle", ("Plot!handle_acceleration", "Plot!handle_force")),
    ("Arm and energy", ("Plot!arm_acceleration", "Plot!energy")),
    ("Tool (blows)", ("Plot!blow_energy", "Plot!tool_force", "RawMessages!last_blow")),
)


def _plot(title: str, series: list[tuple[str, str, str]]) -> dict:
    """A Plot panel's config: the series against the log time."""
    return {
        "foxglovePanelTitle": title,
        "paths": [
            {"value": f"{topic}.{field}", "label": label, "enabled": True, "timestampMethod": "receiveTime"}
            for topic, field, label in series
        ],
        "showXAxisLabels": True,
        "showYAxisLabels": True,
        "showLegend": True,
        "legendDisplay": "floating",
        "showPlotValuesInLegend": True,
        "isSynced": True,
        "xAxisVal": "timestamp",
    }


def _scene() -> dict:
    """The 3D panel's config: the scene's primitives on the body frames, the camera on the arm, a grid on the floor.

    The camera looks at the shipped arms' handle height (about 1.2 m above the ``world``
    origin, 0.3 m in front of it); every model's frames hang from ``world``.
    """
    return {
        "foxglovePanelTitle": "Hand-arm model (displacements amplified)",
        "followTf": FOLLOWED_FRAME,
        "followMode": "follow-position",
        "scene": {},
        "transforms": {},
        "topics": {SCENE_TOPIC: {"visible": True}},
        "layers": {
            "grid": {"layerId": "foxglove.Grid", "visible": True, "frameId": "world", "size": 2, "divisions": 20}
        },
        "cameraState": {
            "perspective": True,
            "distance": 2.0,
            "phi": 60.0,
            "thetaOffset": 45.0,
            "target": [0.0, 0.0, 0.0],
            "targetOffset": [0.3, 0.0, 1.1],
            "targetOrientation": [0.0, 0.0, 0.0, 1.0],
            "fovy": 45.0,
            "near": 0.01,
            "far": 100.0,
        },
    }


def _column(panels: tuple[str, ...]):
    """The split tree of panels one above the other, equal heights."""
    if len(panels) == 1:
        return panels[0]
    return {
        "direction": "column",
        "first": panels[0],
        "second": _column(panels[1:]),
        "splitPercentage": 100.0 / len(panels),
    }


def layout() -> dict:
    """The Foxglove layout of a hav-sim log or live run.

    A 3D panel (``/scene`` on the ``/tf`` frames) beside three tabs: Handle (the handle's
    acceleration and the force of the handle on the hand), Arm and energy (the arm's
    accelerations, the energy ledger) and Tool (blow energy per blow, the tool's contact
    forces and the last blow's values). The plots read the per-sample topics
    (``/hav/plot/drive``, ``/hav/plot/acceleration``, ``/hav/plot/force``, ``/hav/plot/energy``,
    ``/hav/plot/tool``) and the tool's ``/hav/blows``; a shaker run leaves the Tool tab empty.

    Returns
    -------
    dict
        The layout: ``configById``, ``layout``, ``globalVariables``, ``userNodes``,
        ``playbackConfig``.

    Examples
    --------
    >>> doc = layout()
    >>> doc["layout"]["first"], sorted({t for t, _ in plotted()})[:2]
    ('3D!scene', ['/hav/blows', '/hav/plot/acceleration'])
    """
    config: dict[str, dict] = {panel: _plot(title, series) for panel, (title, series) in _PLOTS.items()}
    config["3D!scene"] = _scene()
    config["RawMessages!last_blow"] = {
        "foxglovePanelTitle": "Last blow",
        "topicPath": BLOWS_TOPIC,
        "diffEnabled": False,
        "diffMethod": "custom",
        "diffTopicPath": "",
        "showFullMessageForDiff": False,
        "expansion": "all",
    }
    config["Tab!views"] = {
        "activeTabIdx": 0,
        "tabs": [{"title": title, "layout": _column(panels)} for title, panels in _TABS],
    }
    return {
        "configById": config,
        "globalVariables": {},
        "userNodes": {},
        "playbackConfig": {"speed": 1.0},
        "layout": {"direction": "row", "first": "3D!scene", "second": "Tab!views", "splitPercentage": 40.0},
    }


def plotted() -> set[tuple[str, str]]:
    """The (topic, field) pairs the layout's plots read.

    Returns
    -------
    set of (str, str)
        E.g. ``("/hav/plot/drive", "drive_acc_z")``.
    """
    return {(topic, field) for _, series in _PLOTS.values() for topic, field, _ in series}


def topics() -> set[str]:
    """The topics the layout reads: the plotted ones, and the scene with the frames it is drawn on.

    Returns
    -------
    set of str
    """
    return {topic for topic, _ in plotted()} | {SCENE_TOPIC, TF_TOPIC}


def layout_json() -> str:
    """:func:`layout` as the text of a layout file (indented JSON, a final newline).

    Returns
    -------
    str
    """
    return json.dumps(layout(), indent=2, ensure_ascii=False) + "\n"
