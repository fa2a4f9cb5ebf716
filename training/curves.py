"""Learning curves of training runs: each run's evaluations on the suite's levels
(``evaluations.jsonl``, written by ``training/train.py``) against env steps, one panel per
level, one line per run.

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


def figure(runs: dict[str, list[dict[str, Any]]], out: Path) -> Path:
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib.figure import Figure

    levels = list(next(iter(runs.values()))[0]["levels"])
    fig = Figure(figsize=(3.2 * (len(levels) + 1), 3.2), dpi=110)
    axes = fig.subplots(1, len(levels) + 1, sharey=True)
    for name, rows in runs.items():
        steps = [r["steps"] for r in rows]
        (line,) = axes[0].plot(steps, [r["mean_score"] for r in rows], label=name)
        for ax, lv in zip(axes[1:], levels, strict=True):
            ax.plot(steps, [r["levels"][lv]["score"] for r in rows], color=line.get_color())
    axes[0].set_title("mean over levels", fontsize=9)
    axes[0].set_ylabel("score (validation episodes)")
    axes[0].legend(fontsize=7)
    for ax, lv in zip(axes[1:], levels, strict=True):
        ax.set_title(lv, fontsize=9)
    for ax in axes:
        ax.set_xlabel("env steps")
        ax.set_ylim(0, 1.02)
    fig.tight_layout()
    fig.savefig(out)
    return out


def markdown(runs: dict[str, list[dict[str, Any]]]) -> str:
    levels = list(next(iter(runs.values()))[0]["levels"])
    lines = ["| run | steps | " + " | ".join(levels) + " | mean |",
             "|---" * (len(levels) + 3) + "|"]
    for name, rows in runs.items():
        last = rows[-1]
        cells = [f"{last['levels'][lv]['score']:.2f}" for lv in levels]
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
