#!/usr/bin/env python3
"""Scaling table and chart from fluidbed run logs (docs/jobscripts.md).

Usage: collect.py DIR [DIR ...] [--out PREFIX]
Reads every DIR/*/fluidbed.log (the layout jobscripts/submit.sh makes: one directory per point) or any *.log
given directly; writes PREFIX.csv, PREFIX.md and, with matplotlib, PREFIX.png (PREFIX default: DIR/scaling).

Per run: ranks, map (DMDA or METIS), particles, DEM steps, wall time (the -log_view total when present, else the
run's "done:" line), particle-steps/s, time per stage (-log_view: DEM, Gas, Coupling, Output, Partition), the
owned-particle imbalance at the end and the rebalances. Runs are grouped by case and map and sorted by ranks; a
group whose particle count grows with the ranks is weak scaling (efficiency = t(P0)/t(P) per step), otherwise
strong (speed-up t(P0)/t(P), efficiency = speed-up x P0/P). Runs of the same case, map and rank count (repeats)
are averaged; the spread is reported.
"""
import csv
import os
import re
import sys

STAGES = ["DEM", "Gas", "Coupling", "Output", "Partition", "Main Stage"]


def parse_log(path):
    text = open(path, errors="replace").read()
    # the last run in the file (a restart chain appends its links)
    starts = [m.start() for m in re.finditer(r"^fluidbed \S+ \| case ", text, re.M)]
    if not starts:
        return None
    run = text[starts[-1]:]
    r = {"log": path}
    m = re.search(r"^fluidbed \S+ \| case '([^']*)' .*\| (\d+) ranks, process grid (\d+) x (\d+) x (\d+)", run, re.M)
    if not m:
        return None
    r["case"], r["ranks"] = m.group(1), int(m.group(2))
    r["map"] = "METIS" if re.search(r"partition: particles on the METIS map", run) else "DMDA"
    d = re.search(r"^done: (\d+) steps, t = (\S+) s in (\d+):(\d+):(\d+) wall \((\S+) particle-steps/s", run, re.M)
    if not d:
        return None  # unfinished run
    r["steps"] = int(d.group(1))
    r["t_end"] = float(d.group(2))
    r["wall"] = int(d.group(3)) * 3600 + int(d.group(4)) * 60 + int(d.group(5))
    r["rate"] = float(d.group(6))
    p = re.search(r"^  particles (\d+) \(owned per rank (\d+)\.\.(\d+), ghosts (\d+)\)", run, re.M)
    if p:
        r["particles"] = int(p.group(1))
        r["imbalance"] = int(p.group(3)) / (int(p.group(1)) / r["ranks"]) if int(p.group(1)) else 1.0
        r["ghosts"] = int(p.group(4))
    t = re.search(r"^Time \(sec\):\s+(\S+)", run, re.M)
    if t:
        r["wall"] = float(t.group(1))  # -log_view: the precise total (max over ranks)
        if r.get("particles"):
            r["rate"] = r["particles"] * r["steps"] / r["wall"]
    for s in STAGES:
        sm = re.search(r"^\s*\d+:\s+%s:\s+(\S+)\s+(\S+)%%" % re.escape(s), run, re.M)
        if sm:
            r["stage_" + s] = float(sm.group(1))
    r["rebalances"] = len(re.findall(r"^partition: step \d+: METIS rebalance map", run, re.M))
    return r


def find_logs(args):
    logs = []
    for a in args:
        if os.path.isfile(a):
            logs.append(a)
            continue
        for root, _dirs, files in os.walk(a):
            for f in sorted(files):
                if f == "fluidbed.log" or (f.endswith(".log") and root == a):
                    logs.append(os.path.join(root, f))
    return sorted(set(logs))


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
    runs = [r for r in (parse_log(p) for p in find_logs(args)) if r]
    if not runs:
        sys.stderr.write("collect.py: no finished fluidbed runs (a 'done:' line) in %s\n" % " ".join(args))
        return 1
    # average repeats
    points = {}
    for r in runs:
        points.setdefault((r["case"], r["map"], r["ranks"], r.get("particles", 0)), []).append(r)
    rows = []
    for key in sorted(points):
        rs = points[key]
        per_step = [x["wall"] / max(1, x["steps"]) for x in rs]
        row = {"case": key[0], "map": key[1], "ranks": key[2], "particles": key[3], "runs": len(rs),
               "steps": rs[0]["steps"], "wall_s": sum(x["wall"] for x in rs) / len(rs),
               "s_per_step": sum(per_step) / len(rs), "spread": (max(per_step) - min(per_step)) / min(per_step),
               "particle_steps_per_s": sum(x["rate"] for x in rs) / len(rs),
               "imbalance": sum(x.get("imbalance", 1.0) for x in rs) / len(rs),
               "ghosts": sum(x.get("ghosts", 0) for x in rs) / len(rs),
               "rebalances": sum(x["rebalances"] for x in rs) / len(rs)}
        for s in STAGES:
            v = [x["stage_" + s] for x in rs if "stage_" + s in x]
            row["t_" + s.replace(" ", "_")] = sum(v) / len(v) if v else ""
        rows.append(row)
    # efficiency per group (case, map), relative to the smallest rank count
    for group in sorted({(r["case"], r["map"]) for r in rows}):
        g = sorted([r for r in rows if (r["case"], r["map"]) == group], key=lambda r: r["ranks"])
        base = g[0]
        weak = len({r["particles"] for r in g}) > 1
        for r in g:
            r["scaling"] = "weak" if weak else "strong"
            if weak:
                r["speedup"] = ""
                r["efficiency"] = base["s_per_step"] / r["s_per_step"]
            else:
                r["speedup"] = base["s_per_step"] / r["s_per_step"]
                r["efficiency"] = r["speedup"] * base["ranks"] / r["ranks"]
    cols = ["case", "map", "scaling", "ranks", "particles", "runs", "steps", "wall_s", "s_per_step", "spread",
            "particle_steps_per_s", "speedup", "efficiency", "imbalance", "ghosts", "rebalances"] + \
           ["t_" + s.replace(" ", "_") for s in STAGES]
    with open(out + ".csv", "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=cols)
        w.writeheader()
        for r in rows:
            w.writerow({k: r.get(k, "") for k in cols})

    def fmt(v, spec):
        return ("%" + spec) % v if v != "" else "-"

    lines = ["| case | map | scaling | ranks | particles | wall [s] | s/step | particle-steps/s | speed-up | "
             "efficiency | imbalance | DEM [s] | Gas [s] | Coupling [s] | repeats (spread) |",
             "|---|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---|"]
    for r in rows:
        lines.append("| %s | %s | %s | %d | %d | %.1f | %.4f | %.3g | %s | %s | %.3f | %s | %s | %s | %d (%.0f %%) |" % (
            r["case"], r["map"], r["scaling"], r["ranks"], r["particles"], r["wall_s"], r["s_per_step"],
            r["particle_steps_per_s"], fmt(r["speedup"], ".2f"), fmt(r["efficiency"], ".2f"), r["imbalance"],
            fmt(r["t_DEM"], ".1f"), fmt(r["t_Gas"], ".1f"), fmt(r["t_Coupling"], ".1f"), r["runs"], 100 * r["spread"]))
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
        ax[0].plot([r["ranks"] for r in g], [r["efficiency"] for r in g], style,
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
