# The seed study at 16 bar, scaled down to run on a workstation (2 cores: about 3 minutes per simulated second).
# What is scaled: the cross-section, 5 x 5 mm (4 x 4 cells) instead of 25 x 25 mm (20 x 20), and with it the
# particle count, 2,288 instead of 2.86e5, keeping the bed aspect ratio H/W = 2 (a 10 mm settled bed, as 50 mm in
# 25 mm; the column is 25 mm tall so that slugs do not reach its top) and the run to 5 s instead of 10 s.
# What is kept, because it sets the physics the paper studies: the particles and contact law (Table 1), the
# cell size (1.25 mm = 2.5 d, so the porosity field is resolved as in the paper), the operating pressure and the
# superficial velocity of Table 2 (0.233 m/s), hence the excess velocity u - u_mf = 0.177 m/s that drives the
# bubbles. A narrower bed makes smaller, wall-bounded bubbles (slugging sets in sooner) and mixes over a shorter
# distance, 10 particles across: compare trends with pressure, not absolute mixing times.
# Models: DEM (friction, rotation, walls: the contact law of the paper), gas with Koch-Hill drag (implicit), two-way
# coupling; constant gas density (the run checks dp/p, ~1e-3 here). Output: snapshots every 10 ms for the mixing tool.
case:
  name: scaled_16bar
domain:
  lx: 0.005
  ly: 0.005
  lz: 0.025
grid:
  nx: 4
  ny: 4
  nz: 20
dem:              # Table 1 of the seed paper (Godlieb, Deen & Kuipers 2007)
  diameter: 0.5e-3  # m
  density: 925      # kg/m^3, polyethylene
  kn: 200           # N/m
  e_n: 0.8
  e_t: 0.6
  friction: 0.1
bed:
  count: 2288
  insertion: lattice
  seed: 1
gas:
  enabled: true
  pressure: 16.0e5     # Pa
  inflow_velocity: 0.233  # m/s (Table 2)
  inflow_ramp: 0.5       # s: the flow rises from 0 over 0.5 s; at full flow at once the 8 and 16 bar beds rose as a
                      # plug in this 10-particle-wide column (16 bar: locked against the lid, dp = 1.5 W/A)
  drag: koch_hill
run:
  time: 5.0
  progress_interval: 30
output:
  interval: 0.01
checkpoint:
  interval: 0.5
