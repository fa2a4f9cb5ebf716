"""Ray RLlib PPO on the environments, on one machine or a Ray cluster.

    pip install -e .[rllib]            # ray[rllib]; RLlib 2.61 pins gymnasium 1.2.2
    python training/rllib_ppo.py --env Braking-v0 --iterations 50 --out runs/rllib_braking

On a cluster (every node with the package installed, e.g. ``pip install
rough-terrain-env[rllib]``)::

    ray start --head --port 6379                     # on the head node
    ray start --address HEAD_IP:6379                 # on every other node
    python training/rllib_ppo.py --address auto --env Braking-v0 \\
        --num-env-runners 32 --envs-per-runner 8 --iterations 500 --out runs/rllib_braking

RLlib's env runners build their environments through ``gymnasium.make`` in their own
processes, where the package's IDs are registered only once it is imported: the environment is
registered with RLlib under its ID with a creator that makes ``"rough_terrain_env:<ID>"``
(Gymnasium imports the module named before the colon first), so every runner, on any node,
imports the package itself. Each runner steps its sub-environments through Gymnasium's
``SyncVectorEnv`` (one single environment each): the native vector environment is
stable-baselines3's path (``training/train.py``); RLlib scales by runners instead.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path
from typing import Any


def env_id_of(name: str) -> str:
    """``Braking-v0`` or ``RoughTerrain/Braking-v0`` as the full ID."""
    return name if "/" in name else f"RoughTerrain/{name}"


def make_creator(env_id: str) -> Any:
    """RLlib's env creator for ``env_id``: ``env_config`` goes to ``gymnasium.make``."""

    def creator(env_config: Any) -> Any:
        import gymnasium as gym

        return gym.make(f"rough_terrain_env:{env_id}", **dict(env_config or {}))

    return creator


def register(env_id: str) -> str:
    """Registers ``env_id`` with RLlib (under the same name) and returns the name."""
    from ray.tune.registry import register_env

    register_env(env_id, make_creator(env_id))
    return env_id


def build(env_id: str, *, env_config: dict[str, Any] | None = None, num_env_runners: int = 1,
          envs_per_runner: int = 4, rollout_fragment_length: int = 64,
          train_batch_size: int = 4096, minibatch_size: int = 512, num_epochs: int = 5,
          lr: float = 3e-4, gamma: float = 0.99, seed: int = 0) -> Any:
    """A built RLlib PPO on ``env_id`` (new API stack, torch)."""
    from ray.rllib.algorithms.ppo import PPOConfig

    name = register(env_id)
    config = (
        PPOConfig()
        .environment(name, env_config=env_config or {})
        .env_runners(num_env_runners=num_env_runners, num_envs_per_env_runner=envs_per_runner,
                     rollout_fragment_length=rollout_fragment_length)
        .training(train_batch_size_per_learner=train_batch_size, minibatch_size=minibatch_size,
                  num_epochs=num_epochs, lr=lr, gamma=gamma)
        .framework("torch")
        .debugging(seed=seed)
    )
    return config.build_algo()


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0] if __doc__ else None)
    p.add_argument("--env", default="Braking-v0")
    p.add_argument("--iterations", type=int, default=10)
    p.add_argument("--address", default=None,
                   help="Ray cluster address ('auto' for the one `ray start` made; default: "
                        "a local instance)")
    p.add_argument("--num-env-runners", type=int, default=1)
    p.add_argument("--envs-per-runner", type=int, default=4)
    p.add_argument("--train-batch-size", type=int, default=4096)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--out", default=None, help="folder for the final checkpoint and results")
    args = p.parse_args(argv)
    import ray

    ray.init(address=args.address, include_dashboard=False)
    algo = build(env_id_of(args.env), num_env_runners=args.num_env_runners,
                 envs_per_runner=args.envs_per_runner, train_batch_size=args.train_batch_size,
                 seed=args.seed)
    rows = []
    t0 = time.perf_counter()
    for i in range(args.iterations):
        r = algo.train()
        runners = r.get("env_runners", {})
        row = {"iteration": i + 1, "seconds": time.perf_counter() - t0,
               "env_steps": r.get("num_env_steps_sampled_lifetime"),
               "episode_return_mean": runners.get("episode_return_mean")}
        rows.append(row)
        print(json.dumps(row), file=sys.stderr)
    if args.out:
        out = Path(args.out)
        out.mkdir(parents=True, exist_ok=True)
        algo.save_to_path(str((out / "checkpoint").absolute()))
        (out / "results.json").write_text(json.dumps(rows, indent=2))
    algo.stop()
    ray.shutdown()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
