#!/usr/bin/python3
"""Charts of fluidbed-mixing's bubble and pressure-fluctuation output (docs/bubbles.md):

  OUT/bubbles.png           bubble sizes against the operating pressure: the distribution of the equivalent
                            diameter per run (by number and by volume), its median (10-90 % bars) and largest value
                            against the column width, bubbles per snapshot, rise velocity, solids fraction inside
  OUT/pressure_spectra.png  power spectra of the bed pressure drop per run, and its standard deviation and dominant
                            frequency against the operating pressure

Usage: plot_bubbles.py OUT [RUN_LABEL ...]   (default: every run in OUT/bubbles_summary.csv)
Reads only the CSV files the tool wrote, so it can be re-run by hand to restyle the figures.
"""
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from plot_common import number, pressure_bar, pyplot, read_csv  # noqa: E402

plt = pyplot("plot_bubbles.py")


def value(row, key):
    return number(row.get(key, ""))


def x_axis(rows, labels):
    """Positions of the runs: their pressure [bar] when every run has a distinct one, else 0, 1, ..."""
    p = {r["label"]: pressure_bar(r.get("gas_pressure")) for r in rows}
    by_pressure = all(p.get(l) is not None for l in labels) and len(set(p[l] for l in labels)) == len(labels)
    return ({l: (p[l] if by_pressure else i) for i, l in enumerate(labels)}, by_pressure)


def style_x(ax, xpos, by_pressure, labels):
    if by_pressure:
        ax.set_xlabel("operating pressure [bar]")
        vals = list(xpos.values())
        if max(vals) / max(min(vals), 1e-12) > 5:
            ax.set_xscale("log")
            ax.set_xticks(sorted(vals))
            ax.set_xticklabels(["%g" % v for v in sorted(vals)])
    else:
        ax.set_xticks(range(len(labels)))
        ax.set_xticklabels(labels, rotation=30, ha="right", fontsize=7)


def legend(ax, **kw):
    if ax.get_legend_handles_labels()[0]:
        ax.legend(**kw)


def run_colour(i, n):
    return plt.get_cmap("viridis")(i / max(n - 1, 1))


def plot_bubbles(out, labels):
    summary = {r["label"]: r for r in read_csv(os.path.join(out, "bubbles_summary.csv"))}
    labels = [l for l in labels if l in summary]
    if not labels:
        return
    xpos, by_pressure = x_axis(list(summary.values()), labels)
    labels.sort(key=lambda l: xpos[l])
    fig, axes = plt.subplots(2, 3, figsize=(13, 7.5))
    (a_num, a_vol, a_d), (a_n, a_u, a_s) = axes
    dmax = 0.0
    per_run = {}
    for lab in labels:
        rows = read_csv(os.path.join(out, "bubbles_%s.csv" % lab))
        d = [1e3 * float(r["d_eq"]) for r in rows]
        v = [float(r["volume"]) for r in rows]
        per_run[lab] = (d, v)
        if d:
            dmax = max(dmax, max(d))
    nbins = 30
    edges = [dmax * 1.02 * i / nbins for i in range(nbins + 1)] if dmax > 0 else [0, 1]
    for i, lab in enumerate(labels):
        d, v = per_run[lab]
        if not d:
            continue
        p = pressure_bar(summary[lab].get("gas_pressure"))
        name = lab if p is None else "%g bar" % p
        c = run_colour(i, len(labels))
        kw = dict(bins=edges, histtype="step", lw=1.4, color=c, label=name)
        a_num.hist(d, weights=[1.0 / len(d)] * len(d), **kw)
        tv = sum(v)
        a_vol.hist(d, weights=[x / tv for x in v], **kw)
    width = [value(summary[l], "column_width") for l in labels]
    width = [w for w in width if w]
    for ax, title in ((a_num, "by number"), (a_vol, "by volume")):
        if width:
            ax.axvline(1e3 * width[0], color="k", ls=":", lw=0.8, label="column width")
        ax.set_xlabel("bubble equivalent diameter [mm]")
        ax.set_ylabel("fraction of bubbles" if ax is a_num else "fraction of bubble volume")
        ax.set_title("Diameter distribution, %s" % title, fontsize=9)
        legend(ax, fontsize=7)
    a_num.set_yscale("log")

    xs = [xpos[l] for l in labels]

    def series(key, scale=1.0):
        out_v = []
        for l in labels:
            v = value(summary[l], key)
            out_v.append(None if v is None else v * scale)
        return out_v

    def plot_line(ax, key, scale, fmt, label, **kw):
        ys = series(key, scale)
        pts = [(x, y) for x, y in zip(xs, ys) if y is not None]  # runs without a value are left out
        if pts:
            ax.plot([p[0] for p in pts], [p[1] for p in pts], fmt, label=label, **kw)

    med, lo, hi = series("d_eq_median", 1e3), series("d_eq_p10", 1e3), series("d_eq_p90", 1e3)
    pts = [(x, m, m - a, b - m) for x, m, a, b in zip(xs, med, lo, hi) if None not in (m, a, b)]
    if pts:
        a_d.errorbar([p[0] for p in pts], [p[1] for p in pts], yerr=[[p[2] for p in pts], [p[3] for p in pts]],
                     fmt="o-", capsize=3, label="median (10-90 %)")
    plot_line(a_d, "d_eq_mean", 1e3, "s--", "mean")
    plot_line(a_d, "d_eq_max", 1e3, "^-", "largest")
    if width:
        a_d.axhline(1e3 * width[0], color="k", ls=":", lw=0.8, label="column width")
    a_d.set_ylabel("equivalent diameter [mm]")
    a_d.set_ylim(bottom=0)
    legend(a_d, fontsize=7)
    a_d.set_title("Bubble size (largest / width: slugging when near 1)", fontsize=9)

    plot_line(a_n, "bubbles_per_snapshot", 1.0, "o-", "bubbles per snapshot")
    a_n.set_ylabel("bubbles per snapshot")
    a_n.set_ylim(bottom=0)
    ax2 = a_n.twinx()
    plot_line(ax2, "bubble_fraction", 1.0, "s--", "bubble volume / bed volume", color="C1")
    ax2.set_ylabel("bubble volume / bed volume", color="C1")
    ax2.set_ylim(bottom=0)
    a_n.set_title("Number of bubbles and bubble hold-up", fontsize=9)

    plot_line(a_u, "rise_velocity_mean", 1.0, "o-", "mean")
    plot_line(a_u, "rise_velocity_median", 1.0, "s--", "median")
    a_u.set_ylabel("bubble rise velocity [m/s]")
    a_u.axhline(0, color="k", lw=0.5)
    legend(a_u, fontsize=7)
    a_u.set_title("Rise velocity (tracked centroids)", fontsize=9)

    plot_line(a_s, "solids_mean", 1.0, "o-", "mean over bubbles")
    plot_line(a_s, "solids_volume_weighted", 1.0, "s--", "volume weighted")
    a_s.set_ylabel("solids fraction inside bubbles [-]")
    a_s.set_ylim(bottom=0)
    legend(a_s, fontsize=7)
    a_s.set_title("Particles inside bubbles", fontsize=9)
    for ax in (a_d, a_n, a_u, a_s):
        style_x(ax, xpos, by_pressure, labels)
    thr = value(summary[labels[0]], "threshold")
    fig.suptitle("Bubbles: regions with porosity > %g below the bed surface (paper Fig. 1, quantified)"
                 % (thr if thr is not None else 0.8), fontsize=10)
    fig.tight_layout()
    fig.savefig(os.path.join(out, "bubbles.png"), dpi=130)
    plt.close(fig)


def plot_spectra(out, labels):
    summary = {r["label"]: r for r in read_csv(os.path.join(out, "pressure_summary.csv"))}
    labels = [l for l in labels if l in summary and value(summary[l], "dp_std") is not None]
    if not labels:
        return
    xpos, by_pressure = x_axis(list(summary.values()), labels)
    labels.sort(key=lambda l: xpos[l])
    fig, (a_psd, a_std) = plt.subplots(1, 2, figsize=(11, 4.2))
    for i, lab in enumerate(labels):
        rows = read_csv(os.path.join(out, "pressure_spectrum_%s.csv" % lab))
        f = [float(r["f"]) for r in rows]
        s = [float(r["psd"]) for r in rows]
        pts = [(a, b) for a, b in zip(f, s) if a > 0 and b > 0]
        if not pts:
            continue
        p = pressure_bar(summary[lab].get("gas_pressure"))
        c = run_colour(i, len(labels))
        a_psd.plot([q[0] for q in pts], [q[1] for q in pts], "-", color=c, lw=1.2,
                   label=(lab if p is None else "%g bar" % p))
        fd = value(summary[lab], "f_dominant")
        if fd:
            a_psd.axvline(fd, color=c, ls=":", lw=0.8)
    a_psd.set_xscale("log")
    a_psd.set_yscale("log")
    a_psd.set_xlabel("frequency [Hz]")
    a_psd.set_ylabel("PSD of the bed pressure drop [Pa^2/Hz]")
    a_psd.set_title("Welch spectra (dotted: dominant frequency)", fontsize=9)
    legend(a_psd, fontsize=7)
    xs = [xpos[l] for l in labels]
    std = [value(summary[l], "dp_std") for l in labels]
    mean = [value(summary[l], "dp_mean") for l in labels]
    a_std.plot(xs, [s / m * 100 if m else None for s, m in zip(std, mean)], "o-", label="std / mean")
    a_std.set_ylabel("std of the bed pressure drop / its mean [%]")
    a_std.set_ylim(bottom=0)
    ax2 = a_std.twinx()
    fd = [(x, value(summary[l], "f_dominant")) for x, l in zip(xs, labels)]
    fd = [q for q in fd if q[1] is not None]
    ax2.plot([q[0] for q in fd], [q[1] for q in fd], "s--", color="C1", label="dominant frequency")
    ax2.set_ylabel("dominant frequency [Hz]", color="C1")
    ax2.set_ylim(bottom=0)
    style_x(a_std, xpos, by_pressure, labels)
    a_std.set_title("Pressure fluctuations against pressure", fontsize=9)
    fig.tight_layout()
    fig.savefig(os.path.join(out, "pressure_spectra.png"), dpi=130)
    plt.close(fig)


def main(argv):
    if len(argv) < 2:
        sys.stderr.write(__doc__)
        return 2
    out = argv[1]
    labels = argv[2:]
    if not labels:
        labels = [r["label"] for r in read_csv(os.path.join(out, "bubbles_summary.csv"))]
        labels += [r["label"] for r in read_csv(os.path.join(out, "pressure_summary.csv")) if r["label"] not in labels]
    plot_bubbles(out, list(labels))
    plot_spectra(out, list(labels))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
