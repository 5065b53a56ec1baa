# HSLM-A5: EN 1991-2:2003 Annex E, Table E.1 (N = 14 intermediate coaches,
# D = 22 m, d = 2 m, P = 170 kN) and Figure E.1 (power cars
# 3 m / 11 m / 3 m, 3.525 m to the end coach, shared bogies every D). Moving forces;
# 42 axles, 7.14 MN, 389.525 m first to last axle.
# Written by benchmarks/make_hslm.py; see docs/railway.md.
model: hslm_a5
speed: 90.0                       # default speed [m/s]; swept in practice
axles:                            # offsets [m] behind the first axle, loads [N]
  - {offset: 0.0000, load: 170000.0}
  - {offset: 3.0000, load: 170000.0}
  - {offset: 14.0000, load: 170000.0}
  - {offset: 17.0000, load: 170000.0}
  - {offset: 20.5250, load: 170000.0}
  - {offset: 22.5250, load: 170000.0}
  - {offset: 39.7625, load: 170000.0}
  - {offset: 41.7625, load: 170000.0}
  - {offset: 61.7625, load: 170000.0}
  - {offset: 63.7625, load: 170000.0}
  - {offset: 83.7625, load: 170000.0}
  - {offset: 85.7625, load: 170000.0}
  - {offset: 105.7625, load: 170000.0}
  - {offset: 107.7625, load: 170000.0}
  - {offset: 127.7625, load: 170000.0}
  - {offset: 129.7625, load: 170000.0}
  - {offset: 149.7625, load: 170000.0}
  - {offset: 151.7625, load: 170000.0}
  - {offset: 171.7625, load: 170000.0}
  - {offset: 173.7625, load: 170000.0}
  - {offset: 193.7625, load: 170000.0}
  - {offset: 195.7625, load: 170000.0}
  - {offset: 215.7625, load: 170000.0}
  - {offset: 217.7625, load: 170000.0}
  - {offset: 237.7625, load: 170000.0}
  - {offset: 239.7625, load: 170000.0}
  - {offset: 259.7625, load: 170000.0}
  - {offset: 261.7625, load: 170000.0}
  - {offset: 281.7625, load: 170000.0}
  - {offset: 283.7625, load: 170000.0}
  - {offset: 303.7625, load: 170000.0}
  - {offset: 305.7625, load: 170000.0}
  - {offset: 325.7625, load: 170000.0}
  - {offset: 327.7625, load: 170000.0}
  - {offset: 347.7625, load: 170000.0}
  - {offset: 349.7625, load: 170000.0}
  - {offset: 367.0000, load: 170000.0}
  - {offset: 369.0000, load: 170000.0}
  - {offset: 372.5250, load: 170000.0}
  - {offset: 375.5250, load: 170000.0}
  - {offset: 386.5250, load: 170000.0}
  - {offset: 389.5250, load: 170000.0}
