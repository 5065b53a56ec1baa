# @package _global_
# The paper's cases at 90 m/s, with time histories: tmd [none, paper] x controller.
sweep:
  axes:
    vehicle:
      speed: [90.0]
    tmd: [none, paper]
    controller: [passive, fuzzy]
output:
  histories: true
