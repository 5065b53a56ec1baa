# HSLM-A9: EN 1991-2:2003 Annex E, Table E.1 (N = 11 intermediate coaches,
# D = 26 m, d = 2 m, P = 210 kN) and Figure E.1 (power cars
# 3 m / 11 m / 3 m, 3.525 m to the end coach, shared bogies every D). Moving forces;
# 36 axles, 7.56 MN, 375.525 m first to last axle.
# Written by benchmarks/make_hslm.py; see docs/railway.md.
model: hslm_a9
speed: 90.0                       # default speed [m/s]; swept in practice
axles:                            # offsets [m] behind the first axle, loads [N]
  - {offset: 0.0000, load: 210000.0}
  - {offset: 3.0000, load: 210000.0}
  - {offset: 14.0000, load: 210000.0}
  - {offset: 17.0000, load: 210000.0}
  - {offset: 20.5250, load: 210000.0}
  - {offset: 22.5250, load: 210000.0}
  - {offset: 43.7625, load: 210000.0}
  - {offset: 45.7625, load: 210000.0}
  - {offset: 69.7625, load: 210000.0}
  - {offset: 71.7625, load: 210000.0}
  - {offset: 95.7625, load: 210000.0}
  - {offset: 97.7625, load: 210000.0}
  - {offset: 121.7625, load: 210000.0}
  - {offset: 123.7625, load: 210000.0}
  - {offset: 147.7625, load: 210000.0}
  - {offset: 149.7625, load: 210000.0}
  - {offset: 173.7625, load: 210000.0}
  - {offset: 175.7625, load: 210000.0}
  - {offset: 199.7625, load: 210000.0}
  - {offset: 201.7625, load: 210000.0}
  - {offset: 225.7625, load: 210000.0}
  - {offset: 227.7625, load: 210000.0}
  - {offset: 251.7625, load: 210000.0}
  - {offset: 253.7625, load: 210000.0}
  - {offset: 277.7625, load: 210000.0}
  - {offset: 279.7625, load: 210000.0}
  - {offset: 303.7625, load: 210000.0}
  - {offset: 305.7625, load: 210000.0}
  - {offset: 329.7625, load: 210000.0}
  - {offset: 331.7625, load: 210000.0}
  - {offset: 353.0000, load: 210000.0}
  - {offset: 355.0000, load: 210000.0}
  - {offset: 358.5250, load: 210000.0}
  - {offset: 361.5250, load: 210000.0}
  - {offset: 372.5250, load: 210000.0}
  - {offset: 375.5250, load: 210000.0}
