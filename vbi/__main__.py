"""``vbi`` / ``python -m vbi``: the version and the list of vbi's commands.

``vbi COMMAND ARGS...`` (or ``python -m vbi COMMAND ARGS...``) runs ``vbi-COMMAND ARGS...``
in this interpreter, for environments whose scripts are not on ``PATH``.
"""

from __future__ import annotations

import importlib
import sys
from collections.abc import Sequence

#: command -> (module, one-line description)
COMMANDS: dict[str, tuple[str, str]] = {
    "sweep": ("vbi.cli.sweep", "run a sweep grid into a resumable Zarr store"),
    "report": ("vbi.cli.report", "tables and figures of a sweep store"),
    "reproduce": ("vbi.cli.reproduce", "the paper's figures and tables, with their checks"),
    "tune": ("vbi.cli.tune", "design TMDs against a speed range (vbi.design)"),
}


def usage() -> str:
    """The command list ``vbi`` prints without arguments."""
    from vbi import __version__

    lines = [f"vbi {__version__}: vehicle-bridge interaction at scale", "",
             "usage: vbi COMMAND [ARGS...]   (the same as vbi-COMMAND [ARGS...])",
             "       vbi --version", "", "commands:"]
    lines += [f"  vbi-{name:<10} {text}" for name, (_, text) in COMMANDS.items()]
    lines += ["", "Each command takes --help. See README.md and docs/."]
    return "\n".join(lines)


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``vbi``; returns the exit status.

    Parameters
    ----------
    argv : the arguments after the program name (None: ``sys.argv[1:]``)
    """
    args = list(sys.argv[1:] if argv is None else argv)
    if not args or args[0] in ("-h", "--help", "help"):
        print(usage())
        return 0
    if args[0] in ("--version", "-V", "version"):
        from vbi import __version__

        print(f"vbi {__version__}")
        return 0
    name = args[0].removeprefix("vbi-")
    if name not in COMMANDS:
        print(f"vbi: error: {args[0]}: unknown command (one of "
              f"{', '.join(COMMANDS)}; see vbi --help)", file=sys.stderr)
        return 2
    module = importlib.import_module(COMMANDS[name][0])
    return module.main(args[1:])


if __name__ == "__main__":
    sys.exit(main())
