"""Animated GIF of one run: the robot's body and wheels, its heading, trail and the reference.

Frames are taken at simulated times 0, Δ, 2Δ, … with Δ = max(speed/fps, t_end/(max_frames − 1)),
so a 10 s run at the defaults (20 frames/s, real time) has 201 frames or fewer; each frame shows
the nearest earlier sample. Frames are rendered by blitting on an Agg canvas (the static axes
once, the moving artists per frame) and written with Pillow, as ``matplotlib.animation.
PillowWriter`` does, to a temporary file next to ``path`` that is then renamed into place, so a
reader never sees half a file.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from matplotlib.axes import Axes
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Polygon
from matplotlib.text import Text
from PIL import Image

from ddmr.sim.results import SimResult

__all__ = ["frame_indices", "robot_outline", "write_gif"]

_TRAIL_POINTS = 2000  # most trail/reference vertices drawn per frame


def frame_indices(result: SimResult, *, fps: float = 20.0, speed: float = 1.0,
                  max_frames: int = 201) -> np.ndarray:
    """Row index of each frame: samples at simulated times k Δ, Δ = max(speed/fps,
    t_end/(max_frames − 1)) [s], k = 0 … floor(t_end/Δ)."""
    if not (fps > 0 and speed > 0 and max_frames >= 2):
        raise ValueError("fps and speed must be positive and max_frames at least 2")
    t = result.t
    t_end = float(t[-1] - t[0])
    if t_end <= 0.0:
        return np.zeros(1, dtype=np.int64)
    step = max(speed / fps, t_end / (max_frames - 1))
    n = int(math.floor(t_end / step + 1e-9)) + 1
    times = t[0] + step * np.arange(n)
    idx = np.searchsorted(t, times + 1e-9 * step, side="right") - 1
    return np.clip(idx, 0, t.size - 1).astype(np.int64)


def robot_outline(x: float, y: float, theta: float, D: float, r: float,
                  a: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """World-frame vertices [m] (4×2 each) of the body and the right and left wheels of a robot
    with axle centre (x, y), heading θ [rad], half-track D, wheel radius r and centre-of-mass
    offset a [m]. The body reaches 0.6 D beyond the axle and the centre of mass."""
    front, rear = 0.6 * D + max(a, 0.0), -0.6 * D + min(a, 0.0)
    body = np.array([[rear, -0.8 * D], [front, -0.8 * D], [front, 0.8 * D], [rear, 0.8 * D]])
    half_w = 0.12 * D
    wheel = np.array([[-r, -half_w], [r, -half_w], [r, half_w], [-r, half_w]])
    right = wheel + np.array([0.0, -D])
    left = wheel + np.array([0.0, D])
    c, s = math.cos(theta), math.sin(theta)
    rot = np.array([[c, -s], [s, c]])
    return tuple(p @ rot.T + np.array([x, y]) for p in (body, right, left))  # type: ignore


def _decimate(n: int) -> int:
    return max(1, n // _TRAIL_POINTS)


@dataclass
class _Scene:
    """The figure of an animation and its moving artists."""

    fig: Figure
    ax: Axes
    body: Polygon
    wheel_r: Polygon
    wheel_l: Polygon
    heading: Line2D
    trail: Line2D
    clock: Text
    ref_point: Line2D | None

    @property
    def moving(self) -> list:
        artists = [self.trail, self.body, self.wheel_r, self.wheel_l, self.heading, self.clock]
        return artists + ([self.ref_point] if self.ref_point is not None else [])


def _limits(values: list[np.ndarray], reach: float) -> tuple[float, float]:
    return (min(float(np.nanmin(v)) for v in values) - reach,
            max(float(np.nanmax(v)) for v in values) + reach)


def _scene(result: SimResult, dpi: int) -> _Scene:
    """The static figure (axes, reference path, legend) and the artists each frame moves."""
    x, y = result.signal("x"), result.signal("y")
    p = result.scenario.robot
    has_ref = result.has("x_d") and result.has("y_d")
    xs, ys = [x], [y]
    if has_ref:
        xs.append(result.signal("x_d"))
        ys.append(result.signal("y_d"))
    reach = 0.6 * p.D + abs(p.a) + 0.2
    fig = Figure(figsize=(5.0, 5.0), dpi=dpi, layout="constrained")
    FigureCanvasAgg(fig)
    ax = fig.add_subplot()
    ax.set_xlim(*_limits(xs, reach))
    ax.set_ylim(*_limits(ys, reach))
    ax.set_aspect("equal", adjustable="box")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.grid(True, alpha=0.35)
    ax.set_title(result.scenario.name or "run")
    ref_point = None
    if has_ref:
        d = _decimate(xs[1].size)
        ax.plot(xs[1][::d], ys[1][::d], "k--", lw=1.0, label="reference")
        (ref_point,) = ax.plot([], [], "s", color="k", mfc="none", ms=6, label="reference point")
    (trail_line,) = ax.plot([], [], color="C0", lw=1.3, label="trail")
    body = Polygon(np.zeros((4, 2)), closed=True, fc="C0", ec="k", alpha=0.35)
    wheel_r = Polygon(np.zeros((4, 2)), closed=True, fc="0.2", ec="k")
    wheel_l = Polygon(np.zeros((4, 2)), closed=True, fc="0.2", ec="k")
    for patch in (body, wheel_r, wheel_l):
        ax.add_patch(patch)
    (heading,) = ax.plot([], [], color="C3", lw=2.0, label="heading")
    clock = ax.text(0.02, 0.97, "", transform=ax.transAxes, va="top", fontsize=9)
    ax.legend(loc="lower right", fontsize=7, framealpha=0.8)
    return _Scene(fig, ax, body, wheel_r, wheel_l, heading, trail_line, clock, ref_point)


def _frames(result: SimResult, scene: _Scene, idx: np.ndarray, trail: bool) -> list:
    """One palette image per index in ``idx``. Static parts are drawn once; each frame restores
    them and draws only the moving artists (blitting, ~50× faster than full redraws)."""
    x, y, th = result.signal("x"), result.signal("y"), result.signal("theta")
    p = result.scenario.robot
    has_ref = scene.ref_point is not None
    xd, yd = (result.signal("x_d"), result.signal("y_d")) if has_ref else (None, None)
    d_trail = _decimate(x.size)
    for artist in scene.moving:
        artist.set_animated(True)
    canvas = scene.fig.canvas
    canvas.draw()
    scene.fig.set_layout_engine("none")  # freeze the layout found by the first draw
    background = canvas.copy_from_bbox(scene.fig.bbox)
    nose = 0.6 * p.D + max(p.a, 0.0) + 0.15
    frames = []
    for k in (int(i) for i in idx):
        b, wr, wl = robot_outline(x[k], y[k], th[k], p.D, p.r, p.a)
        scene.body.set_xy(b)
        scene.wheel_r.set_xy(wr)
        scene.wheel_l.set_xy(wl)
        scene.heading.set_data([x[k], x[k] + nose * math.cos(th[k])],
                               [y[k], y[k] + nose * math.sin(th[k])])
        if trail:
            scene.trail.set_data(np.append(x[:k + 1:d_trail], x[k]),
                                 np.append(y[:k + 1:d_trail], y[k]))
        if has_ref:
            scene.ref_point.set_data([xd[k]], [yd[k]])
        scene.clock.set_text(f"t = {result.t[k]:.2f} s")
        canvas.restore_region(background)
        for artist in scene.moving:
            scene.ax.draw_artist(artist)
        rgba = np.asarray(canvas.buffer_rgba())
        frame = Image.fromarray(np.ascontiguousarray(rgba[..., :3]), "RGB")
        # fast octree palette per frame (Pillow's default median cut is ~8× slower)
        frames.append(frame.quantize(colors=255, method=Image.Quantize.FASTOCTREE,
                                     dither=Image.Dither.NONE))
    return frames


def write_gif(result: SimResult, path: str | os.PathLike, *, fps: float = 20.0,
              speed: float = 1.0, trail: bool = True, max_frames: int = 201,
              dpi: int = 80) -> Path:
    """Animate ``result`` into the GIF ``path`` (atomically); returns the path.

    ``fps``: frames per second of the GIF; ``speed``: simulated seconds per real second;
    ``trail``: draw the path travelled so far; ``max_frames`` caps the frame count (the frame
    step grows to fit). Shows the body outline, both wheels, the heading, the reference path
    and the current reference point when the run has one, and the time.
    """
    path = Path(path)
    idx = frame_indices(result, fps=fps, speed=speed, max_frames=max_frames)
    frames = _frames(result, _scene(result, dpi), idx, trail)
    tmp = path.with_name(f".{path.stem}.{os.getpid()}.tmp.gif")
    try:
        frames[0].save(tmp, format="GIF", save_all=True, append_images=frames[1:],
                       duration=max(1, int(round(1000.0 / fps))), loop=0)
        os.replace(tmp, path)
    finally:
        if tmp.exists():
            tmp.unlink()
    return path
