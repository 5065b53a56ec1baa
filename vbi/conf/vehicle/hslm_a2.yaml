# HSLM-A2: EN 1991-2:2003 Annex E, Table E.1 (N = 17 intermediate coaches,
# D = 19 m, d = 3.5 m, P = 200 kN) and Figure E.1 (power cars
# 3 m / 11 m / 3 m, 3.525 m to the end coach, shared bogies every D). Moving forces;
# 48 axles, 9.6 MN, 398.525 m first to last axle.
# Written by benchmarks/make_hslm.py; see docs/railway.md.
model: hslm_a2
speed: 90.0                       # default speed [m/s]; swept in practice
axles:                            # offsets [m] behind the first axle, loads [N]
  - {offset: 0.0000, load: 200000.0}
  - {offset: 3.0000, load: 200000.0}
  - {offset: 14.0000, load: 200000.0}
  - {offset: 17.0000, load: 200000.0}
  - {offset: 20.5250, load: 200000.0}
  - {offset: 24.0250, load: 200000.0}
  - {offset: 36.0125, load: 200000.0}
  - {offset: 39.5125, load: 200000.0}
  - {offset: 55.0125, load: 200000.0}
  - {offset: 58.5125, load: 200000.0}
  - {offset: 74.0125, load: 200000.0}
  - {offset: 77.5125, load: 200000.0}
  - {offset: 93.0125, load: 200000.0}
  - {offset: 96.5125, load: 200000.0}
  - {offset: 112.0125, load: 200000.0}
  - {offset: 115.5125, load: 200000.0}
  - {offset: 131.0125, load: 200000.0}
  - {offset: 134.5125, load: 200000.0}
  - {offset: 150.0125, load: 200000.0}
  - {offset: 153.5125, load: 200000.0}
  - {offset: 169.0125, load: 200000.0}
  - {offset: 172.5125, load: 200000.0}
  - {offset: 188.0125, load: 200000.0}
  - {offset: 191.5125, load: 200000.0}
  - {offset: 207.0125, load: 200000.0}
  - {offset: 210.5125, load: 200000.0}
  - {offset: 226.0125, load: 200000.0}
  - {offset: 229.5125, load: 200000.0}
  - {offset: 245.0125, load: 200000.0}
  - {offset: 248.5125, load: 200000.0}
  - {offset: 264.0125, load: 200000.0}
  - {offset: 267.5125, load: 200000.0}
  - {offset: 283.0125, load: 200000.0}
  - {offset: 286.5125, load: 200000.0}
  - {offset: 302.0125, load: 200000.0}
  - {offset: 305.5125, load: 200000.0}
  - {offset: 321.0125, load: 200000.0}
  - {offset: 324.5125, load: 200000.0}
  - {offset: 340.0125, load: 200000.0}
  - {offset: 343.5125, load: 200000.0}
  - {offset: 359.0125, load: 200000.0}
  - {offset: 362.5125, load: 200000.0}
  - {offset: 374.5000, load: 200000.0}
  - {offset: 378.0000, load: 200000.0}
  - {offset: 381.5250, load: 200000.0}
  - {offset: 384.5250, load: 200000.0}
  - {offset: 395.5250, load: 200000.0}
  - {offset: 398.5250, load: 200000.0}
