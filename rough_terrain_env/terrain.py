"""Rigid terrain: heightfields, fractal generators, the validation obstacles, wheel contact.

Everything is computed by the Rust core (``rust/rough-terrain-core/src/terrain``); this module
is a typed view over it. World frame: x, y horizontal, z up, metres. Heights are (ny, nx)
arrays: ``heights[j, i]`` is the height at ``(x0 + i * spacing, y0 + j * spacing)``.

Generators:

- :func:`midpoint_displacement`: the thesis's fractal midpoint displacement (section 2.3.2,
  eqs. 2.1-2.4) over one square with zero corners.
- :func:`densify`: the same method conditioned on a coarse grid of measured heights.
- :func:`spectral_surface`: fractional Brownian surfaces by spectral synthesis, whose fractal
  dimension holds by construction (the midpoint method's measured D is biased; see
  ``midpoint.rs``).
- :func:`estimate_fractal_dimension`: variogram estimate of D.

Obstacles (sections 3.2-3.5): :func:`bump`, :func:`ramp` and :func:`ditch`, on flat ground or on
a given heightfield, with their default sizes from the core's ``ObstacleParams``.

>>> hf = midpoint_displacement(4, 2.3, size=2.0, amplitude=0.05, seed=1)
>>> hf.shape, hf.spacing
((17, 17), 0.125)
>>> t = bump(1.0)
>>> float(t.height(1.05, 0.0))
0.038
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from functools import lru_cache
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from rough_terrain_env import _core

__all__ = [
    "FractalEstimate",
    "Heightfield",
    "Terrain",
    "WheelContact",
    "bump",
    "default_obstacle_sizes",
    "densify",
    "ditch",
    "estimate_fractal_dimension",
    "flat",
    "fractal_estimate",
    "midpoint_displacement",
    "ramp",
    "spectral_surface",
]

Vec3 = tuple[float, float, float]


@dataclass(frozen=True)
class WheelContact:
    """Contact patch of a wheel (a disc of radius r and width w) with the surface.

    The wheel is cut into N parallel vertical slices across its width (one when the width is
    0), each a spring of stiffness k/N for the tire stiffness k; slice j reaches p_j into the
    surface at the point P_j along the normal n_j (see ``contact.rs``). The patch aggregates
    them, continuously as slices enter or leave contact.

    Attributes:
        penetration: Mean depth (1/N)·Σ max(p_j, 0), m (> 0): the tire force is k times this,
            so level ground gives the depth itself and a feature under one edge a third of it
            (N = 3).
        point: Contact point (world), m: Σ p_j·P_j / Σ p_j.
        normal: Unit normal (world), normalize(Σ p_j·n_j), out of the surface (toward the
            wheel centre when that is above it).
    """

    penetration: float
    point: Vec3
    normal: Vec3


@dataclass(frozen=True)
class FractalEstimate:
    """A variogram fit ``S(h) = E[(z(p+h) - z(p))^2] ∝ h^(2H)``, ``D = 3 - H``.

    Attributes:
        fractal_dimension: The estimate of D.
        hurst: H, half the log-log slope.
        lags: Lags used, grid steps.
        structure: ``S(lag)`` for each lag, m².
    """

    fractal_dimension: float
    hurst: float
    lags: tuple[int, ...]
    structure: NDArray[np.float64]


def _pair(x: ArrayLike, y: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64], bool]:
    xa, ya = np.broadcast_arrays(np.asarray(x, dtype=np.float64), np.asarray(y, dtype=np.float64))
    scalar = xa.ndim == 0
    return np.asarray(xa, order="C"), np.asarray(ya, order="C"), scalar


class _SurfaceQueries:
    """Height, gradient, normal, section and wheel-contact queries shared by both surfaces."""

    _inner: Any

    def height(self, x: ArrayLike, y: ArrayLike) -> Any:
        """Height at (x, y), m.

        Args:
            x: x coordinates (a float or an array; broadcast against ``y``), m.
            y: y coordinates, m.

        Returns:
            A float for scalar inputs, else an array of the broadcast shape.
        """
        xa, ya, scalar = _pair(x, y)
        z = self._inner.height(xa, ya)
        return float(z) if scalar else z

    def gradient(self, x: ArrayLike, y: ArrayLike) -> NDArray[np.float64]:
        """Gradient (∂z/∂x, ∂z/∂y) at (x, y): an array of the broadcast shape plus a last axis
        of length 2. Where the surface has a kink, either side's gradient."""
        xa, ya, _ = _pair(x, y)
        result: NDArray[np.float64] = self._inner.gradient(xa, ya)
        return result

    def normal(self, x: ArrayLike, y: ArrayLike) -> NDArray[np.float64]:
        """Unit upward normal at (x, y): an array of the broadcast shape plus a last axis of
        length 3."""
        xa, ya, _ = _pair(x, y)
        result: NDArray[np.float64] = self._inner.normal(xa, ya)
        return result

    def section(
        self,
        origin: tuple[float, float],
        direction: tuple[float, float],
        s0: float,
        s1: float,
    ) -> NDArray[np.float64]:
        """Vertical section along the line ``origin + s * direction``, s in [s0, s1].

        Args:
            origin: A point of the line (x, y), m.
            direction: Unit horizontal direction (dx, dy).
            s0: Start of the range along the line, m.
            s1: End of the range, m (>= s0).

        Returns:
            An (n, 2) array of (s, z) points in non-decreasing s: every kink is a point, a
            vertical wall is two points with the same s.
        """
        result: NDArray[np.float64] = self._inner.section(
            (float(origin[0]), float(origin[1])), (float(direction[0]), float(direction[1])), s0, s1
        )
        return result

    def wheel_contact(
        self,
        centre: tuple[float, float, float],
        axle: tuple[float, float, float],
        radius: float,
        width: float,
        slices: int = 3,
    ) -> WheelContact | None:
        """Contact of a wheel with the surface, or ``None`` when airborne.

        Args:
            centre: Wheel centre (world), m.
            axle: Unit spin-axis direction (world); axle +y (left) gives heading +x.
            radius: Wheel radius, m.
            width: Wheel width, m.
            slices: Vertical sections across the width (odd, >= 3); a wheel of width 0 (a
                chassis point) is one section through its centre.

        Returns:
            The contact patch of the slices (see :class:`WheelContact` and ``contact.rs``).
        """
        c = self._inner.wheel_contact(
            tuple(float(v) for v in centre), tuple(float(v) for v in axle), radius, width, slices
        )
        if c is None:
            return None
        return WheelContact(penetration=c[0], point=c[1], normal=c[2])


class Heightfield(_SurfaceQueries):
    """A regular grid of heights with bilinear interpolation.

    Outside the grid the coordinates are clamped to the boundary: the edge heights extend
    outward (and the gradient component along a clamped axis is zero).

    Args:
        heights: (ny, nx) heights, m; ``heights[j, i]`` at ``(x0 + i*spacing, y0 + j*spacing)``.
        spacing: Grid spacing (both axes), m.
        origin: (x0, y0), m.

    Raises:
        ParameterError: For a grid smaller than 2 x 2, a non-finite height or a bad spacing.
    """

    __slots__ = ("_inner",)

    def __init__(
        self, heights: ArrayLike, spacing: float, origin: tuple[float, float] = (0.0, 0.0)
    ) -> None:
        z = np.asarray(heights, dtype=np.float64)
        if z.ndim != 2:
            raise ValueError(f"invalid `heights`: must be 2-D (ny, nx), got shape {z.shape}")
        self._inner = _core.Heightfield(z, spacing, (float(origin[0]), float(origin[1])))

    @classmethod
    def _wrap(cls, inner: Any) -> Heightfield:
        obj = cls.__new__(cls)
        obj._inner = inner
        return obj

    @property
    def heights(self) -> NDArray[np.float64]:
        """The heights, a new (ny, nx) array, m."""
        result: NDArray[np.float64] = self._inner.heights
        return result

    @property
    def spacing(self) -> float:
        """Grid spacing, m."""
        return float(self._inner.spacing)

    @property
    def origin(self) -> tuple[float, float]:
        """(x0, y0), the position of ``heights[0, 0]``, m."""
        x0, y0 = self._inner.origin
        return (x0, y0)

    @property
    def shape(self) -> tuple[int, int]:
        """(ny, nx)."""
        ny, nx = self._inner.shape
        return (ny, nx)

    @property
    def section_tolerance(self) -> float:
        """Largest gap between the surface and the chords of :meth:`section`, m."""
        return float(self._inner.section_tolerance)

    def with_section_tolerance(self, tolerance: float) -> Heightfield:
        """A copy whose sections meet another tolerance, m (> 0)."""
        return Heightfield._wrap(self._inner.with_section_tolerance(tolerance))

    def __repr__(self) -> str:
        ny, nx = self.shape
        return f"Heightfield({ny} x {nx}, spacing={self.spacing}, origin={self.origin})"


class Terrain(_SurfaceQueries):
    """Ground (a plane or a :class:`Heightfield`) plus obstacles added to its height.

    Obstacles lie across the x axis (the path runs along +x). Their edges are exact: a wall is
    a jump of the height, returned by :meth:`section` as two points with the same s. At a
    wall, :meth:`height` gives the upper value (the solid's top edge).

    Build with :func:`flat`, :meth:`plane`, :meth:`on` or the obstacle functions, then add more
    obstacles with :meth:`with_bump`, :meth:`with_ramp` and :meth:`with_ditch`.
    """

    __slots__ = ("_inner",)

    def __init__(self, inner: Any) -> None:
        self._inner = inner

    @classmethod
    def plane(cls, z0: float = 0.0, gradient: tuple[float, float] = (0.0, 0.0)) -> Terrain:
        """The plane ``z = z0 + gx x + gy y``."""
        return cls(_core.Terrain.plane(z0, (float(gradient[0]), float(gradient[1]))))

    @classmethod
    def on(cls, ground: Heightfield) -> Terrain:
        """A heightfield as ground, no obstacles."""
        return cls(_core.Terrain.on_heightfield(ground._inner))

    def with_bump(
        self,
        x_start: float,
        length: float | None = None,
        height: float | None = None,
        lateral: tuple[float, float] | None = None,
    ) -> Terrain:
        """A copy with an impulse bump: a rectangular block over x in [x_start, x_start+length].

        Args:
            x_start: Leading edge, m.
            length: Length along x, m (default: ``ObstacleParams`` bump, a 2x4 lying flat).
            height: Height, m (default: ``ObstacleParams``).
            lateral: (y_min, y_max) band, m, or ``None`` for an infinite extent.
        """
        d = default_obstacle_sizes()["bump"]
        return Terrain(
            self._inner.with_bump(
                x_start, _or(length, d["length"]), _or(height, d["height"]), lateral
            )
        )

    def with_ramp(
        self,
        x_start: float,
        length: float | None = None,
        height: float | None = None,
        lateral: tuple[float, float] | None = None,
    ) -> Terrain:
        """A copy with a ramp rising from 0 at x_start to ``height`` over ``length``, then a
        vertical drop-off (defaults from ``ObstacleParams``)."""
        d = default_obstacle_sizes()["ramp"]
        return Terrain(
            self._inner.with_ramp(
                x_start, _or(length, d["length"]), _or(height, d["height"]), lateral
            )
        )

    def with_ditch(
        self,
        x_start: float,
        width: float | None = None,
        depth: float | None = None,
        lateral: tuple[float, float] | None = None,
    ) -> Terrain:
        """A copy with a ditch (negative obstacle): a rectangular trench with vertical walls
        over x in (x_start, x_start + width) (defaults from ``ObstacleParams``)."""
        d = default_obstacle_sizes()["ditch"]
        return Terrain(
            self._inner.with_ditch(x_start, _or(width, d["width"]), _or(depth, d["depth"]), lateral)
        )

    @property
    def obstacles(self) -> list[tuple[str, float, float, tuple[float, float] | None]]:
        """Obstacles as (kind, x_start, x_end, lateral band or None), in the order added."""
        result: list[tuple[str, float, float, tuple[float, float] | None]] = self._inner.obstacles
        return result

    def __repr__(self) -> str:
        return f"Terrain(obstacles={self.obstacles!r})"


def _or(value: float | None, default: float) -> float:
    return default if value is None else value


@lru_cache(maxsize=1)
def _default_sizes() -> dict[str, dict[str, float]]:
    result: dict[str, dict[str, float]] = json.loads(_core.default_obstacle_params_json())
    return result


def default_obstacle_sizes() -> dict[str, dict[str, float]]:
    """The core's default obstacle sizes (``ObstacleParams``), m: ``{"bump": {"height",
    "length"}, "ramp": {"length", "height"}, "ditch": {"width", "depth"}}``. Each number's
    source and argument are in ``params.rs``."""
    return {k: dict(v) for k, v in _default_sizes().items()}


def flat() -> Terrain:
    """Flat ground at z = 0."""
    return Terrain.plane()


def _ground(ground: Heightfield | Terrain | None) -> Terrain:
    if ground is None:
        return flat()
    if isinstance(ground, Heightfield):
        return Terrain.on(ground)
    return ground


def bump(
    x_start: float,
    length: float | None = None,
    height: float | None = None,
    *,
    lateral: tuple[float, float] | None = None,
    ground: Heightfield | Terrain | None = None,
) -> Terrain:
    """An impulse bump (section 3.5.2) on flat ground or on ``ground``.

    Args:
        x_start: Leading edge, m.
        length: Length along x, m (default from ``ObstacleParams``).
        height: Height, m (default from ``ObstacleParams``).
        lateral: (y_min, y_max) band, m, or ``None`` for an infinite extent.
        ground: A heightfield or terrain to place it on (default: flat at z = 0).

    Raises:
        ParameterError: For a non-positive size (the message names the field, e.g.
            ``bump.height``).
    """
    return _ground(ground).with_bump(x_start, length, height, lateral)


def ramp(
    x_start: float,
    length: float | None = None,
    height: float | None = None,
    *,
    lateral: tuple[float, float] | None = None,
    ground: Heightfield | Terrain | None = None,
) -> Terrain:
    """A ramp with a vertical drop-off (section 3.5.3) on flat ground or on ``ground``.

    Args:
        x_start: Foot of the incline, m.
        length: Length of the incline, m (default from ``ObstacleParams``).
        height: Height of its top edge, m (default from ``ObstacleParams``).
        lateral: (y_min, y_max) band, m, or ``None`` for an infinite extent.
        ground: A heightfield or terrain to place it on (default: flat at z = 0).
    """
    return _ground(ground).with_ramp(x_start, length, height, lateral)


def ditch(
    x_start: float,
    width: float | None = None,
    depth: float | None = None,
    *,
    lateral: tuple[float, float] | None = None,
    ground: Heightfield | Terrain | None = None,
) -> Terrain:
    """A negative obstacle (section 3.5.1): a trench with vertical walls.

    Args:
        x_start: Near wall, m.
        width: Width along x, m (default from ``ObstacleParams``).
        depth: Depth, m (default from ``ObstacleParams``).
        lateral: (y_min, y_max) band, m, or ``None`` for an infinite extent.
        ground: A heightfield or terrain to place it in (default: flat at z = 0).
    """
    return _ground(ground).with_ditch(x_start, width, depth, lateral)


def midpoint_displacement(
    iterations: int, fractal_dimension: float, size: float, amplitude: float, seed: int
) -> Heightfield:
    """Fractal terrain by the thesis's midpoint displacement (eqs. 2.1-2.4).

    One square of side ``size`` with its four corners at height 0 is refined ``iterations``
    times: (2^N + 1)² points with spacing size / 2^N, origin (0, 0).

    Args:
        iterations: N, number of passes (0..12).
        fractal_dimension: D, 2 < D < 3 (H = 3 - D).
        size: Side of the square, m.
        amplitude: σ, the full width of the first pass's uniform noise, m; pass n uses
            σ / 2^((n-1) H).
        seed: Seed of the ChaCha8 generator: the same seed gives the same bits.

    Raises:
        ParameterError: Naming the field, e.g. for ``fractal_dimension=3.5``.
    """
    return Heightfield._wrap(
        _core.midpoint_displacement(iterations, fractal_dimension, size, amplitude, seed)
    )


def densify(
    coarse_heights: ArrayLike,
    spacing: float,
    iterations: int,
    fractal_dimension: float,
    amplitude: float,
    seed: int,
    origin: tuple[float, float] = (0.0, 0.0),
) -> Heightfield:
    """Densifies a coarse (L, K) grid of measured heights by midpoint displacement.

    The fine grid has spacing ``spacing / 2^N`` and ((L-1)·2^N + 1, (K-1)·2^N + 1) points; every
    coarse height is kept exactly, at fine index (2^N·j, 2^N·i).

    Args:
        coarse_heights: (L, K) heights, L, K >= 2, m.
        spacing: Coarse spacing, m.
        iterations: N, number of passes.
        fractal_dimension: D, 2 < D < 3.
        amplitude: σ, the full width of the first pass's noise, m.
        seed: Generator seed.
        origin: Position of ``coarse_heights[0, 0]``, m.
    """
    z = np.asarray(coarse_heights, dtype=np.float64)
    if z.ndim != 2:
        raise ValueError(f"invalid `coarse_heights`: must be 2-D, got shape {z.shape}")
    return Heightfield._wrap(
        _core.densify(
            z,
            spacing,
            iterations,
            fractal_dimension,
            amplitude,
            seed,
            (float(origin[0]), float(origin[1])),
        )
    )


def spectral_surface(
    n: int, fractal_dimension: float, size: float, rms: float, seed: int
) -> Heightfield:
    """A fractional Brownian surface by spectral synthesis (power spectrum ∝ |k|^-(2H+2)).

    Its fractal dimension holds by construction: the variogram of the grid values is the
    power law in expectation (aliasing and the waves longer than the grid are accounted for;
    see ``spectral.rs``).

    Args:
        n: Points per side (n x n grid, spacing size / (n - 1), origin (0, 0)).
        fractal_dimension: D, 2 < D < 3.
        size: Side of the square, m.
        rms: Root-mean-square height after the mean is removed, m.
        seed: Generator seed.
    """
    return Heightfield._wrap(_core.spectral_surface(n, fractal_dimension, size, rms, seed))


def fractal_estimate(
    heights: ArrayLike | Heightfield, spacing: float = 1.0, lags: list[int] | None = None
) -> FractalEstimate:
    """Variogram estimate of the fractal dimension, with the data it was fitted to.

    ``S(h)`` is pooled over lags along x and y; ln S is fitted against ln h by least squares
    over ``lags`` (default: 1, 2, 4, ... up to 16 grid steps and an eighth of the shorter side).

    Args:
        heights: (ny, nx) heights, or a :class:`Heightfield`.
        spacing: Grid spacing, m (does not change D).
        lags: Lags in grid steps, or ``None`` for the default.
    """
    if isinstance(heights, Heightfield):
        z, spacing = heights.heights, heights.spacing
    else:
        z = np.asarray(heights, dtype=np.float64)
    if z.ndim != 2:
        raise ValueError(f"invalid `heights`: must be 2-D (ny, nx), got shape {z.shape}")
    d, h, used, s = _core.estimate_fractal_dimension(z, spacing, lags)
    return FractalEstimate(fractal_dimension=d, hurst=h, lags=tuple(used), structure=s)


def estimate_fractal_dimension(heights: ArrayLike | Heightfield, spacing: float = 1.0) -> float:
    """The variogram estimate of D of :func:`fractal_estimate`, as a float."""
    return fractal_estimate(heights, spacing).fractal_dimension
