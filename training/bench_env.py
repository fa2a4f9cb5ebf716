"""Environment throughput: single-environment and vector-environment steps per second at the
control rate, and Python's share of the vector step time. A benchmark, not a test.

    python training/bench_env.py                      # Braking-v0, 64 sub-environments
    python training/bench_env.py --task all --json
    python training/bench_env.py --physics-dt 0.004  # 5 substeps: faster, less accurate

Measured, per task:
- ``single``: ``gymnasium.make(ID).unwrapped`` stepped with random actions, reset at episode
  ends (resets included, as in the vector figure);
- ``vector``: :class:`~rough_terrain_env.envs.vector.RoughTerrainVectorEnv` with N
  sub-environments (``venv.step``: copies, info dicts and autoresets included);
- Python's share: the fraction of each step's wall time spent outside the Rust call, timed
  inside the same calls;
- ``physics``: the simulator's own substep rate per core (``rough-terrain bench``), which
  bounds everything above: env steps/s <= cores * substeps/s / substeps per control step.
"""

from __future__ import annotations

import argparse
import json
import os
import time
from typing import Any

import gymnasium as gym
import numpy as np

import rough_terrain_env  # noqa: F401 (registers the IDs)
from rough_terrain_env.commands.bench import measure as measure_physics
from rough_terrain_env.envs import ENV_IDS
from rough_terrain_env.envs.vector import RoughTerrainVectorEnv


def _actions(rng: np.random.Generator, shape: tuple[int, ...]) -> np.ndarray:
    a = rng.uniform(-1.0, 1.0, shape).astype(np.float32)
    a[..., 0] = 0.5 * a[..., 0] + 0.4  # mostly forward: episodes of typical length
    return a


class _TimedCore:
    """Forwards to a core object and adds up the wall time spent in its ``step`` calls, so
    that Python's share is measured inside the very calls being timed."""

    def __init__(self, core: Any) -> None:
        self._core = core
        self.seconds = 0.0

    def step(self, *args: Any) -> Any:
        t0 = time.perf_counter()
        out = self._core.step(*args)
        self.seconds += time.perf_counter() - t0
        return out

    def reset(self, *args: Any) -> Any:
        t0 = time.perf_counter()
        out = self._core.reset(*args)
        self.seconds += time.perf_counter() - t0
        return out

    def __getattr__(self, name: str) -> Any:
        return getattr(self._core, name)


def bench_single(env_id: str, steps: int, physics_dt: float | None) -> dict[str, float]:
    """Steps per second of one environment through Gymnasium (resets included), and the share
    of the time spent outside the Rust calls."""
    env: Any = gym.make(env_id, physics_dt=physics_dt).unwrapped
    timed = _TimedCore(env._core)
    env._core = timed
    rng = np.random.default_rng(0)
    acts = _actions(rng, (steps, 2))
    env.reset(seed=0)
    timed.seconds = 0.0
    episodes = 0
    t0 = time.perf_counter()
    for a in acts:
        *_, term, trunc, _ = env.step(a)
        if term or trunc:
            env.reset()
            episodes += 1
    t_total = time.perf_counter() - t0
    return {
        "single_steps_per_s": steps / t_total,
        "single_python_share": 1.0 - timed.seconds / t_total,
        "single_episodes": episodes,
    }


def bench_vector(
    task: str, num_envs: int, threads: int, iters: int, physics_dt: float | None
) -> dict[str, float]:
    """Env steps per second of the vector environment (autoresets included) and the share of
    its step time spent outside the Rust call (action conversion, copies, info dicts)."""
    venv = RoughTerrainVectorEnv(task, num_envs, threads=threads, physics_dt=physics_dt)
    rng = np.random.default_rng(1)
    acts = _actions(rng, (iters, num_envs, 2))
    venv.reset(seed=0)
    for a in acts[: max(1, iters // 10)]:  # warm-up
        venv.step(a)
    timed = _TimedCore(venv.core)
    venv._core = timed  # type: ignore[assignment]
    ends = 0
    t0 = time.perf_counter()
    for a in acts:
        _, _, term, trunc, _ = venv.step(a)
        ends += int(term.sum() + trunc.sum())
    t_total = time.perf_counter() - t0
    return {
        "num_envs": num_envs,
        "threads": timed.threads,
        "vector_steps_per_s": num_envs * iters / t_total,
        "vector_python_share": 1.0 - timed.seconds / t_total,
        "vector_episodes_ended": ends,
    }


def bench_physics(threads: int) -> dict[str, float]:
    """The simulator's substep rate (the bound on all of the above)."""
    t = measure_physics(20_000, threads)
    return {
        "physics_substeps_per_s_per_core": t["substeps_per_second_per_core"],
        "physics_parallel_substeps_per_s": t["parallel_substeps_per_second"],
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--task", default="Braking-v0", help="Gymnasium name or 'all'")
    parser.add_argument("--num-envs", type=int, default=64)
    parser.add_argument("--threads", type=int, default=os.cpu_count() or 1)
    parser.add_argument("--single-steps", type=int, default=2000)
    parser.add_argument("--vector-iters", type=int, default=100)
    parser.add_argument(
        "--physics-dt",
        type=float,
        default=None,
        help="physics step, s (default: the task's; the README gives the accuracy of others)",
    )
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    args = parser.parse_args()

    ids = ENV_IDS if args.task == "all" else (f"RoughTerrain/{args.task.split('/')[-1]}",)
    results: dict[str, Any] = {"physics": bench_physics(args.threads)}
    for env_id in ids:
        name = env_id.split("/")[-1]
        env: Any = gym.make(env_id, physics_dt=args.physics_dt).unwrapped
        substeps = round(env.control_dt / env.config["physics_dt"])
        row: dict[str, Any] = {"control_hz": 1.0 / env.control_dt, "substeps": substeps}
        row.update(bench_single(env_id, args.single_steps, args.physics_dt))
        row.update(
            bench_vector(env.task, args.num_envs, args.threads, args.vector_iters, args.physics_dt)
        )
        results[name] = row
    if args.json:
        print(json.dumps(results, indent=2))
        return
    p = results["physics"]
    print(
        f"physics: {p['physics_substeps_per_s_per_core']:,.0f} substeps/s per core, "
        f"{p['physics_parallel_substeps_per_s']:,.0f} on {args.threads} threads"
    )
    for name, r in results.items():
        if name == "physics":
            continue
        print(
            f"{name} ({r['control_hz']:.0f} Hz, {r['substeps']} substeps): "
            f"single {r['single_steps_per_s']:,.0f} steps/s "
            f"(Python {r['single_python_share']:.1%}); "
            f"vector x{r['num_envs']} on {r['threads']} threads "
            f"{r['vector_steps_per_s']:,.0f} env steps/s (Python {r['vector_python_share']:.1%})"
        )


if __name__ == "__main__":
    main()
