source:
  module: dataset
  path: no/such/folder
