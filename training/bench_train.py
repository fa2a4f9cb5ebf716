"""Training throughput: stable-baselines3 PPO's end-to-end env steps per second on the native
vector environment against SB3's ``SubprocVecEnv`` of single environments, with the same
hyperparameters (``training/configs/<task>_ppo.toml``), and where the time goes. A benchmark,
not a test.

    python training/bench_train.py                        # Braking-v0, 64 sub-environments
    python training/bench_train.py --steps 65536 --json
    python training/bench_train.py --variants native,native-light

Each variant trains for ``--steps`` env steps after one warm-up rollout, and splits the wall
time into: the env's steps (``VecEnv.step`` with the normalisation and monitor wrappers),
the rest of the rollout (observations to tensors, the policy's forward pass, the rollout
buffer), and the update (``PPO.train``: the epochs of minibatch gradient steps). ``env alone``
is the same vector environment stepped with random actions and nothing else.

Variants: ``native`` (the harness's env), ``subproc`` (``SubprocVecEnv`` of
``gymnasium.make`` single environments, one process each), ``native-light`` (the native env
with a lighter update: 2 epochs of 4,096-step minibatches instead of 5 of 1,024), and
``native-threads`` (the update on 2 torch threads instead of 1).
"""

from __future__ import annotations

import argparse
import json
import os
import time
from typing import Any

import numpy as np


def _config(task: str) -> dict[str, Any]:
    import importlib.util
    from pathlib import Path

    here = Path(__file__).resolve().parent
    spec = importlib.util.spec_from_file_location("rt_train", here / "train.py")
    assert spec is not None and spec.loader is not None
    train = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(train)
    cfg: dict[str, Any] = train.load_config(here / "configs" / f"{task}_ppo.toml",
                                            ['train_levels=["nominal"]'])
    return cfg


def _make_venv(kind: str, env_id: str, n: int, seed: int) -> Any:
    from stable_baselines3.common.vec_env import SubprocVecEnv, VecMonitor, VecNormalize

    if kind == "subproc":
        import gymnasium as gym

        def maker(i: int) -> Any:
            def make() -> Any:
                import rough_terrain_env  # noqa: F401

                env = gym.make(env_id)
                env.reset(seed=seed + i)
                return env

            return make

        base: Any = SubprocVecEnv([maker(i) for i in range(n)])
        base.seed(seed)
    else:
        from rough_terrain_env.envs.sb3 import make_sb3_vec_env

        base = make_sb3_vec_env(env_id, n, seed=seed)
    return VecNormalize(VecMonitor(base), norm_obs=True, norm_reward=True)


class _Timer:
    def __init__(self) -> None:
        self.seconds = 0.0

    def wrap(self, fn: Any) -> Any:
        def timed(*args: Any, **kwargs: Any) -> Any:
            t0 = time.perf_counter()
            try:
                return fn(*args, **kwargs)
            finally:
                self.seconds += time.perf_counter() - t0

        return timed


def bench_variant(variant: str, cfg: dict[str, Any], steps: int, num_envs: int) -> dict[str, Any]:
    """Trains one variant for ``steps`` env steps; the time split (see the module docs)."""
    import torch
    from stable_baselines3 import PPO

    hp = dict(cfg["hyperparameters"])
    threads = 1
    if variant == "native-light":
        hp.update(n_epochs=2, batch_size=4096)
    if variant == "native-threads":
        threads = 2
    torch.set_num_threads(threads)
    kind = "subproc" if variant == "subproc" else "native"
    t_build = time.perf_counter()
    venv = _make_venv(kind, cfg["env_id"], num_envs, 10**9)
    model = PPO("MlpPolicy", venv, seed=0, device="cpu", verbose=0,
                policy_kwargs=dict(cfg["policy_kwargs"]), **hp)
    build = time.perf_counter() - t_build
    rollout = hp["n_steps"] * num_envs
    model.learn(total_timesteps=rollout)  # warm-up: one rollout and update
    env_t, roll_t, train_t = _Timer(), _Timer(), _Timer()
    venv.step = env_t.wrap(venv.step)  # type: ignore[method-assign]
    model.collect_rollouts = roll_t.wrap(model.collect_rollouts)  # type: ignore[method-assign]
    model.train = train_t.wrap(model.train)  # type: ignore[method-assign]
    start_steps = model.num_timesteps
    t0 = time.perf_counter()
    model.learn(total_timesteps=steps, reset_num_timesteps=False)
    wall = time.perf_counter() - t0
    done = model.num_timesteps - start_steps
    venv.close()
    return {
        "variant": variant, "num_envs": num_envs, "torch_threads": threads,
        "n_epochs": hp["n_epochs"], "batch_size": hp["batch_size"], "n_steps": hp["n_steps"],
        "env_steps": int(done), "seconds": wall, "steps_per_second": done / wall,
        "share_env_step": env_t.seconds / wall,
        "share_rollout_other": (roll_t.seconds - env_t.seconds) / wall,
        "share_update": train_t.seconds / wall,
        "build_seconds": build,
    }


def bench_env_alone(env_id: str, num_envs: int, iters: int = 200) -> float:
    """Env steps per second of the native vector env with random actions, nothing else."""
    from rough_terrain_env.envs.vector import RoughTerrainVectorEnv

    venv = RoughTerrainVectorEnv(env_id.split("/")[-1], num_envs)
    rng = np.random.default_rng(1)
    acts = rng.uniform(-1, 1, (iters, num_envs, 2)).astype(np.float32)
    acts[..., 0] = 0.5 * acts[..., 0] + 0.4
    venv.reset(seed=0)
    for a in acts[:20]:
        venv.step(a)
    t0 = time.perf_counter()
    for a in acts:
        venv.step(a)
    rate = num_envs * iters / (time.perf_counter() - t0)
    venv.close()
    return rate


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0] if __doc__ else None)
    p.add_argument("--task", default="braking")
    p.add_argument("--num-envs", type=int, default=64)
    p.add_argument("--steps", type=int, default=64 * 64 * 8,
                   help="env steps timed per variant (default 8 rollouts of 64 x 64)")
    p.add_argument("--variants", default="native,subproc,native-light,native-threads")
    p.add_argument("--json", action="store_true")
    args = p.parse_args()
    cfg = _config(args.task)
    results: dict[str, Any] = {
        "env_id": cfg["env_id"], "cores": os.cpu_count(),
        "env_alone_steps_per_second": bench_env_alone(cfg["env_id"], args.num_envs),
        "variants": [bench_variant(v, cfg, args.steps, args.num_envs)
                     for v in args.variants.split(",")],
    }
    if args.json:
        print(json.dumps(results, indent=2))
        return
    print(f"{cfg['env_id']}, {args.num_envs} sub-environments, {results['cores']} cores: env "
          f"alone {results['env_alone_steps_per_second']:,.0f} steps/s")
    print(f"{'variant':16s} {'steps/s':>9} {'env step':>9} {'rollout':>9} {'update':>9}")
    for r in results["variants"]:
        print(f"{r['variant']:16s} {r['steps_per_second']:9,.0f} {r['share_env_step']:9.1%} "
              f"{r['share_rollout_other']:9.1%} {r['share_update']:9.1%}")


if __name__ == "__main__":
    main()
