# HSLM-A6: EN 1991-2:2003 Annex E, Table E.1 (N = 13 intermediate coaches,
# D = 23 m, d = 2 m, P = 180 kN) and Figure E.1 (power cars
# 3 m / 11 m / 3 m, 3.525 m to the end coach, shared bogies every D). Moving forces;
# 40 axles, 7.2 MN, 382.525 m first to last axle.
# Written by benchmarks/make_hslm.py; see docs/railway.md.
model: hslm_a6
speed: 90.0                       # default speed [m/s]; swept in practice
axles:                            # offsets [m] behind the first axle, loads [N]
  - {offset: 0.0000, load: 180000.0}
  - {offset: 3.0000, load: 180000.0}
  - {offset: 14.0000, load: 180000.0}
  - {offset: 17.0000, load: 180000.0}
  - {offset: 20.5250, load: 180000.0}
  - {offset: 22.5250, load: 180000.0}
  - {offset: 40.7625, load: 180000.0}
  - {offset: 42.7625, load: 180000.0}
  - {offset: 63.7625, load: 180000.0}
  - {offset: 65.7625, load: 180000.0}
  - {offset: 86.7625, load: 180000.0}
  - {offset: 88.7625, load: 180000.0}
  - {offset: 109.7625, load: 180000.0}
  - {offset: 111.7625, load: 180000.0}
  - {offset: 132.7625, load: 180000.0}
  - {offset: 134.7625, load: 180000.0}
  - {offset: 155.7625, load: 180000.0}
  - {offset: 157.7625, load: 180000.0}
  - {offset: 178.7625, load: 180000.0}
  - {offset: 180.7625, load: 180000.0}
  - {offset: 201.7625, load: 180000.0}
  - {offset: 203.7625, load: 180000.0}
  - {offset: 224.7625, load: 180000.0}
  - {offset: 226.7625, load: 180000.0}
  - {offset: 247.7625, load: 180000.0}
  - {offset: 249.7625, load: 180000.0}
  - {offset: 270.7625, load: 180000.0}
  - {offset: 272.7625, load: 180000.0}
  - {offset: 293.7625, load: 180000.0}
  - {offset: 295.7625, load: 180000.0}
  - {offset: 316.7625, load: 180000.0}
  - {offset: 318.7625, load: 180000.0}
  - {offset: 339.7625, load: 180000.0}
  - {offset: 341.7625, load: 180000.0}
  - {offset: 360.0000, load: 180000.0}
  - {offset: 362.0000, load: 180000.0}
  - {offset: 365.5250, load: 180000.0}
  - {offset: 368.5250, load: 180000.0}
  - {offset: 379.5250, load: 180000.0}
  - {offset: 382.5250, load: 180000.0}
