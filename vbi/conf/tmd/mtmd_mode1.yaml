# Five TMDs at mid-span on mode 1, 0.4 % of its modal mass each (2 % in all), their
# frequencies spread evenly over a band around one centre (the uniform multiple-TMD
# layout of Yamaguchi & Harnpornchai, Earthquake Eng. Struct. Dyn. 22 (1993) 51-62):
#   f_k / f_1 = c (1 + b (k / 4 - 1/2)), k = 0..4, one damping ratio zeta for all.
# c = 0.9864, b = 0.1558, zeta = 0.0346 minimise the worst steady-state amplification
# of the undamped mode under a harmonic force (8.40, against 10.05 = sqrt(1 + 2/0.02) for
# one Den Hartog TMD of the same total mass); found with vbi.design.SpreadDevices on the
# HarmonicEnvelope, see docs/tmd.md. Each device keeps its mass ratio when moved.
name: mtmd_mode1
devices:
  - {span_fraction: 0.5, mass_ratio: 0.004, tune: {mode: 1, frequency_ratio: 0.9096, damping_ratio: 0.0346}}
  - {span_fraction: 0.5, mass_ratio: 0.004, tune: {mode: 1, frequency_ratio: 0.9480, damping_ratio: 0.0346}}
  - {span_fraction: 0.5, mass_ratio: 0.004, tune: {mode: 1, frequency_ratio: 0.9864, damping_ratio: 0.0346}}
  - {span_fraction: 0.5, mass_ratio: 0.004, tune: {mode: 1, frequency_ratio: 1.0248, damping_ratio: 0.0346}}
  - {span_fraction: 0.5, mass_ratio: 0.004, tune: {mode: 1, frequency_ratio: 1.0632, damping_ratio: 0.0346}}
