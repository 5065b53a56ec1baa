"""Envelopes a TMD design is judged on: a layout of devices in, an array of peaks out.

- :class:`EngineEnvelope`: the peak of a variable (``midspan_acc_max``, ...) for every
  case (a vehicle, or any partial config) crossing at every speed of a range; one
  evaluation is one batched engine call per scenario structure
  (:func:`vbi.engine.run_batch` over all cases and speeds).
- :class:`HarmonicEnvelope`: the steady-state amplification of one mode under a
  harmonic modal force, over a grid of forcing frequencies, from the engine's system
  matrices (:func:`vbi.engine.reference.system_matrices`): Den Hartog's problem, the
  verification case of the optimiser.
"""

from __future__ import annotations

import copy
from collections.abc import Mapping, Sequence
from dataclasses import replace
from typing import TYPE_CHECKING, Any

import numpy as np

from vbi.config import resolve, scenario_from_resolved, to_plain
from vbi.engine import Scenario, run_batch
from vbi.engine.batch import check_kernel_band, is_force_train
from vbi.engine.moving_force import band_label
from vbi.engine.reference import system_matrices
from vbi.errors import ConfigError
from vbi.model import Bridge
from vbi.results import PEAKS, attrs
from vbi.tuning import build_devices, resolve_device

if TYPE_CHECKING:  # xarray loads with the first Dataset built
    import xarray as xr

Devices = Sequence[Mapping[str, Any]]


def _merge(base: Mapping[str, Any], case: Mapping[str, Any]) -> dict[str, Any]:
    """``base`` with each section a case gives replaced whole (as a sweep's group axis
    replaces a section: a vehicle option never inherits the base vehicle's keys)."""
    out = copy.deepcopy(dict(base))
    out.update(copy.deepcopy(dict(case)))
    return out


def cases_from_axes(config: Mapping[str, Any] | None, axes: Mapping[str, Any],
                    load_option: Any = None) -> list[dict[str, Any]]:
    """One case per point of a sweep grid, for :class:`EngineEnvelope`.

    Parameters
    ----------
    config : the base scenario config
    axes : a ``sweep.axes`` mapping without the speed (``{"vehicle": {"mass": [1e4, 2e4]},
        "bridge": {"n_modes": [1, 2]}}``); group axes (``vehicle: [hslm_a1, hslm_a2]``)
        need ``load_option``, ``(group, option) -> section`` as for the sweep
    load_option : see above; None refuses group axes

    Returns
    -------
    the points' full configs in C order of the axes (leaf axes patch a value, group
    axes replace a section, exactly as in the sweep)
    """
    import itertools

    from vbi.sweep.grid import Grid, collect_axes, split_base

    def no_groups(group: str, option: str) -> Mapping[str, Any]:
        raise ConfigError(f"sweep.axes.{group}", option, "group axes need a load_option")

    base, _ = split_base(to_plain(config) if config is not None else {})
    resolved = resolve(base)
    found = collect_axes(axes, resolved, load_option or no_groups)
    if any(a.path == ("vehicle", "speed") for a in found):
        raise ConfigError("sweep.axes.vehicle.speed", axes, "the speeds are the envelope's own")
    grid = Grid(resolved, tuple(found))
    return [grid.point_config(index)
            for index in itertools.product(*(range(a.size) for a in found))]


def resolve_layout(devices: Devices) -> list[dict[str, Any]]:
    """Device mappings checked and filled (:func:`vbi.tuning.resolve_device`)."""
    return [resolve_device(i, dev) for i, dev in enumerate(devices)]


def _one_output(resolved: Sequence[Mapping[str, Any]], key: str, what: str) -> Any:
    """The ``output.<key>`` setting every resolved case shares (the first one's), or a
    ConfigError naming a case that sets another (``what`` names it in the message)."""
    first = resolved[0]["output"][key]
    for r in resolved:
        if r["output"][key] != first:
            raise ConfigError(f"output.{key}", r["output"][key],
                              f"a case sets another {what} than the base config's "
                              f"{first!r}: give it in the base config")
    return first


class EngineEnvelope:
    """Peak ``target`` over cases x speeds for a TMD layout, by the batched engine.

    Parameters
    ----------
    config : the base scenario config (nested mapping; its ``tmd`` is the starting layout)
    speeds : vehicle speeds [m/s]
    cases : partial configs, one per vehicle (or any variant: ``[{"vehicle": {...}},
        ...]``); each section a case gives replaces the base's whole (keys it leaves out
        take the defaults); :func:`cases_from_axes` makes them from a sweep grid; None =
        the base config alone
    target : a peak variable of :data:`vbi.results.PEAKS`

    The base config's ``output.acceleration_band`` (the modes the deck accelerations sum)
    and ``output.vehicle_window`` (the window of the vehicle's peaks, which a vehicle
    ``target`` reads) hold for every case; a case that sets another is refused.

    Calling the envelope with a list of device mappings (as in ``tmd.devices``) returns
    the peaks, shape (len(cases), len(speeds)); NaN where a run failed.
    """

    def __init__(self, config: Mapping[str, Any] | None, speeds: Sequence[float],
                 cases: Sequence[Mapping[str, Any]] | None = None,
                 target: str = "midspan_acc_max") -> None:
        if target not in PEAKS:
            raise ConfigError("target", target, f"must be a peak variable, one of {list(PEAKS)}")
        self.target = target
        self.speeds = np.asarray([float(v) for v in speeds])
        if self.speeds.size == 0:
            raise ConfigError("speeds", list(speeds), "give at least one speed")
        base = to_plain(config) if config is not None else {}
        self.cases = [dict(c) for c in (to_plain(cases) if cases else [{}])]
        self.resolved = []
        self.scenarios: list[Scenario] = []
        for case in self.cases:
            r = resolve(_merge(base, case))
            self.resolved.append(r)
            for v in self.speeds:
                point = copy.deepcopy(r)
                point["vehicle"]["speed"] = float(v)
                self.scenarios.append(scenario_from_resolved(point))
        self.acceleration_band = _one_output(self.resolved, "acceleration_band", "band")
        self.vehicle_window = _one_output(self.resolved, "vehicle_window", "window")
        # the RK4 kernel refuses a band leaving out a mode: now, not in the optimiser's loop
        check_kernel_band([s for s in self.scenarios if not is_force_train(s)],
                          self.acceleration_band)
        self.base_devices = self.resolved[0]["tmd"]["devices"]
        self.bridge = self.scenarios[0].bridge
        self.evaluations = 0

    @property
    def shape(self) -> tuple[int, int]:
        return len(self.cases), self.speeds.size

    def with_devices(self, devices: Devices) -> list[Scenario]:
        """The envelope's scenarios with ``devices`` as their TMD layout."""
        layout = resolve_layout(devices)
        built: dict[Bridge, tuple] = {}
        out = []
        for s in self.scenarios:
            tmds = built.get(s.bridge)
            if tmds is None:
                tmds = built[s.bridge] = build_devices(s.bridge, layout)
            out.append(replace(s, tmds=tmds))
        return out

    def run(self, scenarios: Sequence[Scenario]) -> np.ndarray:
        """Peaks of ``target`` of scenarios built by :meth:`with_devices`, (cases, speeds)."""
        groups: dict[tuple, list[int]] = {}
        for i, s in enumerate(scenarios):
            groups.setdefault(s.structure(), []).append(i)
        out = np.full(len(scenarios), np.nan)
        for members in groups.values():
            result = run_batch([scenarios[i] for i in members],
                               acceleration_band=self.acceleration_band,
                               vehicle_window=self.vehicle_window)
            out[members] = result.peaks[self.target]
        self.evaluations += 1
        return out.reshape(self.shape)

    def __call__(self, devices: Devices) -> np.ndarray:
        return self.run(self.with_devices(devices))

    def dataset(self, layouts: Mapping[str, Devices]) -> xr.Dataset:
        """``target`` on (tmd, case, speed) for named layouts, as a sweep store would hold
        it (for :func:`vbi.analysis.tmd.plot_tmd_envelope`)."""
        import xarray as xr

        data = np.stack([self(devices) for devices in layouts.values()])
        ds = xr.Dataset(
            {self.target: (("tmd", "case", "speed"), data, attrs(self.target))},
            coords={"tmd": ("tmd", np.array(list(layouts), dtype=object),
                            {"long_name": "TMD layout"}),
                    "case": ("case", np.arange(len(self.cases)), {"long_name": "case number"}),
                    "speed": ("speed", self.speeds, {"units": "m/s", "long_name": "vehicle speed"})})
        ds.attrs["acceleration_band"] = band_label(self.acceleration_band)
        ds.attrs["vehicle_window"] = self.vehicle_window
        return ds


class HarmonicEnvelope:
    """Steady-state amplification |eta_j| N_j omega_j^2 / F of mode j under a harmonic
    modal force F sin(w t), over forcing ratios w / omega_j, for a TMD layout.

    Parameters
    ----------
    config : scenario config (its bridge; set ``bridge.damping: 0`` for Den Hartog's
        undamped primary); the vehicle is left out of the matrices
    mode : the forced mode j
    ratios : forcing frequency ratios w / omega_j [-]

    Calling it with device mappings returns the amplification, shape (1, len(ratios)).
    """

    def __init__(self, config: Mapping[str, Any] | None, mode: int = 1,
                 ratios: Sequence[float] | None = None) -> None:
        resolved = resolve(config)
        self.base = scenario_from_resolved(resolved)
        if not 1 <= mode <= self.base.bridge.n_modes:
            raise ConfigError("mode", mode, f"must be 1..bridge.n_modes={self.base.bridge.n_modes}")
        self.mode = int(mode)
        self.ratios = np.linspace(0.7, 1.3, 2401) if ratios is None else np.asarray(ratios, float)
        self.bridge = self.base.bridge
        self.base_devices = resolved["tmd"]["devices"]
        self.evaluations = 0

    def __call__(self, devices: Devices) -> np.ndarray:
        s = replace(self.base, tmds=build_devices(self.bridge, resolve_layout(devices)))
        self.evaluations += 1
        return self.response(s)[None, :]

    def response(self, s: Scenario) -> np.ndarray:
        """The amplification of scenario ``s`` (its bridge and TMDs) over the ratios."""
        mass, stiff, damp = system_matrices(s, None)
        n = s.bridge.n_modes
        keep = [i for i in range(mass.size) if i != n]  # the vehicle body is not forced
        m = np.diag(mass[keep])
        k, c = stiff[np.ix_(keep, keep)], damp[np.ix_(keep, keep)]
        omega_j = float(s.bridge.angular_frequencies[self.mode - 1])
        w = self.ratios * omega_j
        system = k[None] - w[:, None, None] ** 2 * m[None] + 1j * w[:, None, None] * c[None]
        force = np.zeros((w.size, len(keep), 1), dtype=complex)
        force[:, self.mode - 1, 0] = 1.0
        eta = np.linalg.solve(system, force)[:, self.mode - 1, 0]
        return np.abs(eta) * s.bridge.modal_mass * omega_j**2
