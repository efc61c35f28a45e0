#!/usr/bin/env python3
"""u_mf from a downward velocity sweep (tools/umf-sweep): the packed branch dp = a u + b u^2 (the Ergun form:
viscous plus inertial loss, least squares over the points below 80 % of the bed weight per area; with fewer than
two such points, or b < 0, dp = a u) meets the fluidized branch dp = plateau (mean of the points above 90 % of
it); u_mf solves a u + b u^2 = plateau. At 16 bar the inertial term matters: a line through the origin would put
u_mf 15 % higher. Writes the table and a chart beside the seed's Table 2 values. When the points carry the bed's
porosity (eps_bed), the table adds eps_mf (the mean porosity of the packed-branch points: the defluidized bed)
and the Koch-Hill u_mf at that eps (tools/drag_laws.py: the drag on a packed bed at eps carries its weight).
usage: plot_umf.py points.csv table.csv chart.png"""
import csv, math, os, sys
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import drag_laws  # noqa: E402
PAPER = {1: 0.088, 2: 0.084, 4: 0.077, 8: 0.067, 16: 0.056}
rows = list(csv.DictReader(open(sys.argv[1])))
by_p = {}
for r in rows:
    by_p.setdefault(float(r["pressure_bar"]), []).append((float(r["u"]), float(r["dp"]), float(r["weight_per_area"])))
eps_of = {(float(r["pressure_bar"]), float(r["u"])): float(r["eps_bed"]) for r in rows if r.get("eps_bed")}
table = []
for p, pts in sorted(by_p.items()):
    w = pts[0][2]
    packed = [(u, dp) for u, dp, _ in pts if dp < 0.8 * w]
    fluid = [dp for u, dp, _ in pts if dp > 0.9 * w]
    plateau = sum(fluid) / len(fluid) if fluid else float("nan")
    a, b = float("nan"), 0.0
    if len(packed) >= 2:  # normal equations of dp = a u + b u^2
        s11 = sum(u ** 2 for u, _ in packed); s12 = sum(u ** 3 for u, _ in packed); s22 = sum(u ** 4 for u, _ in packed)
        r1 = sum(u * dp for u, dp in packed); r2 = sum(u * u * dp for u, dp in packed)
        det = s11 * s22 - s12 * s12
        a, b = (r1 * s22 - r2 * s12) / det, (s11 * r2 - s12 * r1) / det
    if not (b >= 0.0) and packed:
        a, b = sum(u * dp for u, dp in packed) / sum(u * u for u, dp in packed), 0.0
    umf = plateau / a if b == 0.0 else (-a + math.sqrt(a * a + 4 * b * plateau)) / (2 * b)
    eps_packed = [eps_of[(p, u)] for u, _ in packed if (p, u) in eps_of]
    eps_mf = sum(eps_packed) / len(eps_packed) if eps_packed else float("nan")
    kh = drag_laws.umf("koch_hill", eps_mf, p * 1e5) if eps_packed else float("nan")
    table.append((p, umf, PAPER.get(int(p), float("nan")), plateau, w, len(packed), len(fluid), eps_mf, kh))
with open(sys.argv[2], "w") as f:
    f.write("pressure_bar,u_mf,u_mf_paper,plateau_dp,weight_per_area,n_packed,n_fluidized,eps_mf,u_mf_koch_hill_at_eps_mf\n")
    for t in table:
        f.write("%g,%.4f,%.3f,%.3f,%.3f,%d,%d,%.4f,%.4f\n" % t)
try:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
except ImportError:
    print("plot_umf: matplotlib is not available (python3-matplotlib); the table is written"); sys.exit(0)
fig, ax = plt.subplots(figsize=(6.4, 4.2))
for (p, pts), c in zip(sorted(by_p.items()), ["C0", "C1", "C2", "C3", "C4"]):
    pts.sort()
    ax.plot([u for u, _, _ in pts], [dp / w for u, dp, w in pts], "o-", color=c, ms=4, label="%g bar" % p)
    t = [x for x in table if x[0] == p][0]
    ax.axvline(t[1], color=c, ls="--", lw=0.8)
    ax.axvline(t[2], color=c, ls=":", lw=0.8)
ax.axhline(1.0, color="k", lw=0.5)
ax.set_xlabel("superficial gas velocity u [m/s] (sweep downward)")
ax.set_ylabel("bed pressure drop / (bed weight per area)")
ax.set_title("u_mf: dashed ours, dotted paper Table 2", fontsize=10)
ax.legend(fontsize=8)
fig.tight_layout()
fig.savefig(sys.argv[3], dpi=110)
print("plot_umf: wrote", sys.argv[3])
