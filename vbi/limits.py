"""Work limits: what one scenario will cost, estimated before it runs, and refused above limits.

The estimate comes from the engine's own step choice (:func:`vbi.engine.assemble.choose_steps`):
RK4 steps (crossing + free vibration) x state size (2 n_modes + 2 n_tmd + 3) sets the
time, and the memory is the larger of the free-phase propagator (a few dense complex
matrices of the deck-and-TMD state, ``(2 n + 2 m)^2``) and, with histories, the series
kept for every step. ``vbi.simulate`` and the sweep driver both call :func:`check`, so
``vehicle.speed=1e-6``, ``solver.dt=1e-9`` or ``bridge.n_modes=10000`` are refused in one
line with the numbers instead of hanging, overflowing or exhausting memory.

The limits are config keys (``solver.max_steps``, ``solver.max_memory``); they bound the
work, not the physics, so they are not part of a sweep's fingerprint.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from vbi.config import DEFAULTS
from vbi.engine.assemble import Steps, choose_steps
from vbi.engine.batch import is_force_train
from vbi.engine.scenario import Scenario
from vbi.errors import ConfigError, check_number

#: Default ``solver.max_steps`` (in vbi.config.DEFAULTS): RK4 steps of one scenario, a few
#: seconds of one core for a 2-mode quarter car; the default sweep's slowest takes ~6,000.
MAX_STEPS = DEFAULTS["solver"]["max_steps"]
#: Default ``solver.max_memory`` [bytes] one scenario may need.
MAX_MEMORY = DEFAULTS["solver"]["max_memory"]
#: Seconds per step per state variable of a batched run (400 scenarios, 8 modes, 3 TMDs:
#: 3.7e-8 on this project's shared 2-vCPU machine); only to print an order of magnitude.
SECONDS_PER_STEP_STATE = 4.0e-8
#: Bytes per squared free-phase state size: the real system matrix, its complex
#: eigenvectors, their inverse and the propagated output gains.
PROPAGATOR_BYTES = 64
#: Bytes per step of histories: time, six channels, plus one per TMD (float64).
HISTORY_BYTES = 8 * 7


@dataclass(frozen=True)
class Work:
    """Estimated cost of each scenario of a batch (arrays of one value per scenario).

    ``steps`` RK4 steps (float: inf where the count overflows), ``state`` state size,
    ``memory`` bytes, ``seconds`` of one core.
    """

    steps: np.ndarray
    state: np.ndarray
    memory: np.ndarray
    seconds: np.ndarray


def state_size(s: Scenario) -> int:
    """Length of the integrated state: deck modes, TMDs, vehicle dofs and actuators."""
    vm = s.vehicle.matrices
    return 2 * s.bridge.n_modes + 2 * len(s.tmds) + 2 * vm.n_dofs + len(vm.suspension_axle)


def from_steps(scenarios: Sequence[Scenario], st: Steps, histories: bool = False) -> Work:
    """The cost of scenarios sharing one structure, from their :class:`Steps`.

    A step count that overflowed the engine's integer (a crossing of 1e302 s, or an
    infinite one) shows as a count below one; it is reported as infinite.
    """
    first = scenarios[0]
    n, m = first.bridge.n_modes, len(first.tmds)
    steps = (st.n_on + st.n_free).astype(float)
    # an infinite or huge duration / step ratio wraps the engine's int64 count negative
    broken = (st.n_on < 1) | (st.n_free < 0)
    steps = np.where(broken, np.inf, steps)
    state = np.full(len(scenarios), float(state_size(first)))
    memory = np.full(len(scenarios), float(PROPAGATOR_BYTES * (2 * n + 2 * m) ** 2))
    if histories:
        rows = st.history_rows(first.vehicle.matrices.n_dofs)
        with np.errstate(over="ignore", invalid="ignore"):
            memory = np.maximum(memory, np.where(broken, np.inf, rows) * (HISTORY_BYTES + 8 * m))
    with np.errstate(over="ignore", invalid="ignore"):
        seconds = steps * state * SECONDS_PER_STEP_STATE
    return Work(steps, state, memory, seconds)


def steps(scenarios: Sequence[Scenario]) -> Steps:
    """The engine's steps of scenarios sharing one structure, an explicit ``solver.dt``
    checked against RK4's stability bound (ConfigError) only where the RK4 kernel runs:
    the exact moving-force solver (:func:`vbi.engine.batch.is_force_train`) is exact at any
    step, and there the RK4 estimate only bounds the work.

    Parameters
    ----------
    scenarios : scenarios sharing one structure (Scenario.structure())
    """
    return choose_steps(scenarios, stability=not is_force_train(scenarios[0]))


def estimate(scenarios: Sequence[Scenario], histories: bool = False) -> Work:
    """The cost of scenarios sharing one structure (Scenario.structure())."""
    with np.errstate(all="ignore"):  # extreme but finite inputs overflow the bounds
        st = steps(scenarios)
    return from_steps(scenarios, st, histories)


def limits_of(solver: Mapping[str, object]) -> tuple[float, float]:
    """Validated (max_steps, max_memory) of a resolved ``solver`` section."""
    steps = check_number("solver.max_steps", solver.get("max_steps", MAX_STEPS), minimum=1.0,
                         strict=False)
    memory = check_number("solver.max_memory", solver.get("max_memory", MAX_MEMORY),
                          unit=" [bytes]")
    return float(steps), float(memory)


def first_over(work: Work, max_steps: float, max_memory: float) -> int | None:
    """Index of the first scenario above a limit, None if all are within."""
    over = ~(work.steps <= max_steps) | ~(work.memory <= max_memory)
    return int(np.argmax(over)) if over.any() else None


def refusal(work: Work, i: int, max_steps: float, max_memory: float, where: str = ""
            ) -> ConfigError:
    """The one-line error for scenario ``i`` of ``work`` (``where`` names its grid point)."""
    steps, memory, seconds = work.steps[i], work.memory[i], work.seconds[i]
    cost = (f"{_count(steps)} RK4 steps of a {int(work.state[i])}-variable state "
            f"({_duration(seconds)} of one core) and {_bytes(memory)}")
    at = f" (at {where})" if where else ""
    if not steps <= max_steps:
        return ConfigError("solver.max_steps", _plain(max_steps),
                           f"a scenario needs {cost}{at}; raise solver.max_steps to allow it, "
                           "or check vehicle.speed, solver.dt and bridge.n_modes")
    return ConfigError("solver.max_memory", _plain(max_memory),
                       f"a scenario needs {cost}{at}; raise solver.max_memory [bytes] to "
                       "allow it, or reduce bridge.n_modes")


def check(scenarios: Sequence[Scenario], solver: Mapping[str, object], histories: bool = False
          ) -> Work:
    """Estimate and refuse (ConfigError) scenarios above the ``solver`` section's limits."""
    max_steps, max_memory = limits_of(solver)
    work = estimate(scenarios, histories)
    i = first_over(work, max_steps, max_memory)
    if i is not None:
        raise refusal(work, i, max_steps, max_memory)
    return work


def _plain(x: float) -> float | int:
    return int(x) if float(x).is_integer() and abs(x) < 2**63 else x


def _count(x: float) -> str:
    return "infinitely many" if not math.isfinite(x) else f"{x:.3g}"


def _bytes(x: float) -> str:
    if not math.isfinite(x):
        return "unbounded memory"
    for unit, size in (("GiB", 2**30), ("MiB", 2**20), ("KiB", 2**10)):
        if x >= size:
            return f"{x / size:.3g} {unit}"
    return f"{x:.0f} bytes"


def _duration(s: float) -> str:
    if not math.isfinite(s):
        return "no end"
    for unit, size in (("years", 365.25 * 86400), ("days", 86400), ("h", 3600), ("min", 60)):
        if s >= size:
            return f"about {s / size:.3g} {unit}"
    return f"about {s:.2g} s"
