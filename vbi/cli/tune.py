"""``vbi-tune``: optimise one TMD's tuning over a speed range and a set of vehicles.

Usage::

    vbi-tune [--speeds SPEC] [--vehicles A,B | --cases FILE] [--device N] [--position]
             [--target NAME] [--limit X] [--max-evaluations N] [--out DIR] [--name NAME]
             [OVERRIDE ...]

    vbi-tune tmd=tuned_midspan --speeds 'linspace(20,120,41)'
    vbi-tune tmd=tuned_midspan vehicle.model=moving_force bridge.length=20 --position

The scenario config is composed from ``conf/`` as ``vbi-sweep`` does (Hydra overrides:
``tmd=...``, ``bridge.length=...``); its ``tmd`` layout must hold a tuned device
(``mass`` or ``mass_ratio`` and ``tune``). Writes ``<out>/<name>.yaml`` (a ready
``conf/tmd/`` option), ``<name>_convergence.png`` and ``<name>_envelope.png``. Bad input
prints one line ``vbi-tune: error: <key>=<value>: <reason>`` on stderr, exits 2 and
writes nothing. See docs/tmd.md.
"""

from __future__ import annotations

import argparse
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any, NoReturn

PROG = "vbi-tune"


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> NoReturn:
        _fail(f"{message} (see {PROG} --help)")


def _fail(message: str) -> NoReturn:
    text = " ".join(str(message).split())
    print(f"{PROG}: error: {text}", file=sys.stderr)
    raise SystemExit(2)


def parser() -> argparse.ArgumentParser:
    p = _Parser(prog=PROG, description="Optimise a TMD's frequency and damping ratio (and "
                "position) against the worst peak over speeds and vehicles (docs/tmd.md).")
    p.add_argument("overrides", nargs="*", help="Hydra overrides of the scenario config")
    p.add_argument("--speeds", default="linspace(20,120,41)",
                   help="speeds [m/s]: a range string or a comma list (default %(default)s)")
    p.add_argument("--vehicles", help="comma list of conf/vehicle options, one case each")
    p.add_argument("--cases", help="YAML file: a list of partial configs, one case each")
    p.add_argument("--device", type=int, default=0, help="the designed device of tmd.devices")
    p.add_argument("--position", action="store_true", help="also optimise its span_fraction")
    p.add_argument("--target", default="midspan_acc_max", help="peak variable minimised")
    p.add_argument("--limit", type=float, default=3.5,
                   help="limit line on the envelope plot (default 3.5 m/s^2, EN 1990 A2)")
    p.add_argument("--max-evaluations", type=int, default=150)
    p.add_argument("--out", default="results/tune", help="output directory")
    p.add_argument("--name", default="tuned", help="name of the written layout")
    return p


def _speeds(spec: str) -> list[float]:
    from vbi.errors import ConfigError
    from vbi.sweep.axes import parse_values

    raw: Any = spec if "(" in spec else [s for s in spec.split(",") if s.strip()]
    try:
        values = parse_values("--speeds", raw if isinstance(raw, str) else [float(s) for s in raw])
    except ValueError as exc:
        if isinstance(exc, ConfigError):
            raise
        raise ConfigError("--speeds", spec, "must be a range string or numbers") from None
    return [float(v) for v in values]


def _compose(args: argparse.Namespace) -> tuple[dict[str, Any], list[dict[str, Any]] | None]:
    """The scenario config and the cases (None: the config alone)."""
    import yaml
    from hydra import initialize_config_dir
    from omegaconf import OmegaConf

    from vbi.cli.sweep import CONF_DIR, compose_config, option_loader
    from vbi.errors import ConfigError

    with initialize_config_dir(config_dir=str(CONF_DIR), version_base="1.3", job_name=PROG):
        config = OmegaConf.to_container(compose_config(args.overrides), resolve=True)
        cases = None
        if args.vehicles and args.cases:
            raise ConfigError("--vehicles", args.vehicles, "give --vehicles or --cases, not both")
        if args.vehicles:
            cases = [{"vehicle": _vehicle(option_loader(), name.strip())}
                     for name in args.vehicles.split(",") if name.strip()]
    if args.cases:
        try:
            cases = yaml.safe_load(Path(args.cases).read_text())
        except (OSError, yaml.YAMLError) as exc:
            raise ConfigError("--cases", args.cases, f"cannot read: {exc}") from None
        if not isinstance(cases, list) or not all(isinstance(c, dict) for c in cases) or not cases:
            raise ConfigError("--cases", args.cases, "must hold a non-empty list of mappings")
    return config, cases


def _vehicle(load: Any, name: str) -> dict[str, Any]:
    """The ``vehicle`` section of a conf/vehicle option (a --vehicles entry)."""
    from vbi.errors import ConfigError

    try:
        return load("vehicle", name)
    except ConfigError as exc:
        reason = exc.reason.split(";")[0] if "not a config group" in exc.reason else exc.reason
        raise ConfigError("--vehicles", name, reason) from None


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``vbi-tune``; returns the exit status (0 done, 2 bad input)."""
    argv = list(sys.argv[1:] if argv is None else argv)
    args = parser().parse_args(argv)
    from vbi.errors import ConfigError

    try:
        from vbi.cli.sweep import UsageError

        out = Path(args.out)
        if out.exists() and not out.is_dir():
            raise ConfigError("--out", args.out, "exists and is not a directory")
        if args.max_evaluations < 2:
            raise ConfigError("--max-evaluations", args.max_evaluations, "must be >= 2")
        config, cases = _compose(args)
        speeds = _speeds(args.speeds)
        from vbi.design import EngineEnvelope, OneDevice

        envelope = EngineEnvelope(config, speeds, cases, target=args.target)
        design = OneDevice(tuple(envelope.base_devices), envelope.bridge, args.device,
                           position=args.position)
    except (ConfigError, UsageError) as exc:
        _fail(str(exc))
    return _run(args, envelope, design, out, argv)


def _run(args: argparse.Namespace, envelope: Any, design: Any, out: Path,
         argv: Sequence[str]) -> int:
    from vbi.analysis.tmd import plot_convergence, plot_tmd_envelope
    from vbi.design import layout_yaml, optimise
    from vbi.engine.moving_force import band_label
    from vbi.results import attrs

    n = envelope.shape[0] * envelope.shape[1]
    print(f"{PROG}: {envelope.shape[0]} case(s) x {envelope.shape[1]} speeds = {n} scenarios "
          f"per evaluation; minimising the worst {args.target} over {', '.join(design.names)}",
          file=sys.stderr)

    def progress(k: int, x: dict[str, float], value: float, best: float) -> None:
        values = " ".join(f"{name}={v:.5g}" for name, v in x.items())
        print(f"{PROG}: [{k}] {values} worst={value:.6g} best={best:.6g}", file=sys.stderr,
              flush=True)

    start = time.perf_counter()
    result = optimise(envelope, design, max_evaluations=args.max_evaluations, progress=progress)
    wall = time.perf_counter() - start
    units = attrs(args.target)["units"]
    header = [f"written by {PROG} {' '.join(argv)}".strip(),
              f"device {args.device}: {result.design}",
              f"worst {args.target} {result.value:.6g} {units} (tuning rule: "
              f"{result.start_value:.6g}; {result.improvement:.2f} % lower)",
              f"output.acceleration_band: {band_label(envelope.acceleration_band)}",
              "see docs/tmd.md"]
    rule = design.device["tune"]["rule"] or "start"
    layouts = {"none": [], rule: design.layout(result.start), args.name: result.layout}
    ds = envelope.dataset(layouts)
    out.mkdir(parents=True, exist_ok=True)
    target = out / f"{args.name}.yaml"
    target.write_text(layout_yaml(args.name, result.layout, envelope.bridge, header))
    conv = out / f"{args.name}_convergence.png"
    plot_convergence(result.values, result.start_value,
                     f"worst {args.target} [{units}]").savefig(conv, dpi=120)
    env = out / f"{args.name}_envelope.png"
    limit = args.limit if units == "m/s^2" else None
    plot_tmd_envelope(ds, args.target, reference="none", limit=limit).savefig(env, dpi=120)
    worst_none = float(ds[args.target].sel(tmd="none").max())
    print(f"{PROG}: optimum {', '.join(f'{k}={v:.6g}' for k, v in result.design.items())}")
    print(f"{PROG}: worst {args.target}: no TMD {worst_none:.6g}, {rule} {result.start_value:.6g}, "
          f"optimum {result.value:.6g} {units} ({len(result.values)} evaluations, {wall:.1f} s)")
    print(f"{PROG}: wrote {target}, {conv}, {env}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
