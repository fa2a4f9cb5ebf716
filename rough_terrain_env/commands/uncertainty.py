"""``rough-terrain uncertainty``: output uncertainty against input uncertainty (section 4.4).

Every Table 4.1 factor normal with σ = u·mean/3 at each level u; per level the 99 % interval of
the stopping distance (normal fit) or of the eq. 4.1 path error (beta fit), and the asymptote
of the interval width as u -> 0 with its terrain and parameter shares.
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from rough_terrain_env.commands import _args
from rough_terrain_env.commands._output import (
    STDOUT,
    Outputs,
    add_force_argument,
    add_json_argument,
    write_json,
)
from rough_terrain_env.commands.sobol import (
    add_effect_arguments,
    add_engine_arguments,
    engine_options,
    print_resume,
    study_options,
)


def figure_names(maneuver: str) -> tuple[str, str]:
    """The files ``--figure-dir`` receives: the distributions and the width figures."""
    first, second = ("4_10", "4_11") if maneuver == "braking" else ("4_13", "4_14")
    return (f"fig_{first}_{maneuver}_distributions.png", f"fig_{second}_{maneuver}_width.png")


def _levels(text: str) -> tuple[float, ...]:
    try:
        values = tuple(float(v) for v in text.split(","))
    except ValueError as exc:
        raise argparse.ArgumentTypeError(f"expected comma-separated numbers, got {text!r}") from exc
    if not values or any(not 0 < v <= 1 for v in values):  # NaN fails the comparison too
        raise argparse.ArgumentTypeError(f"levels must lie in (0, 1], got {text!r}")
    if len(set(values)) != len(values):
        raise argparse.ArgumentTypeError(f"levels repeat a value: {text!r}")
    return values


def _print(result: dict[str, Any]) -> None:
    print(f"{result['maneuver']} ({result['output']}, {result['fit']} fit): {result['runs']} "
          f"runs, {result['wall_time']:.1f} s")
    print(f"{'u':>6} {'mean':>9} {'std':>9} {'99% lo':>9} {'99% hi':>9} {'KS p':>6}")
    for lv in result["levels"]:
        lo, hi = lv["fit_interval_99"]
        print(f"{lv['u']:6.2f} {lv['mean']:9.4f} {lv['std']:9.4f} {lo:9.4f} {hi:9.4f} "
              f"{lv['ks_pvalue']:6.2f}")
    a = result["asymptote"]
    print(f"asymptote of the 99 % width as u -> 0: {a['w0']:.4g}")
    if "terrain_width_99" in a:
        print(f"nominal robot on new terrains: 99 % width {a['terrain_width_99']:.4g}")
    print_resume(result)


def _uncertainty(args: argparse.Namespace) -> int:
    from rough_terrain_env.analysis import uncertainty

    outputs = Outputs("uncertainty", args.force)
    outputs.file("--json", args.json)
    outputs.folder("--figure-dir", args.figure_dir, figure_names(args.maneuver))
    outputs.check()
    engine = engine_options(args)
    r = uncertainty.study(args.maneuver, levels=args.levels or uncertainty.LEVELS, n=args.n,
                          seed=args.seed,
                          terrain_runs=args.terrain_runs, decompose=args.decompose,
                          speed=args.speed, **study_options(args, ranges=False), **engine)
    result = r.to_dict()
    if args.json:
        write_json(args.json, result)
    if args.figure_dir:
        from rough_terrain_env.analysis import figures  # matplotlib only when asked

        out = Path(args.figure_dir)
        braking = args.maneuver == "braking"
        distributions, width = figure_names(args.maneuver)
        figures.uncertainty_distributions_figure(r, out / distributions,
                                                 "4.10" if braking else "4.13")
        figures.uncertainty_width_figure(r, out / width, "4.11" if braking else "4.14")
    if args.json != STDOUT:
        _print(result)
    return 0


def register(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    """Adds ``uncertainty``."""
    parser = sub.add_parser("uncertainty", help="uncertainty propagation (section 4.4)")
    parser.add_argument("--maneuver", choices=("braking", "turning"), default="braking")
    parser.add_argument("--n", type=_args.int_at_least(3), default=200,
                        help="runs per level (the thesis: 1000)")
    parser.add_argument("--levels", type=_levels, default=None,
                        help="input levels u, comma-separated (default 0.02,0.05,0.1,0.2,0.3,0.5)")
    parser.add_argument("--terrain-runs", type=_args.int_at_least(0), default=0,
                        help="also run the nominal robot on this many terrains")
    parser.add_argument("--decompose", action="store_true",
                        help="also run each level on one fixed terrain (parameter share)")
    parser.add_argument("--seed", type=_args.seed, default=0)
    parser.add_argument("--speed", type=_args.positive, default=4.0, help="initial speed, m/s")
    add_json_argument(parser, "the result")
    parser.add_argument("--figure-dir", metavar="DIR", help="write the figures here")
    add_force_argument(parser)
    add_engine_arguments(parser)
    add_effect_arguments(parser)
    parser.set_defaults(func=_uncertainty, levels=None)
