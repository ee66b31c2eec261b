"""What a reader sees on a matplotlib figure, checked on the figure's own artists.

``covered(fig)`` lists every legend, text or inset that lies over a curve or marker
line: read in display coordinates after a draw, each line sampled along its segments
(a vertical marker line has two points only, at the bottom and top of its axes).
"""
from __future__ import annotations

import numpy as np


def _points(line, per_segment=25):
    xy = line.get_transform().transform(np.asarray(line.get_xydata(), float))
    xy = xy[np.all(np.isfinite(xy), axis=1)]
    if len(xy) < 2:
        return xy
    s = np.linspace(0.0, 1.0, per_segment)[:, None, None]
    return (xy[:-1] + s * (xy[1:] - xy[:-1])).reshape(-1, 2)


def _labels(fig, ax, renderer):
    found = []
    legend = ax.get_legend()
    if legend is not None:
        found.append(("legend", legend.get_window_extent(renderer)))
    for text in ax.texts:
        if text.get_visible() and text.get_text().strip():
            found.append((f"text {text.get_text()[:40]!r}", text.get_window_extent(renderer)))
    for child in ax.child_axes:
        found.append(("inset", child.get_tightbbox(renderer)))
    return found


def covered(fig) -> list[str]:
    """'<label> covers <line>' for every legend, text or inset over a line of an axes."""
    fig.canvas.draw()
    renderer = fig.canvas.get_renderer()
    figure_legends = [("figure legend", leg.get_window_extent(renderer)) for leg in fig.legends]
    out = []
    for ax in fig.axes:
        if ax in [c for a in fig.axes for c in a.child_axes]:
            continue                                  # an inset's own lines are its content
        boxes = _labels(fig, ax, renderer) + figure_legends
        for line in ax.lines:
            if not line.get_visible():
                continue
            pts = _points(line)
            for what, box in boxes:
                inside = (pts[:, 0] > box.x0) & (pts[:, 0] < box.x1) & (pts[:, 1] > box.y0) & (pts[:, 1] < box.y1)
                if inside.any():
                    out.append(f"{what} covers {line.get_label()!r} in {ax.get_ylabel()!r}")
    return out


def line_labels(fig) -> list[str]:
    """The labels of every labelled line of the figure, in drawing order."""
    return [line.get_label() for ax in fig.axes for line in ax.lines if not line.get_label().startswith("_")]


def texts(fig) -> str:
    """Every text on the figure (titles, labels, notes, legend entries), one per line."""
    return "\n".join(t.get_text() for t in fig.findobj(lambda a: hasattr(a, "get_text")) if t.get_text())
