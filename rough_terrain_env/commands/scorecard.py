"""``rough-terrain scorecard``: each headline finding of the thesis against this project, with
the cause of every departure found by switching one unstated assumption at a time
(:mod:`rough_terrain_env.analysis.scorecard`)."""

from __future__ import annotations

import argparse

from rough_terrain_env.commands import _args
from rough_terrain_env.commands._output import (
    STDOUT,
    Outputs,
    add_force_argument,
    add_json_argument,
    write_json,
)


def _scorecard(args: argparse.Namespace) -> int:
    from rough_terrain_env.analysis import scorecard
    from rough_terrain_env.analysis._files import write_text_atomically

    outputs = Outputs("scorecard", args.force)
    outputs.file("--json", args.json)
    outputs.file("--markdown", args.markdown)
    outputs.check()
    quiet = args.quiet or STDOUT in (args.json, args.markdown)
    r = scorecard.scorecard(scorecard.FULL if args.full else scorecard.QUICK, seed=args.seed,
                            threads=args.threads,
                            progress=None if quiet else lambda m: print(f"  {m}", flush=True))
    if args.json:
        write_json(args.json, r.to_dict())
    table = r.markdown()
    if args.markdown == STDOUT:
        print(table, end="")
    elif args.markdown:
        write_text_atomically(args.markdown, table)
    if not quiet:
        d = r.to_dict()
        print(f"{d['reproduced']} of {len(r.findings)} findings reproduced on the defaults, "
              f"{d['preset_reproduced']} of the {sum(f.preset is not None for f in r.findings)} "
              f"the preset changes reproduced under preset `{r.preset}` ({r.wall_time:.0f} s)")
    return 0


def register(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    """Adds ``scorecard``."""
    p = sub.add_parser("scorecard", help="the thesis's findings against this project, and the "
                       "cause of each departure")
    p.add_argument("--full", action="store_true",
                   help="the documented sizes (Sobol n = 512, 300 runs per band; about 25 "
                   "minutes on 2 shared cores) instead of the quick ones (n = 64, 100)")
    p.add_argument("--seed", type=_args.seed, default=0)
    p.add_argument("--threads", type=_args.threads, default=None,
                   help="workers (default: all cores)")
    add_json_argument(p, "every finding and variant")
    p.add_argument("--markdown", metavar="PATH", nargs="?", const=STDOUT, default=None,
                   help="write the tables as Markdown to PATH (alone or with -: standard output)")
    add_force_argument(p)
    p.add_argument("--quiet", action="store_true", help="no progress output")
    p.set_defaults(func=_scorecard)
