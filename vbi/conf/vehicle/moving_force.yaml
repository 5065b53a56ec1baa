# The quarter car's weight m g as one moving force (no body): the quarter car's values
# (mass, speed; stiffness and damping kept but unused), written once in quarter_car.yaml.
defaults:
  - quarter_car
  - _self_

model: moving_force
