"""``rough-terrain benchmark``: controllers and trained policies on the benchmark suite's levels
of a task (:mod:`rough_terrain_env.analysis.benchmark`), scored with 95 % intervals, as JSON,
a Markdown table, a figure and videos of chosen episodes.

Every controller meets the same episodes (each level has its own seeds), so the rows compare
like with like::

    rough-terrain benchmark --env Braking-v0 --controller baseline \\
        --policy training/policies/braking_ppo.zip --json braking.json --markdown braking.md \\
        --figure braking.png --video videos --video-episodes 0,1

``--episodes``, ``--seed``, ``--uncertainty`` and ``--sensor-noise`` change the levels (other
episodes, or harder ones); the JSON then says so (``"canonical": false``). ``controllers`` is
the command's former name and still works.
"""

from __future__ import annotations

import argparse
import sys
from typing import Any

from rough_terrain_env.commands import _args
from rough_terrain_env.commands._output import (
    STDOUT,
    Outputs,
    add_force_argument,
    add_json_argument,
    check_folder,
    make_folder,
    write_json,
)


def env_id(text: str) -> str:
    """An argparse type: one of the package's environments, as ``Bump-v0`` or
    ``RoughTerrain/Bump-v0`` (the ids come from the core's task table)."""
    from rough_terrain_env.envs import ENV_IDS

    value = text if "/" in text else f"RoughTerrain/{text}"
    if value not in ENV_IDS:
        names = ", ".join(i.split("/")[-1] for i in ENV_IDS)
        raise argparse.ArgumentTypeError(f"unknown environment {text!r}; expected one of {names}")
    return value


def controller_spec(text: str) -> str:
    """An argparse type: a controller spec, checked (``baseline`` is resolved per env later)."""
    from rough_terrain_env.analysis import controllers

    try:
        controllers.parse_controller(text, "RoughTerrain/Turning-v0")
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from exc
    return text


def episode_list(text: str) -> list[int]:
    """An argparse type: comma-separated episode indices (integers >= 0)."""
    try:
        values = [int(v) for v in text.split(",") if v.strip()]
    except ValueError as exc:
        raise argparse.ArgumentTypeError(f"expected integers separated by commas, got "
                                         f"{text!r}") from exc
    if not values or min(values) < 0:
        raise argparse.ArgumentTypeError(f"expected integers >= 0, got {text!r}")
    return values


CONTROLLER_HELP = ("baseline (the task's), throttle:U, speed:V[:GAIN], hold[:GAIN] (the "
                   "approach speed), brake:V[:DECEL[:MARGIN]] (V 0: the approach speed), turn "
                   "(the nominal turn, open loop) or random[:SEED]; repeatable")


def add_controller_arguments(p: argparse.ArgumentParser) -> None:
    """``--controller`` and ``--policy`` (shared with ``robustness``)."""
    p.add_argument("--controller", type=controller_spec, action="append", metavar="SPEC",
                   help=CONTROLLER_HELP + " (default: baseline unless --policy is given)")
    p.add_argument("--policy", action="append", metavar="PATH", default=None,
                   help="a saved stable-baselines3 policy (zip; its observation statistics "
                        "inside it or in a vecnormalize.pkl beside it); repeatable")


def build_controllers(args: argparse.Namespace) -> list[Any]:
    """The controllers of ``--controller`` and ``--policy``, in that order."""
    from rough_terrain_env.analysis import controllers

    specs = args.controller or ([] if args.policy else ["baseline"])
    out = [controllers.parse_controller(s, args.env) for s in specs]
    for path in args.policy or []:
        try:
            out.append(controllers.load_policy(path))
        except ImportError as exc:
            raise ValueError(f"--policy: loading a policy needs stable-baselines3 "
                             f"(pip install rough-terrain-env[train]): {exc}") from exc
        except (OSError, ValueError) as exc:
            raise ValueError(f"--policy: {exc}") from exc
    names = [c.name for c in out]
    for i, name in enumerate(names):
        if names.count(name) > 1:
            out[i].name = f"{name} #{names[:i + 1].count(name)}"
    return out


def register(sub: Any) -> None:
    """Adds the subcommand's parser (``controllers``, its former name, as an alias)."""
    p = sub.add_parser("benchmark", aliases=["controllers"],
                       help="score controllers and policies on the benchmark suite's levels",
                       description=__doc__.splitlines()[0] if __doc__ else None)
    p.add_argument("--env", type=env_id, default="RoughTerrain/Bump-v0",
                   help="environment: Braking-v0, Turning-v0, Bump-v0, Ramp-v0 or Ditch-v0")
    p.add_argument("--level", action="append", metavar="L", default=None,
                   help="a level by name or number (0: easiest; repeatable; default: all)")
    add_controller_arguments(p)
    p.add_argument("--episodes", type=_args.int_at_least(1), default=None,
                   help="episodes per level (default: the level's, 200)")
    p.add_argument("--num-envs", type=_args.int_at_least(1), default=32)
    p.add_argument("--seed", type=_args.seed, default=None,
                   help="added to each level's seed: other episodes of the same levels")
    p.add_argument("--uncertainty", type=_args.real(0.0, 1.0), default=None,
                   help="replace the levels' randomisation: normal with u = 3 sigma / mean "
                        "(0: nominal parameters)")
    p.add_argument("--sensor-noise", action="store_true", default=None,
                   help="sensor noise on every level")
    p.add_argument("--threads", type=_args.threads, default=None)
    add_json_argument(p, "the suite's results")
    p.add_argument("--markdown", metavar="PATH", nargs="?", const=STDOUT, default=None,
                   help="write the table as Markdown to PATH (alone or -: standard output)")
    p.add_argument("--figure", metavar="PNG", default=None, help="bar chart of the scores")
    p.add_argument("--video", metavar="DIR", default=None,
                   help="write videos of chosen episodes (--video-episodes) into DIR")
    p.add_argument("--video-episodes", type=episode_list, default=[0], metavar="LIST",
                   help="episode numbers to record per level and controller (default 0)")
    add_force_argument(p)
    p.set_defaults(func=_run)


def _run(args: argparse.Namespace) -> int:
    from rough_terrain_env.analysis import benchmark

    chosen = (list(benchmark.levels(args.env)) if args.level is None
              else [benchmark.level(args.env, name) for name in args.level])
    limit = _args.MAX_SEED - args.num_envs + 1 - max(lv.seed for lv in chosen)
    if args.seed is not None and args.seed > limit:
        raise ValueError(f"--seed: sub-environment i starts from the level's seed + --seed + "
                         f"i, so --seed must be <= {limit} with --num-envs {args.num_envs}, "
                         f"got {args.seed}")
    if args.episodes is not None and args.video:
        bad = [e for e in args.video_episodes if e >= args.episodes]
        if bad:
            raise ValueError(f"--video-episodes: {bad[0]} is not below --episodes "
                             f"{args.episodes}")
    if args.json == STDOUT and args.markdown == STDOUT:
        raise ValueError("--markdown: standard output already carries --json")
    outputs = Outputs("benchmark", args.force)
    outputs.file("--json", args.json)
    outputs.file("--markdown", args.markdown)
    outputs.figure("--figure", args.figure)
    if args.video:
        check_folder("--video", args.video)
    outputs.check()
    bench = build_controllers(args)
    quiet = STDOUT in (args.json, args.markdown)

    def progress(text: str) -> None:
        if not quiet:
            print(f"  running {text}", file=sys.stderr)

    videos: list[str] = []

    def on_score(lv: Any, controller: Any, score: Any) -> None:
        if not args.video:
            return
        folder = make_folder("--video", args.video)
        for path in benchmark.record_videos(args.env, controller, lv, score,
                                            args.video_episodes, folder,
                                            num_envs=args.num_envs, threads=args.threads):
            videos.append(str(path))

    result = benchmark.run(
        args.env, bench, level_names=[lv.name for lv in chosen], episodes=args.episodes,
        seed=args.seed, uncertainty=args.uncertainty, sensor_noise=args.sensor_noise,
        num_envs=args.num_envs, threads=args.threads, progress=progress, on_score=on_score)
    payload = result.to_dict()
    if videos:
        payload["videos"] = videos
    if args.json:
        write_json(args.json, payload)
    table = benchmark.markdown(result)
    if args.markdown == STDOUT:
        sys.stdout.write(table)
    elif args.markdown:
        from rough_terrain_env.analysis._files import write_text_atomically

        write_text_atomically(args.markdown, table)
    if args.figure:
        benchmark.figure(result, args.figure)
    if not quiet:
        print(f"{args.env} ({benchmark.SUITE} v{benchmark.SUITE_VERSION}"
              + (", modified: " + ", ".join(f"{k} {v}" for k, v in result.overrides.items())
                 if result.overrides else "") + ")")
        for r in result.results:
            s = r.score
            lo, hi = s.score_interval
            ends = ", ".join(f"{k} {v}" for k, v in s.end_reasons.items())
            print(f"  {r.level.name:12s} {s.controller:36s} score {s.score:5.3f} "
                  f"[{lo:.2f}, {hi:.2f}]  success {s.success_rate:5.1%}  ({ends})")
        for path in videos:
            print(f"  video {path}")
    return 0
