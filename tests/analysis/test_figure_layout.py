"""Every figure the project makes, rendered: no two texts overlap, none leaves the canvas, every
axes is labelled on both axes (issue 27, "One figure style").

The renderer decides: drawing on an Agg canvas (``canvas.draw()``) lays the figure out (constrained layout), then the
window extent of each visible ``Text`` (titles, axis labels, tick labels, legend entries, bar
labels) is its box in pixels. Boxes are shrunk by half a pixel before comparing, so texts that
merely touch do not count. Texts inside one legend are laid out by the legend and an empty
string draws nothing; both are left out. An axes may leave an axis label empty only when it
shares that axis with an axes that carries the label (``sharex``: labelled once, under the
bottom panel). The inputs are small synthetic ones: the analysis result of
``test_plots_report`` and hand-made data of the right shapes for the study and tool figures.
"""

from __future__ import annotations

import importlib.util
from functools import partial

import numpy as np
import pytest
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.legend import Legend
from matplotlib.patches import StepPatch
from matplotlib.text import Text

from helpers import ROOT
from hav_sim.analysis import glove_figure, plots, population_plots, spectrum_plots
from hav_sim.fit import spectrum_id

from test_plots_report import build_result

SLACK_PX = 0.5


def _tool_module():
    """tools/tool_calibration.py as a module: its figures are drawn from data, no run needed."""
    spec = importlib.util.spec_from_file_location("tool_calibration", ROOT / "tools" / "tool_calibration.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


# --------------------------------------------------------------------------- the checks


def _undrawn_tick_labels(fig: Figure) -> set[int]:
    """Tick labels outside their axis's view interval: matplotlib keeps them but draws none."""
    out = set()
    for ax in fig.axes:
        for axis in (ax.xaxis, ax.yaxis):
            lo, hi = sorted(axis.get_view_interval())
            span = (hi - lo) * 1e-9
            for tick in axis.get_major_ticks() + axis.get_minor_ticks():
                if not lo - span <= tick.get_loc() <= hi + span:
                    out |= {id(tick.label1), id(tick.label2)}
    return out


def _texts(fig: Figure) -> list[tuple[Text, object]]:
    """Visible, drawn, non-empty texts with the legend (or None) each belongs to."""
    undrawn = _undrawn_tick_labels(fig)
    out = []
    for text in fig.findobj(Text):
        if not text.get_visible() or not text.get_text().strip() or id(text) in undrawn:
            continue
        if any(not a.get_visible() for a in _ancestors(text)):
            continue
        owner = next((a for a in _ancestors(text) if isinstance(a, Legend)), None)
        out.append((text, owner))
    return out


def _ancestors(artist):
    """The axes or legend an artist is drawn in (matplotlib keeps no parent pointer for texts)."""
    found = []
    legend = getattr(artist, "_legend_owner", None)
    if legend is not None:
        found.append(legend)
    if artist.axes is not None:
        found.append(artist.axes)
    return found


def _mark_legends(fig: Figure) -> None:
    for legend in fig.findobj(Legend):
        for text in legend.findobj(Text):
            text._legend_owner = legend


def layout_problems(fig: Figure) -> list[str]:
    """What is wrong with a figure's layout, one line per problem; empty when nothing is."""
    canvas_agg = FigureCanvasAgg(fig)  # a Figure made without pyplot has a canvas that cannot render
    canvas_agg.draw()
    _mark_legends(fig)
    renderer = canvas_agg.get_renderer()
    canvas = fig.bbox
    problems = []
    boxes = []
    for text, legend in _texts(fig):
        box = text.get_window_extent(renderer).padded(-SLACK_PX)
        if box.width <= 0 or box.height <= 0:
            continue
        if box.x0 < canvas.x0 - 1 or box.y0 < canvas.y0 - 1 or box.x1 > canvas.x1 + 1 or box.y1 > canvas.y1 + 1:
            problems.append(f"leaves the canvas: {text.get_text()!r}")
        boxes.append((text, legend, box))
    if boxes:
        ext = np.array([b.extents for _, _, b in boxes])  # x0, y0, x1, y1
        hit = (
            (ext[:, None, 0] < ext[None, :, 2])
            & (ext[None, :, 0] < ext[:, None, 2])
            & (ext[:, None, 1] < ext[None, :, 3])
            & (ext[None, :, 1] < ext[:, None, 3])
        )
        for i, j in zip(*np.nonzero(np.triu(hit, 1))):
            (t1, l1, _), (t2, l2, _) = boxes[i], boxes[j]
            if l1 is None or l1 is not l2:  # texts of one legend: the legend's own layout
                problems.append(f"overlap: {t1.get_text()!r} and {t2.get_text()!r}")
    for ax in fig.axes:
        if not ax.get_visible() or not ax.axison:
            continue
        for axis, get in (("x", "get_xlabel"), ("y", "get_ylabel")):
            shared = getattr(ax, f"get_shared_{axis}_axes")().get_siblings(ax)
            if not any(getattr(a, get)().strip() for a in shared if a.axison):
                problems.append(f"no {axis} label on the axes titled {ax.get_title()!r}")
    return problems


def drawn_curves(fig: Figure) -> int:
    return sum(len(ax.get_lines()) + len([p for p in ax.patches if isinstance(p, StepPatch)]) for ax in fig.axes)


# --------------------------------------------------------------------------- every figure


def _fit_figure() -> Figure:
    f = np.geomspace(5, 1000, 40)
    h = 1 / (1 + 1j * f / 80) ** 3  # a phase passing -180°: the unwrapped curve must not jump
    targets = {"dpmi": np.abs(h) * 50, "wrist_z": np.abs(h), "elbow1_z": np.abs(h) * 0.7}
    phase = {"dpmi": np.degrees(np.angle(h)), "wrist_z": np.degrees(np.angle(h))}
    return plots.fit_figure(f, targets, targets, "bent_arm: fit (full) of targets.json", phase, phase)


def _iso_figure() -> Figure:
    f = np.geomspace(10, 500, 18)
    bands = [
        {
            "frequency_hz": x,
            **{f"magnitude{p}": 10 * s for p, s in (("_lower", 0.8), ("_upper", 1.2), ("_mean", 1.0), ("", 1.1))},
            **{f"phase{p}_deg": 10 * s - 40 for p, s in (("_lower", 0.8), ("_upper", 1.2), ("_mean", 1.0), ("", 1.1))},
        }
        for x in f
    ]
    doc = {"per_band": bands, "model": "bent_arm", "axis": "z", "bands_inside": 15, "bands": 18, "rms_log_error": 0.1}
    return plots.iso_reference_figure(doc)


def _vpa_rows() -> dict:
    names = ("fingers", "palm", "hand_back", "wrist", "elbow", "shoulder", "total")
    ref = {n: 10.0 * (i + 1) for i, n in enumerate(names)}
    return {c: {"reference": ref, "identified spectrum": ref, "pulse train": ref} for c in spectrum_id.CONDITIONS}


def _tool_figures() -> dict:
    tool = _tool_module()
    pushes = tool.PUSHES
    curves = {
        label: {
            "a_hw": np.linspace(4, 6, len(pushes)) + i,
            "measured": [4.5 + i, 5.5 + i],
            "load_n": np.linspace(50, 120, len(pushes)),
            "energy_j": np.linspace(8, 9, len(pushes)),
            "warned": [False] * (len(pushes) - 1) + [True],
        }
        for i, label in enumerate(tool.SPEEDS)
    }
    t = np.linspace(0, 46, 400)
    ch = {k: np.sin(t / 3 + i) for i, k in enumerate(tool.CYCLE_CHANNELS)}
    f = np.linspace(0.5, 1000, 2000)
    nominal = np.array([6.3, 8, 10, 12.5, 16, 20, 25, 31.5, 40, 50, 63, 80, 100, 125, 160, 200, 250, 315, 400, 500])
    panel = {
        "model_psd": (f, 1 / f),
        "identified_psd": (f, 2 / f),
        "model_bands": nominal / 100,
        "identified_bands": nominal / 90,
        "nominal_hz": nominal,
    }
    return {
        "tool_push_effect": partial(tool.push_figure, pushes, curves),
        "tool_blow_cycle": partial(tool.cycle_figure, t, ch),
        "tool_handle_spectra": partial(tool.spectrum_figure, {c: panel for c in tool.CONDITIONS}),
    }


def _glove_results() -> list[dict]:
    """Two glove tests of the shape GloveTest.to_dict gives (the figure draws any number)."""
    bands = [25, 31.5, 40, 50, 63, 80, 100, 125, 160, 200, 250, 315, 400, 500, 630, 800, 1000, 1250]
    bare = {"fingers": 0.02, "palm": 0.04, "hand_back": 0.002, "wrist": 0.11, "elbow": 0.025, "total": 0.2}
    out = []
    for name, f_r in (("air_av", 250.0), ("work_thin", 1000.0)):
        tr = 1.0 / np.abs(1.0 - (np.array(bands) / f_r) ** 2 + 0.3j * np.array(bands) / f_r)
        doc = {"glove": name, "model": "bent_arm", "bands_hz": bands, "tr": tr, "tr_m": tr[:10].mean()}
        doc |= {"tr_h": tr[9:].mean(), "criteria": {"tr_m": 0.9, "tr_h": 0.6}}
        out.append(doc | {"vpa_w": {"bare": bare, "gloved": {**bare, "glove": 0.007}}})
    return out


def _population_doc() -> dict:
    """A population report of the shape hav_sim.studies.population.document gives."""
    f = np.linspace(10, 500, 99)
    bands = np.array([10, 12.5, 16, 20, 25, 31.5, 40, 50, 63, 80, 100, 125, 160, 200, 250, 315, 400, 500])
    levels = (5, 25, 50, 75, 95)
    pct = {f"p{p}": (100 + p + 20 * np.sin(f / 60)).tolist() for p in levels}
    names = ["fingers", "palm", "hand_back", "wrist", "elbow", "shoulder", "trunk", "total"]
    vpa = {k: {f"p{p}": 10.0 * (i + 1) + p / 10 for p in levels} for i, k in enumerate(names)}
    limits = (("lower_n_s_m", 80), ("upper_n_s_m", 300), ("mean_n_s_m", 150))
    flat = {key: (0 * bands + v).tolist() for key, v in limits}
    iso = {"axis": "z", "frequency_hz": bands.tolist(), "share_inside": np.linspace(0.2, 1, 18).tolist(), **flat}
    doc = {"model": "bent_arm", "n": 1000, "accepted": 998, "rejected": 2, "frequency_hz": f.tolist()}
    return doc | {"iso10068": iso, "percentiles": {"dpmi_n_s_m": pct, "vpa_mw": vpa}}


@pytest.fixture(scope="module")
def result() -> dict:
    return build_result()


def builders(result: dict) -> dict:
    """Every figure-making function of hav_sim and of the tools, on small inputs."""
    spectra = [spectrum_id.load_identified(c) for c in spectrum_id.CONDITIONS]
    out = {
        "dpmi": plots.dpmi_figure,
        "apparent_mass": plots.apparent_mass_figure,
        "transmissibility_linear": partial(plots.transmissibility_figure, scale="linear"),
        "transmissibility_log": partial(plots.transmissibility_figure, scale="log"),
        "coherence": plots.coherence_figure,
        "vpa_spectra": plots.vpa_spectra_figure,
        "vpa_distribution": plots.vpa_bar_figure,
        "vpa_third_octave": plots.vpa_third_octave_figure,
        "excitation_psd": plots.excitation_psd_figure,
        "acceleration_third_octave": plots.third_octave_acceleration_figure,
    }
    out = {name: partial(build, result) for name, build in out.items()}
    a_hw = np.array([2.0, 3.0, 4.5, 6.0])
    out |= {
        "fit": _fit_figure,
        "iso_reference": _iso_figure,
        "vpa_vs_ahw": partial(plots.vpa_vs_ahw_figure, a_hw, 14.4 * a_hw**2.12, (14.4, 2.12, 0.99), "sweep"),
        "chipping_hammer_spectra": partial(spectrum_plots.spectrum_figure, spectra),
        "chipping_hammer_vpa": partial(spectrum_plots.vpa_figure, _vpa_rows()),
        "glove_test": partial(glove_figure.glove_figure, _glove_results()),
        "population": partial(population_plots.population_figure, _population_doc()),
    }
    return out | _tool_figures()


FIGURES = sorted(builders({}))  # names only: nothing is drawn here


def test_every_figure_of_make_figures_is_covered(result):
    """A figure added to make_figures without joining this test fails here."""
    assert set(plots.FIGURE_NAMES) <= set(FIGURES)


@pytest.mark.parametrize("name", FIGURES)
def test_figure_layout(result, name):
    fig = builders(result)[name]()
    assert drawn_curves(fig) + sum(len(ax.containers) for ax in fig.axes) > 0, name
    assert layout_problems(fig) == [], name


def test_third_octave_values_are_steps_and_phase_unwrapped(result):
    """Band values are steps across their bands; the phase of a response past -180° stays continuous."""
    fig = plots.third_octave_acceleration_figure(result)
    (steps, *_) = [p for p in fig.axes[0].patches if isinstance(p, StepPatch)]
    centres = np.array(result["third_octave_acceleration"]["center_hz"])
    edges = steps.get_data().edges
    assert np.allclose(np.sqrt(edges[:-1] * edges[1:]), centres, rtol=0.03)  # each step spans its band
    assert not fig.axes[0].get_lines()
    fit = _fit_figure()
    phase_lines = [ln for ln in fit.axes[1].get_lines() if "target" in ln.get_label()]
    y = phase_lines[0].get_ydata()
    assert y.min() < -200 and np.max(np.abs(np.diff(y))) < 90  # unwrapped: past -180° without a jump


def test_model_is_drawn_over_the_estimate(result):
    fig = plots.dpmi_figure(result)
    lines = {ln.get_label(): ln for ln in fig.axes[0].get_lines()}
    assert lines["total, model"].get_zorder() > lines["total, estimated"].get_zorder()
    assert lines["total, model"].get_linestyle() != lines["total, estimated"].get_linestyle()


def test_the_check_catches_overlap_clipping_and_missing_labels():
    """The check can fail: a figure drawn the old way (no layout engine, long titles) is caught."""
    fig = Figure(figsize=(4, 3))
    left, right = fig.subplots(1, 2)
    left.set_title("a title far too long for its half of the figure")
    right.set_title("and another one beside it, as wide")
    left.set_xlabel("Frequency (Hz)")
    left.set_ylabel("DPMI (N s/m)")
    fig.text(0.9, 0.5, "off the edge of the canvas")
    problems = layout_problems(fig)
    assert any(p.startswith("overlap:") and "title far too long" in p for p in problems), problems
    assert any(p.startswith("leaves the canvas:") and "off the edge" in p for p in problems), problems
    assert any(p.startswith("no x label") for p in problems) and any(p.startswith("no y label") for p in problems)
