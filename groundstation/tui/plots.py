"""Line plots drawn from ring-buffer snapshots with textual-plotext, redrawn on a timer (never per sample).

``LinePlot.show(x, series)`` replaces the data and refreshes once; the caller decides how often (the
dashboard: ``REDRAW_HZ``). NaN values (a variable not yet received) are left out of each series. A
series longer than ``POINTS_PER_CELL`` points per character column is thinned to every ``k``-th point,
``k = ceil(n / (POINTS_PER_CELL * width))``: a braille cell is two dots wide, so more points cannot show,
and drawing them would cost the UI thread time it needs for keys."""

from __future__ import annotations

import numpy as np
from textual_plotext import PlotextPlot

REDRAW_HZ = 10
POINTS_PER_CELL = 2


class LinePlot(PlotextPlot):
    def __init__(self, title: str, ylabel: str = "", **kwargs) -> None:
        super().__init__(**kwargs)
        self._title = title
        self._ylabel = ylabel
        self.series_count = 0

    def on_mount(self) -> None:
        self.plt.title(self._title)

    def show(self, x: np.ndarray, series: dict[str, np.ndarray]) -> None:
        """Series that share one x axis."""
        self.show_xy({label: (x, y) for label, y in series.items()})

    def show_xy(self, series: dict[str, tuple[np.ndarray, np.ndarray]]) -> None:
        """Series each with its own x values."""
        plt = self.plt
        plt.clear_data()
        plt.title(self._title)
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
