# The quarter car's weight m g as one moving force (no body; stiffness and damping unused).
model: moving_force
mass: 2172.0               # [kg]
stiffness: 85439.6         # [N/m] (unused)
damping: 2219.6            # [N s/m] (unused)
speed: 90.0                # [m/s]
