source:
  module: dataset
  scans: scans
