"""Train a stable-baselines3 policy (PPO or SAC) on a task from a config file, on the native
vector environment, with seeds, TensorBoard logs, checkpoints (resumable), periodic evaluation
on the benchmark suite's levels and a progress bar.

    pip install -e .[train]
    python training/train.py training/configs/braking_ppo.toml --out runs/braking_ppo
    python training/train.py training/configs/braking_ppo.toml --out runs/braking_ppo --resume
    tensorboard --logdir runs/braking_ppo/tb
    rough-terrain benchmark --env Braking-v0 --controller baseline \\
        --policy runs/braking_ppo/model.zip

A config (TOML; ``training/configs/<task>_<algo>.toml``) names the environment, the algorithm,
the budget and seed, the benchmark levels the sub-environments train on (split evenly over
them), an optional warm start of the policy's mean action (``initial_action``), settings
merged into the training environments' configuration (``env_config``: reward weights, say;
the evaluations use the levels as they are), observation/reward normalisation, the
algorithm's hyperparameters, and how often to checkpoint and evaluate; any key can be
overridden with ``--set key=value`` (TOML values, dotted keys: ``--set
hyperparameters.learning_rate=1e-4``).

What ``--out`` receives:

* ``model.zip``: the final policy; ``best_model.zip``: the one with the best mean score on
  the evaluation levels. Both hold their observation statistics inside (one file is the
  policy: ``rough-terrain benchmark --policy``, :func:`rough_terrain_env.analysis.controllers
  .load_policy`); ``vecnormalize.pkl`` beside them is the same statistics in
  stable-baselines3's layout;
* ``checkpoints/``: ``model_<steps>_steps.zip`` with ``model_vecnormalize_<steps>_steps.pkl``
  every ``checkpoints.every`` steps, and on Ctrl-C; ``--resume`` continues from the latest;
* ``evaluations.jsonl``: one line per evaluation (steps, wall time, per level score, success
  rate, intervals); ``videos/<steps>_steps/``: with ``evaluation.video = true``, a video of
  each evaluation level's first episode at every evaluation; ``tb/``: TensorBoard logs
  (training losses, episode returns, the evaluations under ``suite/``); ``monitor.csv``:
  every training episode;
* ``config.toml`` (the resolved config) and ``run.json`` (timings, steps per second, resumes).

Seeds: training sub-environment i starts from ``10**9 + 10**6 * seed + i`` (the suite's own
episodes use seeds below 10**6, its evaluation here the levels' seeds + 500,000), so a policy
is scored on episodes it never trained on. A resumed run continues from the checkpoint's
weights, statistics and step count with fresh episode streams; it is not bit-identical to an
uninterrupted run.
"""

from __future__ import annotations

import argparse
import copy
import json
import re
import sys
import time
from pathlib import Path
from typing import Any

try:
    import tomllib
except ImportError:  # Python 3.10
    import tomli as tomllib  # type: ignore[no-redef]

#: Where the training episodes' seeds start (see the module docs).
TRAIN_SEED_BASE = 10**9
#: Added to a level's seed for the evaluations during training (validation episodes).
EVAL_SEED_OFFSET = 500_000
ALGORITHMS = ("PPO", "SAC")

DEFAULTS: dict[str, Any] = {
    "env_id": None,
    "algo": None,
    "timesteps": 1_000_000,
    "seed": 0,
    "num_envs": 64,
    "threads": 0,
    "device": "cpu",
    "torch_threads": 1,
    "train_levels": ["nominal"],
    "initial_action": [],
    "env_config": {},
    "normalize": {"obs": True, "reward": True, "clip_obs": 10.0, "gamma": 0.99},
    "hyperparameters": {},
    "policy_kwargs": {},
    "checkpoints": {"every": 250_000, "keep": 3, "replay_buffer": False},
    "evaluation": {"every": 250_000, "levels": ["nominal", "hardest"], "episodes": 50,
                   "num_envs": 32, "video": False},
}


class ConfigError(ValueError):
    """A config key or value that is wrong, named."""


#: Tables whose keys are the algorithm's own (not checked here: the algorithm checks them).
FREE_TABLES = ("hyperparameters", "policy_kwargs", "env_config")


def _merge(base: dict[str, Any], patch: dict[str, Any], where: str = "") -> dict[str, Any]:
    for key, value in patch.items():
        name = f"{where}{key}"
        if key not in base:
            raise ConfigError(f"unknown config key {name!r}; expected one of "
                              f"{', '.join(where + k for k in base)}")
        if isinstance(base[key], dict):
            if not isinstance(value, dict):
                raise ConfigError(f"config key {name!r} must be a table")
            if not where and key in FREE_TABLES:
                base[key] = _deep({**base[key]}, value)
            else:
                _merge(base[key], value, f"{name}.")
        else:
            base[key] = value
    return base


def _deep(base: dict[str, Any], patch: dict[str, Any]) -> dict[str, Any]:
    for key, value in patch.items():
        if isinstance(value, dict) and isinstance(base.get(key), dict):
            base[key] = _deep(dict(base[key]), value)
        else:
            base[key] = value
    return base


def _set(cfg: dict[str, Any], assignment: str) -> None:
    key, sep, text = assignment.partition("=")
    if not sep or not key:
        raise ConfigError(f"--set {assignment!r}: expected key=value")
    try:
        value = tomllib.loads(f"v = {text}")["v"]
    except tomllib.TOMLDecodeError:
        value = text  # a bare string
    patch: dict[str, Any] = {}
    node = patch
    parts = key.split(".")
    for p in parts[:-1]:
        node = node.setdefault(p, {})
    node[parts[-1]] = value
    _merge(cfg, patch)


def load_config(path: str | Path, overrides: list[str] | None = None) -> dict[str, Any]:
    """The config of ``path`` over :data:`DEFAULTS`, with ``--set`` overrides, checked."""
    try:
        raw = tomllib.loads(Path(path).read_text(encoding="utf-8"))
    except OSError as exc:
        raise ConfigError(f"config `{path}`: {exc.strerror or exc}") from exc
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"config `{path}`: {exc}") from exc
    cfg = _merge(copy.deepcopy(DEFAULTS), raw)
    for assignment in overrides or []:
        _set(cfg, assignment)
    check_config(cfg)
    return cfg


def check_config(cfg: dict[str, Any]) -> None:
    """Raises :class:`ConfigError` naming the first wrong key."""
    from rough_terrain_env.analysis import benchmark
    from rough_terrain_env.envs import ENV_IDS

    env_id = cfg["env_id"]
    if env_id not in ENV_IDS:
        raise ConfigError(f"env_id: {env_id!r} is not one of {', '.join(ENV_IDS)}")
    if str(cfg["algo"]).upper() not in ALGORITHMS:
        raise ConfigError(f"algo: {cfg['algo']!r} is not one of {', '.join(ALGORITHMS)}")
    cfg["algo"] = str(cfg["algo"]).upper()
    for key in ("timesteps", "num_envs"):
        if not isinstance(cfg[key], int) or cfg[key] < 1:
            raise ConfigError(f"{key}: expected an integer >= 1, got {cfg[key]!r}")
    if not isinstance(cfg["seed"], int) or not 0 <= cfg["seed"] < 1000:
        raise ConfigError(f"seed: expected an integer in [0, 1000), got {cfg['seed']!r}")
    levels = cfg["train_levels"]
    if not isinstance(levels, list) or not levels or len(levels) > cfg["num_envs"]:
        raise ConfigError(f"train_levels: expected 1 to num_envs level names, got {levels!r}")
    for name in [*levels, *cfg["evaluation"]["levels"]]:
        try:
            benchmark.level(env_id, name)
        except ValueError as exc:
            raise ConfigError(f"levels: {exc}") from exc
    for section in ("checkpoints", "evaluation"):
        every = cfg[section]["every"]
        if not isinstance(every, int) or every < 0:
            raise ConfigError(f"{section}.every: expected an integer >= 0 (0: never), got "
                              f"{every!r}")
    if not isinstance(cfg["evaluation"]["episodes"], int) or cfg["evaluation"]["episodes"] < 1:
        raise ConfigError("evaluation.episodes: expected an integer >= 1")
    init = cfg["initial_action"]
    if not isinstance(init, list) or not all(
            isinstance(v, int | float) and not isinstance(v, bool) and -1.0 <= v <= 1.0
            for v in init):
        raise ConfigError(f"initial_action: expected a list of numbers in [-1, 1] (empty: the "
                          f"algorithm's own start), got {init!r}")


def set_initial_action(model: Any, action: list[float]) -> None:
    """Starts the policy's mean action at ``action`` in every state: a warm start from a
    fixed controller (full throttle, say) that training then improves on.

    The output layer's weights are zeroed and its bias set (PPO's Gaussian mean directly;
    SAC's through the tanh squash, clipped to ±0.995 so that the pre-squash value is finite).
    """
    import torch

    dim = int(model.action_space.shape[0])
    if len(action) != dim:
        raise ConfigError(f"initial_action: expected {dim} values (the action space's size), "
                          f"got {len(action)}")
    target = torch.tensor(action, dtype=torch.float32)
    gaussian = hasattr(model.policy, "action_net")  # PPO; SAC's actor squashes its mean
    layer = model.policy.action_net if gaussian else model.actor.mu
    if not gaussian:
        target = torch.atanh(target.clamp(-0.995, 0.995))
    with torch.no_grad():
        layer.weight.zero_()
        layer.bias.copy_(target)


def train_groups(cfg: dict[str, Any]) -> list[tuple[int, dict[str, Any]]]:
    """(sub-environments, env kwargs) per training level: ``num_envs`` split evenly, each
    level's configuration with ``env_config`` merged over it (training only: reward weights,
    say; the evaluations use the levels as they are)."""
    from rough_terrain_env.analysis import benchmark

    names = cfg["train_levels"]
    n, k = cfg["num_envs"], len(names)
    sizes = [n // k + (1 if i < n % k else 0) for i in range(k)]
    groups = []
    for size, name in zip(sizes, names, strict=True):
        kwargs = benchmark.level(cfg["env_id"], name).env_kwargs()
        if cfg["env_config"]:
            kwargs["config"] = _deep(kwargs.get("config", {}), cfg["env_config"])
        groups.append((size, kwargs))
    return groups


def make_env(cfg: dict[str, Any], seed_offset: int = 0, monitor: Path | None = None) -> Any:
    """The training ``VecEnv``: the levels' groups side by side, under ``VecMonitor`` (with
    ``is_success``)."""
    from stable_baselines3.common.vec_env import VecMonitor

    from rough_terrain_env.envs.sb3 import make_sb3_concat_env

    seed = TRAIN_SEED_BASE + 10**6 * cfg["seed"] + seed_offset
    env = make_sb3_concat_env(cfg["env_id"], train_groups(cfg), seed=seed,
                              threads=cfg["threads"] or None)
    return VecMonitor(env, filename=None if monitor is None else str(monitor),
                      info_keywords=("is_success",))


def _normalization(venv: Any) -> Any:
    from stable_baselines3.common.vec_env import VecNormalize

    from rough_terrain_env.analysis.controllers import ObsNormalization

    if isinstance(venv, VecNormalize) and venv.norm_obs:
        return ObsNormalization.from_vecnormalize(venv)
    return None


def save_policy(model: Any, path: Path, cfg: dict[str, Any], extra: dict[str, Any]) -> Path:
    """Saves ``model`` with its observation statistics and the run's metadata inside."""
    from rough_terrain_env.analysis._files import replace_atomically
    from rough_terrain_env.analysis.controllers import embed_normalization

    norm = _normalization(model.get_env())
    task = cfg["env_id"].split("/")[-1]
    meta = {"algo": cfg["algo"], "env_id": cfg["env_id"], "train_levels": cfg["train_levels"],
            "seed": cfg["seed"], "name": f"{cfg['algo']} {task} {path.stem}", **extra}

    def write(tmp: Path) -> None:
        model.save(tmp)
        embed_normalization(tmp, norm, meta)

    return replace_atomically(path, write)


def _policy_of(model: Any, name: str) -> Any:
    from rough_terrain_env.analysis.controllers import Policy

    norm = _normalization(model.get_env())

    def act(obs: Any) -> Any:
        return model.predict(norm(obs) if norm is not None else obs, deterministic=True)[0]

    return Policy(act, name=name)


def evaluate_on_suite(model: Any, cfg: dict[str, Any], videos: Path | None = None
                      ) -> dict[str, Any]:
    """The current policy on the evaluation levels (validation seeds, see the module docs);
    with ``videos``, a video of each level's first episode goes there."""
    from rough_terrain_env.analysis import benchmark, controllers

    ev = cfg["evaluation"]
    policy = _policy_of(model, "policy")
    out: dict[str, Any] = {}
    for name in ev["levels"]:
        lv = benchmark.apply_overrides(benchmark.level(cfg["env_id"], name),
                                       {"episodes": ev["episodes"], "seed": EVAL_SEED_OFFSET})
        threads = cfg["threads"] or None
        s = controllers.evaluate(cfg["env_id"], policy, cases=lv.cases(),
                                 num_envs=ev["num_envs"], threads=threads, **lv.env_kwargs())
        out[name] = {"score": s.score, "score_interval": s.score_interval,
                     "success_rate": s.success_rate, "success_interval": s.success_interval,
                     "end_reasons": s.end_reasons}
        if videos is not None:
            videos.mkdir(parents=True, exist_ok=True)
            out[name]["videos"] = [str(p) for p in benchmark.record_videos(
                cfg["env_id"], policy, lv, s, [0], videos, num_envs=ev["num_envs"],
                threads=threads)]
    return out


def _callbacks(cfg: dict[str, Any], out: Path, start_steps: int, t_start: float,
               eval_state: dict[str, Any]) -> list[Any]:
    from stable_baselines3.common.callbacks import BaseCallback, CheckpointCallback

    callbacks: list[Any] = []
    ck = cfg["checkpoints"]
    if ck["every"]:
        callbacks.append(CheckpointCallback(
            save_freq=max(1, ck["every"] // cfg["num_envs"]), save_path=str(out / "checkpoints"),
            name_prefix="model", save_vecnormalize=True,
            save_replay_buffer=bool(ck["replay_buffer"]) and cfg["algo"] == "SAC"))

        class Prune(BaseCallback):
            """Keeps the newest ``keep`` checkpoints."""

            def _on_step(self) -> bool:
                if self.n_calls % max(1, ck["every"] // cfg["num_envs"]) == 0:
                    prune_checkpoints(out / "checkpoints", int(ck["keep"]))
                return True

        callbacks.append(Prune())
    ev = cfg["evaluation"]
    if ev["every"]:
        class SuiteEval(BaseCallback):
            """Scores the policy on the evaluation levels every ``evaluation.every`` steps."""

            def _on_step(self) -> bool:
                if self.num_timesteps - eval_state["last"] >= ev["every"]:
                    eval_state["last"] = self.num_timesteps
                    run_evaluation(self.model, cfg, out, t_start, eval_state, self.logger)
                return True

        callbacks.append(SuiteEval())
    return callbacks


def run_evaluation(model: Any, cfg: dict[str, Any], out: Path, t_start: float,
                   state: dict[str, Any], logger: Any = None) -> dict[str, Any]:
    """One evaluation: logged, appended to ``evaluations.jsonl``, the best model kept."""
    t0 = time.perf_counter()
    videos = out / "videos" / f"{int(model.num_timesteps)}_steps" if cfg["evaluation"][
        "video"] else None
    levels = evaluate_on_suite(model, cfg, videos)
    mean = sum(v["score"] for v in levels.values()) / len(levels)
    row = {"steps": int(model.num_timesteps), "wall_time": time.perf_counter() - t_start,
           "eval_seconds": time.perf_counter() - t0, "mean_score": mean, "levels": levels}
    with open(out / "evaluations.jsonl", "a", encoding="utf-8") as f:
        f.write(json.dumps(row) + "\n")
    if logger is not None:
        for name, v in levels.items():
            logger.record(f"suite/{name}/score", v["score"])
            logger.record(f"suite/{name}/success_rate", v["success_rate"])
        logger.record("suite/mean_score", mean)
        logger.dump(model.num_timesteps)
    if mean > state.get("best", -1.0):
        state["best"] = mean
        save_policy(model, out / "best_model.zip", cfg, {"steps": int(model.num_timesteps),
                                                         "mean_score": mean})
    print(f"[eval] {row['steps']:>9} steps: mean score {mean:.3f} "
          + " ".join(f"{k} {v['score']:.2f}/{v['success_rate']:.0%}" for k, v in levels.items()),
          file=sys.stderr)
    return row


_STEPS = re.compile(r"model_(\d+)_steps\.zip$")


def checkpoints(folder: Path) -> list[tuple[int, Path]]:
    """The checkpoints in ``folder``, oldest first: (steps, model zip)."""
    if not folder.is_dir():
        return []
    found = [(int(m.group(1)), p) for p in folder.iterdir() if (m := _STEPS.search(p.name))]
    return sorted(found)


def prune_checkpoints(folder: Path, keep: int) -> None:
    """Removes all but the newest ``keep`` checkpoints (and their statistics)."""
    for steps, path in checkpoints(folder)[:-keep] if keep > 0 else []:
        for companion in (path, folder / f"model_vecnormalize_{steps}_steps.pkl",
                          folder / f"model_replay_buffer_{steps}_steps.pkl"):
            companion.unlink(missing_ok=True)


OUTPUTS = ("model.zip", "best_model.zip", "vecnormalize.pkl", "evaluations.jsonl", "run.json")


def train(cfg: dict[str, Any], out: Path, *, resume: bool = False, force: bool = False,
          progress_bar: bool = True, tensorboard: bool = True) -> Path:
    """Trains (or resumes) a run into ``out``; returns the final model's path."""
    import torch
    from stable_baselines3 import PPO, SAC
    from stable_baselines3.common.vec_env import VecNormalize

    existing = [n for n in OUTPUTS if (out / n).exists()] + (
        ["checkpoints/"] if checkpoints(out / "checkpoints") else [])
    if existing and not (resume or force):
        raise SystemExit(f"train.py: error: --out: `{out}` holds an earlier run "
                         f"({', '.join(existing)}); pass --resume to continue it or --force "
                         f"to start over")
    if force and not resume:
        for n in OUTPUTS:
            (out / n).unlink(missing_ok=True)
        prune_checkpoints(out / "checkpoints", 0)
    out.mkdir(parents=True, exist_ok=True)
    torch.set_num_threads(int(cfg["torch_threads"]))
    algo_cls = {"PPO": PPO, "SAC": SAC}[cfg["algo"]]
    found = checkpoints(out / "checkpoints") if resume else []
    if resume and not found:
        raise SystemExit(f"train.py: error: --resume: no checkpoint in `{out / 'checkpoints'}`")
    start_steps = found[-1][0] if found else 0
    env = make_env(cfg, seed_offset=start_steps, monitor=out / "monitor.csv")
    norm = cfg["normalize"]
    if found:
        steps, path = found[-1]
        stats = out / "checkpoints" / f"model_vecnormalize_{steps}_steps.pkl"
        venv = VecNormalize.load(str(stats), env) if stats.exists() else env
        model = algo_cls.load(str(path), env=venv, device=cfg["device"])
        buffer = out / "checkpoints" / f"model_replay_buffer_{steps}_steps.pkl"
        if cfg["algo"] == "SAC" and buffer.exists():
            model.load_replay_buffer(str(buffer))
        print(f"resuming from {path} ({steps} steps)", file=sys.stderr)
    else:
        venv = (VecNormalize(env, norm_obs=norm["obs"], norm_reward=norm["reward"],
                             clip_obs=norm["clip_obs"], gamma=norm["gamma"])
                if norm["obs"] or norm["reward"] else env)
        model = algo_cls("MlpPolicy", venv, seed=cfg["seed"], device=cfg["device"], verbose=0,
                         policy_kwargs=dict(cfg["policy_kwargs"]) or None,
                         tensorboard_log=str(out / "tb") if tensorboard else None,
                         **cfg["hyperparameters"])
        if cfg["initial_action"]:
            set_initial_action(model, [float(v) for v in cfg["initial_action"]])
    if not tensorboard:
        # No outputs; SB3's default logger would make an empty SB3-<date> folder in /tmp.
        from stable_baselines3.common.logger import Logger

        model.set_logger(Logger(folder=None, output_formats=[]))
    (out / "config.toml").write_text(_toml(cfg), encoding="utf-8")
    t_start = time.perf_counter()
    state: dict[str, Any] = {"last": start_steps, "best": _best_so_far(out)}
    remaining = max(0, cfg["timesteps"] - start_steps)
    interrupted = False
    try:
        model.learn(total_timesteps=remaining, reset_num_timesteps=not found,
                    progress_bar=progress_bar, tb_log_name=cfg["algo"].lower(),
                    callback=_callbacks(cfg, out, start_steps, t_start, state))
    except KeyboardInterrupt:
        interrupted = True
        steps = int(model.num_timesteps)
        (out / "checkpoints").mkdir(exist_ok=True)
        model.save(out / "checkpoints" / f"model_{steps}_steps.zip")
        if isinstance(model.get_env(), VecNormalize):
            model.get_env().save(str(out / "checkpoints" / f"model_vecnormalize_{steps}_steps.pkl"))
        print(f"interrupted at {steps} steps; checkpoint saved, continue with --resume",
              file=sys.stderr)
    wall = time.perf_counter() - t_start
    runs = json.loads((out / "run.json").read_text()) if (out / "run.json").exists() else []
    runs.append({"from_steps": start_steps, "to_steps": int(model.num_timesteps),
                 "seconds": wall, "steps_per_second": (model.num_timesteps - start_steps)
                 / max(wall, 1e-9), "interrupted": interrupted})
    (out / "run.json").write_text(json.dumps(runs, indent=2))
    if interrupted:
        env.close()
        raise KeyboardInterrupt
    if cfg["evaluation"]["every"]:
        run_evaluation(model, cfg, out, t_start, state)
    final = save_policy(model, out / "model.zip", cfg, {"steps": int(model.num_timesteps)})
    if isinstance(model.get_env(), VecNormalize):
        model.get_env().save(str(out / "vecnormalize.pkl"))
    if not (out / "best_model.zip").exists():
        save_policy(model, out / "best_model.zip", cfg, {"steps": int(model.num_timesteps)})
    env.close()
    return final


def _best_so_far(out: Path) -> float:
    path = out / "evaluations.jsonl"
    if not path.exists():
        return -1.0
    rows = [json.loads(line) for line in path.read_text().splitlines() if line.strip()]
    return max((r["mean_score"] for r in rows), default=-1.0)


_BARE_KEY = re.compile(r"^[A-Za-z0-9_-]+$")


def _toml(cfg: dict[str, Any]) -> str:
    """The resolved config as TOML that :func:`load_config` reads back (nested tables as
    dotted sections, keys quoted where TOML needs it)."""
    def key(k: str) -> str:
        return k if _BARE_KEY.match(k) else json.dumps(k)

    def value(v: Any) -> str:
        if isinstance(v, bool):
            return "true" if v else "false"
        if isinstance(v, list | tuple):
            return "[" + ", ".join(value(x) for x in v) + "]"
        if v is None or isinstance(v, dict):
            raise ConfigError(f"cannot write {v!r} as a TOML value")
        return json.dumps(v)

    lines: list[str] = []

    def table(prefix: str, d: dict[str, Any]) -> None:
        scalars = [(k, v) for k, v in d.items() if not isinstance(v, dict)]
        tables = [(k, v) for k, v in d.items() if isinstance(v, dict)]
        if prefix and (scalars or not tables):
            lines.extend(["", f"[{prefix}]"])
        lines.extend(f"{key(k)} = {value(v)}" for k, v in scalars if v is not None)
        for k, v in tables:
            table(f"{prefix}.{key(k)}" if prefix else key(k), v)

    table("", cfg)
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0] if __doc__ else None)
    p.add_argument("config", help="a TOML config, e.g. training/configs/braking_ppo.toml")
    p.add_argument("--out", required=True, help="the run's folder")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                   help="override a config key (TOML value; dotted keys), repeatable")
    p.add_argument("--timesteps", type=int, default=None, help="shorthand for --set timesteps=N")
    p.add_argument("--seed", type=int, default=None, help="shorthand for --set seed=N")
    p.add_argument("--resume", action="store_true", help="continue from the latest checkpoint")
    p.add_argument("--force", action="store_true", help="replace an earlier run in --out")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument("--no-tensorboard", action="store_true")
    p.add_argument("--export", default=None, metavar="ZIP",
                   help="copy the best model here when done (e.g. "
                        "training/policies/braking_ppo.zip)")
    args = p.parse_args(argv)
    sets = list(args.set)
    if args.timesteps is not None:
        sets.append(f"timesteps={args.timesteps}")
    if args.seed is not None:
        sets.append(f"seed={args.seed}")
    try:
        cfg = load_config(args.config, sets)
    except ConfigError as exc:
        print(f"train.py: error: {exc}", file=sys.stderr)
        return 2
    progress = not args.no_progress
    if progress:
        try:
            import rich  # noqa: F401
            import tqdm  # noqa: F401
        except ImportError:
            progress = False
    try:
        final = train(cfg, Path(args.out), resume=args.resume, force=args.force,
                      progress_bar=progress, tensorboard=not args.no_tensorboard and
                      _has_tensorboard())
    except KeyboardInterrupt:
        return 130
    if args.export:
        import shutil

        shutil.copyfile(Path(args.out) / "best_model.zip", args.export)
        print(f"exported {args.export}", file=sys.stderr)
    print(final)
    return 0


def _has_tensorboard() -> bool:
    try:
        import tensorboard  # noqa: F401
    except ImportError:
        print("train.py: tensorboard is not installed; no TensorBoard logs", file=sys.stderr)
        return False
    return True


if __name__ == "__main__":
    raise SystemExit(main())
