"""A divergence in one sub-environment of the native vector env truncates only that one."""

from __future__ import annotations

import gymnasium as gym
import numpy as np

import rough_terrain_env  # noqa: F401 (registers the IDs)


def test_a_diverged_autoreset_truncates_instead_of_raising() -> None:
    # The reproduction: both sub-environments roll over at the first step, and both
    # autoresets diverge in the run-up (the whole call raised DivergenceError).
    venv = gym.make_vec("RoughTerrain/Braking-v0", num_envs=2, params={"tire.damping": 2e4})
    venv.reset(seed=[3, 3])
    obs, _, _, _, info = venv.step(np.zeros((2, 2), np.float32))
    assert list(info["end_reason"]) == ["rollover", "rollover"]
    obs2, reward, terminated, truncated, info = venv.step(np.zeros((2, 2), np.float32))
    assert truncated.tolist() == [True, True]
    assert terminated.tolist() == [False, False]
    assert reward.tolist() == [0.0, 0.0]
    assert list(info["end_reason"]) == ["diverged", "diverged"]
    assert all("diverged" in d for d in info["divergence"])
    np.testing.assert_array_equal(obs2, obs)  # the last valid observation
    # The next step tries a fresh reset instead of raising.
    venv.step(np.zeros((2, 2), np.float32))
    venv.close()


def test_a_diverged_explicit_reset_leaves_the_others_running() -> None:
    venv = gym.make_vec("RoughTerrain/Braking-v0", num_envs=2)
    venv.reset(seed=[1, 2])
    venv.step(np.full((2, 2), 0.5, np.float32))
    stiff = {"params": {"tire.stiffness": 1e8}, "reset_mask": [True, False]}
    _, info = venv.reset(seed=[7, None], options=stiff)
    assert info["end_reason"][0] == "diverged"
    assert "diverged" in info["divergence"][0]
    assert not info["_divergence"][1]
    obs, _, _, truncated, info = venv.step(np.full((2, 2), 0.5, np.float32))
    assert truncated.tolist() == [False, False]
    assert info["_sample"].tolist() == [True, False]  # sub-environment 0 reset
    assert list(info["end_reason"]) == ["running", "running"]
    assert np.isfinite(obs).all()
    venv.close()
