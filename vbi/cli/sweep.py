"""``vbi-sweep``: compose the Hydra config, validate the grid, run it into a Zarr store.

Usage::

    vbi-sweep [--dry-run] [--cfg] [--verify] [OVERRIDE ...]

    vbi-sweep                                   # the default sweep -> results/sweep.zarr
    vbi-sweep sweep=smoke store.path=results/smoke.zarr
    vbi-sweep sweep.axes.vehicle.speed=[60,90] sweep.axes.tmd=[paper]
    vbi-sweep tmd=single_midspan sweep.axes.tmd.devices.0.span_fraction='linspace(0.1,0.9,9)'
    vbi-sweep cluster=slurm cluster.jobs=8 cluster.queue=short

The config is composed with Hydra's compose API from ``conf/`` next to this package
(no ``outputs/`` directory, no change of directory; paths are relative to the current
directory). Overrides of ``sweep.axes.*`` may add new axes without Hydra's ``+``, and
range strings need no extra quoting. Bad config prints one line
``vbi-sweep: error: <key>=<value>: <reason>`` on stderr and exits with status 2 before
anything is written. Exit status 1 means some chunks are still pending (rerun).
"""

from __future__ import annotations

import contextlib
import re
import shutil
import sys
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any, NoReturn

PROG = "vbi-sweep"
CONF_DIR = Path(__file__).resolve().parent.parent / "conf"
AXES_PREFIX = "sweep.axes."
_RANGE_VALUE = re.compile(r"^\s*(linspace|range|geomspace)\s*\(.*\)\s*$")
_OVERRIDE = re.compile(r"^(?P<prefix>~|\+\+|\+)?(?P<key>[^=~+][^=]*?)(?:=(?P<value>.*))?$",
                       re.DOTALL)

HELP = f"""usage: {PROG} [--dry-run] [--cfg] [--verify] [OVERRIDE ...]

Run a vehicle-bridge sweep (Hydra config in {CONF_DIR}) into a Zarr store.

options:
  --dry-run   validate and plan, check the store, print the plan; write nothing
  --cfg       print the composed config (physics resolved) and exit
  --verify    on resume, also hash every finished chunk against its record
              (file sizes are always checked)
  -h, --help  show this help

config groups: {{groups}}

examples:
  {PROG} sweep=smoke store.path=results/smoke.zarr
  {PROG} sweep.axes.vehicle.speed=[60,90] sweep.axes.tmd=[paper]
  {PROG} sweep.axes.bridge.length='linspace(50,150,11)'
  {PROG} tmd=single_midspan sweep.axes.tmd.devices.0.span_fraction='linspace(0.1,0.9,9)'
  {PROG} cluster=address cluster.address=tcp://127.0.0.1:8786
  {PROG} cluster=slurm cluster.jobs=8 cluster.queue=short store.mode=overwrite

See docs/sweep.md.
"""


class UsageError(Exception):
    """A command-line problem: printed as one line, exit status 2."""


def _fail(message: str) -> NoReturn:
    text = " ".join(str(message).split())
    print(f"{PROG}: error: {text}", file=sys.stderr)
    raise SystemExit(2)


# ---------------------------------------------------------------------------------------
# overrides
def split_override(text: str) -> tuple[str, str, str | None]:
    """(prefix, key, value) of a Hydra override (value None for ``~key``)."""
    match = _OVERRIDE.match(text)
    if not match:
        return "", text, None
    return match.group("prefix") or "", match.group("key"), match.group("value")


def _axis_path(key: str) -> list[str] | None:
    if not key.startswith(AXES_PREFIX):
        return None
    return key[len(AXES_PREFIX):].split(".")


def rewrite_overrides(overrides: Sequence[str], axes: Mapping[str, Any] | None) -> list[str]:
    """Make ``sweep.axes.*`` overrides convenient.

    - ``sweep.axes.a.b=V`` becomes ``++sweep.axes.a.b=V`` (add or override, no ``+``);
    - an unquoted range string (``linspace(1,2,3)``) is quoted for Hydra's parser;
    - if ``sweep.axes.a`` is currently a leaf axis (a list, e.g. ``tmd: [none, paper]``)
      and the override sets ``sweep.axes.a.b...``, ``~sweep.axes.a`` is inserted first.

    Parameters
    ----------
    overrides : the command line's overrides
    axes : ``sweep.axes`` as composed from the other overrides (None: unknown)
    """
    out: list[str] = []
    deleted: set[str] = set()
    for text in overrides:
        prefix, key, value = split_override(text)
        path = _axis_path(key)
        if path is None:
            out.append(text)
            continue
        if prefix == "~":
            deleted.add(key)
            out.append(text)
            continue
        if value is not None and _RANGE_VALUE.match(value):
            value = f"'{value.strip()}'"
        node: Any = axes
        current = axes.get(path[0]) if isinstance(axes, Mapping) else None
        if (len(path) == 1 and isinstance(current, Mapping) and value is not None
                and value.lstrip().startswith("[")):
            # a group's options where the section holds leaf axes (sweep.axes.vehicle=[a,b]
            # beside sweep.axes.vehicle.speed): they go under the reserved key
            from vbi.sweep.grid import GROUP_OPTIONS_KEY

            out.append(f"{prefix or '++'}{key}.{GROUP_OPTIONS_KEY}={value}")
            continue
        for depth in range(len(path) - 1):
            if not isinstance(node, Mapping) or path[depth] not in node:
                break
            node = node[path[depth]]
            ancestor = AXES_PREFIX + ".".join(path[: depth + 1])
            if not isinstance(node, Mapping):
                if ancestor not in deleted:
                    out.append(f"~{ancestor}")
                    deleted.add(ancestor)
                break
        out.append(f"{prefix or '++'}{key}" + ("" if value is None else f"={value}"))
    return out


def _one_line(message: str) -> str:
    lines: list[str] = []
    for raw in str(message).splitlines():
        line = raw.strip()
        if not line or line.startswith(("See https://hydra.cc", "Set the environment")):
            continue
        if line.startswith("Config search path") or line.startswith("provider="):
            break
        if raw.startswith("\t") and lines:
            sep = " " if lines[-1].endswith(":") else ", "
            lines[-1] = f"{lines[-1]}{sep}{line}"
        else:
            lines.append(line)
    return "; ".join(line.rstrip(".") if i < len(lines) - 1 else line
                     for i, line in enumerate(lines))


# ---------------------------------------------------------------------------------------
# composition
def _compose(overrides: Sequence[str]) -> Any:
    from hydra import compose

    return compose(config_name="config", overrides=list(overrides))


def _culprit(overrides: Sequence[str], user: Sequence[str]) -> str:
    """The first user override whose addition makes composition fail."""
    for i in range(1, len(overrides) + 1):
        try:
            _compose(overrides[:i])
        except Exception:
            text = overrides[i - 1]
            _, key, _ = split_override(text)
            for original in user:
                if split_override(original)[1] == key:
                    return original
            return text
    return " ".join(user)


def compose_config(overrides: Sequence[str]) -> Any:
    """Compose ``conf/config.yaml`` with the overrides (inside an initialized Hydra).

    Raises
    ------
    UsageError
        One line naming the override, for anything Hydra or OmegaConf refuses.
    """
    from omegaconf import OmegaConf

    plain = [o for o in overrides if _axis_path(split_override(o)[1]) is None]
    axes = None
    try:
        if len(plain) != len(overrides):
            axes = OmegaConf.to_container(_compose(plain).sweep.get("axes") or {})
    except Exception:
        pass  # reported below, against the full list
    final = rewrite_overrides(overrides, axes)
    try:
        return _compose(final)
    except Exception as exc:
        culprit = _culprit(final, overrides)
        raise UsageError(f"{culprit}: {_one_line(str(exc)) or type(exc).__name__}") from None


def option_loader() -> Any:
    """``(group, option) -> section`` through Hydra's config repository."""
    from hydra.core.global_hydra import GlobalHydra
    from omegaconf import OmegaConf

    from vbi.errors import ConfigError

    loader = GlobalHydra.instance().config_loader()
    groups = sorted(g for g in loader.list_groups("") if g != "hydra")

    def load(group: str, option: str) -> dict[str, Any]:
        if group not in groups:
            raise ConfigError(f"sweep.axes.{group}", option,
                              f"{group} is not a config group (groups: {', '.join(groups)}); "
                              f"sweep its values instead, e.g. sweep.axes.{group}.<key>=[...]")
        options = loader.get_group_options(group)
        if option not in options:
            raise ConfigError(f"sweep.axes.{group}", option, f"no option {option!r} in "
                              f"conf/{group} (available: {', '.join(options)})")
        # a plain option file (no defaults list, no package header) is its own section:
        # read it from the repository (~5x faster than composing the whole config, which
        # an axis of ten vehicles otherwise pays ten times); anything else is composed
        found = loader.repository.load_config(f"{group}/{option}")
        if (found is not None and not found.defaults_list
                and found.header.get("package") in (None, "")):
            return OmegaConf.to_container(found.config, resolve=True)
        cfg = _compose([f"{group}={option}"])
        return OmegaConf.to_container(cfg[group], resolve=True)

    return load


def _groups() -> str:
    try:
        from hydra import initialize_config_dir
        from hydra.core.global_hydra import GlobalHydra

        with initialize_config_dir(config_dir=str(CONF_DIR), version_base="1.3", job_name=PROG):
            loader = GlobalHydra.instance().config_loader()
            parts = [f"{g} ({', '.join(loader.get_group_options(g))})"
                     for g in sorted(loader.list_groups("")) if g != "hydra"]
        return "; ".join(parts)
    except Exception as exc:  # pragma: no cover - help must not fail
        return f"(cannot list: {exc})"


# ---------------------------------------------------------------------------------------
# main
def _plan(overrides: Sequence[str]) -> tuple[Any, dict[str, Any]]:
    from hydra import initialize_config_dir
    from omegaconf import OmegaConf

    from vbi.sweep.plan import build_plan

    with initialize_config_dir(config_dir=str(CONF_DIR), version_base="1.3", job_name=PROG):
        cfg = compose_config(overrides)
        config = OmegaConf.to_container(cfg, resolve=True)
        plan = build_plan(config, option_loader())
    return plan, config


def _print_plan(plan: Any) -> None:
    grid = plan.grid
    dims = ", ".join(f"{a.dim}={a.size}" + (" (structural)" if a.structural else "")
                     for a in grid.axes)
    print(f"{PROG}: {grid.size} scenarios on ({dims}); {grid.n_chunks} chunks of up to "
          f"{'x'.join(map(str, grid.chunks))}; {plan.checked} scenarios validated")
    if grid.histories:
        print(f"{PROG}: histories on {grid.n_time} steps of {grid.time_step:.4g} s")
    print(f"{PROG}: store {plan.store['path']} (mode {plan.store['mode']})")


def _run(plan: Any, found: Any, full: Mapping[str, Any], cluster_cfg: Mapping[str, Any],
         check: Any) -> Any:
    """Start the cluster and execute; a new store's template is written meanwhile.

    Starting worker processes and writing the template take a second or so each; for a
    store that does not exist yet they overlap (a thread writes the template), and if the
    cluster cannot start, the new store (and any parent directory it created, if empty)
    is removed again so that bad input writes nothing.
    An existing store (store.mode=overwrite) is only replaced once the cluster is up.
    ``check`` is what :func:`vbi.sweep.runner.check_store` found in a resumed store.
    The caller holds the store's lock.
    """
    from concurrent.futures import ThreadPoolExecutor

    from vbi.sweep import cluster as clusters
    from vbi.sweep.runner import execute, open_or_create

    path = Path(plan.store["path"]).absolute()
    new_store = found is None and not path.exists()
    parents = []  # the store's parent directories this run creates, innermost first
    parent = path.parent
    while not parent.exists():
        parents.append(parent)
        parent = parent.parent
    with ThreadPoolExecutor(1, thread_name_prefix="vbi-template") as pool:
        template = pool.submit(open_or_create, plan, found, full) if new_store else None
        stack = contextlib.ExitStack()
        try:
            client = stack.enter_context(clusters.client_for(cluster_cfg))
        except BaseException:
            if template is not None:
                template.exception()  # wait for it
                shutil.rmtree(path, ignore_errors=True)
                for directory in parents:  # only while empty: a job's logs may be there
                    with contextlib.suppress(OSError):
                        directory.rmdir()
            raise
        with stack:
            if template is not None:
                pending, status = template.result()
            elif found is None:
                pending, status = open_or_create(plan, found, full)
            else:
                pending, status = check.pending, check.status
            return execute(plan, client, pending, status,
                           repaired=check.lines() if check is not None else ())


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``vbi-sweep``; returns the exit status (0 done, 1 pending, 2 bad input)."""
    args = list(sys.argv[1:] if argv is None else argv)
    if any(a in ("-h", "--help") for a in args):
        print(HELP.format(groups=_groups()))
        return 0
    flags = [a for a in args if a.startswith("--")]
    for flag in flags:
        if flag not in ("--dry-run", "--cfg", "--verify"):
            _fail(f"{flag}: unknown option (see {PROG} --help)")
    overrides = [a for a in args if not a.startswith("--")]

    from vbi.errors import ConfigError
    from vbi.sweep import cluster as clusters
    from vbi.sweep.plan import resolved_config, shadowed_overrides
    from vbi.sweep.runner import check_store, execute, locked, prepare_store

    plan = None
    try:
        plan, config = _plan(overrides)
        cluster_cfg = clusters.check(config.get("cluster") or {})
        full = resolved_config(config)
        if "--cfg" in flags:
            import yaml

            print(yaml.safe_dump(full, sort_keys=False), end="")
            return 0
        for line in shadowed_overrides(overrides, plan.grid):
            print(f"{PROG}: warning: {line}", file=sys.stderr)
        if "--dry-run" in flags:
            plan, found = prepare_store(plan)
            _print_plan(plan)
            return 0
        with locked(plan) as held:
            if held.taken_over:
                print(f"{PROG}: took over a stale lock ({held.taken_over})", file=sys.stderr)
            plan, found = prepare_store(plan)
            check = None if found is None else check_store(plan, found, "--verify" in flags)
            for line in check.lines() if check is not None else ():
                print(f"{PROG}: damaged: {line}", file=sys.stderr)
            if check is not None and check.pending == []:
                summary = execute(plan, None, [], check.status, repaired=check.lines())
            else:
                summary = _run(plan, found, full, cluster_cfg, check)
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
