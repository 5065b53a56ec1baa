"""Actuator force laws: passive, skyhook, PD and the paper's fuzzy controller.

:data:`LAWS` is the one registry: a law's config name (``controller.kind``, and its
option under ``vbi/conf/controller``) -> its class (:class:`vbi.control.base.Controller`).
Its position in the registry is its code in the kernel's command switch.
"""

from __future__ import annotations

from typing import Any

from vbi.control.base import SIGNALS, Controller
from vbi.control.fuzzy_law import Fuzzy
from vbi.control.laws import PD, Passive, Skyhook
from vbi.errors import ConfigError

__all__ = ["LAWS", "PD", "SIGNALS", "Controller", "Fuzzy", "Passive", "Skyhook", "code",
           "controller_defaults"]

#: kind -> law; the order gives each law its kernel code (``code``)
LAWS: dict[str, type[Controller]] = {law.kind: law for law in (Passive, Skyhook, PD, Fuzzy)}


def controller_defaults(kind: object) -> dict[str, Any]:
    """The documented parameters of one law (without ``kind``), a fresh copy.

    Parameters
    ----------
    kind : the law's name (``controller.kind``)
    """
    if kind not in LAWS:
        raise ConfigError("controller.kind", kind, f"must be one of {list(LAWS)}")
    return LAWS[kind].defaults()


def code(kind: str) -> int:
    """The law's number in the kernel's command switch (its place in :data:`LAWS`).

    Parameters
    ----------
    kind : the law's name
    """
    return list(LAWS).index(kind)
