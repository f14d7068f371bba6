# A tolerance sweep (drake_masonry.spec.tolerance.SweepSpec schema) for `drake-masonry sweep`.
# One study per wall x cell x config x seed; file paths are relative to this file.
# Units: as in each file (the configs state theirs); the results table is SI.
walls:
  - ../walls/running_bond_21.yaml
  - ../walls/nonstandard_28.yaml
cells:
  - ../cells/ur10e_cell.yaml
configs:
  - default.yaml
seeds: [0, 1]      # one case per seed (omit: each config's own seed)
trials: 50         # trials per case (omit: each config's own)
