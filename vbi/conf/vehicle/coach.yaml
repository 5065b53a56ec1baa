# A railway coach with two bogies (10 DOF: car body bounce and pitch, two bogies' bounce
# and pitch, four wheelsets' bounce). Parameters of the "Pioneer R" vehicle in 2D:
# P. Antolin, N. Zhang, J.M. Goicolea, H. Xia, M.A. Astiz, J. Oliva, Consideration of
# nonlinear wheel-rail contact forces for dynamic vehicle-bridge interaction in
# high-speed railways, J. Sound Vib. 332 (2013) 1231-1251 (as tabulated by TTB-2D,
# github.com/DanielCanteroNTNU/TTB-2D, TrainProp_Pioneer_R_vehicle.m): car body 44 t,
# pitch inertia 2.74e6 kg m^2, bogie centres 18 m apart; bogies 1.7 t, 1.7e3 kg m^2,
# wheelbase 2.5 m; wheelsets 1.9 t; primary suspensions 7e5 N/m and 3.8e4 N s/m per
# wheelset; secondary suspensions 3.5e5 N/m and 4e4 N s/m per bogie.
# The wheel-rail contact is not from the source: a stiff linear spring of 2e9 N/m
# (about a linearised Hertz contact; the wheelset's bounce on it is at 163 Hz, far
# above the bridge modes) with no damping stands for a rigid contact.
# Static axle loads follow from equilibrium: (44/4 + 1.7/2 + 1.9) t g = 134.9 kN.
model: coach
speed: 60.0                # [m/s]
axles:
  - offset: 0.0
    suspension: {stiffness: 700000.0, damping: 38000.0}
    wheel: {mass: 1900.0, stiffness: 2.0e9, damping: 0.0}
  - offset: 2.5
    suspension: {stiffness: 700000.0, damping: 38000.0}
    wheel: {mass: 1900.0, stiffness: 2.0e9, damping: 0.0}
  - offset: 18.0
    suspension: {stiffness: 700000.0, damping: 38000.0}
    wheel: {mass: 1900.0, stiffness: 2.0e9, damping: 0.0}
  - offset: 20.5
    suspension: {stiffness: 700000.0, damping: 38000.0}
    wheel: {mass: 1900.0, stiffness: 2.0e9, damping: 0.0}
bodies:
  - {mass: 44000.0, pitch_inertia: 2.74e6, bodies: [1, 2],
     suspension: {stiffness: 350000.0, damping: 40000.0}}
  - {mass: 1700.0, pitch_inertia: 1700.0, axles: [0, 1]}
  - {mass: 1700.0, pitch_inertia: 1700.0, axles: [2, 3]}
