"""Learning curves of training runs: each run's evaluations on the suite's levels
(``evaluations.jsonl``, written by ``training/train.py``) against env steps, one panel per
level, one line per run. Runs of different tasks share a panel by the level's place in their
evaluation (easiest first); its title names every task's level there.

    python training/curves.py runs/braking_ppo runs/braking_sac --out braking_curves.png
    python training/curves.py runs/*_ppo --markdown        # the last evaluation as a table
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any


def load(run: Path) -> list[dict[str, Any]]:
    """The evaluations of a run, in order."""
    path = run / "evaluations.jsonl"
    if not path.exists():
        raise SystemExit(f"curves.py: error: `{run}` has no evaluations.jsonl")
    return [json.loads(line) for line in path.read_text().splitlines() if line.strip()]


def columns(runs: dict[str, list[dict[str, Any]]]) -> list[str]:
    """A label per level place: the level's name, or the runs' names there joined by " / "."""
    names = [list(rows[0]["levels"]) for rows in runs.values()]
    if len({len(n) for n in names}) != 1:
        raise SystemExit("curves.py: error: the runs evaluate different numbers of levels ("
                         + ", ".join(f"{r}: {len(n)}" for r, n in zip(runs, names, strict=True))
                         + ")")
    return [" / ".join(dict.fromkeys(col)) for col in zip(*names, strict=True)]


def _scores(rows: list[dict[str, Any]], place: int) -> list[float]:
    return [list(r["levels"].values())[place]["score"] for r in rows]


def figure(runs: dict[str, list[dict[str, Any]]], out: Path) -> Path:
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib.figure import Figure
    from matplotlib.ticker import FuncFormatter

    levels = columns(runs)
    fig = Figure(figsize=(3.2 * (len(levels) + 1), 3.2), dpi=110)
    axes = fig.subplots(1, len(levels) + 1, sharey=True)
    for name, rows in runs.items():
        steps = [r["steps"] for r in rows]
        (line,) = axes[0].plot(steps, [r["mean_score"] for r in rows], label=name)
        for j, ax in enumerate(axes[1:]):
            ax.plot(steps, _scores(rows, j), color=line.get_color())
    axes[0].set_title("mean over levels", fontsize=9)
    axes[0].set_ylabel("score (validation episodes)")
    axes[0].legend(fontsize=7)
    for ax, lv in zip(axes[1:], levels, strict=True):
        ax.set_title(lv, fontsize=7 if "/" in lv else 9)
    for ax in axes:
        ax.set_xlabel("env steps (millions)")
        ax.xaxis.set_major_formatter(FuncFormatter(lambda x, _: f"{x / 1e6:g}"))
        ax.set_ylim(0, 1.02)
    fig.tight_layout()
    fig.savefig(out)
    return out


def markdown(runs: dict[str, list[dict[str, Any]]]) -> str:
    levels = columns(runs)
    lines = ["| run | steps | " + " | ".join(levels) + " | mean |",
             "|---" * (len(levels) + 3) + "|"]
    for name, rows in runs.items():
        last = rows[-1]
        cells = [f"{_scores([last], j)[0]:.2f}" for j in range(len(levels))]
        lines.append(f"| {name} | {last['steps']:,} | " + " | ".join(cells)
                     + f" | {last['mean_score']:.2f} |")
    return "\n".join(lines) + "\n"


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0] if __doc__ else None)
    p.add_argument("runs", nargs="+", type=Path)
    p.add_argument("--out", type=Path, default=None, help="PNG of the curves")
    p.add_argument("--markdown", action="store_true", help="print the last evaluations")
    args = p.parse_args()
    runs = {run.name: load(run) for run in args.runs}
    if args.out:
        print(figure(runs, args.out))
    if args.markdown or not args.out:
        print(markdown(runs), end="")


if __name__ == "__main__":
    main()
