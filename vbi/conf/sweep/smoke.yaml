# A tiny grid for tests and a first try (40 scenarios in 8 chunks, a few seconds).
axes:
  vehicle:
    speed: linspace(20,200,10)
  bridge:
    n_modes: [1, 2]
  tmd: [none, paper]
  controller: [passive]
chunk_size: 5
