# One undamped TMD at L/4 tuned to mode 2 (the paper's first device).
name: single_quarter
devices:
  - {span_fraction: 0.25, mass: 1.0e4, stiffness: 280401.59, damping: 0.0}
