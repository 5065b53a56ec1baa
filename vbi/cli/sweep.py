"""``vbi-sweep``: parse the command line, print the plan or the summary.

Usage::

    vbi-sweep [OPTIONS] [OVERRIDE ...]

    vbi-sweep                                   # the default sweep -> results/sweep.zarr
    vbi-sweep sweep=smoke store.path=results/smoke.zarr
    vbi-sweep sweep.axes.vehicle.speed=[60,90] sweep.axes.tmd=[paper]
    vbi-sweep tmd=single_midspan sweep.axes.tmd.devices.0.span_fraction='linspace(0.1,0.9,9)'
    vbi-sweep --config-dir my_conf sweep=my_sweep sweep.axes.tmd=[none,my_layout]
    vbi-sweep cluster=slurm cluster.jobs=8 cluster.queue=short

The config is composed by :mod:`vbi.sweep.compose` (Hydra's compose API on
``pkg://vbi.conf`` plus the user's ``--config-dir``: no ``outputs/`` directory, no change
of directory; paths are relative to the current directory). Overrides of ``sweep.axes.*``
may add new axes without Hydra's ``+``, and range strings need no extra quoting. Bad
config prints one line ``vbi-sweep: error: <key>=<value>: <reason>`` on stderr and exits
with status 2 before anything is written. Exit status 1 means some chunks are still
pending (rerun). The work itself (store lock, cluster, tasks) is :mod:`vbi.sweep.runner`.
"""

from __future__ import annotations

import sys
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any, NoReturn

from vbi.sweep.compose import (
    CONF_DIR,
    UsageError,
    compose_config,
    option_loader,
    rewrite_overrides,
    split_override,
)

__all__ = ["CONF_DIR", "UsageError", "compose_config", "main", "option_loader",
           "rewrite_overrides", "split_override"]

PROG = "vbi-sweep"
CFG_PARTS = ("job", "hydra", "all")
INFO_PARTS = ("all", "config", "defaults", "defaults-tree", "plugins", "searchpath")

HELP = f"""usage: {PROG} [OPTIONS] [OVERRIDE ...]

Run a vehicle-bridge sweep (Hydra config tree pkg://vbi.conf) into a Zarr store.

options:
  --dry-run             validate and plan, check the store, print the plan with an
                        estimate of the run time and the store size; write nothing
  --cfg [job]           print the composed config (physics resolved) and exit
  --info                print the config search path and every group's options
  --verify              on resume, also hash every finished chunk against its record
                        (file sizes are always checked)
  -cd, --config-dir DIR a directory of your own configs, searched after the package's
                        (DIR/tmd/x.yaml is tmd=x, also as an axis value); repeatable
  -cn, --config-name N  the primary config (default: config)
  --version             print vbi's version
  -h, --help            show this help

Refused in one line (exit 2): -m/--multirun (put the values under sweep.axes),
--cfg hydra|all, --shell-completion, -cp/--config-path, hydra.* overrides other than
hydra.searchpath.

config groups: {{groups}}

examples:
  {PROG} sweep=smoke store.path=results/smoke.zarr
  {PROG} sweep.axes.vehicle.speed=[60,90] sweep.axes.tmd=[paper]
  {PROG} sweep.axes.bridge.length='linspace(50,150,11)'
  {PROG} tmd=single_midspan sweep.axes.tmd.devices.0.span_fraction='linspace(0.1,0.9,9)'
  {PROG} --config-dir my_conf sweep=my_sweep
  {PROG} cluster=address cluster.address=tcp://127.0.0.1:8786
  {PROG} cluster=slurm cluster.jobs=8 cluster.queue=short store.mode=overwrite

See docs/sweep.md.
"""


def _fail(message: str) -> NoReturn:
    text = " ".join(str(message).split())
    print(f"{PROG}: error: {text}", file=sys.stderr)
    raise SystemExit(2)


# ---------------------------------------------------------------------------------------
# the command line
@dataclass
class Arguments:
    """The parsed command line.

    Attributes
    ----------
    overrides : Hydra overrides, in order
    flags : the plain flags given (``--dry-run``, ``--verify``, ``--info``, ``--version``,
        ``--help``)
    cfg : ``--cfg``'s part (None: not given)
    config_dirs : ``--config-dir`` directories, then ``hydra.searchpath`` entries
    config_name : ``--config-name``
    """

    overrides: list[str] = field(default_factory=list)
    flags: set[str] = field(default_factory=set)
    cfg: str | None = None
    config_dirs: list[str] = field(default_factory=list)
    config_name: str = "config"


def _multirun_hint(overrides: Sequence[str]) -> str:
    hints = []
    for text in overrides:
        _, key, value = split_override(text)
        if value is not None and "," in value and not value.lstrip().startswith(("[", "'")):
            hints.append(f"sweep.axes.{key}=[{value}]")
    example = " ".join(hints) or "sweep.axes.vehicle.speed=[60,90]"
    return (f"-m/--multirun: vbi-sweep sweeps by itself, into one store: give the values "
            f"as axes, e.g. {PROG} {example}")


def _value(args: list[str], i: int, flag: str) -> tuple[str, int]:
    """The value of ``flag`` at ``args[i]`` (``--flag=V`` or ``--flag V``) and the next index."""
    text = args[i]
    if "=" in text and text.startswith("--"):
        return text.split("=", 1)[1], i + 1
    if i + 1 >= len(args) or args[i + 1].startswith("-"):
        raise UsageError(f"{flag}: needs a value (see {PROG} --help)")
    return args[i + 1], i + 2


def parse_arguments(argv: Sequence[str]) -> Arguments:
    """Split the command line into flags and overrides.

    Parameters
    ----------
    argv : the arguments after the program name

    Raises
    ------
    UsageError
        An unknown or refused option, one line.
    """
    from vbi.sweep.compose import hydra_refusal, searchpath_dirs

    args, out, i = list(argv), Arguments(), 0
    while i < len(args):
        text = args[i]
        name = text.split("=", 1)[0] if text.startswith("--") else text
        if not text.startswith("-") or text == "-":
            out.overrides.append(text)
            i += 1
        elif name in ("-h", "--help", "--dry-run", "--verify", "--version", "--resolve"):
            out.flags.add({"-h": "--help"}.get(name, name))
            i += 1
        elif name == "--cfg":
            part = text.split("=", 1)[1] if "=" in text else None
            i += 1
            if part is None and i < len(args) and args[i] in CFG_PARTS:
                part, i = args[i], i + 1
            part = part or "job"
            if part not in CFG_PARTS:
                raise UsageError(f"--cfg {part}: must be one of {', '.join(CFG_PARTS)}")
            if part != "job":
                raise UsageError(f"--cfg {part}: vbi-sweep composes with Hydra's compose API "
                                 "and has no Hydra job config (no run directory, logging or "
                                 "launcher); use --cfg job")
            out.cfg = part
        elif name == "--info":
            out.flags.add("--info")
            i += 1
            if "=" in text or (i < len(args) and args[i] in INFO_PARTS):
                part = text.split("=", 1)[1] if "=" in text else args[i]
                i += 0 if "=" in text else 1
                if part not in INFO_PARTS:
                    raise UsageError(f"--info {part}: must be one of {', '.join(INFO_PARTS)}")
        elif name in ("-cd", "--config-dir"):
            value, i = _value(args, i, name)
            out.config_dirs.append(value)
        elif name in ("-cn", "--config-name"):
            out.config_name, i = _value(args, i, name)
        elif name in ("-cp", "--config-path"):
            raise UsageError(f"{name}: the primary config tree is the package's "
                             "(pkg://vbi.conf); add your own with --config-dir DIR and pick "
                             "a primary config there with --config-name NAME")
        elif name in ("-sc", "--shell-completion"):
            raise UsageError(f"{name}: shell completion is not available for vbi-sweep "
                             f"(see {PROG} --help and {PROG} --info for groups and options)")
        elif name in ("-m", "--multirun"):
            raise UsageError(_multirun_hint([a for a in args if not a.startswith("-")]))
        else:
            raise UsageError(f"{text}: unknown option (see {PROG} --help)")
    for text in out.overrides:
        reason = hydra_refusal(text)
        if reason:
            raise UsageError(reason)
    dirs, out.overrides = searchpath_dirs(out.overrides)
    out.config_dirs += dirs
    return out


def _groups(config_dirs: Sequence[str] = ()) -> str:
    from vbi.sweep.compose import group_options, hydra_session

    try:
        with hydra_session(config_dirs, PROG):
            return "; ".join(f"{g} ({', '.join(o)})" for g, o in group_options().items())
    except Exception as exc:  # pragma: no cover - help must not fail
        return f"(cannot list: {exc})"


def _info(args: Arguments) -> None:
    import vbi
    from vbi.sweep.compose import group_options, hydra_session, search_path_lines

    with hydra_session(args.config_dirs, PROG):
        print(f"{PROG} (vbi {vbi.__version__})")
        print("config search path (first match wins):")
        for line in search_path_lines():
            print(f"  {line}")
        print(f"primary config: {args.config_name}")
        print("config groups:")
        for group, options in group_options().items():
            print(f"  {group}: {', '.join(options)}")


def _print_plan(plan: Any) -> None:
    grid = plan.grid
    dims = ", ".join(f"{a.dim}={a.size}" + (" (structural)" if a.structural else "")
                     for a in grid.axes)
    print(f"{PROG}: {grid.size} scenarios on ({dims}); {grid.n_chunks} chunks of up to "
          f"{'x'.join(map(str, grid.chunks))}; {plan.checked} scenarios validated")
    if grid.histories:
        print(f"{PROG}: histories on {grid.n_time} steps of {grid.time_step:.4g} s")
    print(f"{PROG}: store {plan.store['path']} (mode {plan.store['mode']})")


def _print_estimate(plan: Any, cluster_cfg: Any) -> None:
    from vbi.compile_notice import notify
    from vbi.sweep.estimate import estimate

    notify(PROG)
    for line in estimate(plan.grid, cluster_cfg).lines(PROG):
        print(line)


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``vbi-sweep``; returns the exit status (0 done, 1 pending, 2 bad input).

    Parameters
    ----------
    argv : the arguments after the program name (None: ``sys.argv[1:]``)
    """
    try:
        args = parse_arguments(sys.argv[1:] if argv is None else argv)
    except UsageError as exc:
        _fail(str(exc))
    if "--help" in args.flags:
        print(HELP.format(groups=_groups(args.config_dirs)))
        return 0
    if "--version" in args.flags:
        import vbi

        print(f"vbi {vbi.__version__}")
        return 0

    from vbi.compile_notice import notify
    from vbi.errors import ConfigError
    from vbi.sweep import cluster as clusters
    from vbi.sweep.compose import compose_plan
    from vbi.sweep.plan import resolved_config, shadowed_overrides
    from vbi.sweep.runner import check_store, execute, locked, prepare_store, run_with_cluster

    plan = None
    try:
        if "--info" in args.flags:
            _info(args)
            return 0
        plan, config = compose_plan(args.overrides, args.config_dirs, args.config_name, PROG)
        cluster_cfg = clusters.check(config.get("cluster") or {})
        full = resolved_config(config)
        if args.cfg is not None:
            import yaml

            print(yaml.safe_dump(full, sort_keys=False), end="")
            return 0
        for line in shadowed_overrides(args.overrides, plan.grid):
            print(f"{PROG}: warning: {line}", file=sys.stderr)
        if "--dry-run" in args.flags:
            plan, found = prepare_store(plan)
            _print_plan(plan)
            _print_estimate(plan, cluster_cfg)
            return 0
        with locked(plan) as held:
            if held.taken_over:
                print(f"{PROG}: took over a stale lock ({held.taken_over})", file=sys.stderr)
            plan, found = prepare_store(plan)
            check = None if found is None else check_store(plan, found, "--verify" in args.flags)
            for line in check.lines() if check is not None else ():
                print(f"{PROG}: damaged: {line}", file=sys.stderr)
            if check is not None and check.pending == []:
                summary = execute(plan, None, [], check.status, repaired=check.lines())
            else:
                notify(PROG)
                summary = run_with_cluster(plan, found, full, cluster_cfg, check)
    except (ConfigError, UsageError) as exc:
        _fail(str(exc))
    except OSError as exc:
        where = plan.store["path"] if plan is not None else None
        _fail(f"store.path={where!r}: {exc}")
    except KeyboardInterrupt:
        print(f"{PROG}: interrupted; rerun the same command to resume", file=sys.stderr)
        return 130
    for line in summary.lines():
        print(line)
    return 0 if summary.pending == 0 else 1


if __name__ == "__main__":
    sys.exit(main())
