# A two-axle road vehicle with bounce and pitch and unsprung axle masses (4 DOF:
# body bounce, body pitch, two wheel hops). Parameters: VBI-2D's "Vehicle 2" example
# (D. Cantero, VBI-2D - road vehicle-bridge interaction simulation tool for Matlab,
# SoftwareX 2024; github.com/DanielCanteroNTNU/VBI-2D, A01_VBI_input_and_run.m):
# body 10 t, pitch inertia 2e4 kg m^2, axles 2 m either side of the centre of gravity,
# suspensions 1e6 N/m and 1e4 N s/m, axle masses 1 t, tyres 1e6 N/m and 1e4 N s/m.
# Static axle loads follow from equilibrium: 2 x (5 t + 1 t) g = 2 x 58.86 kN.
model: half_car
speed: 20.0                # [m/s]
axles:
  - offset: 0.0
    suspension: {stiffness: 1000000.0, damping: 10000.0}
    wheel: {mass: 1000.0, stiffness: 1000000.0, damping: 10000.0}
  - offset: 4.0
    suspension: {stiffness: 1000000.0, damping: 10000.0}
    wheel: {mass: 1000.0, stiffness: 1000000.0, damping: 10000.0}
bodies:
  - {mass: 10000.0, pitch_inertia: 20000.0, position: 2.0, axles: [0, 1]}
