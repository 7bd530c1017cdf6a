shoulder:
  lower: -1.5
  upper: 2.0
