"""``rough-terrain field-twin``: field data written from the nominal model plus named unmodelled
effects, with the nuisances real logs have (:mod:`rough_terrain_env.sim2real.twin`).

``--out DIR`` must be a new or empty folder: the twin writes the manifest and one file per trial
there and nothing else; ``--truth PATH`` writes how the data were made (effects, faults, the
robot's own parameters, every trial's draws) to a file outside it. Same seed, same bytes.
``--list-effects`` prints the library of unmodelled effects, ``--schema`` the manifest's JSON
Schema.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from rough_terrain_env.commands import _args
from rough_terrain_env.commands._output import (
    Outputs,
    add_force_argument,
    add_json_argument,
    check_folder,
    write_json,
)


def _run(args: argparse.Namespace) -> int:
    from rough_terrain_env import field
    from rough_terrain_env.sim2real import twin

    if args.schema:
        sys.stdout.write(field.schema_text())
        return 0
    if args.list_effects:
        payload = {"effects": twin.effect_registry()}
        if args.json is None:
            for e in payload["effects"]:
                params = ", ".join(f"{p['name']} [{p['unit']}] {p['default']} "
                                   f"({p['min']}..{p['max']})" for p in e["params"])
                print(f"{e['name']:22s} {e['kind']:8s} {params}")
        else:
            write_json(args.json, payload)
        return 0
    if args.out is None:
        raise ValueError("--out: the dataset folder is required (or --list-effects, --schema)")
    if args.seed is None:
        raise ValueError("--seed: required (same seed, same bytes)")
    out = Path(args.out)
    check_folder("--out", out)
    if out.exists() and any(out.iterdir()):
        raise ValueError(f"--out: `{out}` is not empty; the twin writes only into a new or "
                         f"empty folder")
    outputs = Outputs("field-twin", args.force)
    truth_path = outputs.file("--truth", args.truth)
    if truth_path is not None and out.absolute() in truth_path.absolute().parents:
        raise ValueError("--truth: must lie outside --out (nothing in the dataset may say how "
                         "it was made)")
    outputs.check()
    effects = [twin.parse_effect(e) for e in args.effect]
    faults = [twin.parse_fault(f) for f in args.fault]
    start = time.perf_counter()
    truth = twin.make(out, seed=args.seed, experiment=args.experiment, effects=effects,
                      faults=faults, storage=args.format, threads=args.threads)
    if truth_path is not None:
        write_json(truth_path, truth.to_dict())
    print(f"rough-terrain field-twin: wrote {len(truth.trials)} trials to `{out}` in "
          f"{time.perf_counter() - start:.1f} s", file=sys.stderr)
    return 0


def register(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    """Adds ``field-twin``."""
    p = sub.add_parser("field-twin", help="write field data from the model plus unmodelled "
                       "effects (for checking the diagnosis)")
    p.add_argument("--experiment", default="thesis", metavar="NAME|FILE",
                   help="thesis (bump and ramp traversals of Tables 3.3-3.4, the default), "
                   "bump (its bump traversals), small (four bump traversals per speed set), "
                   "braking or turning (section 4.2's maneuvers on flat ground at 2, 3 and "
                   "4 m/s) or a JSON file of planned trials")
    p.add_argument("--effect", action="append", default=[], metavar="NAME[:PARAM=VALUE,...]",
                   help="an unmodelled effect (repeatable; defaults from --list-effects)")
    p.add_argument("--fault", action="append", default=[], metavar="NAME[:KEY=VALUE,...]",
                   help="a fault outside every model: scale, vibration, clock (repeatable)")
    p.add_argument("--seed", type=_args.int_at_least(0), default=None, metavar="S")
    p.add_argument("--out", metavar="DIR", help="new or empty folder for the dataset")
    p.add_argument("--format", choices=("csv", "rosbag2"), default="csv")
    p.add_argument("--truth", metavar="PATH", help="write the truth here (outside DIR)")
    p.add_argument("--threads", type=_args.int_at_least(1), default=None, metavar="N")
    p.add_argument("--list-effects", action="store_true",
                   help="print the library of unmodelled effects and exit")
    p.add_argument("--schema", action="store_true",
                   help="print the field data manifest's JSON Schema and exit")
    add_json_argument(p, "the effect list (with --list-effects)")
    add_force_argument(p)
    p.set_defaults(func=_run)
