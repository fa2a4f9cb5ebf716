"""Terrain: heightfields, fractal generators, the estimator, obstacles and wheel contact."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.interpolate import RegularGridInterpolator

from rough_terrain_env import ParameterError
from rough_terrain_env import terrain as T

R = 0.061  # wheel radius, Table 3.1
W = 0.066  # wheel width, Table 3.1


def _bits(a: np.ndarray) -> np.ndarray:
    return np.ascontiguousarray(a).view(np.uint64)


@pytest.mark.parametrize("n", [0, 1, 3, 6])
def test_mpd_shape_spacing_and_zero_corners(n: int) -> None:
    hf = T.midpoint_displacement(n, 2.4, 3.0, 0.1, 5)
    side = 2**n + 1
    assert hf.shape == (side, side)
    assert hf.heights.shape == (side, side)
    assert hf.heights.dtype == np.float64
    assert hf.spacing == 3.0 / 2**n
    assert hf.origin == (0.0, 0.0)
    z = hf.heights
    assert z[0, 0] == z[0, -1] == z[-1, 0] == z[-1, -1] == 0.0


def test_mpd_is_deterministic_and_seed_dependent() -> None:
    a = T.midpoint_displacement(6, 2.3, 2.0, 0.05, 42).heights
    b = T.midpoint_displacement(6, 2.3, 2.0, 0.05, 42).heights
    c = T.midpoint_displacement(6, 2.3, 2.0, 0.05, 43).heights
    assert np.array_equal(_bits(a), _bits(b))
    assert np.count_nonzero(a != c) > 0.9 * a.size
    s1 = T.spectral_surface(65, 2.6, 1.0, 0.01, 3).heights
    s2 = T.spectral_surface(65, 2.6, 1.0, 0.01, 3).heights
    s3 = T.spectral_surface(65, 2.6, 1.0, 0.01, 4).heights
    assert np.array_equal(_bits(s1), _bits(s2))
    assert not np.array_equal(s1, s3)


def test_densify_keeps_the_coarse_heights() -> None:
    rng = np.random.default_rng(0)
    coarse = rng.normal(0.0, 0.1, size=(3, 5))
    n = 4
    hf = T.densify(coarse, 0.5, n, 2.5, 0.05, 9, origin=(1.0, -2.0))
    assert hf.shape == (2 * 2**n + 1, 4 * 2**n + 1)
    assert hf.spacing == 0.5 / 2**n
    assert hf.origin == (1.0, -2.0)
    np.testing.assert_array_equal(hf.heights[:: 2**n, :: 2**n], coarse)
    # The coarse points are also where the interpolant passes exactly.
    ys, xs = np.meshgrid(-2.0 + 0.5 * np.arange(3), 1.0 + 0.5 * np.arange(5), indexing="ij")
    np.testing.assert_allclose(hf.height(xs, ys), coarse, rtol=0, atol=1e-15)


def test_bad_inputs_raise_errors_naming_the_field() -> None:
    with pytest.raises(ParameterError, match="fractal_dimension.*3.5"):
        T.midpoint_displacement(4, 3.5, 1.0, 0.1, 0)
    with pytest.raises(ParameterError, match="size"):
        T.midpoint_displacement(4, 2.5, 0.0, 0.1, 0)
    with pytest.raises(ParameterError, match="amplitude"):
        T.midpoint_displacement(4, 2.5, 1.0, -0.1, 0)
    with pytest.raises(ParameterError, match="iterations"):
        T.midpoint_displacement(20, 2.5, 1.0, 0.1, 0)
    with pytest.raises(ParameterError, match="fractal_dimension"):
        T.densify(np.zeros((2, 2)), 1.0, 3, 2.0, 0.1, 0)
    with pytest.raises(ParameterError, match="rms"):
        T.spectral_surface(33, 2.5, 1.0, -1.0, 0)
    with pytest.raises(ParameterError, match="bump.height"):
        T.bump(1.0, 0.1, -0.02)
    with pytest.raises(ParameterError, match="ditch.width"):
        T.ditch(1.0, 0.0, 0.05)
    with pytest.raises(ParameterError, match="y_max"):
        T.ramp(1.0, lateral=(0.5, 0.1))
    with pytest.raises(ParameterError, match="heights"):
        T.Heightfield(np.array([[0.0, np.nan], [0.0, 0.0]]), 0.1)
    with pytest.raises(ParameterError, match="nx"):
        T.Heightfield(np.zeros((3, 1)), 0.1)
    with pytest.raises(ValueError, match="heights"):
        T.Heightfield(np.zeros(4), 0.1)
    with pytest.raises(ParameterError, match="slices"):
        T.flat().wheel_contact((0, 0, 0.05), (0, 1, 0), R, W, slices=4)
    with pytest.raises(ValueError, match="direction"):
        T.flat().section((0.0, 0.0), (1.0, 1.0), 0.0, 1.0)


def test_vectorised_queries_match_scalar_ones_and_an_independent_interpolator() -> None:
    hf = T.midpoint_displacement(5, 2.3, 2.0, 0.1, 1)
    z = hf.heights
    grid = np.arange(z.shape[0]) * hf.spacing
    ref = RegularGridInterpolator((grid, grid), z, method="linear")  # (y, x) order
    rng = np.random.default_rng(1)
    x = rng.uniform(-0.5, 2.5, size=(7, 11))  # partly outside: clamped
    y = rng.uniform(-0.5, 2.5, size=(7, 11))
    h = hf.height(x, y)
    assert h.shape == (7, 11)
    for k in range(0, x.size, 5):
        i, j = np.unravel_index(k, x.shape)
        assert hf.height(float(x[i, j]), float(y[i, j])) == h[i, j]
    inside = ref(np.stack([np.clip(y, 0, 2), np.clip(x, 0, 2)], axis=-1))
    np.testing.assert_allclose(h, inside, rtol=0, atol=1e-13)
    # Broadcasting a scalar against an array.
    np.testing.assert_array_equal(hf.height(x[0], 0.7), hf.height(x[0], np.full(11, 0.7)))


def test_gradient_and_normal_agree_with_finite_differences() -> None:
    hf = T.midpoint_displacement(5, 2.5, 2.0, 0.1, 2)
    rng = np.random.default_rng(2)
    x = rng.uniform(0.1, 1.9, 50)
    y = rng.uniform(0.1, 1.9, 50)
    g = hf.gradient(x, y)
    assert g.shape == (50, 2)
    e = 1e-7  # cells are 0.0625 m: the probes stay in one cell nearly always
    fx = (hf.height(x + e, y) - hf.height(x - e, y)) / (2 * e)
    fy = (hf.height(x, y + e) - hf.height(x, y - e)) / (2 * e)
    close = (np.abs(g[:, 0] - fx) < 1e-6) & (np.abs(g[:, 1] - fy) < 1e-6)
    assert close.mean() > 0.9
    n = hf.normal(x, y)
    np.testing.assert_allclose(np.linalg.norm(n, axis=-1), 1.0, atol=1e-14)
    np.testing.assert_allclose(n[:, :2] / n[:, 2:], -g, atol=1e-12)


def test_estimated_dimension_rises_with_the_requested_one() -> None:
    means = []
    for d in (2.1, 2.3, 2.5, 2.7, 2.9):
        est = [
            T.estimate_fractal_dimension(T.midpoint_displacement(7, d, 1.0, 0.02, s))
            for s in range(4)
        ]
        means.append(float(np.mean(est)))
    assert all(b > a + 0.05 for a, b in zip(means[:-1], means[1:], strict=True)), means


def test_spectral_surface_holds_its_dimension_and_rms() -> None:
    for d in (2.2, 2.8):
        est = [
            T.estimate_fractal_dimension(T.spectral_surface(257, d, 1.0, 0.01, s)) for s in range(4)
        ]
        assert abs(np.mean(est) - d) < 0.05, (d, est)
    z = T.spectral_surface(129, 2.4, 1.0, 0.02, 0).heights
    assert abs(z.mean()) < 1e-15
    assert math.isclose(float(np.sqrt(np.mean(z**2))), 0.02, rel_tol=1e-12)


def test_estimator_closed_forms() -> None:
    # A plane: S(h) ∝ h², H = 1, D = 2.
    x = np.arange(33) * 0.1
    plane = 0.3 * x[None, :] - 0.2 * x[:, None]
    fit = T.fractal_estimate(plane, 0.1)
    assert math.isclose(fit.hurst, 1.0, abs_tol=1e-12)
    assert fit.lags == (1, 2, 4)
    # S(1) pooled over x and y: ((0.3·0.1)² + (0.2·0.1)²) / 2.
    assert math.isclose(fit.structure[0], 0.5 * (0.03**2 + 0.02**2), rel_tol=1e-12)
    # White noise: S is flat, H = 0, D = 3.
    noise = np.random.default_rng(3).normal(size=(129, 129))
    assert abs(T.estimate_fractal_dimension(noise) - 3.0) < 0.02
    with pytest.raises(ParameterError, match="heights"):
        T.estimate_fractal_dimension(np.zeros((9, 9)))


def test_obstacles_have_exact_walls_and_default_sizes() -> None:
    sizes = T.default_obstacle_sizes()
    # The 1-inch board of params.rs (BumpParams), 89 mm along the path.
    assert sizes["bump"] == {"height": 0.025, "length": 0.089}
    t = T.bump(1.0).with_ramp(2.0).with_ditch(4.0)
    assert [o[0] for o in t.obstacles] == ["bump", "ramp", "ditch"]
    b, r, d = sizes["bump"], sizes["ramp"], sizes["ditch"]
    assert t.height(1.0 + b["length"] / 2, 0.3) == b["height"]
    assert math.isclose(t.height(2.0 + r["length"] / 2, -5.0), r["height"] / 2, rel_tol=1e-12)
    assert t.height(4.0 + d["width"] / 2, 0.0) == -d["depth"]
    sec = t.section((0.0, 0.0), (1.0, 0.0), 0.5, 5.0)
    s = sec[:, 0]
    assert np.all(np.diff(s) >= 0)
    for edge, lo_hi in [(1.0, (0.0, b["height"])), (4.0, (0.0, -d["depth"]))]:
        zs = sec[np.isclose(s, edge, atol=1e-12), 1]
        np.testing.assert_allclose(zs, lo_hi, atol=1e-12)
    # The ramp's drop-off.
    zs = sec[np.isclose(s, 2.0 + r["length"], atol=1e-12), 1]
    np.testing.assert_allclose(zs, [r["height"], 0.0], atol=1e-12)


def test_obstacle_on_fractal_ground_follows_the_ground() -> None:
    hf = T.midpoint_displacement(5, 2.3, 2.0, 0.05, 4)
    t = T.bump(0.8, 0.1, 0.04, ground=hf, lateral=(0.5, 1.5))
    x = np.linspace(0.0, 2.0, 201)
    for y in (0.2, 1.0):
        inside = (x >= 0.8) & (x <= 0.8 + 0.1) & (0.5 <= y <= 1.5)
        np.testing.assert_allclose(t.height(x, y), hf.height(x, y) + 0.04 * inside, atol=1e-15)


def test_wheel_contact_closed_forms() -> None:
    flat = T.flat()
    c = flat.wheel_contact((0.2, 0.1, 0.058), (0.0, 1.0, 0.0), R, W)
    assert c is not None
    assert math.isclose(c.penetration, R - 0.058, abs_tol=1e-15)
    np.testing.assert_allclose(c.normal, (0, 0, 1), atol=1e-15)
    assert flat.wheel_contact((0.2, 0.1, R + 1e-4), (0.0, 1.0, 0.0), R, W) is None
    # A 0.03 m step at x = 1: contact starts sqrt(r² - (zc - h)²) before the edge.
    step = T.bump(1.0, 5.0, 0.03)
    zc = R + 0.001
    reach = math.sqrt(R**2 - (zc - 0.03) ** 2)
    assert step.wheel_contact((1.0 - reach - 1e-6, 0.0, zc), (0, 1, 0), R, W) is None
    dx = 0.02
    c = step.wheel_contact((1.0 - dx, 0.0, zc), (0, 1, 0), R, W)
    assert c is not None
    dist = math.hypot(dx, zc - 0.03)
    assert math.isclose(c.penetration, R - dist, abs_tol=1e-12)
    np.testing.assert_allclose(c.normal, (-dx / dist, 0.0, (zc - 0.03) / dist), atol=1e-12)
    np.testing.assert_allclose(c.point, (1.0, 0.0, 0.03), atol=1e-12)
    # A constant slope, axle parallel to it: penetration r - perpendicular distance.
    g = (0.15, 0.1)
    plane = T.Terrain.plane(0.0, g)
    n = np.array([-g[0], -g[1], 1.0]) / math.sqrt(1 + g[0] ** 2 + g[1] ** 2)
    lateral = np.array([0.0, 1.0, g[1]]) / math.hypot(1.0, g[1])  # heading +x
    centre = np.array([0.5, 0.5, 0.15 * 0.5 + 0.1 * 0.5]) + 0.05 * n
    c = plane.wheel_contact(tuple(centre), tuple(lateral), R, W)
    assert c is not None
    assert math.isclose(c.penetration, R - 0.05, abs_tol=1e-12)
    np.testing.assert_allclose(c.normal, n, atol=1e-12)


def test_wheel_contact_patch_on_a_laterally_tilted_plane() -> None:
    """Horizontal axle across a side slope: the mean of the slices' depths and their
    depth-weighted feet, each slice at c + t_j·lateral with t_j in {-W/2, 0, W/2}."""
    g = (0.15, 0.22)
    plane = T.Terrain.plane(0.01, g)
    n = np.array([-g[0], -g[1], 1.0]) / math.sqrt(1 + g[0] ** 2 + g[1] ** 2)
    lateral = np.array([0.0, 1.0, 0.0])  # heading +x; the slope rises along +y too
    for perp in (0.05, R - 0.002):
        centre = np.array([0.4, 0.3, 0.01 + g[0] * 0.4 + g[1] * 0.3]) + perp * n
        depths, feet = [], []
        for t in (-W / 2, 0.0, W / 2):
            cj = centre + t * lateral
            d = (cj[2] - (0.01 + g[0] * cj[0] + g[1] * cj[1])) * n[2]
            depths.append(R - d)
            feet.append(cj - d * n)
        p = np.maximum(np.array(depths), 0.0)
        c = plane.wheel_contact(tuple(centre), tuple(lateral), R, W)
        assert c is not None
        assert math.isclose(c.penetration, p.sum() / 3, abs_tol=1e-12)
        point = (p[:, None] * np.array(feet)).sum(0) / p.sum()
        np.testing.assert_allclose(c.point, point, atol=1e-12)
        np.testing.assert_allclose(c.normal, n, atol=1e-12)
        if perp == 0.05:
            # Every slice touches: the mean depth is the centre's.
            assert math.isclose(c.penetration, R - perp, abs_tol=1e-12)
        else:
            assert p[0] == 0.0  # the downhill edge is off the ground


def test_wheel_contact_is_continuous_as_the_axle_rolls_through_level() -> None:
    flat = T.flat()
    zc = R - 0.002
    points = []
    for th in np.linspace(-1e-3, 1e-3, 201):
        c = flat.wheel_contact((0.0, 0.0, zc), (0.0, math.cos(th), math.sin(th)), R, W)
        assert c is not None
        assert math.isclose(c.penetration, R - zc, abs_tol=1e-15)
        # -sin θ cos θ W² / (6 (R - zc)) to the side: no jump between the edges.
        side = -math.sin(th) * math.cos(th) * W**2 / (6 * (R - zc))
        assert math.isclose(c.point[1], side, abs_tol=1e-12)
        points.append(c.point[1])
    assert np.max(np.abs(np.diff(points))) < 1e-4


def test_chassis_point_of_width_zero() -> None:
    step = T.bump(1.0, 5.0, 0.03)
    dx, zc, r = 0.003, 0.032, 0.005
    c = step.wheel_contact((1.0 - dx, 0.0, zc), (0, 1, 0), r, 0.0)
    assert c is not None
    dist = math.hypot(dx, zc - 0.03)
    assert math.isclose(c.penetration, r - dist, abs_tol=1e-12)
    np.testing.assert_allclose(c.point, (1.0, 0.0, 0.03), atol=1e-12)
    assert step.wheel_contact((0.5, 0.0, r + 1e-6), (0, 1, 0), r, 0.0) is None
