# The speed benchmark of the estimator at the MID-360's full density (20k points a frame at
# 10 Hz): a recorded simulation replayed from disk, so that the per-frame times are those of the
# pipeline alone (a `source: sim` run also casts every ray in the same process, between frames).
# Record the data once, then run:
#   tether sim outdoor_02 --out tether_out/mid360_20k --duration 120 --set sensor.points_per_frame=62000
#   tether run config/mid360_replay.yaml --out tether_out/mid360_replay
# (62000 firings a frame give ~20k returns: rays into the sky return nothing.) The stages are
# those of config/outdoor_02.yaml.
source:
  module: dataset
  path: ../tether_out/mid360_20k
preprocess:
  - { module: deskew }
  - { module: crop, min_range: 0.5, max_range: 60.0 }
  - { module: voxel_grid, leaf: 0.25 }
registration:
  module: vgicp
  resolution: 1.0
  k_neighbors: 10
estimator:
  mode: tight
  window: 5.0
  scan_to_scan: 3
init:
  from_reference: true
sinks:
  - { module: trajectory, path: trajectory.tum }
run:
  threads: 2
