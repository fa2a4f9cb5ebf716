"""``rough-terrain controllers``: scripted baseline controllers on an environment, nominal or
under the thesis's normal randomisation, with success rates and their 95 % intervals
(:mod:`rough_terrain_env.analysis.controllers`).

Every controller meets the same seeds, so their rows compare like with like::

    rough-terrain controllers --env Ditch-v0 --controller speed:1.4 --controller speed:3.2 \\
        --controller speed:7.4 --episodes 200 --uncertainty 0.1 --json ditch.json
"""

from __future__ import annotations

import argparse
from typing import Any

from rough_terrain_env.commands._args import int_at_least
from rough_terrain_env.commands._output import write_json


def register(sub: Any) -> None:
    """Adds the subcommand's parser."""
    p = sub.add_parser("controllers", help="benchmark baseline controllers on an environment",
                       description=__doc__.splitlines()[0] if __doc__ else None)
    p.add_argument("--env", default="Bump-v0",
                   help="environment, e.g. Bump-v0, Ramp-v0, Ditch-v0, Braking-v0")
    p.add_argument("--controller", action="append", metavar="SPEC",
                   help="throttle:U, speed:V[:GAIN] or brake:V[:DECEL[:MARGIN]] (repeatable; "
                        "default: throttle:1 and speed holds at 1.5 and 3 m/s)")
    p.add_argument("--episodes", type=int_at_least(1), default=200)
    p.add_argument("--num-envs", type=int_at_least(1), default=32)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--uncertainty", type=float, default=0.0,
                   help="normal randomisation with u = 3 sigma / mean (0: nominal parameters)")
    p.add_argument("--sensor-noise", action="store_true")
    p.add_argument("--threads", type=int_at_least(1), default=None)
    p.add_argument("--json", metavar="PATH", help="write the scores as JSON (- for stdout)")
    p.set_defaults(func=_run)


def _run(args: argparse.Namespace) -> int:
    from rough_terrain_env.analysis import controllers
    from rough_terrain_env.envs import normal_randomization

    specs = args.controller or ["throttle:1", "speed:1.5", "speed:3"]
    bench = [controllers.parse_controller(s) for s in specs]
    env_id = args.env if "/" in args.env else f"RoughTerrain/{args.env}"
    kwargs: dict[str, Any] = {"sensor_noise": args.sensor_noise}
    if args.uncertainty:
        kwargs["randomization"] = normal_randomization(args.uncertainty)
    scores = [controllers.evaluate(env_id, c, episodes=args.episodes, num_envs=args.num_envs,
                                   seed=args.seed, threads=args.threads, **kwargs)
              for c in bench]
    if args.json:
        write_json(args.json, [s.to_dict() for s in scores])
    if args.json != "-":
        print(f"{env_id}, {args.episodes} episodes each, u = {args.uncertainty:g}")
        for s in scores:
            lo, hi = s.success_interval
            ends = ", ".join(f"{k} {v}" for k, v in s.end_reasons.items())
            print(f"  {s.controller:44s} success {s.success_rate:5.1%} [{lo:.2f}, {hi:.2f}]"
                  f"  {s.mean_duration:5.2f} s  ({ends})")
    return 0
