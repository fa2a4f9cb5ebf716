"""The rasterising renderer: deterministic frames, the picture of the matplotlib renderer it
replaced (where the robot, the obstacle and the side view's wheels are), and its speed."""

import time

import gymnasium as gym
import numpy as np
import pytest
from matplotlib_renderer import Renderer as MatplotlibRenderer

import rough_terrain_env  # noqa: F401
from rough_terrain_env.envs import rendering
from rough_terrain_env.envs.rendering import FRAME_SIZE, Renderer, nice_ticks


def _env_after(env_id, seed, steps, action=(0.3, 0.3)):
    env = gym.make(env_id, render_mode="rgb_array").unwrapped
    env.reset(seed=seed)
    for _ in range(steps):
        *_, term, trunc, _ = env.step(np.array(action, np.float32))
        assert not (term or trunc)
    return env


def _top_box(env):
    """The top panel's pixels (its box fitted to the area's aspect, as matplotlib does)."""
    return env._renderer._top.bounds()


def _centroid(mask):
    ys, xs = np.nonzero(mask)
    assert len(xs) > 20, "nothing of that colour in the frame"
    return np.array([xs.mean(), ys.mean()]), (xs.min(), xs.max(), ys.min(), ys.max())


def _robot(frame, box):
    """Dark pixels (footprint and wheels) inside the top panel, away from its spines."""
    x0, y0, x1, y1 = box
    inner = np.zeros(frame.shape[:2], bool)
    inner[y0 + 4: y1 - 4, x0 + 4: x1 - 4] = True
    return inner & (frame.max(axis=2) < 90)


def _obstacle(frame, colour):
    f = frame.astype(int)
    r, g, b = f[..., 0], f[..., 1], f[..., 2]
    if colour == "red":
        return (r > g + 40) & (r > b + 20)
    return b > r + 60


@pytest.mark.parametrize(
    ("env_id", "seed", "steps", "colour"),
    [("RoughTerrain/Braking-v0", 1, 30, "red"), ("RoughTerrain/Turning-v0", 2, 25, "red"),
     ("RoughTerrain/Ditch-v0", 1, 10, "blue")],
)
def test_the_picture_is_the_matplotlib_renderers(env_id, seed, steps, colour):
    env = _env_after(env_id, seed, steps)
    new = env.render()
    old = MatplotlibRenderer(env._core.terrain_heights).frame(env._core.render_state(),
                                                             env._trail)
    assert new.shape == old.shape == (FRAME_SIZE[1], FRAME_SIZE[0], 3)
    # The obstacle's box (drawn without the orange trail, which would count as red).
    state = env._core.render_state()
    bare_new = Renderer(env._core.terrain_heights).frame(state, [])
    bare_old = MatplotlibRenderer(env._core.terrain_heights).frame(state, [])
    for a, b in zip(_centroid(_obstacle(bare_new, colour))[1],
                    _centroid(_obstacle(bare_old, colour))[1], strict=True):
        assert abs(int(a) - int(b)) <= 3
    box = _top_box(env)
    c_new, _ = _centroid(_robot(new, box))
    c_old, _ = _centroid(_robot(old, box))
    assert np.hypot(*(c_new - c_old)) < 3.0, (c_new, c_old)
    # Side view: the wheels and body (dark) near the panel's centre line, where they were.
    _, (left, top, width, height) = rendering._panel_boxes()
    side = np.zeros(new.shape[:2], bool)
    side[int(top) + 3: int(top + height) - 3, int(left + width / 2 - 60): int(left + width / 2
                                                                             + 60)] = True
    s_new, _ = _centroid(side & (new.max(axis=2) < 90))
    s_old, _ = _centroid(side & (old.max(axis=2) < 90))
    assert np.hypot(*(s_new - s_old)) < 4.0, (s_new, s_old)
    # The terrain's colours: the same colour map over the same panel (mean colour close).
    x0, y0, x1, y1 = box
    terrain_new = new[y0 + 5: y1 - 5, x0 + 5: x1 - 5].reshape(-1, 3).mean(axis=0)
    terrain_old = old[y0 + 5: y1 - 5, x0 + 5: x1 - 5].reshape(-1, 3).mean(axis=0)
    assert np.abs(terrain_new - terrain_old).max() < 12, (terrain_new, terrain_old)
    env.close()


def test_frames_are_deterministic_and_follow_the_episode():
    a = _env_after("RoughTerrain/Turning-v0", 5, 20)
    b = _env_after("RoughTerrain/Turning-v0", 5, 20)
    fa, fb = a.render(), b.render()
    assert np.array_equal(fa, fb)
    # A second renderer of the same state draws the same bits; a frame is a fresh array.
    again = Renderer(a._core.terrain_heights).frame(a._core.render_state(), a._trail)
    assert np.array_equal(again, fa)
    fa2 = a.render()
    assert np.array_equal(fa2, fa) and fa2 is not fa
    a.step(np.array([0.3, 0.3], np.float32))
    assert not np.array_equal(a.render(), fa)
    # A new episode (another terrain) is redrawn, not the cached picture of the last one.
    a.reset(seed=6)
    b.reset(seed=7)
    assert not np.array_equal(a.render(), b.render())
    a.reset(seed=7)
    assert np.array_equal(a.render(), b.render())


def test_vector_env_frames_match_the_single_envs():
    venv = gym.make_vec("RoughTerrain/Bump-v0", num_envs=2, vectorization_mode="vector_entry_point",
                        render_mode="rgb_array")
    venv.reset(seed=3)
    single = gym.make("RoughTerrain/Bump-v0", render_mode="rgb_array").unwrapped
    single.reset(seed=4)
    for _ in range(5):
        venv.step(np.tile([0.5, 0.0], (2, 1)).astype(np.float32))
        single.step(np.array([0.5, 0.0], np.float32))
    frames = venv.render()
    assert np.array_equal(frames[1], single.render())
    venv.close()


def test_nice_ticks():
    assert nice_ticks(-0.5, 8.5) == [0.0, 2.0, 4.0, 6.0, 8.0]
    assert nice_ticks(-1.2, 1.2) == [-1.0, -0.5, 0.0, 0.5, 1.0]
    assert nice_ticks(1.0, 1.0) == [1.0]


def test_rendering_is_faster_than_the_control_rate_on_one_core():
    env = _env_after("RoughTerrain/Braking-v0", 0, 0)
    env.render()  # the episode's static picture
    frames = 60
    t0 = time.perf_counter()
    for _ in range(frames):
        env.render()
    rate = frames / (time.perf_counter() - t0)
    # Measured 190-200 frames/s here (python -m rough_terrain_env.envs.rendering); the
    # control rate is 50.
    assert rate > 50, f"{rate:.0f} frames/s"
