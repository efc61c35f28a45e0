# A DEM scene: 4000 of the seed's polyethylene particles dropped into a 10 x 10 mm column settle into a bed.
# Models: DEM only (no gas: a granular scene does not pay for the gas solver), friction, rotation, walls.
case:
  name: settle
domain:           # box [m]
  lx: 0.010
  ly: 0.010
  lz: 0.030
grid:             # gas cells = particle ownership blocks (1.25 mm, as in the seed)
  nx: 8
  ny: 8
  nz: 24
dem:              # seed, Table 1
  diameter: 0.5e-3
  density: 925
  kn: 200
  e_n: 0.8
  e_t: 0.6
  friction: 0.1
bed:
  count: 4000
  zmin: 0.0
  zmax: 0.030
  seed: 7
run:
  time: 0.15      # s: fall (~0.07 s) and settle
  progress_interval: 2
