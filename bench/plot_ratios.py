"""Ratio to interpolation against the transition length L, from `silk benchmark --json` output.

One panel per metric (L2P, L2Q, NPSS) and one row of panels per benchmark run, one line per
method or row of the run (zero velocity, interpolation, and with --model the network and its
IK settings). Each argument is LABEL=FILE.json, the label the row's title:

    for s in test-takes test-styles; do
      build/release/silk benchmark bandai --data .data/bandai --split $s \\
          --model models/silk-small-bandai.safetensors --json > build/$s.json
    done
    /usr/bin/python3 bench/plot_ratios.py test-takes=build/test-takes.json \\
        test-styles=build/test-styles.json -o docs/images/bandai-ratios.png
"""

import argparse
import json
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

METRICS = ("L2P", "L2Q", "NPSS")
# Method -> (label, colour, line style); the app's colours: SILK orange, the keys' blue.
STYLE = {
    "zerov": ("zero velocity", "#7a828e", ":"),
    "interp": ("interpolation", "#4aa3ff", "-"),
    "silk": ("SILK, network alone (silk)", "#ff9f43", "--"),
    "silk+mirror": ("SILK, mirror averaged", "#e8913a", "-."),
    "silk+mirror+limbs": ("SILK, mirror averaged + limbs", "#cf7422", ":"),
    "silk+mirror+limbs+feet": ("SILK, mirror averaged + limbs + feet (default)", "#b85a10", "-"),
}


def read_run(argument):
    label, sep, path = argument.partition("=")
    if not sep or not label or not path:
        sys.exit(f"plot_ratios: expected LABEL=FILE.json, got '{argument}'")
    with open(path, encoding="utf-8") as f:
        run = json.load(f)
    if "interp" not in run.get("methods", {}):
        sys.exit(f"plot_ratios: {path} has no interp row: not `silk benchmark --json` output")
    return label, run


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("runs", nargs="+", metavar="LABEL=FILE.json")
    parser.add_argument("-o", "--out", required=True, help="the image (.png, .svg)")
    args = parser.parse_args()
    runs = [read_run(a) for a in args.runs]

    fig, axes = plt.subplots(len(runs), len(METRICS), figsize=(4.0 * len(METRICS), 3.0 * len(runs)),
                             squeeze=False, sharex=True)
    for r, (label, run) in enumerate(runs):
        methods = run["methods"]
        interp = methods["interp"]
        lengths = sorted(interp[METRICS[0]], key=int)
        for c, metric in enumerate(METRICS):
            ax = axes[r][c]
            for method in sorted(methods, key=lambda m: list(STYLE).index(m) if m in STYLE else len(STYLE)):
                name, colour, style = STYLE.get(method, (method, None, "-"))
                ratios = [methods[method][metric][L] / interp[metric][L] for L in lengths]
                ax.plot([int(L) for L in lengths], ratios, style, color=colour, marker="o", markersize=3,
                        label=name, linewidth=1.6)
            ax.set_title(f"{metric}, {label} ({run['windows']} windows)", fontsize=10)
            ax.set_xticks([int(L) for L in lengths])
            ax.set_ylim(bottom=0.0)
            ax.grid(True, alpha=0.3)
            if r == len(runs) - 1:
                ax.set_xlabel("transition length L (frames at 30 fps)")
            if c == 0:
                ax.set_ylabel("ratio to interpolation")
    handles, labels = axes[0][0].get_legend_handles_labels()
    columns = min(len(labels), 3)  # three a row: six labels do not fit one
    fig.legend(handles, labels, loc="lower center", ncol=columns, frameon=False, fontsize=9)
    fig.tight_layout(rect=(0, 0.035 * -(-len(labels) // columns), 1, 1))
    fig.savefig(args.out, dpi=110)
    print(f"{args.out}: {', '.join(label for label, _ in runs)}")


if __name__ == "__main__":
    main()
