"""``rough-terrain throughput`` (alias ``bench``): whole-simulator throughput on the reference
workload (the controller suite is ``rough-terrain benchmark``).

The robot under the eq. 3.2 speed controller over fractal terrain of D = 2.3, timed inside
Rust (no Python in the loop): integrator steps per second and real-time factor on one core,
then the same workload on every core side by side.
"""

from __future__ import annotations

import argparse
import json
import os
from typing import Any

from rough_terrain_env import _core
from rough_terrain_env.commands import _args
from rough_terrain_env.commands._output import (
    STDOUT,
    Outputs,
    add_force_argument,
    add_json_argument,
    write_json,
)


def measure(steps: int = 20_000, threads: int | None = None, repeats: int = 5) -> dict[str, Any]:
    """Throughput as a dict (see the core's ``throughput::Throughput``): medians over
    ``repeats`` single and parallel timings taken in turn, with their ranges."""
    if steps < 1:
        raise ValueError(f"steps must be >= 1, got {steps}")
    if repeats < 1:
        raise ValueError(f"repeats must be >= 1, got {repeats}")
    if threads is not None and threads < 1:
        raise ValueError(f"threads must be >= 1, got {threads}")
    n = threads if threads is not None else (os.cpu_count() or 1)
    result: dict[str, Any] = json.loads(_core.throughput_json(steps, n, repeats))
    return result


def _bench(args: argparse.Namespace) -> int:
    outputs = Outputs("throughput", args.force)
    outputs.file("--json", args.json)
    outputs.check()
    result = measure(args.steps, args.threads, args.repeats)
    if args.json:
        write_json(args.json, result)
    if args.json != STDOUT:
        for key, value in result.items():
            print(f"{key:>32}: {value:.6g}" if isinstance(value, float) else f"{key:>32}: {value}")
    return 0


def register(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    """Adds ``bench``."""
    parser = sub.add_parser("throughput", aliases=["bench"],
                            help="measure simulator throughput (alias: bench)")
    add_json_argument(parser, "the result")
    add_force_argument(parser)
    parser.add_argument("--steps", type=_args.int_at_least(1), default=20_000,
                        help="steps per simulator")
    parser.add_argument("--threads", type=_args.threads, default=None,
                        help="workers (default: all cores)")
    parser.add_argument("--repeats", type=_args.int_at_least(1), default=5,
                        help="timings of each kind, taken in turn; medians are reported")
    parser.set_defaults(func=_bench)
