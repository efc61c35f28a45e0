#!/usr/bin/env python3
"""The table of tools/bench-coupled, from the two runs' OUT/summary.json (docs/output.md, format
fluidbed-run-summary-1), not their logs: DEM steps (time.steps), throughput (throughput.particle_steps_per_s and
.per_core), the -log_view stage times (stages.<name>.avg_s: the average over ranks that -log_view's "Summary of
Stages" prints) and contacts per particle (particles.contacts_per_particle). Then the cost of a coupled DEM step
over a DEM-only one, and the core-hours of one full seed case at the coupled run's throughput per core.
With --medians, the pairs of several repeats (tools/bench-coupled --repeats N): the median and the range of the
per-core throughput, of both step ratios and of the seed case's core-hours.
usage: bench_coupled_report.py COUPLED/summary.json DEM/summary.json RANKS SEED_N SEED_T SEED_DT
       bench_coupled_report.py --medians RANKS SEED_N SEED_T SEED_DT COUPLED1 DEM1 [COUPLED2 DEM2 ...]"""
import json
import sys

STAGES = ["Main Stage", "DEM", "Gas", "Coupling", "Output"]


def read(path):
    """(DEM steps, particle-steps/s, per core, {stage: avg s}, contacts per particle) of one run's summary."""
    try:
        s = json.load(open(path))
    except (OSError, ValueError) as e:
        raise SystemExit("bench_coupled_report: cannot read the run summary %s: %s" % (path, e))
    if s.get("format") != "fluidbed-run-summary-1":
        raise SystemExit("bench_coupled_report: %s is not a fluidbed-run-summary-1 file (format %r)"
                         % (path, s.get("format")))
    stages = {k: float(v["avg_s"]) for k, v in s["stages"].items() if k in STAGES}
    return (int(s["time"]["steps"]), float(s["throughput"]["particle_steps_per_s"]),
            float(s["throughput"]["per_core"]), stages, float(s["particles"]["contacts_per_particle"]))


def ratios(coupled, dem):
    """(per core, coupled DEM step / DEM-only step, all / DEM stage within the coupled run) of one repeat."""
    steps, _, core, st, _ = read(coupled)
    dsteps, _, _, dst, _ = read(dem)
    work = st.get("DEM", 0) + st.get("Gas", 0) + st.get("Coupling", 0)
    return core, (work / steps) / (dst.get("DEM", 0) / dsteps), work / st.get("DEM", 0)


def median(v):
    v = sorted(v)
    n = len(v)
    return v[n // 2] if n % 2 else 0.5 * (v[n // 2 - 1] + v[n // 2])


def medians(argv):
    """--medians RANKS SEED_N SEED_T SEED_DT C1 D1 [C2 D2 ...]: median (min-max) over the repeats."""
    runs = argv[6:]
    if len(argv) < 8 or len(runs) % 2:
        raise SystemExit(__doc__.strip().splitlines()[-1].strip())
    n, T, dt = int(argv[3]), float(argv[4]), float(argv[5])
    psteps = n * T / dt
    r = [ratios(runs[i], runs[i + 1]) for i in range(0, len(runs), 2)]
    cols = list(zip(*r))
    hours = [psteps / c / 3600 for c in cols[0]]
    print("\nover %d repeats on %s ranks, median (min-max):" % (len(r), argv[2]))
    print("  per core: %.3g particle-steps/s (%.3g-%.3g)" % (median(cols[0]), min(cols[0]), max(cols[0])))
    print("  within the coupled run (all / DEM stage): %.3f (%.3f-%.3f)" % (median(cols[2]), min(cols[2]),
                                                                              max(cols[2])))
    print("  coupled DEM step / DEM-only step: %.3f (%.3f-%.3f)" % (median(cols[1]), min(cols[1]), max(cols[1])))
    print("  seed case: %.1f core-hours (%.1f-%.1f)" % (median(hours), min(hours), max(hours)))


def main(argv):
    if len(argv) > 1 and argv[1] == "--medians":
        return medians(argv)
    if len(argv) != 7:
        raise SystemExit(__doc__.strip().splitlines()[-2])
    steps, rate, core, st, cpp = read(argv[1])
    dsteps, drate, dcore, dst, dcpp = read(argv[2])
    print("\n%-9s %8s %14s %12s %10s %10s %10s %10s" % ("run", "DEM steps", "part-steps/s", "per core", "DEM s",
                                                        "Gas s", "Coupling s", "contacts"))
    print("%-9s %8d %14.3g %12.3g %10.3f %10.3f %10.3f %10.2f" % ("coupled", steps, rate, core, st.get("DEM", 0),
                                                                  st.get("Gas", 0), st.get("Coupling", 0), cpp))
    print("%-9s %8d %14.3g %12.3g %10.3f %10s %10s %10.2f" % ("DEM only", dsteps, drate, dcore, dst.get("DEM", 0),
                                                              "-", "-", dcpp))
    work = st.get("DEM", 0) + st.get("Gas", 0) + st.get("Coupling", 0)
    print("time split of the coupled run: DEM %.1f %%, gas %.1f %%, coupling %.1f %%"
          % tuple(100 * st.get(k, 0) / work for k in ["DEM", "Gas", "Coupling"]))
    _, over_dem_only, within = ratios(argv[1], argv[2])
    print("coupled DEM step / DEM-only step: %.3f (target <= 1.3); within the coupled run (all / DEM stage): %.3f"
          % (over_dem_only, within))
    # one full seed case at this throughput per core (parallel efficiency as measured here; no set-up, no output)
    n, T, dt = int(argv[4]), float(argv[5]), float(argv[6])
    psteps = n * T / dt
    print("seed case (%d particles, %g s at DEM dt %.4g s: %.3g particle-steps) at %.3g particle-steps/s per core: "
          "%.1f core-hours" % (n, T, dt, psteps, core, psteps / core / 3600))


if __name__ == "__main__":
    main(sys.argv)
