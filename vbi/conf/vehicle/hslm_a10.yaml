# HSLM-A10: EN 1991-2:2003 Annex E, Table E.1 (N = 11 intermediate coaches,
# D = 27 m, d = 2 m, P = 210 kN) and Figure E.1 (power cars
# 3 m / 11 m / 3 m, 3.525 m to the end coach, shared bogies every D). Moving forces;
# 36 axles, 7.56 MN, 388.525 m first to last axle.
# Written by benchmarks/make_hslm.py; see docs/railway.md.
model: hslm_a10
speed: 90.0                       # default speed [m/s]; swept in practice
axles:                            # offsets [m] behind the first axle, loads [N]
  - {offset: 0.0000, load: 210000.0}
  - {offset: 3.0000, load: 210000.0}
  - {offset: 14.0000, load: 210000.0}
  - {offset: 17.0000, load: 210000.0}
  - {offset: 20.5250, load: 210000.0}
  - {offset: 22.5250, load: 210000.0}
  - {offset: 44.7625, load: 210000.0}
  - {offset: 46.7625, load: 210000.0}
  - {offset: 71.7625, load: 210000.0}
  - {offset: 73.7625, load: 210000.0}
  - {offset: 98.7625, load: 210000.0}
  - {offset: 100.7625, load: 210000.0}
  - {offset: 125.7625, load: 210000.0}
  - {offset: 127.7625, load: 210000.0}
  - {offset: 152.7625, load: 210000.0}
  - {offset: 154.7625, load: 210000.0}
  - {offset: 179.7625, load: 210000.0}
  - {offset: 181.7625, load: 210000.0}
  - {offset: 206.7625, load: 210000.0}
  - {offset: 208.7625, load: 210000.0}
  - {offset: 233.7625, load: 210000.0}
  - {offset: 235.7625, load: 210000.0}
  - {offset: 260.7625, load: 210000.0}
  - {offset: 262.7625, load: 210000.0}
  - {offset: 287.7625, load: 210000.0}
  - {offset: 289.7625, load: 210000.0}
  - {offset: 314.7625, load: 210000.0}
  - {offset: 316.7625, load: 210000.0}
  - {offset: 341.7625, load: 210000.0}
  - {offset: 343.7625, load: 210000.0}
  - {offset: 366.0000, load: 210000.0}
  - {offset: 368.0000, load: 210000.0}
  - {offset: 371.5250, load: 210000.0}
  - {offset: 374.5250, load: 210000.0}
  - {offset: 385.5250, load: 210000.0}
  - {offset: 388.5250, load: 210000.0}
