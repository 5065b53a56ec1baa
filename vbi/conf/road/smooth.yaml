# No road profile: r(x) = 0 (the first wave's results). See docs/roughness.md.
kind: smooth
