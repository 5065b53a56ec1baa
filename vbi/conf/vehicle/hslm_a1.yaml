# HSLM-A1: EN 1991-2:2003 Annex E, Table E.1 (N = 18 intermediate coaches,
# D = 18 m, d = 2 m, P = 170 kN) and Figure E.1 (power cars
# 3 m / 11 m / 3 m, 3.525 m to the end coach, shared bogies every D). Moving forces;
# 50 axles, 8.5 MN, 397.525 m first to last axle.
# Written by benchmarks/make_hslm.py; see docs/railway.md.
model: hslm_a1
speed: 90.0                       # default speed [m/s]; swept in practice
axles:                            # offsets [m] behind the first axle, loads [N]
  - {offset: 0.0000, load: 170000.0}
  - {offset: 3.0000, load: 170000.0}
  - {offset: 14.0000, load: 170000.0}
  - {offset: 17.0000, load: 170000.0}
  - {offset: 20.5250, load: 170000.0}
  - {offset: 22.5250, load: 170000.0}
  - {offset: 35.7625, load: 170000.0}
  - {offset: 37.7625, load: 170000.0}
  - {offset: 53.7625, load: 170000.0}
  - {offset: 55.7625, load: 170000.0}
  - {offset: 71.7625, load: 170000.0}
  - {offset: 73.7625, load: 170000.0}
  - {offset: 89.7625, load: 170000.0}
  - {offset: 91.7625, load: 170000.0}
  - {offset: 107.7625, load: 170000.0}
  - {offset: 109.7625, load: 170000.0}
  - {offset: 125.7625, load: 170000.0}
  - {offset: 127.7625, load: 170000.0}
  - {offset: 143.7625, load: 170000.0}
  - {offset: 145.7625, load: 170000.0}
  - {offset: 161.7625, load: 170000.0}
  - {offset: 163.7625, load: 170000.0}
  - {offset: 179.7625, load: 170000.0}
  - {offset: 181.7625, load: 170000.0}
  - {offset: 197.7625, load: 170000.0}
  - {offset: 199.7625, load: 170000.0}
  - {offset: 215.7625, load: 170000.0}
  - {offset: 217.7625, load: 170000.0}
  - {offset: 233.7625, load: 170000.0}
  - {offset: 235.7625, load: 170000.0}
  - {offset: 251.7625, load: 170000.0}
  - {offset: 253.7625, load: 170000.0}
  - {offset: 269.7625, load: 170000.0}
  - {offset: 271.7625, load: 170000.0}
  - {offset: 287.7625, load: 170000.0}
  - {offset: 289.7625, load: 170000.0}
  - {offset: 305.7625, load: 170000.0}
  - {offset: 307.7625, load: 170000.0}
  - {offset: 323.7625, load: 170000.0}
  - {offset: 325.7625, load: 170000.0}
  - {offset: 341.7625, load: 170000.0}
  - {offset: 343.7625, load: 170000.0}
  - {offset: 359.7625, load: 170000.0}
  - {offset: 361.7625, load: 170000.0}
  - {offset: 375.0000, load: 170000.0}
  - {offset: 377.0000, load: 170000.0}
  - {offset: 380.5250, load: 170000.0}
  - {offset: 383.5250, load: 170000.0}
  - {offset: 394.5250, load: 170000.0}
  - {offset: 397.5250, load: 170000.0}
