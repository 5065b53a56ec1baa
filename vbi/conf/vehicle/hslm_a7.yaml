# HSLM-A7: EN 1991-2:2003 Annex E, Table E.1 (N = 13 intermediate coaches,
# D = 24 m, d = 2 m, P = 190 kN) and Figure E.1 (power cars
# 3 m / 11 m / 3 m, 3.525 m to the end coach, shared bogies every D). Moving forces;
# 40 axles, 7.6 MN, 397.525 m first to last axle.
# Written by benchmarks/make_hslm.py; see docs/railway.md.
model: hslm_a7
speed: 90.0                       # default speed [m/s]; swept in practice
axles:                            # offsets [m] behind the first axle, loads [N]
  - {offset: 0.0000, load: 190000.0}
  - {offset: 3.0000, load: 190000.0}
  - {offset: 14.0000, load: 190000.0}
  - {offset: 17.0000, load: 190000.0}
  - {offset: 20.5250, load: 190000.0}
  - {offset: 22.5250, load: 190000.0}
  - {offset: 41.7625, load: 190000.0}
  - {offset: 43.7625, load: 190000.0}
  - {offset: 65.7625, load: 190000.0}
  - {offset: 67.7625, load: 190000.0}
  - {offset: 89.7625, load: 190000.0}
  - {offset: 91.7625, load: 190000.0}
  - {offset: 113.7625, load: 190000.0}
  - {offset: 115.7625, load: 190000.0}
  - {offset: 137.7625, load: 190000.0}
  - {offset: 139.7625, load: 190000.0}
  - {offset: 161.7625, load: 190000.0}
  - {offset: 163.7625, load: 190000.0}
  - {offset: 185.7625, load: 190000.0}
  - {offset: 187.7625, load: 190000.0}
  - {offset: 209.7625, load: 190000.0}
  - {offset: 211.7625, load: 190000.0}
  - {offset: 233.7625, load: 190000.0}
  - {offset: 235.7625, load: 190000.0}
  - {offset: 257.7625, load: 190000.0}
  - {offset: 259.7625, load: 190000.0}
  - {offset: 281.7625, load: 190000.0}
  - {offset: 283.7625, load: 190000.0}
  - {offset: 305.7625, load: 190000.0}
  - {offset: 307.7625, load: 190000.0}
  - {offset: 329.7625, load: 190000.0}
  - {offset: 331.7625, load: 190000.0}
  - {offset: 353.7625, load: 190000.0}
  - {offset: 355.7625, load: 190000.0}
  - {offset: 375.0000, load: 190000.0}
  - {offset: 377.0000, load: 190000.0}
  - {offset: 380.5250, load: 190000.0}
  - {offset: 383.5250, load: 190000.0}
  - {offset: 394.5250, load: 190000.0}
  - {offset: 397.5250, load: 190000.0}
