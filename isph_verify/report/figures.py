"""Figures as embedded PNG data URIs (matplotlib, Agg backend: no display, no network).

Each function takes plain arrays already read from result files and returns a data URI;
none of them computes anything a result file holds.
"""

from __future__ import annotations

import base64
import io

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

COLOURS = {1: "#1f77b4", 2: "#d62728", 3: "#2ca02c", 4: "#9467bd"}
DPI = 96


def to_data_uri(fig) -> str:
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=DPI)  # layout done by tight_layout (a "tight" bbox
    # would draw every figure twice)
    plt.close(fig)
    return "data:image/png;base64," + base64.b64encode(buf.getvalue()).decode("ascii")


def line_panels(panels, ncols=2, width=5.2, height=3.6, sharex=False) -> str:
    """``panels``: list of dicts {title, xlabel, ylabel, lines: [{x, y, label, style...}],
    logx, logy, hline}. One axes per panel."""
    nrows = -(-len(panels) // ncols)
    fig, axes = plt.subplots(
        nrows, ncols, figsize=(width * ncols, height * nrows), squeeze=False, sharex=sharex
    )
    for ax, panel in zip(axes.ravel(), panels):
        for ln in panel["lines"]:
            kw = {k: v for k, v in ln.items() if k not in ("x", "y")}
            ax.plot(ln["x"], ln["y"], **kw)
        if panel.get("hline") is not None:
            ax.axhline(panel["hline"], color="0.5", lw=0.8, ls=":")
        ax.set_xscale("log" if panel.get("logx") else "linear")
        ax.set_yscale("log" if panel.get("logy") else "linear")
        for axis, log in ((ax.xaxis, panel.get("logx")), (ax.yaxis, panel.get("logy"))):
            if log:
                plain_log_labels(axis)
        # a log y axis has no offset text and the x ticks are below, so matplotlib's automatic
        # title placement (a tight bbox of the y axis per title, 7 % of the figures' time)
        # would leave the title at y = 1: given, the same pixels
        ax.set_title(panel.get("title", ""), fontsize=10, y=1.0 if panel.get("logy") else None)
        ax.set_xlabel(panel.get("xlabel", ""))
        ax.set_ylabel(panel.get("ylabel", ""))
        ax.grid(True, which="both", alpha=0.3)
        if any(ln.get("label") for ln in panel["lines"]):
            ax.legend(fontsize=7.5, loc=panel.get("legend", "best"))
    for ax in axes.ravel()[len(panels) :]:
        ax.set_visible(False)
    _panel_margins(fig, nrows, ncols, width, height)
    return to_data_uri(fig)


_SUPERSCRIPT = str.maketrans(
    "0123456789-", "\u2070\u00b9\u00b2\u00b3\u2074\u2075\u2076\u2077\u2078\u2079\u207b"
)


class PlainLogFormatter(matplotlib.ticker.LogFormatterSciNotation):
    """matplotlib's log-axis labels (the same ticks labelled, the same numbers) as plain text
    with Unicode superscripts, 10\u207b\u00b3 and 2\u00d710\u207b\u00b3, instead of mathtext.

    Measured: the mathtext labels' parsing (pyparsing) and layout were the largest part of
    the quick report's figure time (``_get_layout`` 2.3 s, pyparsing 0.9 s of 7.9 s of
    savefig under the profiler); DejaVu Sans, matplotlib's default font, has the glyphs."""

    def __call__(self, x, pos=None):
        label = super().__call__(x, pos)
        if not label:
            return label
        body = label.removeprefix("$\\mathdefault{").removesuffix("}$")
        if "^{" not in body:  # a plain number below axes.formatter.min_exponent
            return body.replace("-", "\u2212")
        mantissa, exponent = body.split("^{")
        mantissa = mantissa.replace("\\times", "\u00d7").replace("-", "\u2212")
        return mantissa + exponent.removesuffix("}").translate(_SUPERSCRIPT)


def plain_log_labels(axis) -> None:
    """``PlainLogFormatter`` for the major and minor labels of a log ``axis``, with the
    arguments ``LogScale`` gives its own formatters (default ``subs``: minor labels allowed,
    shown when the axis spans too few decades for the major ones)."""
    base = axis.get_transform().base
    axis.set_major_formatter(PlainLogFormatter(base))
    axis.set_minor_formatter(PlainLogFormatter(base, labelOnlyBase=False))


# Margins of ``line_panels`` in inches: tick labels and axis label on the left and below each
# panel, the title above it. Fixed instead of ``tight_layout``, which draws the whole figure
# once more only to measure its text (a third of the rendering time of a four-panel log-log
# figure; the quick report draws ten such figures).
PANEL_MARGINS = {"left": 0.85, "right": 0.2, "bottom": 0.6, "top": 0.35, "wspace": 1.05}
PANEL_MARGINS["hspace"] = 0.95


def _panel_margins(fig, nrows: int, ncols: int, width: float, height: float) -> None:
    """``subplots_adjust`` for ``PANEL_MARGINS`` on panels of ``width`` x ``height`` in."""
    m = PANEL_MARGINS
    W, H = width * ncols, height * nrows
    ax_w = (W - m["left"] - m["right"] - (ncols - 1) * m["wspace"]) / ncols
    ax_h = (H - m["bottom"] - m["top"] - (nrows - 1) * m["hspace"]) / nrows
    fig.subplots_adjust(
        left=m["left"] / W,
        right=1.0 - m["right"] / W,
        bottom=m["bottom"] / H,
        top=1.0 - m["top"] / H,
        wspace=m["wspace"] / ax_w,
        hspace=m["hspace"] / ax_h,
    )


def lattice_grid(fields: dict, key: str) -> np.ndarray:
    """Values of the fluid + wall particles (NPZ of `isph-verify run`) as an array [j, i]
    (y index first, as matplotlib expects): the two kinds form a regular (N+2)^2 grid."""
    keep = fields["kind"] < 2  # FLUID = 0, WALL = 1; dummies lie outside the cavity
    ij = fields["ij"][keep]
    m = ij.max() + 1
    grid = np.full((m, m), np.nan)
    grid[ij[:, 1], ij[:, 0]] = fields[key][keep]
    return grid


def flow_field(fields: dict, title: str, stride: int = 2) -> str:
    """Figure 4: velocity vectors and streamlines of the steady state."""
    u, v = lattice_grid(fields, "u"), lattice_grid(fields, "v")
    s = np.linspace(0.0, 1.0, u.shape[0])
    fig, (a, b) = plt.subplots(1, 2, figsize=(11, 5.2))
    sl = slice(1, None, stride)
    a.quiver(
        s[sl],
        s[sl],
        u[sl, sl],
        v[sl, sl],
        np.hypot(u[sl, sl], v[sl, sl]),
        cmap="viridis",
        scale=12,
        width=0.003,
    )
    a.set_title(f"velocity vectors ({title})", fontsize=10)
    speed = np.hypot(u, v)
    b.streamplot(s, s, u, v, density=1.6, color=speed, cmap="viridis", linewidth=0.8, arrowsize=0.8)
    b.set_title(f"streamlines ({title})", fontsize=10)
    for ax in (a, b):
        ax.set_aspect("equal")
        ax.set_xlim(0, 1)
        ax.set_ylim(0, 1)
        ax.set_xlabel("x / L")
        ax.set_ylabel("y / L")
    fig.tight_layout()
    return to_data_uri(fig)


def error_maps(maps, ncols=3) -> str:
    """``maps``: list of (title, grid x, |error| array [j, i]); shared log colour scale."""
    # walls carry prescribed velocities (zero error): scale on the interior only
    finite = np.concatenate([m[1:-1, 1:-1][np.isfinite(m[1:-1, 1:-1])].ravel() for _, _, m in maps])
    finite = finite[finite > 0]
    lo, hi = (np.percentile(finite, 2), finite.max()) if finite.size else (1e-8, 1.0)
    nrows = -(-len(maps) // ncols)
    fig, axes = plt.subplots(nrows, ncols, figsize=(4.2 * ncols, 3.8 * nrows), squeeze=False)
    norm = matplotlib.colors.LogNorm(vmin=max(lo, 1e-12), vmax=max(hi, 2 * lo))
    im = None
    for ax, (title, s, m) in zip(axes.ravel(), maps):
        im = ax.pcolormesh(
            s, s, np.clip(m, norm.vmin, None), norm=norm, cmap="magma", shading="nearest"
        )
        ax.set_aspect("equal")
        ax.set_title(title, fontsize=9, y=1.0)  # as line_panels: axes on [0, 1], no offset text
        ax.set_xlabel("x / L")
    for ax in axes.ravel()[len(maps) :]:
        ax.set_visible(False)
    fig.tight_layout()
    if im is not None:
        bar = fig.colorbar(im, ax=axes.ravel().tolist(), shrink=0.85, label="|u_SPH - u_FEM| / U")
        plain_log_labels(bar.ax.yaxis)
    return to_data_uri(fig)


def pareto_scatter(points, front, xlabel, ylabel, title) -> str:
    """``points``: list of (x, y, label, colour); ``front``: indices on the Pareto front."""
    fig, ax = plt.subplots(figsize=(7.5, 5))
    seen = set()
    for x, y, label, colour in points:
        ax.scatter([x], [y], color=colour, s=22, zorder=3, label=None if label in seen else label)
        seen.add(label)
    if front:
        fx = [points[k][0] for k in front]
        fy = [points[k][1] for k in front]
        ax.step(fx, fy, where="post", color="k", lw=1.2, zorder=2, label="Pareto front")
        ax.scatter(fx, fy, facecolors="none", edgecolors="k", s=70, zorder=4)
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.set_title(title, fontsize=10)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=7.5)
    fig.tight_layout()
    return to_data_uri(fig)
