# The paper's three 10 t TMDs at L/4, L/2 and 3L/4 (Table 1), each Den Hartog tuned and
# damped to the mode it was meant for (mode 2 at the quarter points, mode 1 at mid-span):
# f_t = f_j / (1 + mu), zeta = sqrt(3 mu / (8 (1 + mu)^3)), mu = m phi_j(x)^2 / N_j
# (0.01 for each on the paper's bridge). Each device is tuned on its own, as if alone on
# its mode. The stiffness and damping follow the bridge: see docs/tmd.md.
name: paper_tuned
devices:
  - {span_fraction: 0.25, mass: 1.0e4, tune: {mode: 2, rule: den_hartog}}
  - {span_fraction: 0.50, mass: 1.0e4, tune: {mode: 1, rule: den_hartog}}
  - {span_fraction: 0.75, mass: 1.0e4, tune: {mode: 2, rule: den_hartog}}
