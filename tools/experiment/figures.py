#!/usr/bin/env python3
"""The figures of paper A's experiment from the files handeye-experiment
writes into DIR: receptive fields against iterations (Figs. 7 and 9), the
forward network's output error against iterations (Fig. 8), the reverse
network's test-error distribution (Figs. 10 and 11), the reach error
histogram, and (written by the experiment itself) the Stop-to-Fixate strip
(Fig. 12); and the open loop's error over the reaches of learning while
reaching (reach_learning.png).

usage: figures.py DIR
"""
import csv
import json
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def read(path):
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def main(out):
    report = json.load(open(os.path.join(out, "report.json")))
    # Each step's figures where it ran (--only runs one step).
    if "reach" in report:
        paper_figures(out, report)
    if "reach_learning" in report:
        reach_learning_figure(out, report["reach_learning"])


def reach_learning_figure(out, summary):
    """The open loop's error (the eye's, before any correction) over the
    consecutive reaches, learning while reaching against the control."""
    rows = read(os.path.join(out, "reach_learning.csv"))
    plt.figure(figsize=(7, 4))
    for mode, colour in (("learning", "tab:blue"), ("control", "tab:grey")):
        pts = [(int(r["reach"]), 1000 * float(r["open_loop_m"])) for r in rows
               if r["mode"] == mode and r["open_loop_m"] not in ("nan", "")]
        if not pts:
            continue
        xs, ys = zip(*pts)
        plt.plot(xs, ys, ".", color=colour, ms=3, alpha=0.5)
        # A running median over 25 reaches.
        med = []
        for i in range(len(ys)):
            w = sorted(ys[max(0, i - 12):i + 13])
            med.append(w[len(w) // 2])
        first = summary[mode]["open_loop_error_m"]["first_median"]
        last = summary[mode]["open_loop_error_m"]["last_median"]
        label = f"{mode}: first {summary['window']} median {1000 * first:.2f} mm, last {1000 * last:.2f} mm" \
            if first is not None and last is not None else mode
        plt.plot(xs, med, "-", color=colour, lw=1.5, label=label)
    plt.xlabel("reach")
    plt.ylabel("open-loop error (mm, the eye's)")
    plt.title("learning while reaching")
    plt.legend()
    plt.tight_layout()
    plt.savefig(os.path.join(out, "reach_learning.png"), dpi=110)
    plt.close()


def paper_figures(out, report):
    curves = {n: read(os.path.join(out, f"{n}_curve.csv")) for n in ("forward", "reverse")}
    for fig, name, paper in (("fig07_forward_rfs", "forward", 108), ("fig09_reverse_rfs", "reverse", 50)):
        rows = curves[name]
        it = [int(r["iteration"]) for r in rows]
        plt.figure(figsize=(6, 4))
        for k in range(3):
            plt.plot(it, [int(r[f"rf_{k}"]) for r in rows], label=f"output {k + 1}")
        plt.axhline(paper, color="grey", ls="--", lw=0.8, label=f"paper: {paper}")
        plt.xscale("symlog", linthresh=100)
        plt.xlabel("iterations")
        plt.ylabel("receptive fields")
        plt.title(f"{name} network: receptive fields")
        plt.legend()
        plt.tight_layout()
        plt.savefig(os.path.join(out, f"{fig}.png"), dpi=110)
        plt.close()
    rows = curves["forward"]
    plt.figure(figsize=(6, 4))
    it = [int(r["iteration"]) for r in rows]
    for k, j in enumerate(("j1", "j2", "j3")):
        plt.plot(it, [100 * float(r[f"error_{k}"]) for r in rows], label=j)
    plt.plot(it, [100 * float(r["error_mean"]) for r in rows], "k", lw=1.5, label="mean")
    plt.axvline(600, color="grey", ls=":", lw=0.8)
    plt.axhline(10, color="grey", ls="--", lw=0.8, label="paper: <10% after 600")
    plt.xscale("symlog", linthresh=100)
    plt.xlabel("iterations")
    plt.ylabel("output error (% of the test range)")
    plt.title("forward network: output error")
    plt.legend()
    plt.tight_layout()
    plt.savefig(os.path.join(out, "fig08_forward_error.png"), dpi=110)
    plt.close()
    fig, axes = plt.subplots(1, 2, figsize=(10, 4))
    for ax, name in zip(axes, ("forward", "reverse")):
        errs = [float(r["error"]) for r in read(os.path.join(out, f"{name}_test.csv"))]
        ax.plot(range(len(errs)), errs, "o", ms=4)
        ax.axhline(0.05, color="grey", ls="--", lw=0.8, label="0.05")
        below = sum(e < 0.05 for e in errs) / max(1, len(errs))
        ax.set_title(f"{name} network, test samples: {100 * below:.0f}% below 0.05")
        ax.set_xlabel("test sample")
        ax.set_ylabel("normalised error")
        ax.legend()
    plt.tight_layout()
    plt.savefig(os.path.join(out, "fig10_11_test_error.png"), dpi=110)
    plt.close()
    reach = read(os.path.join(out, "reach.csv"))
    err = [1000 * float(r["error_m"]) for r in reach if r["error_m"] not in ("nan", "")]
    ol = [1000 * float(r["open_loop_m"]) for r in reach if r["open_loop_m"] not in ("nan", "")]
    plt.figure(figsize=(6, 4))
    top = max(err + ol + [20])
    bins = [top * i / 30 for i in range(31)]
    if ol:
        plt.hist(ol, bins=bins, alpha=0.5, label="open loop (eye)")
    plt.hist(err, bins=bins, alpha=0.7, label="closed loop (ground truth)")
    plt.axvline(10, color="grey", ls="--", lw=0.8, label="10 mm")
    frac = report["reach"]["fraction_within_10mm"]
    plt.title(f"reach error: {100 * frac:.0f}% within 10 mm")
    plt.xlabel("error (mm)")
    plt.ylabel("trials")
    plt.legend()
    plt.tight_layout()
    plt.savefig(os.path.join(out, "reach_error.png"), dpi=110)
    plt.close()


if __name__ == "__main__":
    if len(sys.argv) != 2:
        sys.exit(__doc__)
    main(sys.argv[1])
