"""A plot over real steps that does not depend on the viewer's timeline.

Rerun's time-series views plot against the timeline the time panel is on, and the
recorder's default timeline is ``sim`` (so that the root-Q race of one search reads against
its simulations). A per-step series plotted there has cumulative simulations on its x axis.
:class:`StepPlot` draws the series on a **step-indexed axis** instead, as 2D line strips with
their own axes, ticks and labels (a ``Spatial2DView``): logged once per real step, it shows
steps 0..t at the time cursor on any timeline.

Entities under ``entity``: ``frame`` (the axes and grid, ``LineStrips2D``), ``ticks`` (tick
labels, ``Points2D``), ``series`` (one ``LineStrips2D`` strip per series, in the order they
were first added, and a ``Points2D`` legend labelled with each series' label and newest value).
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["StepPlot", "PLOT_WIDTH", "PLOT_HEIGHT", "nice_ticks"]

PLOT_WIDTH = 1000.0
PLOT_HEIGHT = 500.0
_AXIS_COLOR = (150, 150, 150)
_GRID_COLOR = (70, 70, 70)


def nice_ticks(lo: float, hi: float, count: int = 5) -> list[float]:
    """About ``count`` round tick values covering ``[lo, hi]`` (steps of 1, 2 or 5 x 10^k)."""
    if not (math.isfinite(lo) and math.isfinite(hi)) or hi <= lo:
        return [lo]
    raw = (hi - lo) / max(1, count)
    mag = 10.0 ** math.floor(math.log10(raw))
    step = next(m * mag for m in (1.0, 2.0, 5.0, 10.0) if m * mag >= raw)
    first = math.ceil(lo / step - 1e-9) * step
    ticks = []
    v = first
    while v <= hi + 1e-9 * step:
        ticks.append(round(v, 12))
        v += step
    return ticks


class StepPlot:
    """Series of one value per real step, redrawn each step on a step-indexed axis.

    ``add(key, label, t, value, color)`` records a point (``key`` identifies the series); ``log(rec)`` draws every series up to the
    newest step. Long runs keep at most ``max_points`` points per series (evenly spaced over
    the steps so far, the newest always included), so a step's drawing stays small.
    """

    def __init__(self, entity: str, *, y_label: str = "", zero_line: bool = False, max_points: int = 400):
        self.entity = entity.rstrip("/")
        self.y_label = y_label
        self.zero_line = bool(zero_line)
        self.max_points = int(max_points)
        self._series: dict[str, tuple[list[int], list[float], tuple]] = {}
        self._order: list[str] = []
        self._labels: dict[str, str] = {}

    def add(self, key: str, label: str, t: int, value: float, color) -> None:
        if not math.isfinite(value):
            return
        if key not in self._series:
            self._series[key] = ([], [], tuple(int(c) for c in color))
            self._order.append(key)
            self._labels[key] = label
        ts, vs, _ = self._series[key]
        if ts and ts[-1] == t:
            vs[-1] = float(value)
        else:
            ts.append(int(t))
            vs.append(float(value))

    def bounds(self):
        """``(t_max, lo, hi)``: the x extent and the padded y range of everything added."""
        vals = [v for ts, vs, _ in self._series.values() for v in vs]
        t_max = max((ts[-1] for ts, _, _ in self._series.values() if ts), default=0)
        if self.zero_line:
            vals.append(0.0)
        if not vals:
            return t_max, 0.0, 1.0
        lo, hi = min(vals), max(vals)
        pad = 0.08 * (hi - lo) if hi > lo else max(0.5, 0.1 * abs(hi))
        return t_max, lo - pad, hi + pad

    @staticmethod
    def transform(t, value, t_max: int, lo: float, hi: float):
        """Scene coordinates of (step, value): x in ``[0, PLOT_WIDTH]`` across steps
        ``0..t_max``, y in ``[0, PLOT_HEIGHT]`` upwards (the view's y axis points down)."""
        x = np.asarray(t, dtype=np.float64) * (PLOT_WIDTH / max(1, t_max))
        y = PLOT_HEIGHT - (np.asarray(value, dtype=np.float64) - lo) * (PLOT_HEIGHT / (hi - lo))
        return x, y

    def _thin(self, ts: list[int], vs: list[float]):
        if len(ts) <= self.max_points:
            return np.asarray(ts), np.asarray(vs)
        keep = np.unique(np.linspace(0, len(ts) - 1, self.max_points).round().astype(np.int64))
        return np.asarray(ts)[keep], np.asarray(vs)[keep]

    def log(self, rec) -> None:
        import rerun as rr

        if not self._series:
            return
        t_max, lo, hi = self.bounds()
        e = self.entity
        W, H = PLOT_WIDTH, PLOT_HEIGHT
        frame = [[[0.0, 0.0], [0.0, H], [W, H]]]
        colors = [_AXIS_COLOR]
        labels_pos, labels = [], []
        for v in nice_ticks(lo, hi, 5):
            _, y = self.transform(0, v, t_max, lo, hi)
            frame.append([[0.0, float(y)], [W, float(y)]])
            colors.append(_GRID_COLOR)
            labels_pos.append([-8.0, float(y)])
            labels.append(f"{v:g}")
        for s in nice_ticks(0, max(1, t_max), 6):
            if s != int(s):
                continue
            x, _ = self.transform(s, lo, t_max, lo, hi)
            frame.append([[float(x), H], [float(x), H + 10.0]])
            colors.append(_AXIS_COLOR)
            labels_pos.append([float(x), H + 22.0])
            labels.append(f"{int(s)}")
        labels_pos.append([W / 2, H + 48.0])
        labels.append("step")
        if self.y_label:
            labels_pos.append([W / 2, -22.0])
            labels.append(self.y_label)
        if self.zero_line and lo < 0 < hi:
            _, y0 = self.transform(0, 0.0, t_max, lo, hi)
            frame.append([[0.0, float(y0)], [W, float(y0)]])
            colors.append((200, 200, 200))
        rec.log(f"{e}/frame", rr.LineStrips2D(frame, colors=colors, radii=rr.Radius.ui_points(0.8)))
        rec.log(f"{e}/ticks", rr.Points2D(labels_pos, labels=labels, radii=rr.Radius.ui_points(0.1),
                                          colors=[_AXIS_COLOR], show_labels=True))
        strips, colors_s, legend, legend_labels = [], [], [], []
        for key in self._order:
            ts, vs, color = self._series[key]
            tt, vv = self._thin(ts, vs)
            x, y = self.transform(tt, vv, t_max, lo, hi)
            strips.append(np.stack([x, y], axis=1))
            colors_s.append(color)
            legend_labels.append(f"{self._labels[key]} {vv[-1]:.3f}")
        # The legend: each series' label and newest value right of the plot, in the order of
        # the newest values, pushed apart so that no two labels overlap.
        ys = _spread([pts[-1, 1] for pts in strips], gap=40.0)
        legend = [[W + 14.0, y] for y in ys]
        colors_arr = np.asarray(colors_s, dtype=np.uint8)
        # One entity for every series (a log call costs about as much as its data here).
        rec.log(f"{e}/series", rr.LineStrips2D(strips, colors=colors_arr, radii=rr.Radius.ui_points(1.5)),
                rr.Points2D(legend, labels=legend_labels, colors=colors_arr, radii=rr.Radius.ui_points(3.0),
                            show_labels=True))


def _spread(ys: list[float], gap: float) -> list[float]:
    """``ys`` moved as little as needed for neighbours to be at least ``gap`` apart (order kept)."""
    order = sorted(range(len(ys)), key=lambda k: ys[k])
    out = list(map(float, ys))
    for prev, k in zip(order, order[1:]):
        out[k] = max(out[k], out[prev] + gap)
    return out
