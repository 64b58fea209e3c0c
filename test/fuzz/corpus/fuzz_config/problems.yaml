detector:
  alpha: high
  no_such_key: 1
  k: [1, 2]
vocabulary:
  levels: -3
