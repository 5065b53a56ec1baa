# The default grid: 96 speeds x 4 model sizes x 2 TMD layouts x 2 controllers
# (1,536 scenarios). Dims: speed, n_modes, tmd, controller.
axes:
  vehicle:
    speed: linspace(10,200,96)
  bridge:
    n_modes: [1, 2, 4, 8]
  tmd: [none, paper]
  controller: [passive, fuzzy]
