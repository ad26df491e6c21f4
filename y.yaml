tracker:
  spatial:
    sigma: abc
