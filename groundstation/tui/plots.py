"""Line plots drawn from ring-buffer snapshots with textual-plotext, redrawn at a bounded rate (never per
sample).

``LinePlot.show(x, series)`` replaces the data and refreshes once; its ``title`` is reactive. NaN values
(a variable not yet received) are left out of each series. A series longer than ``POINTS_PER_CELL``
points per character column is thinned to every ``k``-th point, ``k = ceil(n / (POINTS_PER_CELL *
width))``: a braille cell is two dots wide, so more points cannot show, and drawing them would cost the UI
thread time it needs for keys.

``RedrawLimit`` is how a pane redraws when data is pushed to it: at once if the last drawing is at least
``1 / REDRAW_HZ`` old, else once on a timer when it is, so new data is always drawn in the end and never
more than ``REDRAW_HZ`` times a second."""

from __future__ import annotations

import time
from collections import deque
from collections.abc import Callable

import numpy as np
from textual.reactive import reactive
from textual.timer import Timer
from textual.widget import Widget
from textual_plotext import PlotextPlot

REDRAW_HZ = 10
POINTS_PER_CELL = 2


class LinePlot(PlotextPlot):
    title: reactive[str] = reactive("")
    """The plot's title, drawn above it."""

    def __init__(self, title: str, ylabel: str = "", **kwargs) -> None:
        super().__init__(**kwargs)
        self.set_reactive(LinePlot.title, title)
        self._ylabel = ylabel
        self.series_count = 0

    def on_mount(self) -> None:
        self.plt.title(self.title)

    def watch_title(self, title: str) -> None:
        self.plt.title(title)
        self.refresh()

    def show(self, x: np.ndarray, series: dict[str, np.ndarray]) -> None:
        """Series that share one x axis."""
        self.show_xy({label: (x, y) for label, y in series.items()})

    def show_xy(self, series: dict[str, tuple[np.ndarray, np.ndarray]]) -> None:
        """Series each with its own x values."""
        plt = self.plt
        plt.clear_data()
        plt.title(self.title)
        if self._ylabel:
            plt.ylabel(self._ylabel)
        self.series_count = 0
        for label, (x, y) in series.items():
            x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
            keep = np.isfinite(x) & np.isfinite(y)
            if keep.sum() < 2:
                continue
            x, y = x[keep], y[keep]
            step = max(1, -(-len(x) // (POINTS_PER_CELL * max(self.size.width, 20))))
            plt.plot(x[::step].tolist(), y[::step].tolist(), label=label, marker="braille")
            self.series_count += 1
        self.refresh()


class RedrawLimit:
    """Calls ``draw`` for each ``request()``, but at most ``hz`` times a second (see the module docstring);
    ``drawn_at`` keeps the monotonic times of the latest drawings."""

    def __init__(self, widget: Widget, draw: Callable[[], None], hz: float = REDRAW_HZ) -> None:
        self._widget = widget
        self._draw = draw
        self.period_s = 1.0 / hz
        self._timer: Timer | None = None
        self.drawn_at: deque[float] = deque(maxlen=100)

    def request(self) -> None:
        if self._timer is not None:
            return  # a drawing is already due
        wait_s = (self.drawn_at[-1] + self.period_s - time.monotonic()) if self.drawn_at else 0.0
        if wait_s <= 0:
            self._now()
        else:
            self._timer = self._widget.set_timer(wait_s, self._due)

    def _due(self) -> None:
        self._timer = None
        self._now()

    def _now(self) -> None:
        self.drawn_at.append(time.monotonic())
        self._draw()
