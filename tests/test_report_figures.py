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


SUPERSCRIPTS = "\u2070\u00b9\u00b2\u00b3\u2074\u2075\u2076\u2077\u2078\u2079\u207b"


@pytest.mark.parametrize("limits", [(1e-4, 0.2), (2e-3, 4.5e-2), (1e-12, 1e3), (0.3, 0.9)])
def test_plain_log_labels_are_matplotlibs_labels_in_plain_text(limits):
    """``PlainLogFormatter`` labels exactly the ticks matplotlib's mathtext formatter labels
    (major and minor: a span under one decade labels minor ticks), each with the tick's
    number: the label read back (superscripts and the times sign undone) equals the tick
    value within 1e-12 relative (ticks sit at whole coefficients times decades), and it holds
    no mathtext. A dropped minus sign or digit fails by a factor of 10 or more."""
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots()
    ax.set_yscale("log")
    ax.set_ylim(*limits)
    plain = {"major": figures.PlainLogFormatter(10.0), "minor": None}
    plain["minor"] = figures.PlainLogFormatter(10.0, labelOnlyBase=False)
    undo = str.maketrans(SUPERSCRIPTS, "0123456789-")
    labelled = 0
    for which, ref in (
        ("major", ax.yaxis.get_major_formatter()),
        ("minor", ax.yaxis.get_minor_formatter()),
    ):
        locs = ax.yaxis.get_majorticklocs() if which == "major" else ax.yaxis.get_minorticklocs()
        ref.set_locs(locs)
        mine = plain[which]
        mine.set_axis(ax.yaxis)
        mine.set_locs(locs)
        for x in locs:
            a, b = ref(x), mine(x)
            assert (a == "") == (b == "")
            if not b:
                continue
            labelled += 1
            assert "$" not in b and "\\" not in b
            text = b.replace("\u2212", "-")
            head = text.rstrip(SUPERSCRIPTS)
            if head != text:  # [m x]10^e
                assert head.endswith("10")
                mant = head[:-2].removesuffix("\u00d7") or "1"
                value = float(mant) * 10.0 ** int(text[len(head) :].translate(undo))
            else:
                value = float(text)
            assert abs(value / x - 1.0) < 1e-12
    plt.close(fig)
    assert labelled >= 2
