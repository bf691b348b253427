source:
  module: dataset
  path: .
preprocess:
  - module: voxel_grid
    leaf: -0.5
