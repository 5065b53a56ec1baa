# A random road of an ISO 8608 class: G_d(n) = G_d(n0) (n/n0)^-2, n0 = 0.1 cycle/m,
# G_d(n0) = the class's geometric mean (vbi.road.ISO8608_GEOMETRIC_MEAN). Monte Carlo:
#   vbi-sweep road=iso8608 road.class=C sweep.axes.road.seed='range(0,100)'
# See docs/roughness.md.
kind: iso8608
class: A                     # A..H
seed: 0                      # non-negative integer: one seed is one road
band: [0.011, 2.83]          # spatial frequencies [cycle/m] (ISO 8608 range)
approach: 100.0              # road ridden before the span [m]
points_per_wavelength: 8.0   # table points per shortest wavelength 1/band[1], 4..32: the
                             # road's resolution (one engine step a point; docs/roughness.md)
