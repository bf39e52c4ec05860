#!/usr/bin/python3
"""The loss curve of a run as a PNG: training L1 loss per logged step and the validation L2P
at L = 5, 15, 30, 45 (the run folder's train_log.csv and val_log.csv). Several folders are the
stages of one run (--init), in order: each is drawn up to the step where the next one began,
and a dotted line marks where each stage began (its data plan changes the loss).

    models/train/plot_log.py runs/small [runs/stage2 ...] --out models/silk-small-bandai-loss.png
"""
import argparse
import csv
import os

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def read(path):
    if not os.path.exists(path):
        return []
    with open(path) as f:
        return list(csv.DictReader(f))


def stage_rows(runs, name):
    """The rows of every stage's `name` log, each stage cut where the next one began."""
    starts = [stage_start(run) for run in runs]
    rows = []
    for i, run in enumerate(runs):
        end = next((s for s in starts[i + 1:] if s is not None), None)
        rows += [r for r in read(os.path.join(run, name)) if end is None or int(r["step"]) < end]
    return rows


def stage_start(run):
    """The first step a run folder logged (None for an empty log)."""
    log = read(os.path.join(run, "train_log.csv"))
    return int(log[0]["step"]) if log else None


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("runs", nargs="+", help="the run folder (several: the stages of one run, in order)")
    p.add_argument("--out", required=True, help="the PNG to write")
    a = p.parse_args()
    train, val = stage_rows(a.runs, "train_log.csv"), stage_rows(a.runs, "val_log.csv")

    fig, (left, right) = plt.subplots(1, 2, figsize=(11, 4), dpi=110)
    left.plot([int(r["step"]) for r in train], [float(r["loss"]) for r in train], lw=0.8)
    left.set(xlabel="step", ylabel="L1 loss (normalised features, missing frames)", yscale="log",
             title="training loss")
    left.grid(alpha=0.3)
    for L in (5, 15, 30, 45):
        right.plot([int(r["step"]) for r in val], [float(r[f"L2P@{L}"]) for r in val], marker="o", ms=3, label=f"L = {L}")
    right.set(xlabel="step", ylabel="L2P", title="validation L2P (held-out takes)")
    right.grid(alpha=0.3)
    right.legend()
    for start in map(stage_start, a.runs[1:]):
        for ax in (left, right) if start is not None else ():
            ax.axvline(start, color="grey", ls=":", lw=1)
    fig.tight_layout()
    fig.savefig(a.out)
    print(f"wrote {a.out}")


if __name__ == "__main__":
    main()
