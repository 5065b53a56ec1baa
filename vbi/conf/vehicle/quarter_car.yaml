# The paper's quarter car: a 1-DOF body on a spring and damper (first-wave flat keys).
model: quarter_car
mass: 2172.0               # [kg]
stiffness: 85439.6         # [N/m]
damping: 2219.6            # [N s/m]
speed: 90.0                # [m/s]
