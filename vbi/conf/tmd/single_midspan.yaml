# One undamped TMD at L/2 tuned to mode 1 (the paper's middle device). Its placement
# can be swept: sweep.axes.tmd.devices.0.span_fraction='linspace(0.1,0.9,9)'.
name: single_midspan
devices:
  - {span_fraction: 0.5, mass: 1.0e4, stiffness: 17525.08, damping: 0.0}
