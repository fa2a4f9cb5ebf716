"""``rough-terrain diagnose DIR``: where the simulation departs from a field dataset, which
unmodelled effect explains it (or that none does), and how far the gap shrinks held out
(:mod:`rough_terrain_env.sim2real.diagnose`; the method is in ``docs/sim2real.md``).

Without DIR it diagnoses the example dataset the package ships (made by the field twin with one
effect; its truth is not shipped). ``--report DIR`` writes a Markdown report with figures into
a new or empty folder. ``--blind-check`` runs the built-in blind check instead: cases drawn
and written by a separate process, diagnosed from their files only, scored against the truth.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from rough_terrain_env.commands import _args
from rough_terrain_env.commands._output import (
    Outputs,
    add_force_argument,
    add_json_argument,
    check_folder,
    write_json,
)
from rough_terrain_env.sim2real.blind import CLASSES


def example_dataset() -> Path:
    """The example field dataset shipped with the package."""
    return Path(__file__).resolve().parent.parent / "sim2real" / "example"


def _run(args: argparse.Namespace) -> int:
    from rough_terrain_env.sim2real import blind, diagnose, report

    outputs = Outputs("diagnose", args.force)
    outputs.file("--json", args.json)
    if args.report is not None:
        folder = check_folder("--report", args.report)
        if folder.exists() and any(folder.iterdir()):
            raise ValueError(f"--report: `{folder}` is not empty; reports go to a new or "
                             f"empty folder")
    outputs.check()
    if not args.blind_check and (args.candidate is not None or args.experiment != "thesis"
                                 or args.klass or args.no_checks):
        raise ValueError("--candidate, --experiment, --class and --no-checks go with "
                         "--blind-check (a dataset's library is narrowed with --exclude)")
    if args.blind_check:
        if args.dir is not None:
            raise ValueError("DIR: --blind-check draws its own cases; give no DIR")
        summary = blind.run(cases=args.cases, seed=args.seed, threads=args.threads,
                            progress=not args.quiet, experiment=args.experiment,
                            library=args.candidate,
                            classes=tuple(args.klass or blind.CLASSES),
                            checks=not args.no_checks)
        if args.json is not None:
            write_json(args.json, summary)
        if args.json != "-":
            print(blind.format_text(summary))
        return 0
    folder = Path(args.dir) if args.dir is not None else example_dataset()
    opts = diagnose.Options(threads=args.threads, seed=args.seed)
    result = diagnose.diagnose(folder, exclude=args.exclude, options=opts)
    if args.json is not None:
        write_json(args.json, result.to_dict())
    if args.report is not None:
        report.write(result, args.report, folder)
    if args.json != "-":
        print(report.format_text(result))
    return 0


def register(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    """Adds ``diagnose``."""
    p = sub.add_parser("diagnose", help="diagnose the gap between a field dataset and the "
                       "simulation")
    p.add_argument("dir", nargs="?", metavar="DIR",
                   help="field dataset folder (default: the shipped example)")
    p.add_argument("--exclude", action="append", default=[], metavar="NAME",
                   help="leave an effect out of the candidate library (repeatable)")
    p.add_argument("--report", metavar="DIR", help="write a Markdown report with figures")
    p.add_argument("--blind-check", action="store_true",
                   help="run the built-in blind check instead of diagnosing DIR")
    p.add_argument("--cases", type=_args.int_at_least(1), default=6, metavar="N",
                   help="blind-check cases per class (default 6)")
    p.add_argument("--experiment", default="thesis", metavar="NAME|FILE",
                   help="blind check: the field twin's experiment for every case (default "
                   "thesis)")
    p.add_argument("--candidate", action="append", default=None, metavar="NAME",
                   help="blind check: narrow the candidate library to these effects "
                   "(repeatable; default all)")
    p.add_argument("--class", dest="klass", action="append", default=None,
                   choices=CLASSES,
                   help="blind check: only these classes of cases (repeatable; default all)")
    p.add_argument("--no-checks", action="store_true",
                   help="blind check: skip the known-effect checks (left out, restored, held-out "
                   "speed)")
    p.add_argument("--seed", type=_args.int_at_least(0), default=0, metavar="S")
    p.add_argument("--threads", type=_args.int_at_least(1), default=None, metavar="N")
    p.add_argument("--quiet", action="store_true", help="no progress on standard error")
    add_json_argument(p, "the result")
    add_force_argument(p)
    p.set_defaults(func=_run)
