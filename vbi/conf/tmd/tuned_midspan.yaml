# One TMD at L/2 with 1 % of mode 1's modal mass, Den Hartog tuned and damped. It stays
# tuned when moved: sweep.axes.tmd.devices.0.span_fraction='linspace(0.1,0.9,9)' keeps
# mass_ratio to the effective modal mass N_1 / phi_1(x)^2 (see docs/tmd.md).
name: tuned_midspan
devices:
  - {span_fraction: 0.5, mass_ratio: 0.01, tune: {mode: 1, rule: den_hartog}}
