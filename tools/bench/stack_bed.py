#!/usr/bin/env python3
"""The seed-size benchmark bed (docs/benchmark.md, `tools/bench-dem --seed-size`): COPIES copies of a settled bed
(a LAMMPS `atom_style sphere` data file with Atoms and Velocities) stacked along z in the same box, every other
copy mirrored in x and y, so that the copies do not line up column on column. Copy k sits k * H higher, H being
the bed's top (highest centre plus radius) above its floor: each copy's lowest particles rest on the highest
ones of the copy below, no pair overlaps more than in the original bed. The 28,600 bed of the peers' protocol
stacked ten times is the seed's 286,000 particles in a 52 mm bed (the seed's bed is 50 mm).

usage: stack_bed.py IN.data OUT.data [COPIES]     (default 10)"""
import sys


def read_data(path):
    lines = open(path).read().split("\n")
    box, atoms, vels, section = {}, [], [], None
    for line in lines:
        s = line.split("#")[0].split()
        if not s:
            continue
        if len(s) == 4 and s[2].endswith("lo") and s[3].endswith("hi"):
            box[s[2][0]] = (float(s[0]), float(s[1]))
        elif s[0] in ("Atoms", "Velocities"):
            section = s[0]
        elif section == "Atoms" and len(s) >= 7 and s[0].isdigit():
            atoms.append(s)
        elif section == "Velocities" and len(s) >= 4 and s[0].isdigit():
            vels.append(s)
    if not atoms or set(box) != {"x", "y", "z"}:
        raise SystemExit("stack_bed: %s is not a LAMMPS sphere data file with a box and an Atoms section" % path)
    return box, atoms, {v[0]: v for v in vels}


def main(argv):
    if len(argv) < 3:
        sys.stderr.write(__doc__)
        return 2
    copies = int(argv[3]) if len(argv) > 3 else 10
    box, atoms, vels = read_data(argv[1])
    (x0, x1), (y0, y1), (z0, z1) = box["x"], box["y"], box["z"]
    top = max(float(a[6]) + 0.5 * float(a[2]) for a in atoms)
    height = top - z0
    if z0 + copies * height > z1:
        raise SystemExit("stack_bed: %d copies of a %.4g m bed do not fit under the box top %.4g m" % (copies, height, z1))
    n = len(atoms)
    out = ["LAMMPS data file: %d copies of %s stacked (tools/bench/stack_bed.py), %d spheres" % (copies, argv[1], n * copies),
           "", "%d atoms" % (n * copies), "1 atom types", "",
           "%r %r xlo xhi" % (x0, x1), "%r %r ylo yhi" % (y0, y1), "%r %r zlo zhi" % (z0, z1), "", "Atoms # sphere", ""]
    vout = ["", "Velocities", ""]
    for k in range(copies):
        mirror = k % 2 == 1
        for a in atoms:
            x, y, z = float(a[4]), float(a[5]), float(a[6])
            if mirror:
                x, y = x0 + x1 - x, y0 + y1 - y
            new_id = int(a[0]) + k * n
            out.append(" ".join([str(new_id), a[1], a[2], a[3], repr(x), repr(y), repr(z + k * height)] + a[7:]))
            v = vels.get(a[0])
            if v is not None:
                vv = [float(c) for c in v[1:7]] + [0.0] * (6 - len(v[1:7]))
                if mirror:  # the mirror x -> -x, y -> -y is a rotation by pi about z: angular velocity turns with it
                    vv[0], vv[1], vv[3], vv[4] = -vv[0], -vv[1], -vv[3], -vv[4]
                vout.append(" ".join([str(new_id)] + [repr(c) for c in vv]))
    with open(argv[2], "w") as f:
        f.write("\n".join(out + (vout if len(vout) > 3 else [])) + "\n")
    print("stack_bed: %d copies of %d particles, bed %.4g m tall each, %.4g m in all" % (copies, n, height, copies * height))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
