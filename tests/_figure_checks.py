"""What a reader checks on a figure: no text cut off at its edges, no legend over the data, whole
numbers on axes that count iterations or trials."""

from __future__ import annotations

import io
from typing import Any

from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.text import Text


def rendered(fig: Any) -> Any:
    """Draw ``fig`` as its PNG would be (same dpi) and return the renderer."""
    canvas = FigureCanvasAgg(fig)
    fig.savefig(io.BytesIO(), format="png", dpi=110)
    return canvas.get_renderer()


def clipped_texts(fig: Any) -> list[str]:
    """The non-empty visible texts whose box leaves the figure."""
    renderer = rendered(fig)
    box = fig.bbox
    # tick labels of ticks outside the view exist but are not drawn
    undrawn: set[int] = set()
    for ax in fig.axes:
        for axis in (ax.xaxis, ax.yaxis):
            drawn = {id(lbl) for tick in axis._update_ticks() for lbl in (tick.label1, tick.label2)}
            undrawn |= {id(lbl) for tick in axis.get_major_ticks() + axis.get_minor_ticks()
                        for lbl in (tick.label1, tick.label2)} - drawn
    out = []
    for t in fig.findobj(Text):
        if not t.get_visible() or not t.get_text().strip() or id(t) in undrawn:
            continue
        bb = t.get_window_extent(renderer)
        if bb.x0 < box.x0 - 0.5 or bb.y0 < box.y0 - 0.5 or bb.x1 > box.x1 + 0.5 or bb.y1 > box.y1 + 0.5:
            out.append(t.get_text())
    return out


def legends_over_axes(fig: Any) -> list[str]:
    """Legends whose box overlaps an axes' plotting area (where the data are)."""
    renderer = rendered(fig)
    legends = list(fig.legends) + [ax.get_legend() for ax in fig.axes if ax.get_legend() is not None]
    out = []
    for leg in legends:
        lb = leg.get_window_extent(renderer)
        for ax in fig.axes:
            if lb.overlaps(ax.get_window_extent(renderer)):
                out.append(", ".join(t.get_text() for t in leg.get_texts()))
    return out


def non_integer_ticks(fig: Any, words: tuple[str, ...] = ("iteration", "trials")) -> list[float]:
    """Tick positions that are not whole numbers on x axes whose label names a count."""
    rendered(fig)
    out = []
    for ax in fig.axes:
        if any(w in ax.get_xlabel() for w in words):
            lo, hi = ax.get_xlim()
            out += [float(x) for x in ax.get_xticks() if lo <= x <= hi and abs(x - round(x)) > 1e-9]
    return out


def capture(monkeypatch: Any, module: Any) -> list[Any]:
    """The figures ``module`` saves through its ``figure_png`` (still saved)."""
    figs: list[Any] = []
    real = module.figure_png

    def keep(fig: Any, path: Any, **kw: Any) -> Any:
        figs.append(fig)
        return real(fig, path, **kw)

    monkeypatch.setattr(module, "figure_png", keep)
    return figs
