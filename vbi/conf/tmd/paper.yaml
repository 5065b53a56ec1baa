# The paper's Table 1: undamped TMDs at L/4 and 3L/4 (tuned to mode 2) and L/2 (mode 1).
name: paper
devices:
  - {span_fraction: 0.25, mass: 1.0e4, stiffness: 280401.59, damping: 0.0}
  - {span_fraction: 0.50, mass: 1.0e4, stiffness: 17525.08, damping: 0.0}
  - {span_fraction: 0.75, mass: 1.0e4, stiffness: 280401.59, damping: 0.0}
