#!/usr/bin/env python3
"""The table of tools/bench-dem: reads the runs manifest (runs.tsv) and the results of each kept (code, ranks,
repeat) run: fluidbed's LOG.json, LIGGGHTS' log; prints medians over the repeats. The last line is
    fluidbed/liggghts per-core throughput ratio: X.XX     (agitated phase, 1 rank)
Then the peak resident set (RSS) per rank of each code, and its bytes per particle: with a second manifest of
the same codes on a smaller bed (bench-dem --seed-size), the difference of the two sizes' RSS over the difference
of their particle counts (what one more particle costs, fixed costs cancelled); without one, RSS / particles
per rank (an upper bound: it includes the executable, MPI and the libraries).
usage: bench_table.py LOGDIR/runs.tsv [MIN_SHARE [MAX_OTHER [LOGDIR/runs_small.tsv]]]"""
import glob
import json
import re
import statistics
import sys

LOOP = re.compile(r"^Loop time of ([0-9.eE+-]+) on (\d+) procs for (\d+) steps with (\d+) atoms")


def fluidbed_log(path):
    """fluidbed's results of a run: LOG.json beside LOG.log (fluidbed-bench-dem -bench_json, format
    fluidbed-bench-dem-1), not the log's RESULT lines."""
    js = path[:-len(".log")] + ".json" if path.endswith(".log") else path + ".json"
    try:
        doc = json.load(open(js))
    except OSError as e:
        raise SystemExit("bench_table: %s: %s (fluidbed-bench-dem -bench_json writes it; logs of a bench-dem "
                         "older than -bench_json have only RESULT lines)" % (js, e.strerror))
    if doc.get("format") != "fluidbed-bench-dem-1":
        raise SystemExit("bench_table: %s is not a fluidbed-bench-dem-1 file (format %r)" % (js, doc.get("format")))
    out = {}
    for ph, p in doc["phases"].items():
        out[ph] = dict(n=int(doc["particles"]), steps=int(p["steps"]), ms_min=float(p["ms_min"]),
                       ms_median=float(p["ms_median"]), psps_core=float(p["per_core"]),
                       contacts=float(p["contacts_per_particle"]), rebuilds=int(p["rebuilds"]),
                       blocks=[float(b) for b in p["block_ms"]])
    return out


def trapezoid_mean(samples):
    """Time average of a piecewise-linear signal given (step, value) samples (deduplicated by step)."""
    pts = sorted(dict(samples).items())
    if len(pts) < 2:
        return pts[0][1] if pts else float("nan")
    area = sum(0.5 * (v0 + v1) * (s1 - s0) for (s0, v0), (s1, v1) in zip(pts, pts[1:]))
    return area / (pts[-1][0] - pts[0][0])


def liggghts_log(path):
    """Runs in the order of bench_liggghts.in: warm-up, static, then the agitated chunks."""
    runs, rows, header = [], [], None
    for line in open(path):
        s = line.split()
        m = LOOP.match(line)
        if line.startswith("Neighbor list builds") and runs:
            runs[-1]["builds"] = int(s[-1])  # printed after the run's Loop time (not with 'post no')
        if m:
            runs.append(dict(time=float(m.group(1)), procs=int(m.group(2)), steps=int(m.group(3)),
                             n=int(m.group(4)), rows=rows))
            rows, header = [], None
        elif s and s[0] == "Step":
            header = s
        elif header and len(s) == len(header) and s[0].isdigit():
            row = dict(zip(header, s))
            if "nctot" in row:
                rows.append((int(row["Step"]), float(row["nctot"])))
    if len(runs) < 3:
        raise SystemExit("bench_table: %s has %d 'Loop time' lines, expected at least 3" % (path, len(runs)))
    n, procs = runs[0]["n"], runs[0]["procs"]
    out = {}
    for ph, rs in (("static", runs[1:2]), ("agitated", runs[2:])):
        t = sum(r["time"] for r in rs)
        steps = sum(r["steps"] for r in rs)
        blocks = [1e3 * r["time"] / r["steps"] for r in rs]
        samples = [x for r in rs for x in r["rows"]]
        # compute contact/atom counts each touching pair once per atom: its sum is 2 x pair contacts
        out[ph] = dict(n=n, steps=steps, ms_min=min(blocks), ms_median=statistics.median(blocks),
                       psps_core=n * steps / t / procs, contacts=trapezoid_mean(samples) / n,
                       rebuilds=sum(r.get("builds", 0) for r in rs) if all("builds" in r for r in rs) else None,
                       blocks=blocks)
    return out


def peak_rss_kb(log):
    """The largest peak RSS [KB] over the ranks of a run (4th field of LOG.time.RANK), or None (older logs)."""
    vals = []
    for path in glob.glob(log[:-len(".log")] + ".time.*" if log.endswith(".log") else log + ".time.*"):
        f = open(path).read().split()
        if len(f) >= 4:
            vals.append(float(f[3]))
    return max(vals) if vals else None


def kept_runs(manifest):
    """(code, ranks) -> [log of each kept repeat]"""
    out = {}
    for fields in [l.rstrip("\n").split("\t") for l in open(manifest)][1:]:
        if fields[3] == "best":
            out.setdefault((fields[0], int(fields[1])), []).append(fields[4])
    return out


def particles_of(code, log):
    res = fluidbed_log(log) if code == "fluidbed" else liggghts_log(log)
    return next(iter(res.values()))["n"]


def memory_table(manifest, base_manifest):
    runs = kept_runs(manifest)
    base = kept_runs(base_manifest) if base_manifest else {}
    print()
    print("Memory: peak resident set per rank (median over repeats; the largest rank of each run)")
    for (code, ranks) in sorted(runs, key=lambda k: (k[0] != "fluidbed", k[1])):
        logs = runs[(code, ranks)]
        rss = [r for r in (peak_rss_kb(l) for l in logs) if r is not None]
        if not rss:
            print("  %-9s %d rank(s): no RSS recorded (older logs)" % (code, ranks))
            continue
        n = particles_of(code, logs[0])
        kb = statistics.median(rss)
        line = "  %-9s %d rank(s): %8.1f MB per rank, %6.0f bytes per particle (RSS / particles per rank)" % (
            code, ranks, kb / 1024, kb * 1024 / (n / ranks))
        if (code, ranks) in base:
            b_logs = base[(code, ranks)]
            b_rss = [r for r in (peak_rss_kb(l) for l in b_logs) if r is not None]
            if b_rss:
                bn = particles_of(code, b_logs[0])
                bkb = statistics.median(b_rss)
                line += "; %.0f bytes per particle from %d to %d particles ((RSS - RSS_%d) / %d)" % (
                    (kb - bkb) * 1024 / ((n - bn) / ranks), bn, n, bn, n - bn)
        print(line)


def main():
    manifest = sys.argv[1]
    floor = float(sys.argv[2]) if len(sys.argv) > 2 else 0.0
    max_other = float(sys.argv[3]) if len(sys.argv) > 3 else 1e9
    base_manifest = sys.argv[4] if len(sys.argv) > 4 else None
    lines = [l.rstrip("\n").split("\t") for l in open(manifest)][1:]
    runs = {}  # (code, ranks) -> [(result, share)]
    attempts = {}
    for fields in lines:
        code, ranks, rep, attempt, log, share = fields[:6]
        other = float(fields[6]) if len(fields) > 7 else 0.0  # older manifests had no other-load column
        if attempt != "best":
            attempts[(code, int(ranks))] = attempts.get((code, int(ranks)), 0) + 1
            continue
        res = fluidbed_log(log) if code == "fluidbed" else liggghts_log(log)
        runs.setdefault((code, int(ranks)), []).append((res, float(share), other))
    if not runs:
        raise SystemExit("bench_table: no runs in " + manifest)

    med = {}
    n = None
    print()
    print("DEM benchmark, medians over repeats (ms/step: min = fastest timing block of all repeats, median = median")
    print("over repeats of each run's median block; LIGGGHTS' static phase is one 'run', so min = median there)")
    hdr = "%-9s %5s  %-9s %8s %8s  %12s  %9s  %8s  %6s %6s" % ("code", "ranks", "phase", "ms/step", "", "M p-steps/s",
                                                                 "contacts/", "rebuilds", "cpu", "other")
    print(hdr)
    print("%-9s %5s  %-9s %8s %8s  %12s  %9s  %8s  %6s %6s" % ("", "", "", "min", "median", "per core", "particle", "",
                                                                "share", "load"))
    for (code, ranks) in sorted(runs, key=lambda k: (k[0] != "fluidbed", k[1])):
        rr = runs[(code, ranks)]
        for ph in ("static", "agitated"):
            rs = [r[ph] for r, _, _ in rr if ph in r]
            if not rs:
                continue
            n = rs[0]["n"]
            m = dict(ms_min=min(r["ms_min"] for r in rs),
                     ms_median=statistics.median(r["ms_median"] for r in rs),
                     psps_core=statistics.median(r["psps_core"] for r in rs),
                     contacts=statistics.median(r["contacts"] for r in rs))
            reb = [r["rebuilds"] for r in rs if r["rebuilds"] is not None]
            med[(code, ranks, ph)] = m
            share = min(s for _, s, _ in rr)
            other = max(o for _, _, o in rr)
            print("%-9s %5d  %-9s %8.3f %8.3f  %12.3f  %9.3f  %8s  %5.0f%% %6.2f%s" % (
                code, ranks, ph, m["ms_min"], m["ms_median"], m["psps_core"] / 1e6, m["contacts"],
                ("%d" % statistics.median(reb)) if reb else "-", 100 * share, other,
                " !" if share < floor or other > max_other else ""))
    print("(%d particles; %s runs in all, %d kept. cpu share: the lowest of the kept runs (floor %.0f %%); other load:"
          % (n, sum(attempts.values()), sum(len(v) for v in runs.values()), 100 * floor))
    print(" the most other processes used beside a kept run, in cores (ceiling %.2f); '!': over a limit, noisy)"
          % max_other)
    print()
    print("2-rank parallel efficiency, throughput_2 / (2 x throughput_1), medians:")
    for code in ("fluidbed", "liggghts"):
        parts = []
        for ph in ("static", "agitated"):
            a, b = med.get((code, 1, ph)), med.get((code, 2, ph))
            if a and b:
                # per-core throughputs: eff = (2 psps_core_2) / (2 psps_core_1)
                parts.append("%s %.0f %%" % (ph, 100 * b["psps_core"] / a["psps_core"]))
        best = []
        for ph in ("static", "agitated"):
            a, b = med.get((code, 1, ph)), med.get((code, 2, ph))
            if a and b:
                best.append("%s %.0f %%" % (ph, 100 * a["ms_min"] / (2 * b["ms_min"])))
        if parts:
            print("  %-9s %s   (from the fastest blocks: %s)" % (code, ", ".join(parts), ", ".join(best)))
    memory_table(manifest, base_manifest)
    f, l = med.get(("fluidbed", 1, "static")), med.get(("liggghts", 1, "static"))
    if f and l:
        print("fluidbed/liggghts per-core throughput ratio, static phase, 1 rank: %.2f" % (f["psps_core"] / l["psps_core"]))
    f, l = med.get(("fluidbed", 2, "agitated")), med.get(("liggghts", 2, "agitated"))
    if f and l:
        print("fluidbed/liggghts per-core throughput ratio, agitated phase, 2 ranks: %.2f"
              % (f["psps_core"] / l["psps_core"]))
    f, l = med.get(("fluidbed", 1, "agitated")), med.get(("liggghts", 1, "agitated"))
    if f and l:
        print("fluidbed/liggghts per-core throughput ratio: %.2f" % (f["psps_core"] / l["psps_core"]))
    else:
        print("fluidbed/liggghts per-core throughput ratio: n/a (LIGGGHTS not run on 1 rank)")


if __name__ == "__main__":
    main()
