#!/usr/bin/env python3
"""Draws the paper-resolution figures of docs/results.md from results/paper-runs (the runs'
summary.json and thinned timeseries.csv, collected by scripts/paper-runs.py):

  fig2c_x_vs_t_dR0.png    x(t) of the centre at F_m = 1.5e-4 for every R0 (d/R0 from 0.65 to 1)
  fig2e_vmin_vs_dR0.png   v_min against d/R0 at F_m = 1.5e-4 (stuck runs marked at zero)
  fig2d_x_vs_t_F.png      x(t) at d/R0 = 0.70 for every F_m
  fig2f_vmin_vs_F.png     v_min against F_m at d/R0 = 0.70

The v_min figures carry the capsule model's critical point (docs/results.md, The limiting model
beside the simulation) for the two force mappings, from `squeeze theory critical` (the binary in
$SQUEEZE, default target/release/squeeze; left out, with a message, when there is none): the
lattice values read as SI numbers scaled by 1e-6 (lengths in µm, kappa_A in N/m, forces in µN =
lattice force units), kappa_A = (kappa_s + 2 kappa_alpha)/3, overdamped criterion. The force on
the capsule is F_m V (the body force on the capsule's volume) or F_m nx pi d^2 (the pressure drop
of the whole period on a capsule that plugs the neck).

usage: "$(bash scripts/figures-env.sh)" scripts/paper-figures.py [DIR]   (matplotlib in a venv)
DIR: the collected runs (default results/paper-runs; results/paper-runs-volume-control for the
runs with the volume control); the figures are written there.
"""
import csv
import json
import math
import os
import subprocess
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

root = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..")
runs_dir = sys.argv[1] if len(sys.argv) > 1 else os.path.join(root, "results", "paper-runs")
out = runs_dir

runs = []
for name in sorted(os.listdir(runs_dir)):
    p = os.path.join(runs_dir, name, "summary.json")
    # Variants (a held run, another grid, another kappa_V) are not points of the figures.
    if not os.path.isfile(p) or name.endswith("_held") or "grid53" in name or "kappa_v" in name:
        continue
    s = json.load(open(p))
    rows = list(csv.DictReader(open(os.path.join(runs_dir, name, "timeseries.csv"))))
    c = s["config"]
    runs.append(
        {
            "name": name,
            "r0": c["container"]["radius"],
            "ratio": s["neck_inscribed_radius"] / c["container"]["radius"],
            "f": c["fluid"]["body_force"][0],
            # A run made before the volume guard (`run.max_volume_change`, 10 % by default)
            # whose volume moved by more than that ends `unstable` with the current code.
            "outcome": (
                "unstable: volume %+.1f %%" % (100 * s["volume_drift"])
                if abs(s["max_volume_drift"]) > 0.1
                else s["outcome"]
            ),
            "v_min": s["v_min"],
            "t": [int(r["step"]) for r in rows],
            "x": [float(r["x"]) for r in rows],
            "geometry": s["geometry"],
        }
    )


def neck_lines(ax, run):
    neck = run["geometry"]["neck"]
    ax.axhline(neck["entry"] - 0.5, color="0.4", ls="--", lw=0.8)
    ax.axhline(neck["entry"] + neck["length"] - 0.5, color="0.4", ls=":", lw=0.8)


def trajectories(sel, label, fname, title):
    if not sel:
        return
    fig, ax = plt.subplots(figsize=(7, 4.5))
    cmap = plt.get_cmap("viridis")
    for k, r in enumerate(sel):
        ax.plot(
            r["t"],
            r["x"],
            color=cmap(k / max(1, len(sel) - 1)),
            label="%s (%s)" % (label(r), r["outcome"]),
        )
    neck_lines(ax, sel[0])
    ax.set_xlabel("step")
    ax.set_ylabel("x of the centre (nodes)")
    ax.set_title(title + "  (dashed: neck entry, dotted: exit)")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(os.path.join(out, fname), dpi=110)
    plt.close(fig)


SQUEEZE = os.environ.get("SQUEEZE", os.path.join(root, "target", "release", "squeeze"))


def model_force(ratio, d, length, kappa_a):
    """The capsule model's critical force F* (lattice units) at d/R0 = ratio."""
    r0 = d / ratio
    out = subprocess.run(
        [SQUEEZE, "theory", "critical", "--model", "capsule", "--r0", "%.9ge-6" % r0,
         "--ratio", "%.9g" % ratio, "--l", "%.9ge-6" % length, "--kappa-a", "%.9g" % kappa_a,
         "--dynamics", "overdamped", "--json"],
        check=True, capture_output=True, text=True).stdout
    return json.loads(out)["critical_force"] * 1e6


def model_marks(sel):
    """The model's critical d/R0 at the runs' F_m, and its critical F_m at their d/R0, for the
    two force mappings: [(label, critical d/R0 or None, critical F_m or None)]."""
    if not sel or not os.path.isfile(SQUEEZE):
        print("no squeeze binary at %s: figures without the model" % SQUEEZE)
        return None
    c = json.load(open(os.path.join(runs_dir, sel[0]["name"], "summary.json")))["config"]
    g, k = c["geometry"], c["container"]
    d, length, nx = g["neck_radius"], g["neck_length"], g["nx"]
    kappa_a = (k["kappa_s"] + 2 * k["kappa_alpha"]) / 3
    volume = lambda ratio: 4 / 3 * math.pi * (d / ratio) ** 3
    maps = [("F = F_m V", volume), ("F = F_m nx pi d^2", lambda ratio: nx * math.pi * d * d)]
    return d, length, kappa_a, maps


def crossing(ratios, excess):
    """The ratio between grid points where excess changes sign from < 0 (stuck) to >= 0."""
    for (r1, e1), (r2, e2) in zip(zip(ratios, excess), zip(ratios[1:], excess[1:])):
        if e1 < 0 <= e2:
            return r1 + (r2 - r1) * (-e1) / (e2 - e1)
    return None


def vmin(sel, key, xlabel, fname, title, logx=False, model=None):
    if not sel:
        return
    fig, ax = plt.subplots(figsize=(6, 4.2))
    passed = [r for r in sel if r["outcome"] == "pass"]
    stuck = [r for r in sel if r["outcome"] == "stuck"]
    ax.plot([r[key] for r in passed], [r["v_min"] for r in passed], "o-", label="pass")
    ax.plot([r[key] for r in stuck], [0.0] * len(stuck), "x", ms=9, mew=2, color="C3",
            label="stuck")
    for (label, at), style in zip(model or [], ["--", ":"]):
        if at is not None:
            ax.axvline(at, color="0.3", ls=style, lw=1.2,
                       label="capsule model, %s: %s = %.3g" % (label, xlabel.split(" ")[0], at))
    if logx:
        ax.set_xscale("log")
    ax.set_xlabel(xlabel)
    ax.set_ylabel("v_min (lattice units)")
    ax.set_title(title)
    ax.legend()
    fig.tight_layout()
    fig.savefig(os.path.join(out, fname), dpi=110)
    plt.close(fig)


at_f = sorted([r for r in runs if abs(r["f"] - 1.5e-4) < 1e-12], key=lambda r: -r["ratio"])
trajectories(at_f, lambda r: "d/R0 = %.3f" % r["ratio"], "fig2c_x_vs_t_dR0.png",
             "F_m = 1.5e-4, L = 100")
m = model_marks(at_f)
marks_f = None
if m:
    d, length, kappa_a, maps = m
    ratios = [0.30 + 0.01 * i for i in range(70)]  # the model takes d/R0 < 1
    fstar = [model_force(r, d, length, kappa_a) for r in ratios]
    marks_f = [(label, crossing(ratios, [1.5e-4 * f(r) - fs for r, fs in zip(ratios, fstar)]))
               for label, f in maps]
    print("capsule model, critical d/R0 at F_m = 1.5e-4:", marks_f)
vmin(at_f, "ratio", "d/R0", "fig2e_vmin_vs_dR0.png", "v_min at F_m = 1.5e-4, L = 100",
     model=marks_f)
at_r = sorted([r for r in runs if abs(r["ratio"] - 0.7) < 1e-3], key=lambda r: r["f"])
trajectories(at_r, lambda r: "F_m = %g" % r["f"], "fig2d_x_vs_t_F.png", "d/R0 = 0.70, L = 100")
marks_r = None
if m and at_r:
    fs = model_force(0.7, d, length, kappa_a)
    marks_r = [(label, fs / f(0.7)) for label, f in maps]
    print("capsule model, critical F_m at d/R0 = 0.70:", marks_r)
vmin(at_r, "f", "F_m (lattice units)", "fig2f_vmin_vs_F.png", "v_min at d/R0 = 0.70, L = 100",
     logx=True, model=marks_r)
print("figures in", out)
