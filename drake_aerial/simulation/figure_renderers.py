"""Renderers shared by the figures a process draws, for a process that draws many (the
worker of `simulate`): once `pool` is called, every figure the figures module makes
draws on the process's one Agg renderer of its pixel size and dpi, whose text sizes stay
cached from one figure to the next, and every such renderer lays out mathtext through one
parser whose parses stay cached too. A figure drawn first on a stand-in log (the figures'
titles, labels, legends, the time axis's ticks) leaves the real one little text to lay
out. The pixels are those of matplotlib's own renderers: a figure drawn on a pooled
renderer clears it first, as a figure saved twice does on its own.

Each renderer holds its pixels (about 4 MB for a figure of `simulate`), kept until the
process ends: a process that draws a few figures only has no use for the pool.
matplotlib is imported by `pool`, not with this module (the command's own process
imports it and never draws).
"""

from __future__ import annotations

_renderers: dict[tuple, object] = {}  # (width, height, dpi) -> RendererAgg
_parser = None   # the pooled renderers' _CachingParser
_canvas = None   # the _PooledCanvas class, made by pool()


def _classes():
    """The pooled canvas and the caching parser (matplotlib imported here)."""
    import matplotlib
    from matplotlib.backends.backend_agg import FigureCanvasAgg, RendererAgg
    from matplotlib.mathtext import MathTextParser

    class _CachingParser(MathTextParser):
        """A MathTextParser whose parses are kept whole (matplotlib's own cache keeps
        the last 50 of every parser of the process), keyed as matplotlib keys them: the
        string, the dpi, the font and what the rendering reads from the rcParams."""

        def __init__(self, output: str):
            super().__init__(output)
            self._parses: dict = {}

        def parse(self, s, dpi=72, prop=None, *, antialiased=None):
            rc = matplotlib.rcParams
            key = (s, dpi, prop.copy() if prop is not None else None,
                   rc["text.antialiased"] if antialiased is None else antialiased,
                   rc["text.hinting"], rc["text.hinting_factor"])
            parsed = self._parses.get(key)
            if parsed is None:
                parsed = self._parses[key] = super().parse(s, dpi, prop,
                                                           antialiased=antialiased)
            return parsed

    class _PooledCanvas(FigureCanvasAgg):
        """An Agg canvas drawing on the process's renderer of its size and dpi."""

        def get_renderer(self):
            width, height = self.get_width_height(physical=True)
            key = (width, height, self.figure.dpi)
            renderer = _renderers.get(key)
            if renderer is None:
                renderer = _renderers[key] = RendererAgg(width, height, self.figure.dpi)
                renderer.mathtext_parser = _parser
            self.renderer, self._lastKey = renderer, key
            return renderer

    return _PooledCanvas, _CachingParser


def pool() -> None:
    """From now on, the figures this process makes draw on the shared renderers."""
    global _canvas, _parser
    if _canvas is None:
        canvas, parser = _classes()
        _parser = parser("path")  # RendererAgg's own is a MathTextParser("path")
        _canvas = canvas


def pooled() -> bool:
    """Whether `pool` was called in this process."""
    return _canvas is not None


def attach(fig) -> None:
    """Gives ``fig`` (just made, Agg) a pooled canvas, once `pool` was called."""
    if _canvas is not None:
        _canvas(fig)
