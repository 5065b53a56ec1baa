# No actuator.
kind: passive
name: passive
