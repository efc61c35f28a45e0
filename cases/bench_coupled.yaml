# The coupled benchmark scene (tools/bench-coupled): 28,600 seed particles (the DEM benchmark's count) fluidized
# at 1 bar and 0.265 m/s on the seed's 1.25 mm cells, in a 12.5 x 12.5 mm column (10 x 10 cells) 50 mm tall:
# a 21 mm settled bed. Models: everything the seed case uses.
case:
  name: bench_coupled
domain: {lx: 0.0125, ly: 0.0125, lz: 0.05}
grid: {nx: 10, ny: 10, nz: 40}
dem: {diameter: 0.5e-3, density: 925, kn: 200, e_n: 0.8, e_t: 0.6, friction: 0.1}
bed: {count: 28600, insertion: lattice, zmax: 0.045}
gas: {enabled: true, pressure: 1.0e5, inflow_velocity: 0.265}
run: {time: 0.25, progress_interval: 30}
# On several ranks the particles go on a METIS map, rebalanced by particle count when it passes 1.02 max/mean
# (checked every 10 flow steps): the bubbling bed carries particles from rank to rank within milliseconds. The
# pair kernel's time on a rank follows its particles, not its listed pairs (docs/partition.md, "Which work"), so
# the count balances it better than the cost model. One rank ignores this.
partition: {map: metis, weight: particles, rebalance_threshold: 1.02, check_interval: 10}
