#!/usr/bin/python3
"""The loss curve of a run as a PNG: training L1 loss per logged step and the validation L2P
at L = 5, 15, 30, 45 (the run folder's train_log.csv and val_log.csv).

    models/train/plot_log.py runs/small --out models/silk-small-bandai-loss.png
"""
import argparse
import csv
import os

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def read(path):
    with open(path) as f:
        return list(csv.DictReader(f))


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("run", help="the run folder")
    p.add_argument("--out", required=True, help="the PNG to write")
    a = p.parse_args()
    train = read(os.path.join(a.run, "train_log.csv"))
    val_path = os.path.join(a.run, "val_log.csv")
    val = read(val_path) if os.path.exists(val_path) else []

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
    fig.tight_layout()
    fig.savefig(a.out)
    print(f"wrote {a.out}")


if __name__ == "__main__":
    main()
