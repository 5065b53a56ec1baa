# r(x) = amplitude sin(2 pi x / wavelength), for verification. See docs/roughness.md.
kind: harmonic
amplitude: 0.005             # [m]
wavelength: 10.0             # [m]
approach: 100.0              # road ridden before the span [m]
