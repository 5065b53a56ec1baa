"""Actuator force laws: passive, skyhook, PD and the paper's fuzzy controller."""

from vbi.control.laws import PD, SIGNALS, Passive, Skyhook

__all__ = ["PD", "SIGNALS", "Passive", "Skyhook"]
