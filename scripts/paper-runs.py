#!/usr/bin/env python3
"""Collects finished paper runs into results/paper-runs: each run's summary.json, its
timeseries.csv thinned to every 1000 steps, and table.md (outcome, v_free, v_min, passage time,
steps, volume drift at the end and the largest during the run).

usage: scripts/paper-runs.py RUNS_DIR [COMMIT]
RUNS_DIR holds one folder per run, named after its config in examples/paper/.
"""
import json
import os
import shutil
import sys

runs, commit = sys.argv[1], (sys.argv[2] if len(sys.argv) > 2 else "?")
root = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..")
out = os.path.join(root, "results", "paper-runs")
os.makedirs(out, exist_ok=True)
rows = []
for name in sorted(os.listdir(runs)):
    src = os.path.join(runs, name)
    summary = os.path.join(src, "summary.json")
    if not os.path.isfile(summary):
        continue
    s = json.load(open(summary))
    dst = os.path.join(out, name)
    os.makedirs(dst, exist_ok=True)
    shutil.copy(summary, os.path.join(dst, "summary.json"))
    with open(os.path.join(src, "timeseries.csv")) as f, open(
        os.path.join(dst, "timeseries.csv"), "w"
    ) as g:
        for k, line in enumerate(f):
            step = line.split(",", 1)[0]
            if k == 0 or (step.isdigit() and int(step) % 1000 == 0):
                g.write(line)
    for png in ("trajectory.png", "shape.png"):
        if os.path.isfile(os.path.join(src, png)):
            shutil.copy(os.path.join(src, png), os.path.join(dst, png))
    c = s["config"]
    r0 = c["container"]["radius"]
    d = s.get("neck_inscribed_radius") or 0
    f = c["fluid"]["body_force"][0]
    g = s["geometry"]
    fmt = lambda v, p="%.3e": "—" if v is None else p % v
    rows.append(
        (
            f,
            r0,
            "| %s | %d × %d × %d | %g | %.3f | %g | **%s** | %s | %s | %s | %d | %+.2f %% | %.2f %% |"
            % (
                name,
                g["nx"],
                g["ny"],
                g["nz"],
                r0,
                d / r0,
                f,
                s["outcome"]
                + (
                    " (held: stuck_time = %g)" % c["run"]["stuck_time"]
                    if name.endswith("_held")
                    else ""
                ),
                fmt(s["v_free"]),
                fmt(s["v_min"]),
                fmt(s["passage_time"], "%d"),
                s["steps"],
                100 * s["volume_drift"],
                100 * s["max_volume_drift"],
            ),
        )
    )
rows.sort()
with open(os.path.join(out, "table.md"), "w") as t:
    t.write(
        "Paper-geometry runs (neck d = 5.5, L = 100, tau = 1, 1280 faces, the paper's moduli, "
        "interpolated walls), squeeze commit %s.\n"
        "Each: `squeeze run examples/paper/NAME.toml --out out/paper/NAME` (run here with "
        "`vtk_interval = 0`); regenerate this table with `scripts/paper-runs.py RUNS_DIR COMMIT`.\n\n"
        % commit
    )
    t.write(
        "| run | grid | R0 | d/R0 | F_m | outcome | v_free | v_min | passage time | steps | volume drift (end) | largest drift |\n"
        "|---|---|---|---|---|---|---|---|---|---|---|---|\n"
    )
    for _, _, line in rows:
        t.write(line + "\n")
print(open(os.path.join(out, "table.md")).read())
