"""The matplotlib renderer the environments used before the rasteriser of
:mod:`rough_terrain_env.envs.rendering` (0.22 s a frame): kept here as the reference its
pictures are compared against (tests/test_rendering.py).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray

#: Frame size in pixels (width, height); both even, as video encoders want.
FRAME_SIZE = (640, 480)
_DPI = 80

#: ``heights(x, y)``: terrain heights at the points (x[k], y[k]), None before a reset.
TerrainHeights = Callable[[NDArray[np.float64], NDArray[np.float64]], NDArray[np.float64] | None]


class Renderer:
    """Draws frames for one environment whose terrain ``heights`` samples."""

    def __init__(self, heights: TerrainHeights) -> None:
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from matplotlib.figure import Figure

        self._heights_at = heights
        w, h = FRAME_SIZE
        self._fig = Figure(figsize=(w / _DPI, h / _DPI), dpi=_DPI)
        self._canvas = FigureCanvasAgg(self._fig)
        grid = self._fig.add_gridspec(2, 1, height_ratios=[3, 1], hspace=0.3)
        self._top = self._fig.add_subplot(grid[0])
        self._side = self._fig.add_subplot(grid[1])
        self._fig.subplots_adjust(left=0.09, right=0.97, top=0.95, bottom=0.08)
        self._heights: NDArray[np.float64] | None = None
        self._extent: tuple[float, float, float, float] | None = None

    def new_episode(self) -> None:
        """Forgets the cached terrain image (a new episode may have a new terrain)."""
        self._heights = None

    def _sample(self, x: NDArray[np.float64], y: NDArray[np.float64]) -> NDArray[np.float64]:
        z = self._heights_at(np.ascontiguousarray(x.ravel()), np.ascontiguousarray(y.ravel()))
        return np.zeros(x.shape) if z is None else z.reshape(x.shape)

    def _terrain(
        self, area: Sequence[float]
    ) -> tuple[NDArray[np.float64], tuple[float, float, float, float]]:
        if self._heights is None or self._extent is None:
            x0, x1, y0, y1 = (float(v) for v in area)
            nx = 200
            ny = max(2, int(round(nx * (y1 - y0) / (x1 - x0))))
            gx, gy = np.meshgrid(np.linspace(x0, x1, nx), np.linspace(y0, y1, ny))
            self._heights = self._sample(gx, gy)
            self._extent = (x0, x1, y0, y1)
        return self._heights, self._extent

    def frame(
        self, state: dict[str, Any], trail: Sequence[tuple[float, float]]
    ) -> NDArray[np.uint8]:
        """The RGB frame (H, W, 3) of ``state`` (the core's render state)."""
        from matplotlib.patches import Circle, Polygon, Rectangle

        top, side = self._top, self._side
        top.clear()
        side.clear()
        heights, extent = self._terrain(state["area"])
        x0, x1, y0, y1 = extent
        span = max(float(np.ptp(heights)), 1e-3)
        top.imshow(
            heights,
            origin="lower",
            extent=extent,
            cmap="terrain",
            vmin=float(heights.min()) - 0.1 * span,
            vmax=float(heights.max()) + 0.1 * span,
            interpolation="bilinear",
        )
        for rect, height in state["obstacles"]:
            ox0, ox1, oy0, oy1 = rect
            oy0, oy1 = max(oy0, y0), min(oy1, y1)
            colour = "tab:red" if height > 0 else "tab:blue"
            top.add_patch(Rectangle((ox0, oy0), ox1 - ox0, oy1 - oy0, fc=colour, ec="k", alpha=0.6))
        if state["nominal_path"]:
            path = np.asarray(state["nominal_path"])
            top.plot(path[:, 0], path[:, 1], "w--", lw=1.2, label="nominal path")
        if len(trail) > 1:
            t = np.asarray(trail)
            top.plot(t[:, 0], t[:, 1], color="tab:orange", lw=1.5, label="path")
        top.add_patch(Polygon(np.asarray(state["footprint"]), fc="0.2", ec="k", alpha=0.8))
        for wx, wy, _ in state["wheels"]:
            top.add_patch(Circle((wx, wy), 0.025, fc="k"))
        top.set_xlim(x0, x1)
        top.set_ylim(y0, y1)
        top.set_aspect("equal")
        top.set_xlabel("x (m)")
        top.set_ylabel("y (m)")
        top.set_title(f"t = {state['time']:.2f} s", fontsize=9)

        # Side view: the section along the heading through the CG.
        px, py, pz = state["position"]
        roll, pitch, yaw = state["euler"]
        c, s = math.cos(yaw), math.sin(yaw)
        reach = 1.2
        u = np.linspace(-reach, reach, 241)
        ground = self._sample(px + u * c, py + u * s)
        side.fill_between(u, ground, ground.min() - 0.1, color="0.6")
        side.plot(u, ground, "k", lw=1)
        # Body outline: a box through the CG pitched by `pitch` (nose down for pitch > 0).
        fp = np.asarray(state["footprint"])
        length = float(np.hypot(*(fp[0] - fp[3])))
        r = state["wheel_radius"]
        cp, sp = math.cos(pitch), math.sin(pitch)
        box = np.array(
            [[-length / 2, -0.03], [length / 2, -0.03], [length / 2, 0.05], [-length / 2, 0.05]]
        )
        body = np.column_stack([box[:, 0] * cp + box[:, 1] * sp, -box[:, 0] * sp + box[:, 1] * cp])
        side.add_patch(Polygon(body + [0.0, pz], fc="0.3", ec="k"))
        for wx, wy, wz in state["wheels"]:
            along = (wx - px) * c + (wy - py) * s
            side.add_patch(Circle((along, wz), r, fc="none", ec="k", lw=1.2))
        side.set_xlim(-reach, reach)
        z_lo = float(min(ground.min(), pz - 0.25))
        side.set_ylim(z_lo - 0.02, z_lo + 0.6)
        side.set_aspect("equal")
        side.set_xlabel("along heading (m)")
        side.set_ylabel("z (m)")
        side.set_title(
            f"roll {math.degrees(roll):+.1f} deg, pitch {math.degrees(pitch):+.1f} deg", fontsize=9
        )

        self._canvas.draw()
        rgba = np.asarray(self._canvas.buffer_rgba())
        frame: NDArray[np.uint8] = np.ascontiguousarray(rgba[:, :, :3])
        return frame

    def close(self) -> None:
        """Drops the figure."""
        self._fig.clear()
