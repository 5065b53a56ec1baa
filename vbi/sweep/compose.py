"""Compose a sweep config with Hydra: the package's tree plus a user's own directories.

The config tree ships inside the package as ``vbi/conf`` and is found through Hydra's
``pkg://vbi.conf`` search path, so it works the same from a checkout, an editable
install or a wheel. A user's directories (``--config-dir DIR`` on the command line,
``hydra.searchpath=[...]`` as an override, or ``config_dirs`` here) come after it in
the search path, exactly where Hydra's own ``--config-dir`` puts them: their options
are new options of the same groups (``DIR/tmd/my_layout.yaml`` is ``tmd=my_layout``,
also as an axis value ``sweep.axes.tmd=[none,my_layout]``), and ``DIR/config.yaml`` or
any other primary config is selected with ``config_name``.

Composition uses Hydra's compose API (no run directory, no change of directory, no
logging setup). The search path is built with Hydra's internal helpers (what
``hydra.main`` does for ``--config-dir``): they are stable within hydra-core 1.3, which
pyproject pins. ``${hydra:...}`` interpolations (``${hydra:runtime.choices.sweep}``)
resolve against the composed Hydra config.
"""

from __future__ import annotations

import contextlib
import os
import re
from collections.abc import Iterator, Mapping, Sequence
from importlib import resources
from pathlib import Path
from typing import Any

from vbi.errors import ConfigError

#: The package that holds the config tree.
CONF_MODULE = "vbi.conf"
#: Its directory on disk (for tools that read option files without Hydra).
CONF_DIR = Path(str(resources.files(CONF_MODULE)))
#: The primary config's default name.
CONFIG_NAME = "config"
AXES_PREFIX = "sweep.axes."
#: ``hydra.*`` overrides that are honoured (the others are refused, see :func:`hydra_refusal`).
HYDRA_KEYS_HONOURED = ("hydra.searchpath",)
_RANGE_VALUE = re.compile(r"^\s*(linspace|range|geomspace)\s*\(.*\)\s*$")
_OVERRIDE = re.compile(r"^(?P<prefix>~|\+\+|\+)?(?P<key>[^=~+][^=]*?)(?:=(?P<value>.*))?$",
                       re.DOTALL)


class UsageError(Exception):
    """A command-line or composition problem: printed as one line, exit status 2."""


# ---------------------------------------------------------------------------------------
# overrides
def split_override(text: str) -> tuple[str, str, str | None]:
    """(prefix, key, value) of a Hydra override (value None for ``~key``).

    Parameters
    ----------
    text : one override as typed, e.g. ``++sweep.axes.vehicle.speed=[60,90]``
    """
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
    from vbi.sweep.grid import GROUP_OPTIONS_KEY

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


def hydra_refusal(override: str) -> str | None:
    """Why a ``hydra.*`` override is refused (None: honoured or not a hydra key).

    Parameters
    ----------
    override : one override as typed
    """
    _, key, _ = split_override(override)
    if not (key == "hydra" or key.startswith("hydra.")) or key in HYDRA_KEYS_HONOURED:
        return None
    if key.startswith(("hydra.run", "hydra.sweep", "hydra.output_subdir", "hydra.job.chdir")):
        return (f"{override}: vbi-sweep writes no Hydra run directory and does not change "
                "directory (paths are relative to the current directory; the results go "
                "to store.path)")
    if key.startswith(("hydra.verbose", "hydra.job_logging", "hydra.hydra_logging")):
        return (f"{override}: vbi-sweep does not configure logging through Hydra; its "
                "messages go to stdout/stderr (sweep.progress=false silences the bar)")
    return (f"{override}: vbi-sweep composes its config with Hydra's compose API; of the "
            "hydra.* settings only hydra.searchpath is used (or --config-dir DIR)")


def searchpath_dirs(overrides: Sequence[str]) -> tuple[list[str], list[str]]:
    """(directories of ``hydra.searchpath=[...]`` overrides, the other overrides).

    Parameters
    ----------
    overrides : the command line's overrides
    """
    dirs, rest = [], []
    for text in overrides:
        _, key, value = split_override(text)
        if key != "hydra.searchpath" or value is None:
            rest.append(text)
            continue
        inner = value.strip()
        if inner.startswith("[") and inner.endswith("]"):
            inner = inner[1:-1]
        dirs += [d.strip().strip("'\"") for d in inner.split(",") if d.strip()]
    return dirs, rest


# ---------------------------------------------------------------------------------------
# the search path
def _source(entry: str) -> str:
    """A search-path entry: ``pkg://``/``file://`` as given, a plain path made absolute."""
    if "://" in entry:
        return entry
    return f"file://{os.path.abspath(entry)}"


def check_config_dir(entry: str) -> None:
    """A user's config directory must exist (Hydra would skip it without a word).

    Parameters
    ----------
    entry : a directory, ``file://DIR`` or ``pkg://module``
    """
    if entry.startswith("pkg://"):
        return
    path = entry[len("file://"):] if entry.startswith("file://") else entry
    if not os.path.isdir(path):
        raise UsageError(f"--config-dir {entry}: not a directory "
                         f"({os.path.abspath(path)} does not exist)")


@contextlib.contextmanager
def hydra_session(config_dirs: Sequence[str] = (), job_name: str = "vbi-sweep") -> Iterator[Any]:
    """Initialize Hydra on ``pkg://vbi.conf`` plus ``config_dirs``; yields the config loader.

    Parameters
    ----------
    config_dirs : a user's config directories (paths, ``file://`` or ``pkg://`` entries),
        searched after the package's tree, in this order
    job_name : Hydra's job name (``${hydra:job.name}``)
    """
    from hydra._internal.hydra import Hydra
    from hydra._internal.utils import create_config_search_path
    from hydra.core.global_hydra import GlobalHydra

    for entry in config_dirs:
        check_config_dir(entry)
    search_path = create_config_search_path(f"pkg://{CONF_MODULE}")
    for entry in config_dirs:
        search_path.append(provider="command-line", path=_source(entry))
    # append() put them after "schema"; Hydra keeps "structured://" last
    entries = search_path.get_path()
    schema = [e for e in entries if e.provider == "schema"]
    entries[:] = [e for e in entries if e.provider != "schema"] + schema
    instance = GlobalHydra.instance()
    previous = instance.hydra if instance.is_initialized() else None
    instance.clear()
    Hydra.create_main_hydra2(task_name=job_name, config_search_path=search_path)
    try:
        yield instance.config_loader()
    finally:
        instance.clear()
        if previous is not None:
            instance.initialize(previous)


def search_path_lines() -> list[str]:
    """The current session's config search path, one ``provider: path`` a line."""
    from hydra.core.global_hydra import GlobalHydra

    loader = GlobalHydra.instance().config_loader()
    return [f"{e.provider}: {e.path}" for e in loader.get_search_path().get_path()]


# ---------------------------------------------------------------------------------------
# composition
def _compose(overrides: Sequence[str], config_name: str = CONFIG_NAME,
             with_hydra: bool = False) -> Any:
    from hydra import compose

    return compose(config_name=config_name, overrides=list(overrides),
                   return_hydra_config=with_hydra)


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


def _culprit(overrides: Sequence[str], user: Sequence[str], config_name: str) -> str:
    """The first user override whose addition makes composition fail (or the primary
    config itself)."""
    try:
        _compose([], config_name)
    except Exception:
        return f"--config-name {config_name}"
    for i in range(1, len(overrides) + 1):
        try:
            _compose(overrides[:i], config_name)
        except Exception:
            text = overrides[i - 1]
            _, key, _ = split_override(text)
            for original in user:
                if split_override(original)[1] == key:
                    return original
            return text
    return " ".join(user) or f"--config-name {config_name}"


def compose_config(overrides: Sequence[str], config_name: str = CONFIG_NAME,
                   with_hydra: bool = False) -> Any:
    """Compose the primary config with the overrides (inside :func:`hydra_session`).

    Parameters
    ----------
    overrides : Hydra overrides; ``sweep.axes.*`` ones are rewritten by
        :func:`rewrite_overrides`
    config_name : the primary config (``config`` = ``vbi/conf/config.yaml``)
    with_hydra : keep the ``hydra`` node (for :func:`to_container` to resolve
        ``${hydra:...}``, and for ``--cfg hydra``)

    Returns
    -------
    omegaconf.DictConfig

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
            axes = OmegaConf.to_container(_compose(plain, config_name).sweep.get("axes") or {})
    except Exception:
        pass  # reported below, against the full list
    final = rewrite_overrides(overrides, axes)
    try:
        return _compose(final, config_name, with_hydra)
    except Exception as exc:
        culprit = _culprit(final, overrides, config_name)
        raise UsageError(f"{culprit}: {_one_line(str(exc)) or type(exc).__name__}") from None


def to_container(cfg: Any) -> dict[str, Any]:
    """The composed config as plain Python, every interpolation resolved.

    ``${hydra:...}`` resolves against the composed Hydra node (which is then dropped).

    Parameters
    ----------
    cfg : what :func:`compose_config` returned

    Raises
    ------
    UsageError
        One line naming the key whose interpolation fails.
    """
    from hydra.core.hydra_config import HydraConfig
    from omegaconf import OmegaConf
    from omegaconf.errors import OmegaConfBaseException

    hydra_node = cfg.get("hydra") if "hydra" in cfg else None
    if hydra_node is not None:
        HydraConfig.instance().set_config(cfg)
    job = OmegaConf.masked_copy(cfg, [k for k in cfg if k != "hydra"])
    try:
        out = OmegaConf.to_container(job, resolve=True)
    except OmegaConfBaseException as exc:
        key = getattr(exc, "full_key", None) or "config"
        text = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        raise UsageError(f"{key}: cannot resolve its interpolation: {text}") from None
    finally:
        if hydra_node is not None:
            HydraConfig.instance().cfg = None
    return out


def option_loader() -> Any:
    """``(group, option) -> section`` through Hydra's config repository (every directory
    of the session's search path)."""
    from hydra.core.global_hydra import GlobalHydra
    from omegaconf import OmegaConf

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
                              f"conf/{group} (available: {', '.join(options)}; add your own "
                              f"as DIR/{group}/{option}.yaml with --config-dir DIR)")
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


def group_options() -> dict[str, list[str]]:
    """Config group -> its options, over the session's whole search path."""
    from hydra.core.global_hydra import GlobalHydra

    loader = GlobalHydra.instance().config_loader()
    return {g: list(loader.get_group_options(g))
            for g in sorted(loader.list_groups("")) if g != "hydra"}


def compose_plan(overrides: Sequence[str], config_dirs: Sequence[str] = (),
                 config_name: str = CONFIG_NAME, job_name: str = "vbi-sweep"
                 ) -> tuple[Any, dict[str, Any]]:
    """Compose, resolve and plan a sweep: (:class:`vbi.sweep.plan.Plan`, plain config).

    Parameters
    ----------
    overrides : Hydra overrides (``sweep.axes.*`` ones need no ``+``)
    config_dirs : a user's config directories (see :func:`hydra_session`)
    config_name : the primary config
    job_name : Hydra's job name

    Raises
    ------
    UsageError, vbi.errors.ConfigError
        One line naming the override or the key and its value.
    """
    from vbi.sweep.plan import build_plan

    with hydra_session(config_dirs, job_name):
        config = to_container(compose_config(overrides, config_name, with_hydra=True))
        plan = build_plan(config, option_loader())
    return plan, config
