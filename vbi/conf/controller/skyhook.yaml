# Skyhook damper U = -c_sky dy/dt, saturated at force_limit, optional first-order lag.
kind: skyhook
name: skyhook
sky_damping: 5000.0     # [N s/m]
force_limit: 2000.0     # [N]
time_constant: 0.0      # [s]
