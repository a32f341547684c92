"""Figures: legends off the traces, the zoomed strong-motion panels, the abort marker."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402

from stst import plots  # noqa: E402
from stst.errors import ParameterError  # noqa: E402


@pytest.fixture(autouse=True)
def _close_figures():
    yield
    plt.close("all")


def _quake(duration: float = 30.0, fs: float = 256.0):
    t = np.arange(0.0, duration, 1 / fs)
    ground = np.exp(-(((t - 8.0) / 3.0) ** 2)) * np.sin(2 * np.pi * 1.7 * t)
    d = np.cumsum(np.cumsum(ground)) / fs**2
    return t, ground, d


def _panels(t, ground, d):
    return [
        ("displacement", "mm", 1e3 * d, 1e3 * d * 1.02),
        ("acceleration", "m/s²", ground, 0.97 * ground),
    ]


def _legend_covers_no_data_point(fig) -> None:
    fig.canvas.draw()
    legends = [*fig.legends, *(ax.get_legend() for ax in fig.axes if ax.get_legend() is not None)]
    assert legends, "the figure has a legend"
    for legend in legends:
        box = legend.get_window_extent()
        for ax in fig.axes:
            frame = ax.get_window_extent()
            for line in ax.get_lines():
                xy = line.get_transform().transform(line.get_xydata())
                visible = (
                    (xy[:, 0] >= frame.x0)
                    & (xy[:, 0] <= frame.x1)
                    & (xy[:, 1] >= frame.y0)
                    & (xy[:, 1] <= frame.y1)
                )
                xy = xy[visible & np.isfinite(xy).all(axis=1)]
                inside = (
                    (xy[:, 0] >= box.x0) & (xy[:, 0] <= box.x1) & (xy[:, 1] >= box.y0) & (xy[:, 1] <= box.y1)
                )
                assert not inside.any(), (
                    f"legend covers {inside.sum()} points of a line in {ax.get_ylabel()!r}"
                )
            assert not box.overlaps(frame), "the legend sits outside every axes"


@pytest.mark.parametrize("zoom", [False, True])
def test_overlay_legend_is_off_the_traces(zoom):
    t, ground, d = _quake()
    window = plots.strong_motion_window(t, ground) if zoom else None
    _legend_covers_no_data_point(
        plots.overlay(t, _panels(t, ground, d), "STT", "STST", title="Fig", zoom=window)
    )


def test_overlay_with_a_legend_entry_per_trace():
    t, ground, d = _quake()
    fig = plots.overlay(t, _panels(t, ground, d), "command", "response")
    (legend,) = fig.legends
    labels = [x.get_text() for x in legend.get_texts()]
    assert labels[:2] == ["command", "response"] and "error" in labels[2]


def test_dt_study_legend_is_off_the_traces():
    rows = [
        {
            "dt_s": dt,
            "targets": targets,
            "table": table,
            "roof_displacement_nrmse_pct": 100 * dt * k,
            "roof_acceleration_nrmse_pct": 90 * dt * k,
        }
        for dt in (1 / 2048, 1 / 1024, 1 / 512, 1 / 256)
        for k, targets in enumerate(("explicit", "displacement"), start=1)
        for table in ("ideal", "servo")
    ]
    _legend_covers_no_data_point(plots.dt_study_figure(rows))


def test_zoom_adds_a_column_with_the_window():
    t, ground, d = _quake()
    window = (5.0, 11.0)
    fig = plots.overlay(t, _panels(t, ground, d), "STT", "STST", zoom=window)
    assert len(fig.axes) == 8  # 2 quantities × (trace, error) × (full, zoom)
    grid = np.array(fig.axes).reshape(4, 2)
    for ax in grid[:, 0]:
        assert ax.get_xlim() == pytest.approx((t[0], t[-1]))
    for ax in grid[:, 1]:
        assert ax.get_xlim() == pytest.approx(window)
    # the zoomed panel's y-range comes from the data in the window
    inside = (t >= 5.0) & (t <= 11.0)
    lo, hi = grid[0, 1].get_ylim()
    assert lo <= 1e3 * d[inside].min() and hi >= 1.02e3 * d[inside].max()
    assert hi - lo < 1.2 * (1.02e3 * d[inside].max() - 1e3 * d[inside].min()) + 1e-9


def test_without_zoom_one_column():
    t, ground, d = _quake()
    fig = plots.overlay(t, _panels(t, ground, d), "STT", "STST")
    assert len(fig.axes) == 4


def test_abort_notes_the_title_marks_the_time_and_scales_to_the_data_before():
    t, ground, d = _quake()
    value = 1e3 * d.copy()
    tail = t > 20.0
    value[tail] += 1e3 * np.expm1(t[tail] - 20.0)  # diverges to ~2e7 mm after the abort
    fig = plots.overlay(
        t,
        [("displacement", "mm", 1e3 * d, value)],
        "command",
        "response",
        title="Figure 9",
        abort=(20.0, "stroke limit"),
    )
    assert fig.get_suptitle() == "Figure 9\naborted at t = 20.00 s: stroke limit"
    top, bottom = fig.axes
    before = t <= 20.0
    lo, hi = top.get_ylim()
    data_lo = min((1e3 * d)[before].min(), value[before].min())
    data_hi = max((1e3 * d)[before].max(), value[before].max())
    assert lo <= data_lo and hi >= data_hi and hi - lo <= 1.2 * (data_hi - data_lo)
    assert hi < value.max()  # the tail is cut, not squashing the plot
    for ax in (top, bottom):
        assert ax.get_xlim()[1] == pytest.approx(t[-1])  # nothing beyond the data
        marks = [
            line
            for line in ax.get_lines()
            if line.get_linestyle() == "--" and np.all(np.asarray(line.get_xdata()) == 20.0)
        ]
        assert len(marks) == 1


def test_abort_with_zoom_and_no_reason():
    t, ground, d = _quake()
    fig = plots.overlay(t, _panels(t, ground, d), "a", "b", zoom=(5.0, 9.0), abort=(7.5, ""))
    assert fig.get_suptitle() == "aborted at t = 7.50 s"
    assert len(fig.axes) == 8


def test_strong_motion_window():
    t, ground, _ = _quake(60.0)
    start, end = plots.strong_motion_window(t, ground)
    assert 0.0 < start < 8.0 < end < 16.0
    energy = np.cumsum(ground**2)
    inside = energy[(t >= start) & (t <= end)]
    assert (inside[-1] - inside[0]) / energy[-1] == pytest.approx(0.9, abs=0.01)
    s2, e2 = plots.strong_motion_window(t, ground, max_duration=3.0)
    peak = t[np.argmax(np.abs(ground))]
    assert e2 - s2 == pytest.approx(3.0) and s2 <= peak <= e2 and start <= s2 and e2 <= end


def test_strong_motion_window_of_a_long_record_is_at_most_ten_seconds():
    t = np.arange(0.0, 60.0, 0.01)
    a = np.sin(2 * np.pi * t) * (1 + 0.5 * np.sin(0.1 * t))  # energy spread over the whole record
    start, end = plots.strong_motion_window(t, a)
    assert end - start == pytest.approx(10.0)


def test_strong_motion_window_edge_cases():
    t = np.arange(0.0, 30.0, 0.01)
    assert plots.strong_motion_window(t, np.zeros(t.size)) == (0.0, 10.0)
    impulse = np.zeros(t.size)
    impulse[1000] = 1.0
    s, e = plots.strong_motion_window(t, impulse)
    assert s <= 10.0 <= e and s < e
    with pytest.raises(ParameterError, match="signal"):
        plots.strong_motion_window(t, np.zeros(3))
    with pytest.raises(ParameterError, match="fraction"):
        plots.strong_motion_window(t, impulse, fraction=(0.9, 0.1))


def test_bad_zoom_is_refused():
    t, ground, d = _quake()
    with pytest.raises(ParameterError, match="zoom"):
        plots.overlay(t, _panels(t, ground, d), "a", "b", zoom=(40.0, 50.0))


def test_paper_style_calls_still_work(tmp_path):
    """As :mod:`stst.experiments.paper` calls them: positional labels, title keyword, save to PNG."""
    t, ground, d = _quake(5.0)
    fig = plots.overlay(t, [("displacement", "mm", d, d)], "command", "response", title="Figure 7: sine")
    path = plots.save(fig, tmp_path / "fig7_sine_pid.png")
    assert path.read_bytes()[:4] == b"\x89PNG"
    rows = [
        {
            "dt_s": 0.001,
            "targets": "explicit",
            "table": "ideal",
            "roof_displacement_nrmse_pct": 1.0,
            "roof_acceleration_nrmse_pct": 2.0,
        }
    ]
    assert plots.save(plots.dt_study_figure(rows), tmp_path / "dt.png").is_file()
