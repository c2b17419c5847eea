"""The report's line figures: fixed panel margins (no tight_layout pass) that keep every
panel's text inside the figure and the panels apart."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")
import numpy as np  # noqa: E402
import pytest  # noqa: E402

from isph_verify.report import figures  # noqa: E402


def _panels(k):
    dx = 1.0 / np.array([11.0, 18, 26, 36, 51, 71, 101])
    out = []
    for i in range(k):
        log = i % 2 == 0
        lines = [
            {"x": dx, "y": (m + 1) * dx**2, "marker": "o", "ls": "none", "label": f"method {m}"}
            for m in range(4)
        ]
        if not log:  # linear axes with the widest tick labels the report draws (-0.0025)
            lines = [{"x": np.linspace(0, 1, 30), "y": -0.0025 * np.sin(np.linspace(0, 6, 30))}]
        out.append(
            {
                "title": f"RMS u on y = 0.5, h = {i} dx",
                "xlabel": "dx / L",
                "ylabel": "p / (rho U^2)",
                "lines": lines,
                "logx": log,
                "logy": log,
            }
        )
    return out


@pytest.mark.parametrize("k", [1, 2, 3, 4, 6])
def test_panel_text_inside_the_figure_and_panels_apart(monkeypatch, k):
    figs = []
    monkeypatch.setattr(figures, "to_data_uri", lambda fig: figs.append(fig) or "")
    figures.line_panels(_panels(k))
    (fig,) = figs
    fig.canvas.draw()
    renderer = fig.canvas.get_renderer()
    W, H = fig.bbox.width, fig.bbox.height
    boxes = [ax.get_tightbbox(renderer) for ax in fig.axes if ax.get_visible()]
    assert len(boxes) == k
    for bb in boxes:  # every tick label, axis label and title within the figure (1 px slack)
        assert bb.x0 >= -1 and bb.y0 >= -1 and bb.x1 <= W + 1 and bb.y1 <= H + 1
    for i, a in enumerate(boxes):  # no two panels' text overlaps
        for c in boxes[i + 1 :]:
            overlap_x = min(a.x1, c.x1) - max(a.x0, c.x0)
            overlap_y = min(a.y1, c.y1) - max(a.y0, c.y0)
            assert overlap_x <= 0 or overlap_y <= 0
    matplotlib.pyplot.close(fig)


def test_panel_margins_in_inches():
    fig, axes = matplotlib.pyplot.subplots(2, 2, figsize=(10.4, 7.2), squeeze=False)
    figures._panel_margins(fig, 2, 2, 5.2, 3.6)
    m = figures.PANEL_MARGINS
    left = axes[0, 0].get_position()
    right = axes[0, 1].get_position()
    low = axes[1, 0].get_position()
    assert left.x0 * 10.4 == pytest.approx(m["left"], rel=1e-12)
    assert (1 - right.x1) * 10.4 == pytest.approx(m["right"], rel=1e-12)
    assert (right.x0 - left.x1) * 10.4 == pytest.approx(m["wspace"], rel=1e-12)
    assert (left.y0 - low.y1) * 7.2 == pytest.approx(m["hspace"], rel=1e-12)
    assert (1 - left.y1) * 7.2 == pytest.approx(m["top"], rel=1e-12)
    matplotlib.pyplot.close(fig)
