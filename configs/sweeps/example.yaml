# An example sweep (`cnnav sweep configs/sweeps/example.yaml`): the exploration noise of the
# motor map (learning.sigma0) against its decay (learning.lam), 2 x 2 cells x 5 seeds, each
# (cell, seed) one task: learn, then the compare protocol's episodes (Tables 2-4).
config: ../default.yaml      # the base config, relative to this file
set:                         # overrides of the base config, for every cell
  - learning.max_actions=5000
grid:                        # config key path -> values; the cells are their product
  learning.sigma0: [1.0, 0.3]
  learning.lam: [0.99, 0.995]
baseline: {learning.sigma0: 1.0, learning.lam: 0.99}   # default: the grid's first cell
seeds: 5                     # per cell: the base config's seed, +1, ...
metric: table4_learned_steps # the cross-cell table's sort key (lower is better)
