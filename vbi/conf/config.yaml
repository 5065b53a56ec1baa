# vbi-sweep's primary config. Everything here can be overridden on the command line:
#   vbi-sweep sweep=smoke bridge.damping=2000 store.path=results/smoke.zarr
# The physics sections (bridge, vehicle, tmd, controller, solver, output, road) are the
# single-scenario contract of DESIGN.md; with the options the defaults list picks they are
# the paper's case, and the one source of it: vbi.config.DEFAULTS, vbi.model and
# vbi.vehicle read these files (vbi.defaults; docs/architecture.md). See docs/sweep.md.
defaults:
  - _self_
  - vehicle: quarter_car     # quarter_car | moving_force | half_car | hslm_a1..a10 | ...
  - tmd: none
  - controller: passive
  - road: smooth
  - sweep: default
  - cluster: local

bridge:
  length: 100.0              # L [m]
  youngs_modulus: 207.0e9    # E [Pa]
  second_moment: 0.174       # I [m^4]
  mass_per_length: 20000.0   # mu [kg/m]
  damping: 1750.0            # c_eq, viscous damping per metre of span [N s/m^2] (zeta_j ~ 1/j^2)
  n_modes: 2                 # sine modes kept
  damping_ratio: null        # uniform modal zeta instead of c_eq; giving both is an error:
                             #   bridge.damping=null bridge.damping_ratio=0.01

# vehicle: from the vehicle group (conf/vehicle/*.yaml); vehicle.speed=60, vehicle.mass=3000
# (quarter car) override it, vehicle=half_car picks another one. See docs/engine.md.

solver:
  dt: null                   # null = chosen from the fastest rate and steps_per_period
  free_vibration: null       # [s] after the exit; null = one fundamental period
  convective: true
  steps_per_period: 30.0
  max_steps: 10000000       # refuse a scenario needing more RK4 steps (vbi.limits)
  max_memory: 2147483648    # [bytes] refuse a scenario needing more memory

output:
  histories: false           # true: time histories on a common `time` axis
  history_dt: null           # [s] step of that axis; null = the smallest step of the grid
  points: [0.5]              # span fractions x / L of deck_disp_max / deck_acc_max (point dim)
  acceleration_band: null    # modes summed in deck_acc_max: null = every mode; en1990 =
                             #   f_j <= max(30 Hz, 1.5 f_1, f_3) (EN 1990 A2.4.4.2.1(4)P); or [Hz]
  vehicle_window: run        # the vehicle's peaks (body_*_max, actuator_force_max) over the
                             #   run (crossing + free phase) | crossing (to the last exit)

sweep:
  chunk_size: 2000           # scenarios per chunk = per Dask task (structural dims get 1)
  retries: 2                 # resubmissions of a task that raised
  progress: true             # tqdm bar on stderr
  max_scenarios: 1000000     # refuse a bigger grid (raise it on a cluster; docs/sweep.md)
  # axes: from the sweep group (sweep=default | paper | smoke)

store:
  path: results/sweep.zarr   # relative to the current directory
  mode: resume               # resume | overwrite
  lock_stale_after: 600.0    # [s] heartbeat age after which another host's lock is stale
