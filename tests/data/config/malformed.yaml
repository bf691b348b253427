source:
  module: dataset
  path: [unclosed
preprocess:
  - { module: crop }
