# The default demo (the README's first command): a small bubbling bed of the seed's particles at 1 bar.
# A quasi-2D column, 16 mm wide and 2.5 mm (5 particles) deep, so that the bubbles show in a slice in ParaView;
# 4,400 particles, a 12 mm bed, u = 0.265 m/s (the seed's 1 bar velocity, 3 u_mf). 2.5 s of bed in about
# five minutes on 2 ranks (a quiet 2-core machine), with a snapshot every 10 ms for the mixing analysis and the
# charts. 2.5 s, not less: this bed mixes in t95 ~ 0.4-0.8 s, so the analysis windows must be 1 s long to hold
# t95 (a shorter window only extrapolates), and six of them from 0.5 s need 2.5 s (tools/run-demo.sh).
# Models: DEM with friction and rotation, gas with Koch-Hill drag, two-way coupling.
case:
  name: demo
domain: {lx: 0.016, ly: 0.0025, lz: 0.04}
grid: {nx: 13, ny: 2, nz: 32}
dem:
  diameter: 0.5e-3
  density: 925
  kn: 200
  e_n: 0.8
  e_t: 0.6
  friction: 0.1
bed:
  count: 4400
  insertion: lattice
  zmax: 0.03
gas:
  enabled: true
  pressure: 1.0e5
  inflow_velocity: 0.265
run:
  time: 2.5
  progress_interval: 10
output:
  interval: 0.01
