#!/usr/bin/env python3
"""Scaling table and chart from fluidbed runs (docs/jobscripts.md).

Usage: collect.py DIR [DIR ...] [--out PREFIX]
Reads every DIR/**/summary.json (the run summary each fluidbed run leaves in its output directory, docs/output.md;
jobscripts/submit.sh makes one directory per point), or a summary.json or a point's fluidbed.log given directly
(the summary beside it); writes PREFIX.csv, PREFIX.md and, with matplotlib, PREFIX.png (PREFIX default:
DIR/scaling).

Per run: ranks, map (DMDA or METIS), particles, DEM steps, wall time (the -log_view total, "Time (sec)", when the
run had -log_view, else the time loop's), particle-steps/s, time per stage (DEM, Gas, Coupling, Output,
Partition: the -log_view stage times, average over ranks), the owned-particle imbalance at the end and the
rebalances. Runs are grouped by case and map and sorted by ranks; a group whose particle count grows with the
ranks is weak scaling (efficiency = t(P0)/t(P) per step), otherwise strong (speed-up t(P0)/t(P), efficiency =
speed-up x P0/P). Repeats of a point (same case, map, ranks) are represented by their median run (by s/step: what
the efficiency uses), with the best wall time and the spread. The lines jobscripts/local/run-point.sh appends to
the point's fluidbed.log (each rank's CPU share, the machine's other load) are read from there.
"""
import csv
import json
import os
import re
import sys

STAGES = ["DEM", "Gas", "Coupling", "Output", "Partition", "Main Stage"]
SUMMARY = "summary.json"


def parse_run(path):
    """One run from its summary.json (None when it is not a fluidbed run summary)."""
    try:
        with open(path) as f:
            d = json.load(f)
    except (OSError, ValueError) as e:
        sys.stderr.write("collect.py: skipping %s: %s\n" % (path, e))
        return None
    if not str(d.get("format", "")).startswith("fluidbed-run-summary-"):
        return None
    r = {"summary": path, "case": d["case"]["name"], "ranks": int(d["ranks"])}
    r["map"] = "METIS" if d["partition"]["map"] == "metis" else "DMDA"
    if r["ranks"] == 1:
        r["map"] = "DMDA"  # one rank owns everything whatever the map: the common base of both maps' groups
    r["steps"] = int(d["time"]["steps"])
    r["t_end"] = float(d["time"]["end_s"])
    r["wall"] = float(d["wall_s"])
    r["rate"] = float(d["throughput"]["particle_steps_per_s"])
    p = d["particles"]
    r["particles"] = int(p["count"])
    r["imbalance"] = p["owned_max"] / (p["count"] / r["ranks"]) if p["count"] else 1.0
    r["ghosts"] = int(p["ghosts"])
    if d.get("log_view") and d.get("stages_total_s"):
        r["wall"] = float(d["stages_total_s"])  # -log_view's "Time (sec)": the whole run, set-up included
        if r["particles"]:
            r["rate"] = r["particles"] * r["steps"] / r["wall"]
    for s, t in (d.get("stages") or {}).items():
        if s in STAGES:
            r["stage_" + s] = float(t["avg_s"])
    r["rebalances"] = int(d["partition"]["rebalances"])
    # jobscripts/local/run-point.sh: each rank's CPU share and the machine's other load during the run, appended
    # to the point's log (the last run's lines: a log may hold several runs)
    log = os.path.join(os.path.dirname(path), "fluidbed.log")
    if os.path.isfile(log):
        text = open(log, errors="replace").read()
        starts = [m.start() for m in re.finditer(r"^fluidbed \S+ \| case ", text, re.M)]
        run = text[starts[-1]:] if starts else text
        shares = [(float(a) + float(b)) / max(1e-9, float(c))
                  for a, b, c in re.findall(r"^rank-cpu: (\S+) user (\S+) sys (\S+) wall", run, re.M)]
        if shares:
            r["cpu_share"] = min(shares)
        o = re.search(r"^local-load: other (\S+) cores", run, re.M)
        if o:
            r["other_cores"] = float(o.group(1))
    return r


def find_summaries(args):
    found, missing = [], []
    for a in args:
        if os.path.isfile(a):
            s = a if a.endswith(".json") else os.path.join(os.path.dirname(a) or ".", SUMMARY)
            (found if os.path.isfile(s) else missing).append(s)
            continue
        for root, _dirs, files in os.walk(a):
            if SUMMARY in files:
                found.append(os.path.join(root, SUMMARY))
            elif "fluidbed.log" in files:
                missing.append(os.path.join(root, SUMMARY))
    for m in sorted(set(missing)):
        sys.stderr.write("collect.py: no %s (the run has not finished, or is older than the run summary)\n" % m)
    return sorted(set(found))


def main(argv):
    args, out = [], None
    i = 1
    while i < len(argv):
        if argv[i] == "--out" and i + 1 < len(argv):
            out = argv[i + 1]
            i += 2
            continue
        if argv[i] in ("-h", "--help"):
            print(__doc__)
            return 0
        args.append(argv[i])
        i += 1
    if not args:
        sys.stderr.write(__doc__)
        return 2
    out = out or os.path.join(args[0] if os.path.isdir(args[0]) else os.path.dirname(args[0]) or ".", "scaling")
    runs = [r for r in (parse_run(p) for p in find_summaries(args)) if r]
    if not runs:
        sys.stderr.write("collect.py: no fluidbed run summaries (%s) in %s\n" % (SUMMARY, " ".join(args)))
        return 1
    # average repeats
    points = {}
    for r in runs:
        points.setdefault((r["case"], r["map"], r["ranks"], r.get("particles", 0)), []).append(r)
    rows = []
    for key in sorted(points):
        rs = points[key]
        # a point's numbers are those of its median run (by s/step); the best wall time and the spread beside
        rs = sorted(rs, key=lambda x: x["wall"] / max(1, x["steps"]))
        per_step = [x["wall"] / max(1, x["steps"]) for x in rs]
        med = rs[(len(rs) - 1) // 2]
        row = {"case": key[0], "map": key[1], "ranks": key[2], "particles": key[3], "runs": len(rs),
               "steps": med["steps"], "wall_s": med["wall"], "best_wall_s": rs[0]["wall"],
               "s_per_step": per_step[(len(rs) - 1) // 2], "spread": (per_step[-1] - per_step[0]) / per_step[0],
               "particle_steps_per_s": med["rate"], "imbalance": med.get("imbalance", 1.0),
               "ghosts": med.get("ghosts", 0), "rebalances": med["rebalances"],
               "cpu_share": med.get("cpu_share", ""), "other_cores": med.get("other_cores", "")}
        for s in STAGES:
            row["t_" + s.replace(" ", "_")] = med.get("stage_" + s, "")
        rows.append(row)
    # efficiency per group (case, map), relative to the smallest rank count of the case: a group without a run
    # there (e.g. METIS, whose 1-rank run is the DMDA one) is measured against the case's run at that count
    bases = {}
    for group in sorted({(r["case"], r["map"]) for r in rows}):
        g = sorted([r for r in rows if (r["case"], r["map"]) == group], key=lambda r: r["ranks"])
        weak = len({r["particles"] for r in g}) > 1
        p0 = min(r["ranks"] for r in rows if r["case"] == group[0])
        at_p0 = [r for r in rows if r["case"] == group[0] and r["ranks"] == p0 and (weak or r["particles"] == g[0]["particles"])]
        base = g[0] if g[0]["ranks"] == p0 or not at_p0 else sorted(at_p0, key=lambda r: r["map"])[0]
        if base is not g[0]:
            bases[group] = base  # the chart draws the group's line from the common base
        for r in g:
            r["scaling"] = "weak" if weak else "strong"
            if weak:
                r["speedup"] = ""
                r["efficiency"] = base["s_per_step"] / r["s_per_step"]
            else:
                r["speedup"] = base["s_per_step"] / r["s_per_step"]
                r["efficiency"] = r["speedup"] * base["ranks"] / r["ranks"]
    cols = ["case", "map", "scaling", "ranks", "particles", "runs", "steps", "wall_s", "best_wall_s", "s_per_step", "spread",
            "particle_steps_per_s", "speedup", "efficiency", "imbalance", "ghosts", "rebalances", "cpu_share",
            "other_cores"] + \
           ["t_" + s.replace(" ", "_") for s in STAGES]
    with open(out + ".csv", "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=cols)
        w.writeheader()
        for r in rows:
            w.writerow({k: r.get(k, "") for k in cols})

    def fmt(v, spec):
        return ("%" + spec) % v if v != "" else "-"

    lines = ["| case | map | scaling | ranks | particles | wall [s] (best) | s/step | particle-steps/s | speed-up | "
             "efficiency | imbalance | ghosts | DEM [s] | Gas [s] | Coupling [s] | repeats (spread) | "
             "CPU share | other load [cores] |",
             "|---|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---|---:|---:|"]
    for r in rows:
        lines.append("| %s | %s | %s | %d | %d | %.1f (%.1f) | %.4f | %.3g | %s | %s | %.3f | %.0f | %s | %s | %s | %d (%.0f %%) "
                     "| %s | %s |" % (
            r["case"], r["map"], r["scaling"], r["ranks"], r["particles"], r["wall_s"], r["best_wall_s"], r["s_per_step"],
            r["particle_steps_per_s"], fmt(r["speedup"], ".2f"), fmt(r["efficiency"], ".2f"), r["imbalance"],
            r["ghosts"], fmt(r["t_DEM"], ".1f"), fmt(r["t_Gas"], ".1f"), fmt(r["t_Coupling"], ".1f"), r["runs"],
            100 * r["spread"], fmt(r["cpu_share"], ".2f"), fmt(r["other_cores"], ".2f")))
    open(out + ".md", "w").write("\n".join(lines) + "\n")
    print("\n".join(lines))
    print("\nwrote %s.csv and %s.md" % (out, out))
    try:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        print("(no chart: matplotlib is not installed; apt-get install python3-matplotlib)")
        return 0
    fig, ax = plt.subplots(1, 2, figsize=(12, 4.3))
    for group in sorted({(r["case"], r["map"]) for r in rows}):
        g = sorted([r for r in rows if (r["case"], r["map"]) == group], key=lambda r: r["ranks"])
        style = "--s" if group[1] == "METIS" else "-o"
        pts = [(r["ranks"], r["efficiency"]) for r in g]
        if group in bases:
            pts = [(bases[group]["ranks"], 1.0)] + pts
        ax[0].plot([p[0] for p in pts], [p[1] for p in pts], style,
                   label="%s, %s map (%s)" % (group[0], group[1], g[0]["scaling"]))
    ax[0].set_xscale("log", base=2)
    ax[0].set_xlabel("ranks")
    ax[0].set_ylabel("parallel efficiency")
    ax[0].set_ylim(0, 1.2)
    ax[0].axhline(1.0, color="grey", lw=0.5)
    ax[0].grid(True, alpha=0.3)
    ax[0].legend(fontsize=8)
    ax[0].set_title("parallel efficiency")
    labels, bottoms = [], None
    x = list(range(len(rows)))
    for s, c in zip(["DEM", "Gas", "Coupling", "Output", "Partition"],
                    ["tab:blue", "tab:orange", "tab:green", "tab:grey", "tab:red"]):
        v = [(r["t_" + s] if r["t_" + s] != "" else 0.0) * r["ranks"] for r in rows]  # core-seconds
        if not any(v):
            continue
        ax[1].bar(x, v, bottom=bottoms, color=c, label=s)
        bottoms = v if bottoms is None else [a + b for a, b in zip(bottoms, v)]
    ax[1].set_xticks(x)
    ax[1].set_xticklabels(["%s\n%s %d" % (r["case"][:14], r["map"], r["ranks"]) for r in rows], fontsize=7)
    ax[1].set_ylabel("core-seconds (stage time x ranks)")
    ax[1].set_title("where the time goes (-log_view stages)")
    ax[1].legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(out + ".png", dpi=110)
    print("wrote %s.png" % out)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
