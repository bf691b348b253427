source:
  module: dataset
  path: .
preprocess:
  - module: voxel_grid
    lef: 0.2
