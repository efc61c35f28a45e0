#!/usr/bin/python3
"""Plots of fluidbed-mixing output (docs/mixing.md), after Godlieb, Deen & Kuipers (2007):

  OUT/mixing_M_<run>.png  mixing number M(t) of every window with its fit (paper Fig. 3), one panel a direction
  OUT/t95_vs_run.png      t95 per direction against the operating pressure (or the run), 2-sigma bars (Fig. 4),
                          over the measured windows only: a run and direction with none is left out (not drawn
                          at an extrapolated 1e8 s), and each point says how many of its windows were measured
  OUT/porosity_pdf.png    porosity PDFs of all runs over the analysed period (Fig. 2; -mixing_pdf_mode)

Usage: plot_mixing.py OUT [RUN_LABEL ...]   (default: every OUT/<label>/ holding run_info.csv)
Reads only the CSV files the tool wrote, so it can be re-run by hand to restyle the figures.
"""
import math
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from plot_common import key_values, number, pressure_bar, pyplot, read_csv  # noqa: E402

plt = pyplot("plot_mixing.py")

DIRECTION_NAMES = {"x": "horizontal x", "y": "horizontal y", "z": "vertical z"}


def run_info(out, label):
    return key_values(os.path.join(out, label, "run_info.csv"))


def plot_mixing_numbers(out, label):
    dirs = [d for d in "xyz" if os.path.exists(os.path.join(out, label, "mixing_M_%s.csv" % d))]
    if not dirs:
        return
    fig, axes = plt.subplots(len(dirs), 1, figsize=(7, 2.6 * len(dirs)), sharex=True, squeeze=False)
    windows = {(r["window"], r["direction"]): r for r in read_csv(os.path.join(out, label, "mixing_windows.csv"))}
    for ax, d in zip(axes[:, 0], dirs):
        rows = read_csv(os.path.join(out, label, "mixing_M_%s.csv" % d))
        by_window = {}
        for r in rows:
            by_window.setdefault(r["window"], []).append(r)
        cmap = plt.get_cmap("viridis")
        n = max(len(by_window), 1)
        data = [float(r["M"]) for r in rows]
        for i, (w, rs) in enumerate(sorted(by_window.items(), key=lambda kv: int(kv[0]))):
            t = [float(r["t"]) for r in rs]
            m = [float(r["M"]) for r in rs]
            mf = [float(r["M_fit"]) for r in rs]
            c = cmap(i / max(n - 1, 1))
            info = windows.get((w, d), {})
            status = info.get("status", "measured")
            t95 = number(info.get("t95"))
            if status == "measured" and t95 is not None:
                lab = "window %s: t95 = %.3g s" % (info.get("t_start", w), t95)
            else:  # no t95 worth printing: say why instead
                lab = "window %s: %s" % (info.get("t_start", w), status.replace("_", " "))
            if status == "measured":
                data += mf
            ax.plot(t, m, ".", ms=2.5, color=c, alpha=0.7)
            ax.plot(t, mf, "-" if status == "measured" else ":", lw=1.2, color=c, label=lab)
        ax.axhline(1.0, color="k", lw=0.6, ls=":")
        if data:  # the axis follows the data and the measured fits: a fit that failed may run far off
            lo, hi = min(min(data), 0.0), max(max(data), 1.0)
            ax.set_ylim(lo - 0.1 * (hi - lo), hi + 0.1 * (hi - lo))
        ax.set_ylabel("M (%s)" % DIRECTION_NAMES[d])
        ax.legend(fontsize=6, ncol=2, loc="lower right")
    axes[-1, 0].set_xlabel("t from window start [s]")
    p = pressure_bar(run_info(out, label).get("gas_pressure"))
    fig.suptitle("Mixing number and fit M = 1 - A exp(-gamma t) cos(omega t): %s%s"
                 % (label, "" if p is None else " (%.3g bar)" % p), fontsize=9)
    fig.tight_layout()
    fig.savefig(os.path.join(out, "mixing_M_%s.png" % label), dpi=150)
    plt.close(fig)


def plot_t95(out, labels):
    rows = [r for r in read_csv(os.path.join(out, "t95_summary.csv")) if r["label"] in labels]
    if not rows:
        return
    pressures = {r["label"]: pressure_bar(r["gas_pressure"]) for r in rows}
    by_pressure = all(v is not None for v in pressures.values()) and len(set(pressures.values())) == len(labels)
    xpos = {lab: (pressures[lab] if by_pressure else i) for i, lab in enumerate(labels)}
    # t95 = a + b log2(p / 1 bar) per direction, where fluidbed-mixing found a line (dashed; docs/mixing.md)
    trend = {}
    tpath = os.path.join(out, "t95_pressure_trend.csv")
    if os.path.exists(tpath):
        for r in read_csv(tpath):
            a, b = number(r.get("t95_at_1bar")), number(r.get("slope_per_doubling"))
            if a is not None and b is not None:
                trend[r["direction"]] = (a, b)
    fig, ax = plt.subplots(figsize=(6, 4))
    marker = {"x": "o", "y": "s", "z": "^"}
    shift = {"x": -0.02, "y": 0.0, "z": 0.02}
    for d in "xyz":
        rs = [r for r in rows if r["direction"] == d]
        if not rs:
            continue
        rs.sort(key=lambda r: xpos[r["label"]])
        rs = [r for r in rs if number(r.get("t95_mean")) is not None]  # no measured window: no point
        if not rs:
            continue
        x = [xpos[r["label"]] * (1 + shift[d]) if by_pressure else xpos[r["label"]] + shift[d] * 5 for r in rs]
        y = [number(r["t95_mean"]) for r in rs]
        e = [number(r.get("t95_2sigma")) or 0.0 for r in rs]  # one measured window: no spread, no bar
        line = ax.errorbar(x, y, yerr=e, marker=marker[d], capsize=3, label=DIRECTION_NAMES[d])
        tr = trend.get(d)
        if by_pressure and tr is not None and len(x) > 1:  # the weighted line of t95_pressure_trend.csv
            ps = sorted(xpos[r["label"]] for r in rs)
            grid = [ps[0] * (ps[-1] / ps[0]) ** (k / 40.0) for k in range(41)]
            ax.plot(grid, [tr[0] + tr[1] * math.log2(g) for g in grid], linestyle="--", linewidth=0.8,
                    color=line[0].get_color())
        for xi, yi, r in zip(x, y, rs):
            if "n_measured" in r:
                ax.annotate("%s/%s" % (r["n_measured"], r["n_windows"]), (xi, yi), textcoords="offset points",
                            xytext=(4, 4), fontsize=6)
    if by_pressure:
        ax.set_xlabel("operating pressure [bar]")
        if max(xpos.values()) / max(min(xpos.values()), 1e-12) > 5:
            ax.set_xscale("log")
        elif len(set(xpos.values())) == 1:  # one run: some room around its pressure
            p0 = next(iter(xpos.values()))
            ax.set_xlim(0.8 * p0, 1.2 * p0)
    else:
        ax.set_xticks(range(len(labels)))
        ax.set_xticklabels(labels, rotation=30, ha="right", fontsize=8)
        ax.set_xlabel("run")
    ax.set_ylabel("t95 [s] (bars: 2 sigma over the measured windows)")
    ax.set_ylim(bottom=0)
    if ax.get_legend_handles_labels()[0]:
        ax.legend()
    else:
        ax.text(0.5, 0.5, "no measured mixing time", transform=ax.transAxes, ha="center", va="center")
    missing = sorted({"%s %s" % (r["label"], r["direction"]) for r in rows if number(r.get("t95_mean")) is None})
    ax.set_title("95 % mixing time (labels: measured/windows)" +
                 ("\nno measured window: " + ", ".join(missing) if missing else ""), fontsize=8 if missing else 10)
    fig.tight_layout()
    fig.savefig(os.path.join(out, "t95_vs_run.png"), dpi=150)
    plt.close(fig)


def plot_pdfs(out, labels):
    fig, ax = plt.subplots(figsize=(6, 4))
    any_pdf = False
    for lab in labels:
        rows = read_csv(os.path.join(out, lab, "porosity_pdf.csv"))
        if not rows:
            continue
        any_pdf = True
        p = pressure_bar(run_info(out, lab).get("gas_pressure"))
        ax.plot([float(r["bin_centre"]) for r in rows], [float(r["pdf"]) for r in rows], "-",
                label=lab if p is None else "%s (%.3g bar)" % (lab, p))
    if not any_pdf:
        plt.close(fig)
        return
    ax.set_xlabel("cell porosity [-]")
    ax.set_ylabel("PDF [-]")
    ax.set_xlim(0, 1)
    ax.legend(fontsize=8)
    ax.set_title("Porosity PDF over the analysed period (paper Fig. 2)", fontsize=10)
    fig.tight_layout()
    fig.savefig(os.path.join(out, "porosity_pdf.png"), dpi=150)
    plt.close(fig)


def main(argv):
    if len(argv) < 2:
        sys.stderr.write(__doc__)
        return 2
    out = argv[1]
    labels = argv[2:] or sorted(d for d in os.listdir(out) if os.path.exists(os.path.join(out, d, "run_info.csv")))
    for lab in labels:
        plot_mixing_numbers(out, lab)
    plot_t95(out, labels)
    plot_pdfs(out, labels)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
