source:
  module: crop
