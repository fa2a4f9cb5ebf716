"""Ray RLlib on the environments: PPO built on a registered ID runs a training iteration on a
local Ray instance (skipped where RLlib is not installed: ``pip install .[rllib]``, which pins
gymnasium 1.2.2)."""

import importlib.util
from pathlib import Path

import pytest

rllib = pytest.importorskip("ray.rllib", reason="RLlib is not installed (pip install .[rllib])")

ROOT = Path(__file__).resolve().parents[1]


def _script():
    # Not put in sys.modules: the env creator is then pickled by value for the env runners,
    # which import the package through the "rough_terrain_env:<ID>" form of the ID.
    spec = importlib.util.spec_from_file_location("rt_rllib_ppo",
                                                  ROOT / "training" / "rllib_ppo.py")
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.mark.filterwarnings("ignore::DeprecationWarning")
@pytest.mark.filterwarnings("ignore::UserWarning")
@pytest.mark.filterwarnings("ignore::FutureWarning")
def test_rllib_ppo_runs_a_training_iteration_on_a_local_ray_instance():
    import ray

    script = _script()
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    try:
        algo = script.build("RoughTerrain/Bump-v0", env_config={"max_episode_steps": 100},
                            num_env_runners=1, envs_per_runner=2, rollout_fragment_length=64,
                            train_batch_size=256, minibatch_size=64, num_epochs=1)
        result = algo.train()
        assert result["training_iteration"] == 1
        assert result["num_env_steps_sampled_lifetime"] >= 256
        # Episodes ended in the runner (their infos, terrain_seed included, were batched).
        assert result["env_runners"]["num_episodes"] > 0
        algo.stop()
    finally:
        ray.shutdown()
