#!/usr/bin/python3
"""The seed paper's pictures from fluidbed-mixing's slice CSVs (docs/bubbles.md):

  OUT/fig1_slices.png    particles in a slice two cells deep through the middle of the bed (paper Fig. 1): the
                         runs side by side (by operating pressure), one row per chosen time; discs of the particles'
                         true diameter
  OUT/fig3_<run>.png     the vertical mixing number M(t) of one window with its fit (paper Fig. 3) and slices at
                         chosen times beside it, the particles white (below the median height at the window start)
                         or black, as the analysis colours them

Usage: plot_pictures.py OUT [RUN_LABEL ...]   (default: every OUT/<label>/ holding slice_info.csv)
Reads OUT/<run>/slice_particles.csv, slice_info.csv and mixing_M_z.csv only.
"""
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from plot_common import key_values, number, pyplot, read_csv  # noqa: E402

plt = pyplot("plot_pictures.py")
from matplotlib.collections import EllipseCollection  # noqa: E402

BACKGROUND = "0.72"  # grey, so that white particles show


def info_of(out, label):
    return key_values(os.path.join(out, label, "slice_info.csv"))


def num(d, key):
    return number(d.get(key, ""))


def pictures_of(out, label, figure):
    """{(t_requested, t): [rows]} of one figure, in the order written."""
    pics = {}
    for r in read_csv(os.path.join(out, label, "slice_particles.csv")):
        if r["figure"] == figure:
            pics.setdefault((float(r["t_requested"]), float(r["t"])), []).append(r)
    return pics


def draw_slice(ax, rows, info, z_top, coloured):
    d = num(info, "diameter")
    x_lo, x_hi, z_lo = num(info, "x_lo"), num(info, "x_hi"), num(info, "z_lo")
    ax.set_facecolor(BACKGROUND if coloured else "white")
    if rows:
        xy = [(1e3 * float(r["x"]), 1e3 * float(r["z"])) for r in rows]
        if coloured:
            face = ["white" if r["colour"] == "white" else "black" for r in rows]
        else:
            face = "#2b5c8a"
        ec = EllipseCollection(widths=1e3 * d, heights=1e3 * d, angles=0, units="xy", offsets=xy,
                               offset_transform=ax.transData, facecolors=face, edgecolors="0.35" if coloured else "0.8",
                               linewidths=0.15)
        ax.add_collection(ec)
    ax.set_xlim(1e3 * x_lo, 1e3 * x_hi)
    ax.set_ylim(1e3 * z_lo, 1e3 * z_top)
    ax.set_aspect("equal")
    ax.tick_params(labelsize=6)


def top_of(info, pics):
    """Upper edge of the pictures: a few diameters above the highest particle, within the particles' box."""
    d = num(info, "diameter")
    zmax = max([float(r["z"]) for rows in pics.values() for r in rows] or [num(info, "z_hi")])
    return min(num(info, "z_hi"), zmax + 3 * d)


def pressure_bar(text):
    try:
        return float(text) / 1e5
    except (TypeError, ValueError):
        return None


def panel_size(info, z_top, max_height=6.5, max_width=2.0):
    w = num(info, "x_hi") - num(info, "x_lo")
    h = z_top - num(info, "z_lo")
    width = min(max_width, max_height * w / h)
    return width, width * h / w


def plot_fig1(out, labels):
    runs = [(l, info_of(out, l), pictures_of(out, l, "fig1")) for l in labels]
    runs = [r for r in runs if r[1] and r[2] and num(r[1], "diameter")]
    if not runs:
        return
    runs.sort(key=lambda r: (pressure_bar(r[1].get("gas_pressure")) or 0, r[0]))
    z_top = max(top_of(info, pics) for _, info, pics in runs)
    w, h = panel_size(runs[0][1], z_top)
    # one row per time, the runs side by side; a single run shows its times side by side instead
    cells = [[(c, i) for c in range(len(runs))] for i in range(max(len(r[2]) for r in runs))]
    if len(runs) == 1:
        cells = [[(0, i) for i in range(len(runs[0][2]))]]
    n_rows, n_cols = len(cells), len(cells[0])
    fig, axes = plt.subplots(n_rows, n_cols, figsize=(max(4.0, 0.4 + (w + 0.35) * n_cols), 0.6 + (h + 0.45) * n_rows),
                             squeeze=False)
    for r_i, row in enumerate(cells):
        for c_i, (c, i) in enumerate(row):
            label, info, pics = runs[c]
            ax = axes[r_i][c_i]
            items = list(pics.items())
            if i >= len(items):
                ax.axis("off")
                continue
            (t_req, t), rows = items[i]
            p = pressure_bar(info.get("gas_pressure"))
            draw_slice(ax, rows, info, z_top, coloured=False)
            ax.set_title("%s, t = %.3g s" % ((label if p is None else "%g bar" % p), t), fontsize=7)
            if c_i == 0:
                ax.set_ylabel("z [mm]", fontsize=7)
            ax.set_xlabel("x [mm]", fontsize=7)
    depth = 1e3 * (num(runs[0][1], "slice_y_hi") - num(runs[0][1], "slice_y_lo"))
    fig.suptitle("Particles in a slice %.3g mm deep\nthrough the middle of the bed (paper Fig. 1)" % depth, fontsize=8)
    fig.tight_layout()
    fig.savefig(os.path.join(out, "fig1_slices.png"), dpi=200)
    plt.close(fig)


def plot_fig3(out, label):
    info = info_of(out, label)
    pics = pictures_of(out, label, "fig3")
    if not info or not pics or not num(info, "diameter"):
        return
    window = info.get("window", "")
    t_start = num(info, "window_start")
    rows_m = [r for r in read_csv(os.path.join(out, label, "mixing_M_z.csv")) if r["window"] == window]
    z_top = top_of(info, pics)
    w, h = panel_size(info, z_top, max_height=4.5, max_width=1.6)
    n = len(pics)
    fig = plt.figure(figsize=(4.2 + (w + 0.3) * n, h + 1.0))
    grid = fig.add_gridspec(1, n + 1, width_ratios=[4.0] + [w] * n)
    ax_m = fig.add_subplot(grid[0, 0])
    if rows_m:
        t = [float(r["t"]) for r in rows_m]
        ax_m.plot(t, [float(r["M"]) for r in rows_m], "k.", ms=3, label="M (vertical)")
        ax_m.plot(t, [float(r["M_fit"]) for r in rows_m], "-", color="C3", lw=1.2, label="fit")
        ax_m.legend(fontsize=7, loc="lower right")
    else:
        ax_m.text(0.5, 0.5, "no M(t) of the vertical direction\n(-mixing_directions without z)",
                  ha="center", va="center", transform=ax_m.transAxes, fontsize=7)
    ax_m.axhline(1.0, color="k", lw=0.5, ls=":")
    for (t_req, t), _ in pics.items():
        ax_m.axvline(t - t_start, color="0.5", lw=0.6, ls="--")
    ax_m.set_xlabel("t from the window start [s]", fontsize=8)
    ax_m.set_ylabel("mixing number M [-]", fontsize=8)
    ax_m.tick_params(labelsize=7)
    for i, ((t_req, t), rows) in enumerate(pics.items()):
        ax = fig.add_subplot(grid[0, i + 1])
        draw_slice(ax, rows, info, z_top, coloured=True)
        ax.set_title("t = %.3g s" % (t - t_start), fontsize=7)
        ax.set_xlabel("x [mm]", fontsize=6)
        if i == 0:
            ax.set_ylabel("z [mm]", fontsize=6)
        else:
            ax.set_yticklabels([])
    p = pressure_bar(info.get("gas_pressure"))
    fig.suptitle("Vertical mixing, window from %.3g s: %s%s (paper Fig. 3; white: below the median height at the "
                 "window start)" % (t_start, label, "" if p is None else ", %g bar" % p), fontsize=8)
    fig.tight_layout()
    fig.savefig(os.path.join(out, "fig3_%s.png" % label), dpi=200)
    plt.close(fig)


def main(argv):
    if len(argv) < 2:
        sys.stderr.write(__doc__)
        return 2
    out = argv[1]
    labels = argv[2:] or sorted(d for d in os.listdir(out) if os.path.exists(os.path.join(out, d, "slice_info.csv")))
    plot_fig1(out, labels)
    for lab in labels:
        plot_fig3(out, lab)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
