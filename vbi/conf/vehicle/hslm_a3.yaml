# HSLM-A3: EN 1991-2:2003 Annex E, Table E.1 (N = 16 intermediate coaches,
# D = 20 m, d = 2 m, P = 180 kN) and Figure E.1 (power cars
# 3 m / 11 m / 3 m, 3.525 m to the end coach, shared bogies every D). Moving forces;
# 46 axles, 8.28 MN, 397.525 m first to last axle.
# Written by benchmarks/make_hslm.py; see docs/railway.md.
model: hslm_a3
speed: 90.0                       # default speed [m/s]; swept in practice
axles:                            # offsets [m] behind the first axle, loads [N]
  - {offset: 0.0000, load: 180000.0}
  - {offset: 3.0000, load: 180000.0}
  - {offset: 14.0000, load: 180000.0}
  - {offset: 17.0000, load: 180000.0}
  - {offset: 20.5250, load: 180000.0}
  - {offset: 22.5250, load: 180000.0}
  - {offset: 37.7625, load: 180000.0}
  - {offset: 39.7625, load: 180000.0}
  - {offset: 57.7625, load: 180000.0}
  - {offset: 59.7625, load: 180000.0}
  - {offset: 77.7625, load: 180000.0}
  - {offset: 79.7625, load: 180000.0}
  - {offset: 97.7625, load: 180000.0}
  - {offset: 99.7625, load: 180000.0}
  - {offset: 117.7625, load: 180000.0}
  - {offset: 119.7625, load: 180000.0}
  - {offset: 137.7625, load: 180000.0}
  - {offset: 139.7625, load: 180000.0}
  - {offset: 157.7625, load: 180000.0}
  - {offset: 159.7625, load: 180000.0}
  - {offset: 177.7625, load: 180000.0}
  - {offset: 179.7625, load: 180000.0}
  - {offset: 197.7625, load: 180000.0}
  - {offset: 199.7625, load: 180000.0}
  - {offset: 217.7625, load: 180000.0}
  - {offset: 219.7625, load: 180000.0}
  - {offset: 237.7625, load: 180000.0}
  - {offset: 239.7625, load: 180000.0}
  - {offset: 257.7625, load: 180000.0}
  - {offset: 259.7625, load: 180000.0}
  - {offset: 277.7625, load: 180000.0}
  - {offset: 279.7625, load: 180000.0}
  - {offset: 297.7625, load: 180000.0}
  - {offset: 299.7625, load: 180000.0}
  - {offset: 317.7625, load: 180000.0}
  - {offset: 319.7625, load: 180000.0}
  - {offset: 337.7625, load: 180000.0}
  - {offset: 339.7625, load: 180000.0}
  - {offset: 357.7625, load: 180000.0}
  - {offset: 359.7625, load: 180000.0}
  - {offset: 375.0000, load: 180000.0}
  - {offset: 377.0000, load: 180000.0}
  - {offset: 380.5250, load: 180000.0}
  - {offset: 383.5250, load: 180000.0}
  - {offset: 394.5250, load: 180000.0}
  - {offset: 397.5250, load: 180000.0}
