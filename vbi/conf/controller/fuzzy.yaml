# The paper's Mamdani controller (Table 2), tabulated; see docs/fuzzy.md for the gains.
# U = force_scale * S(clip(e / error_scale), clip(de / rate_scale)), |U| <= force_limit
kind: fuzzy
name: fuzzy
signal: suspension      # suspension (the paper: e = -(y - w_c)) | body (e = -y)
error_scale: 0.01       # [m] |e| at the edge of the error universe
rate_scale: 0.05        # [m/s] |de/dt| at the edge of the rate universe
force_scale: 1000.0     # [N] force at the edge of the output universe
force_limit: 1000.0     # [N]
time_constant: 0.0      # [s] first-order actuator lag, 0 = none
membership: {}          # MF triples on [-1, 1]; empty = the documented defaults
