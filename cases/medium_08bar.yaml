# The seed study at 8 bar in a column wide enough for its bubbles (docs/reproduction.md, "the medium series").
# Why this size: by Darton's bubble-size correlation the 1-bar bubble is ~9 mm across 25 mm above the distributor,
# so the 5 mm scaled column slugs at every pressure; 12.5 x 12.5 mm (25 particles, 10 x 10 cells of the seed's
# 1.25 mm across) lets bubbles form inside the bed. Bed aspect ratio H/W = 2 as in the paper (a 25 mm settled bed
# of 35,750 particles), column twice the bed (50 mm), 10 s with snapshots every 10 ms so that the paper's eight
# 2-s analysis windows (1-3 s ... 8-10 s) exist. Cost: a few hours on 2 cores; run it with tools/run-series.sh,
# which continues from the newest checkpoint after a stop.
# Kept from the seed (Table 1 and 2): particles and contact law, cell size 2.5 d, operating pressure, superficial
# velocity 0.244 m/s (u_mf 0.067 m/s + the excess 0.177 m/s), the same start-up ramp for all five pressures.
# Models: DEM (friction, rotation, walls), gas with Koch-Hill drag (implicit), two-way coupling, constant gas
# density (the run checks dp/p).
case:
  name: medium_08bar
domain:
  lx: 0.0125
  ly: 0.0125
  lz: 0.05
grid:
  nx: 10
  ny: 10
  nz: 40
dem:              # Table 1 of the seed paper (Godlieb, Deen & Kuipers 2007)
  diameter: 0.5e-3  # m
  density: 925      # kg/m^3, polyethylene
  kn: 200           # N/m
  e_n: 0.8
  e_t: 0.6
  friction: 0.1
bed:
  count: 35750
  insertion: lattice
  seed: 1
gas:
  enabled: true
  pressure: 8.0e5     # Pa
  inflow_velocity: 0.244  # m/s (Table 2)
  inflow_ramp: 0.5       # s: the flow rises from 0 over 0.5 s (inside the first second, which the analysis excludes)
  drag: koch_hill
run:
  time: 10.0
  progress_interval: 60
output:
  interval: 0.01
checkpoint:
  interval: 0.5
# On several ranks: a METIS map rebalanced by particle count above 1.02, checked every 10 flow steps (the bubbling
# bed moves its particles between ranks; docs/partition.md). One rank ignores this.
partition: {map: metis, weight: particles, rebalance_threshold: 1.02, check_interval: 10}
