#!/usr/bin/env python3
"""Collects finished paper runs into results/paper-runs: each run's summary.json, its
timeseries.csv thinned to every 1000 steps, its plots and the squeeze commit that ran it
(commit.txt); then writes table.md over every run collected there (outcome, v_free, v_min,
passage time, steps, volume drift at the end and the largest during the run, the volume
control's time, the wall contact's distance, commit).

usage: scripts/paper-runs.py RUNS_DIR COMMIT [OUT]
RUNS_DIR holds one folder per run, named after its config in examples/paper/, run by COMMIT;
OUT defaults to results/paper-runs.
"""
import json
import os
import shutil
import sys

if len(sys.argv) not in (3, 4):
    sys.exit(__doc__)
runs, commit = sys.argv[1], sys.argv[2]
root = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..")
out = sys.argv[3] if len(sys.argv) == 4 else os.path.join(root, "results", "paper-runs")
os.makedirs(out, exist_ok=True)
for name in sorted(os.listdir(runs)):
    src = os.path.join(runs, name)
    summary = os.path.join(src, "summary.json")
    if not os.path.isfile(summary):
        continue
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
    with open(os.path.join(dst, "commit.txt"), "w") as g:
        g.write(commit + "\n")
rows = []
for name in sorted(os.listdir(out)):
    summary = os.path.join(out, name, "summary.json")
    if not os.path.isfile(summary):
        continue
    s = json.load(open(summary))
    run_commit = open(os.path.join(out, name, "commit.txt")).read().strip()
    c = s["config"]
    r0 = c["container"]["radius"]
    d = s.get("neck_inscribed_radius") or 0
    f = c["fluid"]["body_force"][0]
    g = s["geometry"]
    fmt = lambda v, p="%.3e": "—" if v is None else p % v
    # The volume control's time the run used (summaries before it existed: off), and the
    # wall contact's distance (none before physics version 4).
    t = s.get("volume_control_time", c["container"].get("volume_control_time")) or 0
    t = "off" if t == 0 else "%.3g" % t
    contact = c["container"].get("wall_contact") or 0
    contact = "none" if contact == 0 else "%g" % contact
    rows.append(
        (
            f,
            r0,
            "| %s | %d × %d × %d | %g | %.3f | %g | **%s** | %s | %s | %s | %d | %+.2f %% | %.2f %% | %s | %s | %s |"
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
                t,
                contact,
                run_commit,
            ),
        )
    )
rows.sort()
with open(os.path.join(out, "table.md"), "w") as t:
    t.write(
        "Paper-geometry runs (neck d = 5.5, L = 100, tau = 1, 1280 faces, the paper's moduli, "
        "interpolated walls); the squeeze commit that ran each is in its row.\n"
        "Each: `squeeze run examples/paper/NAME.toml --out out/paper/NAME` (run here with "
        "`vtk_interval = 0`); collect runs and regenerate this table with "
        "`scripts/paper-runs.py RUNS_DIR COMMIT [OUT]`.\n\n"
    )
    t.write(
        "| run | grid | R0 | d/R0 | F_m | outcome | v_free | v_min | passage time | steps | volume drift (end) | largest drift | volume control T | wall contact | commit |\n"
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n"
    )
    for _, _, line in rows:
        t.write(line + "\n")
print(open(os.path.join(out, "table.md")).read())
