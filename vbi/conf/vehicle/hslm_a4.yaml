# HSLM-A4: EN 1991-2:2003 Annex E, Table E.1 (N = 15 intermediate coaches,
# D = 21 m, d = 3 m, P = 190 kN) and Figure E.1 (power cars
# 3 m / 11 m / 3 m, 3.525 m to the end coach, shared bogies every D). Moving forces;
# 44 axles, 8.36 MN, 394.525 m first to last axle.
# Written by benchmarks/make_hslm.py; see docs/railway.md.
model: hslm_a4
speed: 90.0                       # default speed [m/s]; swept in practice
axles:                            # offsets [m] behind the first axle, loads [N]
  - {offset: 0.0000, load: 190000.0}
  - {offset: 3.0000, load: 190000.0}
  - {offset: 14.0000, load: 190000.0}
  - {offset: 17.0000, load: 190000.0}
  - {offset: 20.5250, load: 190000.0}
  - {offset: 23.5250, load: 190000.0}
  - {offset: 38.2625, load: 190000.0}
  - {offset: 41.2625, load: 190000.0}
  - {offset: 59.2625, load: 190000.0}
  - {offset: 62.2625, load: 190000.0}
  - {offset: 80.2625, load: 190000.0}
  - {offset: 83.2625, load: 190000.0}
  - {offset: 101.2625, load: 190000.0}
  - {offset: 104.2625, load: 190000.0}
  - {offset: 122.2625, load: 190000.0}
  - {offset: 125.2625, load: 190000.0}
  - {offset: 143.2625, load: 190000.0}
  - {offset: 146.2625, load: 190000.0}
  - {offset: 164.2625, load: 190000.0}
  - {offset: 167.2625, load: 190000.0}
  - {offset: 185.2625, load: 190000.0}
  - {offset: 188.2625, load: 190000.0}
  - {offset: 206.2625, load: 190000.0}
  - {offset: 209.2625, load: 190000.0}
  - {offset: 227.2625, load: 190000.0}
  - {offset: 230.2625, load: 190000.0}
  - {offset: 248.2625, load: 190000.0}
  - {offset: 251.2625, load: 190000.0}
  - {offset: 269.2625, load: 190000.0}
  - {offset: 272.2625, load: 190000.0}
  - {offset: 290.2625, load: 190000.0}
  - {offset: 293.2625, load: 190000.0}
  - {offset: 311.2625, load: 190000.0}
  - {offset: 314.2625, load: 190000.0}
  - {offset: 332.2625, load: 190000.0}
  - {offset: 335.2625, load: 190000.0}
  - {offset: 353.2625, load: 190000.0}
  - {offset: 356.2625, load: 190000.0}
  - {offset: 371.0000, load: 190000.0}
  - {offset: 374.0000, load: 190000.0}
  - {offset: 377.5250, load: 190000.0}
  - {offset: 380.5250, load: 190000.0}
  - {offset: 391.5250, load: 190000.0}
  - {offset: 394.5250, load: 190000.0}
