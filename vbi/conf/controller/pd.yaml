# PD law U = kp e + kd de/dt on the suspension deflection (or the body displacement).
kind: pd
name: pd
kp: 20000.0             # [N/m]
kd: 2000.0              # [N s/m]
signal: suspension      # suspension | body
force_limit: 2000.0     # [N]
time_constant: 0.0      # [s]
