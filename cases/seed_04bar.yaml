# The seed study at 4 bar, full size (paper Tables 1 and 2): 2.86e5 particles in a 25 x 25 x 100 mm column,
# 20 x 20 x 80 gas cells, u = 0.253 m/s = u_mf (0.077 m/s) + 0.177 m/s, 10 s. Too long for a workstation: run it
# on a cluster (jobscripts/), e.g. mpiexec -n 64 fluidbed -case cases/seed_04bar.yaml.
# Models: DEM (friction, rotation, walls), gas with Koch-Hill drag (implicit), two-way coupling; constant gas
# density (dp/p ~ 3e-3 at 1 bar, checked at run time).
case:
  name: seed_04bar
domain:           # m
  lx: 0.025
  ly: 0.025
  lz: 0.1
grid:             # 1.25 mm cells, 2.5 particle diameters
  nx: 20
  ny: 20
  nz: 80
dem:              # Table 1 of the seed paper (Godlieb, Deen & Kuipers 2007)
  diameter: 0.5e-3  # m
  density: 925      # kg/m^3, polyethylene
  kn: 200           # N/m
  e_n: 0.8
  e_t: 0.6
  friction: 0.1
bed:
  count: 286000
  insertion: lattice   # 0.30 of the box volume: random sequential insertion would jam
  seed: 1
gas:
  enabled: true
  pressure: 4.0e5     # Pa
  temperature: 293.15  # K
  inflow_velocity: 0.253  # m/s, superficial (Table 2)
  inflow_ramp: 0.5       # s: start-up ramp, inside the first second the analysis excludes (docs/reproduction.md)
  flow_step: 1.0e-4    # s (Table 1)
  drag: koch_hill
run:
  time: 10.0           # s (Table 1); the mixing windows are 1-3 s ... 8-10 s
  progress_interval: 30
output:
  interval: 0.01       # s between snapshots (M(t) and the porosity PDF)
checkpoint:
  interval: 0.5        # s
