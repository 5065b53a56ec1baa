# HSLM-A8: EN 1991-2:2003 Annex E, Table E.1 (N = 12 intermediate coaches,
# D = 25 m, d = 2.5 m, P = 190 kN) and Figure E.1 (power cars
# 3 m / 11 m / 3 m, 3.525 m to the end coach, shared bogies every D). Moving forces;
# 38 axles, 7.22 MN, 387.525 m first to last axle.
# Written by benchmarks/make_hslm.py; see docs/railway.md.
model: hslm_a8
speed: 90.0                       # default speed [m/s]; swept in practice
axles:                            # offsets [m] behind the first axle, loads [N]
  - {offset: 0.0000, load: 190000.0}
  - {offset: 3.0000, load: 190000.0}
  - {offset: 14.0000, load: 190000.0}
  - {offset: 17.0000, load: 190000.0}
  - {offset: 20.5250, load: 190000.0}
  - {offset: 23.0250, load: 190000.0}
  - {offset: 42.5125, load: 190000.0}
  - {offset: 45.0125, load: 190000.0}
  - {offset: 67.5125, load: 190000.0}
  - {offset: 70.0125, load: 190000.0}
  - {offset: 92.5125, load: 190000.0}
  - {offset: 95.0125, load: 190000.0}
  - {offset: 117.5125, load: 190000.0}
  - {offset: 120.0125, load: 190000.0}
  - {offset: 142.5125, load: 190000.0}
  - {offset: 145.0125, load: 190000.0}
  - {offset: 167.5125, load: 190000.0}
  - {offset: 170.0125, load: 190000.0}
  - {offset: 192.5125, load: 190000.0}
  - {offset: 195.0125, load: 190000.0}
  - {offset: 217.5125, load: 190000.0}
  - {offset: 220.0125, load: 190000.0}
  - {offset: 242.5125, load: 190000.0}
  - {offset: 245.0125, load: 190000.0}
  - {offset: 267.5125, load: 190000.0}
  - {offset: 270.0125, load: 190000.0}
  - {offset: 292.5125, load: 190000.0}
  - {offset: 295.0125, load: 190000.0}
  - {offset: 317.5125, load: 190000.0}
  - {offset: 320.0125, load: 190000.0}
  - {offset: 342.5125, load: 190000.0}
  - {offset: 345.0125, load: 190000.0}
  - {offset: 364.5000, load: 190000.0}
  - {offset: 367.0000, load: 190000.0}
  - {offset: 370.5250, load: 190000.0}
  - {offset: 373.5250, load: 190000.0}
  - {offset: 384.5250, load: 190000.0}
  - {offset: 387.5250, load: 190000.0}
