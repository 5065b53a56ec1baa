"""The dataset contract: variable names, units and long names, and one scenario's Dataset."""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import numpy as np
import yaml

if TYPE_CHECKING:  # xarray and the engine load lazily: analysis reads only the names below
    import xarray as xr

    from vbi.engine import BatchResult, Scenario

#: a scenario's ``status`` in a sweep store (int8, one byte per scenario), by name
STATUS: dict[str, int] = {"pending": 0, "done": 1, "failed": 2}
STATUS_PENDING, STATUS_DONE, STATUS_FAILED = STATUS["pending"], STATUS["done"], STATUS["failed"]
STATUS_ATTRS: dict[str, Any] = {"units": "1", "long_name": "scenario status",
                                "flag_values": list(STATUS.values()),
                                "flag_meanings": " ".join(STATUS)}

# name: (units, long_name)
PEAKS: dict[str, tuple[str, str]] = {
    "midspan_disp_max": ("m", "max abs mid-span deflection over the run"),
    "midspan_acc_max": ("m/s^2", "max abs mid-span acceleration over the run"),
    "body_disp_max": ("m", "max abs vehicle body displacement over the run"),
    "body_acc_max": ("m/s^2", "max abs vehicle body acceleration over the run"),
    "body_acc_rms": ("m/s^2", "rms vehicle body acceleration during the crossing"),
    "suspension_stroke_max": ("m", "max abs suspension stroke y - w_c while on the span"),
    "actuator_force_max": ("N", "max abs actuator force over the run"),
    "daf": ("1", "dynamic amplification midspan_disp_max / (W L^3 / 48 EI), W the vehicle's "
                 "total static load"),
}
#: peaks at the deck output points (``output.points``) and their maximum over the points
POINT_PEAKS: dict[str, tuple[str, str]] = {
    "deck_disp_max": ("m", "max abs deck deflection at each output point over the run"),
    "deck_acc_max": ("m/s^2", "max abs deck acceleration at each output point over the run"),
}
ENVELOPES: dict[str, tuple[str, str]] = {
    "deck_disp_max_envelope": ("m", "max of deck_disp_max over the output points"),
    "deck_acc_max_envelope": ("m/s^2", "max of deck_acc_max over the output points"),
}
#: per-body peaks (dim ``body``) of vehicles with several bodies or a pitching body
BODY_PEAKS: dict[str, tuple[str, str]] = {
    "body_bounce_max": ("m", "max abs bounce of each vehicle body over the run"),
    "body_bounce_acc_max": ("m/s^2", "max abs bounce acceleration of each body"),
    "body_pitch_max": ("rad", "max abs pitch of each body (NaN: the body does not pitch)"),
    "body_pitch_acc_max": ("rad/s^2", "max abs pitch acceleration of each body"),
}
#: with the per-body peaks (dim ``body``)
BODY_RMS: dict[str, tuple[str, str]] = {
    "body_bounce_acc_rms": ("m/s^2", "rms bounce acceleration of each body during the crossing"),
}
TMD_PEAKS: dict[str, tuple[str, str]] = {
    "tmd_stroke_max": ("m", "max abs TMD displacement relative to the deck over the run"),
}
#: each device's constants as simulated (a tuned device's resolved against the bridge)
TMD_CONSTANTS: dict[str, tuple[str, str]] = {
    "tmd_mass": ("kg", "TMD mass as simulated"),
    "tmd_stiffness": ("N/m", "TMD stiffness as simulated (resolved from its tuning rule)"),
    "tmd_damping": ("N s/m", "TMD damping as simulated (resolved from its tuning rule)"),
}
HISTORIES: dict[str, tuple[str, str]] = {
    "midspan_disp": ("m", "mid-span deflection"),
    "midspan_acc": ("m/s^2", "mid-span acceleration"),
    "body_disp": ("m", "vehicle body displacement"),
    "body_acc": ("m/s^2", "vehicle body acceleration"),
    "contact_disp": ("m", "deck displacement under the wheel (0 off the span)"),
    "actuator_force": ("N", "actuator force on the body"),
    "tmd_disp": ("m", "TMD mass displacement"),
}
#: every body, axle and suspension (dims (time, body|axle|suspension)) of a vehicle with
#: more than one of any; HISTORIES keep the first of each under the quarter car's names
VEHICLE_HISTORIES: dict[str, tuple[str, str, str]] = {
    "body_bounce": ("body", "m", "bounce of each vehicle body"),
    "body_bounce_acc": ("body", "m/s^2", "bounce acceleration of each vehicle body"),
    "axle_contact_disp": ("axle", "m", "deck displacement under each axle (0 off the span)"),
    "suspension_actuator_force": ("suspension", "N", "actuator force of each suspension"),
}
MODAL: dict[str, tuple[str, str]] = {
    "frequency": ("Hz", "bridge natural frequency f_j"),
    "critical_speed_paper": ("m/s", "critical speed 2 f_j L (paper Eq. 5)"),
    "critical_speed_resonance": ("m/s", "resonance speed of mode j under one load, 2 f_j L / j"),
}
COORDS: dict[str, tuple[str, str]] = {
    "time": ("s", "time since the vehicle entered the span"),
    "mode": ("1", "bending mode number j"),
    "tmd_index": ("1", "TMD number in the layout"),
    "point": ("1", "deck output point x / L"),
    "body": ("1", "vehicle body number"),
    "axle": ("1", "axle number, front first"),
    "suspension": ("1", "suspension (actuator) number"),
}
ALL_VARIABLES = {**PEAKS, **POINT_PEAKS, **ENVELOPES, **BODY_PEAKS, **BODY_RMS, **TMD_PEAKS,
                 **TMD_CONSTANTS, **HISTORIES,
                 **{k: v[1:] for k, v in VEHICLE_HISTORIES.items()}, **MODAL, **COORDS}


#: the vehicle's peaks, whose window ``output.vehicle_window`` sets
VEHICLE_WINDOWED = ("body_disp_max", "body_acc_max", "actuator_force_max", *BODY_PEAKS)


def attrs(name: str, vehicle_window: str = "run") -> dict[str, str]:
    """``units`` and ``long_name`` of a contract variable.

    Parameters
    ----------
    name : a variable of the contract
    vehicle_window : ``output.vehicle_window``; ``"crossing"`` names the window of the
        vehicle's peaks (:data:`VEHICLE_WINDOWED`) in their long_name
    """
    units, long_name = ALL_VARIABLES[name]
    if vehicle_window == "crossing" and name in VEHICLE_WINDOWED:
        if long_name.endswith(" over the run"):
            long_name = long_name.removesuffix(" over the run") + " up to the last exit"
        else:
            long_name += "; up to the last exit"
    return {"units": units, "long_name": long_name}


def tmd_constants(scenarios: Sequence[Scenario], width: int) -> dict[str, np.ndarray]:
    """``tmd_mass``, ``tmd_stiffness``, ``tmd_damping`` of each scenario, shape
    (len(scenarios), width), NaN past a scenario's last device.

    Parameters
    ----------
    scenarios : the scenarios
    width : number of TMD slots (the most devices of any scenario)
    """
    out = {name: np.full((len(scenarios), width), np.nan) for name in TMD_CONSTANTS}
    for b, s in enumerate(scenarios):
        for k, t in enumerate(s.tmds):
            out["tmd_mass"][b, k] = t.mass
            out["tmd_stiffness"][b, k] = t.stiffness
            out["tmd_damping"][b, k] = t.damping
    return out


def modal_dataset(scenario: Scenario) -> xr.Dataset:
    """frequency(mode) and both critical-speed definitions.

    Parameters
    ----------
    scenario : the scenario (its bridge)
    """
    import xarray as xr

    br = scenario.bridge
    mode = br.mode_numbers
    return xr.Dataset(
        {
            "frequency": ("mode", br.frequencies, attrs("frequency")),
            "critical_speed_paper": ("mode", br.critical_speeds_paper, attrs("critical_speed_paper")),
            "critical_speed_resonance": (
                "mode", br.critical_speeds_resonance, attrs("critical_speed_resonance")
            ),
        },
        coords={"mode": ("mode", mode, attrs("mode"))},
    )


def per_body(scenario: Scenario) -> bool:
    """Whether a scenario's dataset carries the per-body peaks (several bodies or pitch).

    Parameters
    ----------
    scenario : the scenario (its vehicle)
    """
    vm = scenario.vehicle.matrices
    return len(vm.body_dofs) > 1 or bool((vm.body_dofs[:, 1] >= 0).any())


def per_part_histories(scenario: Scenario) -> bool:
    """Whether a scenario's histories carry VEHICLE_HISTORIES (more than one body, axle or
    suspension).

    Parameters
    ----------
    scenario : the scenario (its vehicle)
    """
    vm = scenario.vehicle.matrices
    return max(len(vm.body_dofs), scenario.vehicle.n_axles, len(vm.suspension_axle)) > 1


def scenario_dataset(scenario: Scenario, result: BatchResult, index: int,
                     resolved: dict[str, Any] | None = None) -> xr.Dataset:
    """One scenario of a batch result as a Dataset following the contract.

    Parameters
    ----------
    scenario : the scenario
    result : the batch's result
    index : the scenario's place in the batch
    resolved : its resolved config, stored in the attrs (None: not stored)
    """
    import xarray as xr

    ds = modal_dataset(scenario)
    window = (resolved or {}).get("output", {}).get("vehicle_window", "run")
    for name in PEAKS:
        ds[name] = xr.DataArray(result.peaks[name][index], attrs=attrs(name, window))
    m = len(scenario.tmds)
    ds = ds.assign_coords(tmd_index=("tmd_index", np.arange(m), attrs("tmd_index")))
    ds["tmd_stroke_max"] = ("tmd_index", result.tmd_stroke_max[index], attrs("tmd_stroke_max"))
    for name, values in tmd_constants([scenario], m).items():
        ds[name] = ("tmd_index", values[0], attrs(name))
    ds = ds.assign_coords(point=("point", result.points, attrs("point")))
    ds["deck_disp_max"] = ("point", result.deck_disp_max[index], attrs("deck_disp_max"))
    ds["deck_acc_max"] = ("point", result.deck_acc_max[index], attrs("deck_acc_max"))
    for name in ENVELOPES:
        ds[name] = xr.DataArray(result.peaks[name][index], attrs=attrs(name))
    if per_body(scenario):
        nbody = len(scenario.vehicle.bodies)
        ds = ds.assign_coords(body=("body", np.arange(nbody), attrs("body")))
        for k, name in enumerate(BODY_PEAKS):
            ds[name] = ("body", result.body_peaks[index, :, k], attrs(name, window))
        if result.body_bounce_acc_rms is not None:
            ds["body_bounce_acc_rms"] = ("body", result.body_bounce_acc_rms[index],
                                         attrs("body_bounce_acc_rms"))
    ds["tmd_span_fraction"] = ("tmd_index", np.array([t.span_fraction for t in scenario.tmds]),
                               {"units": "1", "long_name": "TMD position x / L"})
    ds["speed_parameter"] = xr.DataArray(
        scenario.vehicle.speed / (2.0 * scenario.bridge.frequencies[0] * scenario.bridge.length),
        attrs={"units": "1", "long_name": "speed parameter alpha = v / (2 f_1 L)"},
    )
    ds["status"] = xr.DataArray(
        np.int8(STATUS_DONE if result.ok[index] else STATUS_FAILED), attrs=dict(STATUS_ATTRS))
    if result.time is not None:
        t = result.time[index]
        ds = ds.assign_coords(time=("time", t, attrs("time")))
        for name, series in result.histories.items():
            ds[name] = ("time", series[index], attrs(name))
        ds["tmd_disp"] = (("tmd_index", "time"), result.tmd_disp[index], attrs("tmd_disp"))
        if result.vehicle_histories is not None and per_part_histories(scenario):
            for name, series in result.vehicle_histories.items():
                dim = VEHICLE_HISTORIES[name][0]
                values = series[index]
                if dim not in ds.coords:
                    ds = ds.assign_coords({dim: (dim, np.arange(values.shape[1]), attrs(dim))})
                ds[name] = (("time", dim), values, attrs(name))
    if resolved is not None:
        ds.attrs["config"] = yaml.safe_dump(resolved, sort_keys=False)
    from vbi import __version__

    ds.attrs["vbi_version"] = __version__
    return ds
