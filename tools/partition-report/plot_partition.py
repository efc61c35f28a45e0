#!/usr/bin/python3
"""Chart of a fluidbed-partition-report CSV (docs/partition.md): against the rank count, for every bed and map,
  (a) particle imbalance max/mean per rank (the DEM's parallel efficiency is at most mean/max),
  (b) ghost particles per owned particle (the ghost exchange's traffic and the duplicated pair work),
  (c) neighbour ranks, mean and max (messages per DEM step).

Usage: plot_partition.py REPORT.csv OUT.png
"""
import csv
import sys

try:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
except ImportError:
    sys.stderr.write("plot_partition.py: matplotlib is not installed (apt-get install python3-matplotlib); no chart\n")
    sys.exit(3)


def main(argv):
    if len(argv) != 3:
        sys.stderr.write(__doc__)
        return 2
    rows = list(csv.DictReader(open(argv[1], newline="")))
    if not rows:
        sys.stderr.write("plot_partition.py: %s holds no rows\n" % argv[1])
        return 1
    beds = list(dict.fromkeys(r["bed"] for r in rows))
    colours = ["tab:blue", "tab:orange", "tab:green", "tab:red"]
    fig, ax = plt.subplots(1, 3, figsize=(14, 4.3))
    for b, bed in enumerate(beds):
        for m, style in (("DMDA", "-o"), ("METIS", "--s")):
            sel = [r for r in rows if r["bed"] == bed and r["map"] == m]
            if not sel:
                continue
            P = [int(r["ranks"]) for r in sel]
            c = colours[b % len(colours)]
            label = "%s, %s map" % (bed, m)
            ax[0].plot(P, [float(r["imbalance"]) for r in sel], style, color=c, label=label)
            ax[1].plot(P, [float(r["ghosts_per_owned"]) for r in sel], style, color=c, label=label)
            ax[2].plot(P, [float(r["neighbours_max"]) for r in sel], style, color=c, label=label + " (max)")
            ax[2].plot(P, [float(r["neighbours_mean"]) for r in sel], style, color=c, alpha=0.35)
    n = rows[0]["n_particles"]
    titles = ["particles per rank, max/mean", "ghost particles per owned particle",
              "neighbour ranks (max; faint: mean)"]
    for a, t in zip(ax, titles):
        a.set_xscale("log", base=2)
        a.set_xlabel("ranks")
        a.set_title(t)
        a.grid(True, which="both", alpha=0.3)
    ax[0].set_ylim(bottom=1.0)
    ax[0].legend(fontsize=8)
    fig.suptitle("Particle partition of the seed bed (%s particles, 20 x 20 x 80 blocks): DMDA map vs METIS map" % n)
    fig.tight_layout()
    fig.savefig(argv[2], dpi=110)
    print("wrote %s" % argv[2])
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
