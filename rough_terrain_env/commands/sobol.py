"""``rough-terrain sobol``: Sobol sensitivity indices (thesis section 4.3).

``--model closed-form`` runs the check of section 4.3.2 on the analytic stopping distance (m_v,
m_t, I_t, mu); ``--model stiff`` the same factors on the simulation with near-rigid springs;
``--model simulation`` the eleven factors of Table 4.1 on fractal terrain (braking: stopping
distance, turning: eq. 4.1 path error). The JSON lists, per factor, ``name``, ``bounds``,
``first``, ``total`` and their confidence half-widths ``first_conf``, ``total_conf``, plus the
run's ``wall_time`` in seconds.
"""

from __future__ import annotations

import argparse
from typing import Any

from rough_terrain_env.analysis.study_engine import DEFAULT_CHUNK
from rough_terrain_env.commands import _args
from rough_terrain_env.commands._output import (
    STDOUT,
    Outputs,
    add_force_argument,
    add_json_argument,
    make_folder,
    write_json,
)


def engine_options(args: argparse.Namespace) -> dict[str, Any]:
    """Study-engine keyword arguments from the shared options; checks ``--out-dir`` and, when
    it is given, tells the command line what to say after Ctrl-C."""
    if args.out_dir is not None:
        make_folder("--out-dir", args.out_dir)
        args.on_interrupt = (f"the finished chunks are kept in `{args.out_dir}`: run the same "
                             f"command again to resume")
    return {"out_dir": args.out_dir, "backend": args.backend, "threads": args.threads,
            "chunk_size": args.chunk_size, "progress": not args.quiet}


def add_engine_arguments(parser: argparse.ArgumentParser) -> None:
    """Options of the study engine, shared by the study commands."""
    parser.add_argument("--out-dir", metavar="DIR", default=None,
                        help="keep finished chunks here; rerunning resumes from them")
    parser.add_argument("--backend", choices=("local", "ray"), default="local",
                        help="run chunks here (default) or on a Ray cluster")
    parser.add_argument("--threads", type=_args.threads, default=None,
                        help="workers per chunk (default: all cores)")
    parser.add_argument("--chunk-size", type=_args.int_at_least(1), default=DEFAULT_CHUNK,
                        metavar="N", help=f"runs per chunk, the unit of saving (default "
                                          f"{DEFAULT_CHUNK}; resuming needs the same size)")
    parser.add_argument("--quiet", action="store_true", help="no progress bar")


def _effect(text: str) -> tuple[str, bool]:
    name, sep, value = text.partition("=")
    if not sep or value not in ("on", "off"):
        raise argparse.ArgumentTypeError(f"expected NAME=on or NAME=off, got {text!r}")
    return name, value == "on"


def add_effect_arguments(parser: argparse.ArgumentParser) -> None:
    """``--effect NAME=on|off``, repeatable: the core's switchable effects (``Effects`` in
    ``vehicle/model.rs``), for sim-to-real studies; and ``--preset NAME``, a named set of the
    thesis's unstated assumptions (``rough_terrain_env.analysis.scorecard.PRESETS``)."""
    parser.add_argument("--effect", type=_effect, action="append", default=[],
                        metavar="NAME=on|off",
                        help="switch a model effect, e.g. combined_slip=off (repeatable)")
    from rough_terrain_env.analysis.scorecard import PRESETS

    parser.add_argument("--preset", choices=tuple(PRESETS), default=None,
                        help="thesis: the set of unstated assumptions closest to the thesis's "
                        "findings (see docs/validation.md's scorecard); --effect overrides it")


def study_options(args: argparse.Namespace, *, ranges: bool) -> dict[str, Any]:
    """``effects`` (``--effect`` over the preset's), and the preset's ``terrain_settings``
    and, with ``ranges`` (a Sobol study), ``factor_range``."""
    options: dict[str, Any] = {"effects": {}}
    if args.preset is not None:
        from rough_terrain_env.analysis import scorecard

        switch = scorecard.preset(args.preset)
        options = switch.sobol_options() if ranges else switch.uncertainty_options()
    options["effects"] = {**options["effects"], **dict(args.effect)}
    return options


def _print(result: dict[str, Any]) -> None:
    print(f"{result['model']}, {result['maneuver']}: n = {result['n']}, {result['runs']} runs, "
          f"{result['wall_time']:.1f} s")
    print(f"{'factor':>22} {'first':>8} {'+-':>6} {'total':>8} {'+-':>6}")
    for f in result["factors"]:
        print(f"{f['name']:>22} {f['first']:8.4f} {f['first_conf']:6.3f} {f['total']:8.4f} "
              f"{f['total_conf']:6.3f}")
    if "terrain_share" in result:
        print(f"terrain realisation alone: {100 * result['terrain_share']:.1f} % of the variance")
    print_resume(result)


def print_resume(result: dict[str, Any]) -> None:
    """What a study run with ``--out-dir`` took from its chunk folder, if anything."""
    chunks = result.get("chunks")
    if chunks and (chunks["resumed_runs"] or chunks["damaged_chunks_rerun"]):
        print(f"resumed {chunks['resumed_runs']} runs from finished chunks; "
              f"{chunks['damaged_chunks_rerun']} damaged chunks were run again")


def _sobol(args: argparse.Namespace) -> int:
    if args.model in ("closed-form", "stiff") and args.maneuver != "braking":
        raise ValueError(f"--model {args.model} exists for --maneuver braking only")
    if args.model != "simulation" and (args.preset or args.effect):
        raise ValueError(f"--preset and --effect change the simulation on fractal terrain; "
                         f"--model {args.model} has neither")
    outputs = Outputs("sobol", args.force)
    outputs.file("--json", args.json)
    outputs.figure("--figure", args.figure)
    outputs.check()
    engine = engine_options(args)
    from rough_terrain_env.analysis import sobol  # SALib takes seconds to import

    if args.model == "closed-form":
        r = sobol.closed_form_study(args.n, model=args.variant, seed=args.seed, speed=args.speed)
    elif args.model == "stiff":
        r = sobol.stiff_simulation_study(args.n, seed=args.seed, speed=args.speed, **engine)
    else:
        r = sobol.maneuver_study(args.maneuver, args.n, seed=args.seed, terrain=args.terrain,
                                 terrain_seed=args.terrain_seed, terrain_runs=args.terrain_runs,
                                 speed=args.speed, **study_options(args, ranges=True),
                                 **engine)
    result = r.to_dict()
    if args.json:
        write_json(args.json, result)
    if args.figure:
        from rough_terrain_env.analysis import figures  # matplotlib only when asked

        figures.sobol_figure(r, args.figure, "4.7" if args.maneuver == "braking" else "4.8")
    if args.json != STDOUT:
        _print(result)
    return 0


def register(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    """Adds ``sobol``."""
    parser = sub.add_parser("sobol", help="Sobol sensitivity indices (section 4.3)")
    parser.add_argument("--maneuver", choices=("braking", "turning"), default="braking")
    parser.add_argument("--model", choices=("simulation", "closed-form", "stiff"),
                        default="simulation",
                        help="simulation: Table 4.1 on fractal terrain; closed-form: the "
                             "analytic stopping distance; stiff: the simulation with "
                             "near-rigid springs (section 4.3.2)")
    parser.add_argument("--n", type=_args.int_at_least(2), default=256,
                        help="base sample size (a power of two; runs = n (k + 2)); "
                             "the thesis: about 1000")
    parser.add_argument("--seed", type=_args.seed, default=0,
                        help="seed of the sample's scrambling")
    parser.add_argument("--speed", type=_args.positive, default=4.0, help="initial speed, m/s")
    parser.add_argument("--variant", choices=("exact", "thesis"), default="exact",
                        help="closed form: derived again (exact) or the thesis's B.15-B.18")
    parser.add_argument("--terrain", choices=("random", "fixed", "factor"), default="random",
                        help="terrain realisation per run: new (thesis), fixed, or a factor")
    parser.add_argument("--terrain-seed", type=_args.seed, default=0,
                        help="seed for --terrain fixed")
    parser.add_argument("--terrain-runs", type=_args.int_at_least(0), default=0,
                        help="also run the nominal robot on this many realisations")
    add_json_argument(parser, "the indices")
    parser.add_argument("--figure", metavar="PNG", help="write a bar chart")
    add_force_argument(parser)
    add_engine_arguments(parser)
    add_effect_arguments(parser)
    parser.set_defaults(func=_sobol)
