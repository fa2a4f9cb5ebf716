"""``rough-terrain robustness``: controllers' success rate, score and metric bands against the
thesis's input uncertainty u (section 4.4), on one figure; with ``--sobol``, the Sobol total
indices of each controller's score over the factors of Table 4.1: which uncertainty hurts it
most (:mod:`rough_terrain_env.analysis.robustness`).

::

    rough-terrain robustness --env Braking-v0 --controller baseline \\
        --policy training/policies/braking_ppo.zip --levels 0.02,0.05,0.1,0.2,0.3,0.5 \\
        --episodes 200 --json braking_u.json --figure braking_u.png
    rough-terrain robustness --env Braking-v0 --controller baseline --sobol --n 128 \\
        --json braking_sobol.json --figure braking_sobol.png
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
    write_json,
)
from rough_terrain_env.commands.benchmark import (
    add_controller_arguments,
    build_controllers,
    env_id,
)


def _levels(text: str) -> list[float]:
    try:
        values = [float(v) for v in text.split(",")]
    except ValueError as exc:
        raise argparse.ArgumentTypeError(f"expected comma-separated numbers, got {text!r}") from exc
    if not values or any(not 0 <= v <= 1 for v in values):  # NaN fails the comparison too
        raise argparse.ArgumentTypeError(f"levels must lie in [0, 1], got {text!r}")
    if len(set(values)) != len(values):
        raise argparse.ArgumentTypeError(f"levels repeat a value: {text!r}")
    return sorted(values)


def _param_range(text: str) -> tuple[str, tuple[float, float]]:
    name, _, rest = text.partition("=")
    try:
        lo, hi = (float(v) for v in rest.split(":"))
    except ValueError as exc:
        raise argparse.ArgumentTypeError(f"expected group.field=LO:HI, got {text!r}") from exc
    if not name or not lo < hi:
        raise argparse.ArgumentTypeError(f"expected group.field=LO:HI with LO < HI, got {text!r}")
    return name, (lo, hi)


def register(sub: Any) -> None:
    """Adds the subcommand's parser."""
    p = sub.add_parser("robustness", help="controllers against input uncertainty; Sobol "
                       "indices of their scores", description=__doc__.splitlines()[0]
                       if __doc__ else None)
    p.add_argument("--env", type=env_id, default="RoughTerrain/Braking-v0",
                   help="environment: Braking-v0, Turning-v0, Bump-v0, Ramp-v0 or Ditch-v0")
    add_controller_arguments(p)
    p.add_argument("--base-level", default="nominal", metavar="L",
                   help="the benchmark level whose settings and seed are the base (default "
                        "nominal; its own randomisation is replaced)")
    p.add_argument("--levels", type=_levels, default=None,
                   help="uncertainty levels u, comma-separated (default: the thesis's "
                        "0.02,0.05,0.1,0.2,0.3,0.5; 0 is nominal parameters)")
    p.add_argument("--episodes", type=_args.int_at_least(2), default=None,
                   help="episodes per level and controller (default: the level's, 200)")
    p.add_argument("--seed", type=_args.int_at_least(0, 2**40), default=None,
                   help="added to the base level's seed")
    p.add_argument("--sobol", action="store_true",
                   help="Sobol indices of each controller's score instead of the bands")
    p.add_argument("--n", type=_args.int_at_least(2, 2**16), default=64,
                   help="Sobol base sample (n (k + 2) factor samples; default 64)")
    p.add_argument("--repeats", type=_args.int_at_least(1, 1000), default=8,
                   help="episodes per Sobol factor sample, on the same seeds (default 8)")
    p.add_argument("--param", type=_param_range, action="append", default=None,
                   metavar="NAME=LO:HI",
                   help="a further Sobol factor: a robot parameter by dotted name, uniform "
                        "over [LO, HI] (e.g. an unmodelled effect's magnitude); repeatable")
    p.add_argument("--num-envs", type=_args.int_at_least(1), default=32)
    p.add_argument("--threads", type=_args.threads, default=None)
    add_json_argument(p, "the bands or indices")
    p.add_argument("--figure", metavar="PNG", default=None)
    add_force_argument(p)
    p.set_defaults(func=_run)


def _run(args: argparse.Namespace) -> int:
    from rough_terrain_env.analysis import benchmark, robustness

    benchmark.level(args.env, args.base_level)  # an unknown level is an error before work
    if not args.sobol and (args.param or args.n != 64 or args.repeats != 8):
        raise ValueError("--n, --repeats and --param belong to --sobol")
    if args.sobol and args.levels is not None:
        raise ValueError("--levels: the Sobol study samples the factors uniformly; drop "
                         "--levels or --sobol")
    outputs = Outputs("robustness", args.force)
    outputs.file("--json", args.json)
    outputs.figure("--figure", args.figure)
    outputs.check()
    bench = build_controllers(args)
    quiet = args.json == STDOUT

    def progress(text: str) -> None:
        if not quiet:
            print(f"  running {text}", file=sys.stderr)

    if args.sobol:
        results = [robustness.sobol_indices(
            args.env, c, n=args.n, repeats=args.repeats, base=args.base_level,
            seed=args.seed or 0, params=dict(args.param or []), num_envs=args.num_envs,
            threads=args.threads, progress=progress) for c in bench]
        if args.json:
            write_json(args.json, {"env_id": args.env, "sobol": [r.to_dict() for r in results]})
        if args.figure:
            robustness.sobol_figure(results, args.figure)
        if not quiet:
            for r in results:
                print(f"{r.controller} on {args.env.split('/')[-1]} ({r.base.name}): mean "
                      f"score {r.mean_score:.3f}, {r.episodes} episodes, {r.wall_time:.1f} s")
                for name, st in r.ranking():
                    print(f"  {name:28s} total {st:6.3f}")
        return 0
    bands = robustness.uncertainty_bands(
        args.env, bench, args.levels, base=args.base_level, episodes=args.episodes,
        seed=args.seed, num_envs=args.num_envs, threads=args.threads, progress=progress)
    if args.json:
        write_json(args.json, bands.to_dict())
    if args.figure:
        robustness.bands_figure(bands, args.figure)
    if not quiet:
        print(f"{args.env} on level {bands.base.name}, {bands.base.episodes} episodes per "
              f"point, {bands.wall_time:.1f} s")
        for b in bands.bands:
            lo, hi = b.success_interval
            print(f"  u = {b.uncertainty:<5g} {b.controller:36s} success {b.success_rate:5.1%} "
                  f"[{lo:.2f}, {hi:.2f}]  score {b.score:.3f}")
    return 0
