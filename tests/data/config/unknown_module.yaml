source:
  module: datset
  path: .
