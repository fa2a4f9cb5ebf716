"""Headless frames of an episode: a top view (terrain heights, obstacles, allowed area,
nominal path, trail, robot footprint and wheels) over a side view (terrain section along the
heading through the CG, body and wheels, with roll and pitch in its title).

The frame is rasterised with Pillow into an image whose static part (the terrain's colour
map, axes, ticks and labels, obstacles, nominal path) is drawn once per episode; a frame
copies it and draws what moves. No display, no GPU, no matplotlib figure: a frame costs
about a millisecond on one core (``python -m rough_terrain_env.envs.rendering`` measures it).
The layout is the one the matplotlib renderer of earlier versions had (the same panels at the
same pixels, the same colours), so a robot or an obstacle is where it used to be.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from functools import lru_cache
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray
from PIL import Image, ImageDraw, ImageFont

#: Frame size in pixels (width, height); both even, as video encoders want.
FRAME_SIZE = (640, 480)

#: ``heights(x, y)``: terrain heights at the points (x[k], y[k]), None before a reset.
TerrainHeights = Callable[[NDArray[np.float64], NDArray[np.float64]], NDArray[np.float64] | None]

# Figure fractions of the panels' boxes (matplotlib's subplots_adjust and a 3:1 grid with
# hspace 0.3 of the earlier renderer), before each box shrinks to its data's aspect.
_LEFT, _RIGHT, _TOP, _BOTTOM = 0.09, 0.97, 0.95, 0.08
_HEIGHT_RATIOS = (3.0, 1.0)
_HSPACE = 0.3
#: Half-length of the side view's section along the heading, m; height of its window, m.
SIDE_REACH = 1.2
SIDE_HEIGHT = 0.6
#: Wheel marker radius in the top view, m.
WHEEL_MARK = 0.025

_WHITE = (255, 255, 255)
_BLACK = (0, 0, 0)
_RED = (214, 39, 40)  # matplotlib's tab:red
_BLUE = (31, 119, 180)  # tab:blue
_ORANGE = (255, 127, 14)  # tab:orange
_GROUND = (153, 153, 153)  # "0.6"
_BODY = (77, 77, 77)  # "0.3"
_FOOTPRINT = (51, 51, 51)  # "0.2"


@lru_cache(maxsize=1)
def _terrain_lut() -> NDArray[np.uint8]:
    """matplotlib's ``terrain`` colour map as a 256-entry RGB table (computed once)."""
    from matplotlib import colormaps

    rgba = colormaps["terrain"](np.linspace(0.0, 1.0, 256))
    lut: NDArray[np.uint8] = np.round(rgba[:, :3] * 255).astype(np.uint8)
    return lut


@lru_cache(maxsize=4)
def _font(size: int) -> Any:
    return ImageFont.load_default(size=size)


def _panel_boxes() -> tuple[tuple[float, float, float, float], tuple[float, float, float, float]]:
    """(left, top, width, height) in pixels of the top and the side panels' full boxes."""
    w, h = FRAME_SIZE
    left, width = _LEFT * w, (_RIGHT - _LEFT) * w
    top, total = (1.0 - _TOP) * h, (_TOP - _BOTTOM) * h
    r_top, r_side = _HEIGHT_RATIOS
    unit = total / (r_top + r_side + _HSPACE * (r_top + r_side) / 2.0)
    gap = _HSPACE * unit * (r_top + r_side) / 2.0
    h_top, h_side = r_top * unit, r_side * unit
    return (left, top, width, h_top), (left, top + h_top + gap, width, h_side)


def _fit(box: tuple[float, float, float, float], data_w: float, data_h: float) -> tuple[
    float, float, float, float
]:
    """The centred sub-box of ``box`` with the data's aspect (equal scales on both axes)."""
    left, top, width, height = box
    scale = min(width / data_w, height / data_h)
    w, h = data_w * scale, data_h * scale
    return left + (width - w) / 2.0, top + (height - h) / 2.0, w, h


def nice_ticks(lo: float, hi: float, target: int = 6) -> list[float]:
    """Round tick values in [lo, hi], about ``target`` of them (steps 1, 2, 2.5, 5 x 10^k)."""
    span = hi - lo
    if not span > 0:
        return [lo]
    raw = span / target
    mag = 10.0 ** math.floor(math.log10(raw))
    step = next(m * mag for m in (1.0, 2.0, 2.5, 5.0, 10.0) if m * mag >= raw)
    first = math.ceil(lo / step - 1e-9)
    ticks = []
    k = first
    while k * step <= hi + 1e-9 * step:
        ticks.append(round(k * step, 10))
        k += 1
    return ticks


def _label(value: float) -> str:
    text = f"{value:g}"
    return "0" if text == "-0" else text


class _Axes:
    """A panel: the pixel box of a data window, with its transform."""

    def __init__(
        self, box: tuple[float, float, float, float], xlim: tuple[float, float],
        ylim: tuple[float, float],
    ) -> None:
        self.left, self.top, self.width, self.height = box
        self.xlim, self.ylim = xlim, ylim
        self.sx = self.width / (xlim[1] - xlim[0])
        self.sy = self.height / (ylim[1] - ylim[0])

    def px(self, x: NDArray[np.float64] | float) -> Any:
        return self.left + (np.asarray(x) - self.xlim[0]) * self.sx

    def py(self, y: NDArray[np.float64] | float) -> Any:
        return self.top + (self.ylim[1] - np.asarray(y)) * self.sy

    def points(self, xy: NDArray[np.float64]) -> list[tuple[float, float]]:
        xs, ys = self.px(xy[:, 0]), self.py(xy[:, 1])
        return list(zip(xs.tolist(), ys.tolist(), strict=True))

    def bounds(self) -> tuple[int, int, int, int]:
        """Integer pixel bounds (x0, y0, x1, y1), x1 and y1 exclusive."""
        x0, y0 = int(round(self.left)), int(round(self.top))
        return x0, y0, int(round(self.left + self.width)), int(round(self.top + self.height))

    def frame(self, draw: ImageDraw.ImageDraw, xlabel: str, ylabel: str,
              image: Image.Image) -> None:
        """Spines, ticks with labels, axis labels."""
        x0, y0, x1, y1 = self.bounds()
        draw.rectangle((x0 - 1, y0 - 1, x1, y1), outline=_BLACK, width=1)
        font = _font(10)
        for t in nice_ticks(*self.xlim):
            x = float(self.px(t))
            draw.line((x, y1, x, y1 + 3), fill=_BLACK)
            draw.text((x, y1 + 4), _label(t), fill=_BLACK, font=font, anchor="mt")
        for t in nice_ticks(*self.ylim, target=4 if self.height < 150 else 6):
            y = float(self.py(t))
            draw.line((x0 - 4, y, x0 - 1, y), fill=_BLACK)
            draw.text((x0 - 6, y), _label(t), fill=_BLACK, font=font, anchor="rm")
        draw.text(((x0 + x1) / 2, y1 + 16), xlabel, fill=_BLACK, font=font, anchor="mt")
        # The y label, rotated: drawn on its own strip and pasted.
        strip = Image.new("RGB", (int(font.getlength(ylabel)) + 4, 14), _WHITE)
        ImageDraw.Draw(strip).text((2, 1), ylabel, fill=_BLACK, font=font)
        rotated = strip.rotate(90, expand=True)
        image.paste(rotated, (max(0, x0 - 44), int((y0 + y1) / 2 - rotated.height / 2)))


def _dashed(
    draw: ImageDraw.ImageDraw, pts: NDArray[np.float64], fill: tuple[int, int, int],
    width: int, on: float = 6.0, off: float = 3.0,
) -> None:
    """A dashed polyline through pixel points ``pts`` (K, 2)."""
    seg = np.diff(pts, axis=0)
    lengths = np.hypot(seg[:, 0], seg[:, 1])
    s = np.concatenate([[0.0], np.cumsum(lengths)])
    total = float(s[-1])
    if total <= 0:
        return
    start = 0.0
    while start < total:
        stop = min(start + on, total)
        grid = np.linspace(start, stop, max(2, int((stop - start) / 2) + 2))
        xs = np.interp(grid, s, pts[:, 0])
        ys = np.interp(grid, s, pts[:, 1])
        draw.line(list(zip(xs.tolist(), ys.tolist(), strict=True)), fill=fill, width=width)
        start += on + off


class Renderer:
    """Draws frames for one environment whose terrain ``heights`` samples."""

    def __init__(self, heights: TerrainHeights) -> None:
        self._heights_at = heights
        self._top_box, self._side_box = _panel_boxes()
        self._background: Image.Image | None = None
        self._top: _Axes | None = None
        self._key: tuple[Any, ...] | None = None
        self._side = _Axes(_fit(self._side_box, 2 * SIDE_REACH, SIDE_HEIGHT),
                           (-SIDE_REACH, SIDE_REACH), (0.0, SIDE_HEIGHT))
        self._side_px = self._side.bounds()
        self._u = np.linspace(-SIDE_REACH, SIDE_REACH, 241)

    def new_episode(self) -> None:
        """Forgets the static picture (a new episode may have a new terrain and obstacle)."""
        self._background = None

    def _sample(self, x: NDArray[np.float64], y: NDArray[np.float64]) -> NDArray[np.float64]:
        z = self._heights_at(np.ascontiguousarray(x.ravel()), np.ascontiguousarray(y.ravel()))
        return np.zeros(x.shape) if z is None else np.asarray(z).reshape(x.shape)

    def _static(self, state: dict[str, Any]) -> Image.Image:
        """The episode's static picture: terrain colours, obstacles, nominal path, axes."""
        x0, x1, y0, y1 = (float(v) for v in state["area"])
        key = (x0, x1, y0, y1, repr(state["obstacles"]), len(state["nominal_path"]))
        if self._background is not None and key == self._key:
            return self._background
        top = _Axes(_fit(self._top_box, x1 - x0, y1 - y0), (x0, x1), (y0, y1))
        bx0, by0, bx1, by1 = top.bounds()
        nx, ny = bx1 - bx0, by1 - by0
        # Heights at the pixel centres, rows from the top (y1) down.
        gx = x0 + (np.arange(nx) + 0.5) / nx * (x1 - x0)
        gy = y1 - (np.arange(ny) + 0.5) / ny * (y1 - y0)
        heights = self._sample(*np.meshgrid(gx, gy))
        lo, hi = float(heights.min()), float(heights.max())
        span = max(hi - lo, 1e-3)
        vmin, vmax = lo - 0.1 * span, hi + 0.1 * span
        index = np.clip(((heights - vmin) / (vmax - vmin) * 255.0).round(), 0, 255)
        canvas = np.full((FRAME_SIZE[1], FRAME_SIZE[0], 3), 255, dtype=np.uint8)
        canvas[by0:by1, bx0:bx1] = _terrain_lut()[index.astype(np.intp)]
        image = Image.fromarray(canvas)
        draw = ImageDraw.Draw(image, "RGBA")
        for rect, height in state["obstacles"]:
            ox0, ox1, oy0, oy1 = rect
            oy0, oy1 = max(oy0, y0), min(oy1, y1)
            colour = _RED if height > 0 else _BLUE
            box = (float(top.px(ox0)), float(top.py(oy1)), float(top.px(ox1)),
                   float(top.py(oy0)))
            draw.rectangle(box, fill=(*colour, 153), outline=_BLACK)
        if state["nominal_path"]:
            path = np.asarray(state["nominal_path"], dtype=np.float64)
            pix = np.column_stack([top.px(path[:, 0]), top.py(path[:, 1])])
            _dashed(draw, pix, _WHITE, 2)
        # The panels outside their boxes are white: what spills over (obstacles beyond the
        # area) is cut as a plot clips it.
        plain = ImageDraw.Draw(image)
        fw, fh = FRAME_SIZE
        for rect in ((0, 0, fw, by0 - 1), (0, by1, fw, fh), (0, 0, bx0 - 1, fh),
                     (bx1, 0, fw, fh)):
            if rect[2] > rect[0] and rect[3] > rect[1]:
                plain.rectangle(rect, fill=_WHITE)
        top.frame(plain, "x (m)", "y (m)", image)
        sx0, sy0, sx1, sy1 = self._side_px
        plain.text(((sx0 + sx1) / 2, sy1 + 16), "along heading (m)", fill=_BLACK,
                   font=_font(10), anchor="mt")
        self._background, self._top, self._key = image, top, key
        return image

    def frame(
        self, state: dict[str, Any], trail: Sequence[tuple[float, float]]
    ) -> NDArray[np.uint8]:
        """The RGB frame (H, W, 3) of ``state`` (the core's render state)."""
        image = self._static(state).copy()
        top = self._top
        assert top is not None
        draw = ImageDraw.Draw(image, "RGBA")
        bx0, by0, bx1, by1 = top.bounds()
        if len(trail) > 1:
            t = np.asarray(trail, dtype=np.float64)
            draw.line(top.points(t), fill=_ORANGE, width=2, joint="curve")
        draw.polygon(top.points(np.asarray(state["footprint"], dtype=np.float64)[:, :2]),
                     fill=(*_FOOTPRINT, 204), outline=_BLACK)
        r = WHEEL_MARK * top.sx
        for wx, wy, _ in state["wheels"]:
            cx, cy = float(top.px(wx)), float(top.py(wy))
            draw.ellipse((cx - r, cy - r, cx + r, cy + r), fill=_BLACK)
        # Whatever the moving parts drew outside the top panel is cut.
        plain = ImageDraw.Draw(image)
        self._restore_margins(image, top)
        plain.text(((bx0 + bx1) / 2, by0 - 4), f"t = {state['time']:.2f} s", fill=_BLACK,
                   font=_font(11), anchor="mb")
        self._draw_side(image, plain, state)
        frame: NDArray[np.uint8] = np.asarray(image)
        return frame

    def _restore_margins(self, image: Image.Image, top: _Axes) -> None:
        """Puts back the static picture around the top panel (a robot leaving the area is
        clipped at the panel's edge)."""
        assert self._background is not None
        bx0, by0, bx1, by1 = top.bounds()
        fw, fh = FRAME_SIZE
        for rect in ((0, 0, fw, by0 - 1), (0, by1 + 1, fw, self._side_px[1] - 1),
                     (0, by0 - 1, bx0 - 1, by1 + 1), (bx1 + 1, by0 - 1, fw, by1 + 1)):
            if rect[2] > rect[0] and rect[3] > rect[1]:
                image.paste(self._background.crop(rect), rect[:2])

    def _draw_side(self, image: Image.Image, draw: ImageDraw.ImageDraw,
                   state: dict[str, Any]) -> None:
        px, py, pz = state["position"]
        roll, pitch, yaw = state["euler"]
        c, s = math.cos(yaw), math.sin(yaw)
        u = self._u
        ground = self._sample(px + u * c, py + u * s)
        z_lo = float(min(ground.min(), pz - 0.25)) - 0.02
        panel = (self._side.left, self._side.top, self._side.width, self._side.height)
        ax = _Axes(panel, (-SIDE_REACH, SIDE_REACH), (z_lo, z_lo + SIDE_HEIGHT))
        x0, y0, x1, y1 = self._side_px
        draw.rectangle((x0, y0, x1 - 1, y1 - 1), fill=_WHITE)
        gx, gy = ax.px(u), ax.py(ground)
        base = float(ax.py(ground.min() - 0.1))
        poly = [(float(gx[0]), base), *zip(gx.tolist(), gy.tolist(), strict=True),
                (float(gx[-1]), base)]
        side = ImageDraw.Draw(image, "RGBA")
        side.polygon(poly, fill=_GROUND)
        side.line(list(zip(gx.tolist(), gy.tolist(), strict=True)), fill=_BLACK, width=1)
        fp = np.asarray(state["footprint"], dtype=np.float64)
        length = float(np.hypot(*(fp[0, :2] - fp[3, :2])))
        cp, sp = math.cos(pitch), math.sin(pitch)
        box = np.array(
            [[-length / 2, -0.03], [length / 2, -0.03], [length / 2, 0.05], [-length / 2, 0.05]]
        )
        body = np.column_stack([box[:, 0] * cp + box[:, 1] * sp,
                                -box[:, 0] * sp + box[:, 1] * cp + pz])
        side.polygon(ax.points(body), fill=_BODY, outline=_BLACK)
        rw = state["wheel_radius"] * ax.sx
        for wx, wy, wz in state["wheels"]:
            along = (wx - px) * c + (wy - py) * s
            cx, cy = float(ax.px(along)), float(ax.py(wz))
            side.ellipse((cx - rw, cy - rw, cx + rw, cy + rw), outline=_BLACK, width=1)
        # Clip to the panel: white beyond its box, then the frame and ticks.
        fw = FRAME_SIZE[0]
        for rect in ((0, y0 - 30, fw, y0 - 1), (0, y1, fw, y1 + 14), (0, y0 - 1, x0 - 1, y1),
                     (x1, y0 - 1, fw, y1)):
            draw.rectangle(rect, fill=_WHITE)
        ax.frame(draw, "", "z (m)", image)
        draw.text(((x0 + x1) / 2, y0 - 4),
                  f"roll {math.degrees(roll):+.1f} deg, pitch {math.degrees(pitch):+.1f} deg",
                  fill=_BLACK, font=_font(11), anchor="mb")

    def close(self) -> None:
        """Drops the cached picture."""
        self._background = None


#: Video file types :func:`write_video` writes, best first (MP4 needs imageio's ffmpeg).
VIDEO_SUFFIXES = (".mp4", ".gif")


def video_suffix() -> str:
    """The best video type available here: ``.mp4`` where imageio and its ffmpeg are
    installed (``pip install imageio[ffmpeg]``, or moviepy), else ``.gif`` (Pillow)."""
    try:
        import imageio.v2  # noqa: F401
        import imageio_ffmpeg  # type: ignore[import-untyped]  # noqa: F401
    except ImportError:
        return ".gif"
    return ".mp4"


def write_video(path: str | Path, frames: Sequence[NDArray[np.uint8]], fps: int = 50,
                suffix: str | None = None) -> Path:
    """Writes ``frames`` (H, W, 3 each) as a video at ``fps``; ``path`` gets ``suffix``
    (default: :func:`video_suffix`) unless it already ends in one of :data:`VIDEO_SUFFIXES`.
    Written to a temporary name and renamed, so an interruption leaves no partial file."""
    from rough_terrain_env.analysis._files import replace_atomically

    if not frames:
        raise ValueError("no frames to write")
    target = Path(path)
    if target.suffix.lower() not in VIDEO_SUFFIXES:
        target = target.with_name(target.name + (suffix or video_suffix()))
    kind = target.suffix.lower()

    def write(tmp: Path) -> None:
        if kind == ".mp4":
            import imageio.v2 as imageio

            with imageio.get_writer(tmp, format="FFMPEG", mode="I", fps=fps, codec="libx264",
                                    macro_block_size=1, ffmpeg_log_level="error") as w:
                for f in frames:
                    w.append_data(f)  # type: ignore[attr-defined]
        else:
            images = [Image.fromarray(f) for f in frames]
            images[0].save(tmp, format="GIF", save_all=True, append_images=images[1:],
                           duration=max(20, round(1000 / fps)), loop=0)

    return replace_atomically(target, write)


def _measure(frames: int = 250) -> dict[str, float]:
    """Frames per second of ``render()`` on Braking-v0 episodes on this core (the render calls
    only, the first frame of each episode, which draws its terrain, included)."""
    import time

    import gymnasium as gym

    import rough_terrain_env  # noqa: F401 (registers the IDs)

    env: Any = gym.make("RoughTerrain/Braking-v0", render_mode="rgb_array").unwrapped
    env.reset(seed=0)
    seconds = 0.0
    for _ in range(frames):
        t0 = time.perf_counter()
        env.render()
        seconds += time.perf_counter() - t0
        *_, term, trunc, _ = env.step(np.array([0.3, 0.2], dtype=np.float32))
        if term or trunc:
            env.reset()
    env.close()
    return {"frames": frames, "seconds": seconds, "frames_per_second": frames / seconds}


if __name__ == "__main__":
    print(_measure())
