"""The code's own contract, measured on the source of vbi/ (AST, nothing imported): every
public function, method and class documents each of its parameters in a numpy-style
``Parameters`` section, with a unit in brackets where the parameter is a physical
quantity; no function is 80 lines or longer; no function outside the numba kernels takes
more than 12 parameters."""

from __future__ import annotations

import ast
import functools
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1] / "vbi"
#: parameters that are physical quantities: their description names a unit, e.g. ``[m]``
PHYSICAL = {"mass", "stiffness", "damping", "speed", "length", "dt", "time_constant",
            "force_limit", "sky_damping", "kp", "kd", "force", "error_scale", "rate_scale",
            "force_scale", "youngs_modulus", "second_moment", "mass_per_length",
            "free_vibration", "offset", "load", "pitch_inertia", "position", "history_dt"}
MAX_LINES = 80
MAX_PARAMETERS = 12
#: numba kernels of vbi/engine exempt from the parameter limit (each is checked to be a
#: kernel: decorated with njit); the others group their arrays in named tuples.
#: ``_advance`` (13) keeps its signature for the time-varying-force kernel of issue 10
NUMBA_KERNELS = {"_advance"}
#: Known failures in files other engineers own this session (named in the hand-over).
#: Length or parameter count: (file, function) -> owner; a fixed one fails
#: test_pending_failures_still_fail, so the list only shrinks.
PENDING: dict[tuple[str, str], str] = {}
#: Undocumented parameters per file of another engineer: at most this many (a ratchet;
#: every other file has none).
UNDOCUMENTED: dict[str, int] = {
    "vbi/analysis/store_reader.py": 1,
    "vbi/analysis/tmd.py": 5,
    "vbi/cli/tune.py": 2,
    "vbi/design/envelope.py": 5,
    "vbi/design/layout.py": 4,
    "vbi/design/optimise.py": 7,
    "vbi/engine/assemble.py": 14,
    "vbi/engine/batch.py": 1,
    "vbi/engine/free.py": 17,
    "vbi/engine/moving_force.py": 10,
    "vbi/engine/phase_rhs.py": 14,
    "vbi/engine/reference.py": 19,
    "vbi/limits.py": 22,
    "vbi/road.py": 29,
    "vbi/sweep/axes.py": 5,
    "vbi/sweep/cluster.py": 3,
    "vbi/sweep/grid.py": 16,
    "vbi/sweep/location.py": 21,
    "vbi/sweep/lock.py": 12,
    "vbi/sweep/plan.py": 12,
    "vbi/sweep/preload.py": 1,
    "vbi/sweep/runner.py": 38,
    "vbi/sweep/store.py": 34,
    "vbi/tuning.py": 17,
    "vbi/vehicle.py": 22,
}


def _modules() -> list[Path]:
    return sorted(ROOT.rglob("*.py"))


@functools.cache
def _tree(path: Path) -> ast.Module:
    return ast.parse(path.read_text())


def _rel(path: Path) -> str:
    return str(path.relative_to(ROOT.parent))


def _parameters(node: ast.FunctionDef | ast.AsyncFunctionDef) -> list[str]:
    a = node.args
    names = [x.arg for x in (*a.posonlyargs, *a.args, *a.kwonlyargs)]
    names += [x.arg for x in (a.vararg, a.kwarg) if x is not None]
    return [n for n in names if n not in ("self", "cls")]


NAMES = re.compile(r"\s*(\*{0,2}[A-Za-z_]\w*(?:\s*,\s*\*{0,2}[A-Za-z_]\w*)*)\s*(?::(.*))?$")


def documented(doc: str | None) -> dict[str, str]:
    """Parameter name -> its description, from a numpy-style ``Parameters`` section (or,
    for a class, ``Attributes``): ``name : text`` or ``a, b : text`` at the section's
    indent, the description running on over the more indented lines below."""
    if not doc:
        return {}
    lines = doc.expandtabs().splitlines()
    out: dict[str, str] = {}
    for i, line in enumerate(lines[:-1]):
        if line.strip() not in ("Parameters", "Attributes") or set(lines[i + 1].strip()) != {"-"}:
            continue
        base = len(line) - len(line.lstrip())
        current: list[str] = []
        for k in range(i + 2, len(lines)):
            text = lines[k]
            indent = len(text) - len(text.lstrip())
            if k + 1 < len(lines) and text.strip() and set(lines[k + 1].strip()) == {"-"}:
                break  # the next section's title
            match = NAMES.match(text)
            if text.strip() and indent == base and match:
                current = [n.strip().lstrip("*") for n in match.group(1).split(",")]
                for name in current:
                    out[name] = match.group(2) or ""
            elif text.strip() and indent > base:
                for name in current:
                    out[name] += " " + text.strip()
            elif text.strip():
                current = []
    return out


def _is_public_scope(path: Path) -> bool:
    return not any(part.startswith("_") and part != "__init__.py" for part in
                   path.relative_to(ROOT).parts)


def _dataclass_fields(cls: ast.ClassDef) -> list[str]:
    fields = []
    for item in cls.body:
        if isinstance(item, ast.AnnAssign) and isinstance(item.target, ast.Name):
            if "ClassVar" not in ast.unparse(item.annotation):
                fields.append(item.target.id)
    return fields


def _is_record(cls: ast.ClassDef) -> bool:
    decorators = " ".join(ast.unparse(d) for d in cls.decorator_list)
    bases = " ".join(ast.unparse(b) for b in cls.bases)
    return "dataclass" in decorators or "NamedTuple" in bases


def _undocumented() -> list[str]:
    problems = []
    for path in _modules():
        if not _is_public_scope(path):
            continue
        tree = _tree(path)
        for node in tree.body:
            if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef):
                if not node.name.startswith("_"):
                    problems += _check(path, node.name, _parameters(node),
                                       ast.get_docstring(node))
            elif isinstance(node, ast.ClassDef) and not node.name.startswith("_"):
                problems += _check_class(path, node)
    return problems


def _check_class(path: Path, cls: ast.ClassDef) -> list[str]:
    doc = ast.get_docstring(cls)
    problems = []
    init = next((f for f in cls.body if isinstance(f, ast.FunctionDef)
                 and f.name == "__init__"), None)
    if init is not None:
        problems += _check(path, cls.name, _parameters(init), doc or ast.get_docstring(init))
    elif _is_record(cls):
        problems += _check(path, cls.name, _dataclass_fields(cls), doc)
    elif not doc:
        problems.append(f"{_rel(path)}: {cls.name} has no docstring")
    for f in cls.body:
        if isinstance(f, ast.FunctionDef) and not f.name.startswith("_") and not any(
                ast.unparse(d).endswith(("property", "setter")) for d in f.decorator_list):
            problems += _check(path, f"{cls.name}.{f.name}", _parameters(f),
                               ast.get_docstring(f))
    return problems


def _check(path: Path, name: str, params: list[str], doc: str | None) -> list[str]:
    where = f"{_rel(path)}: {name}"
    if not doc:
        return [f"{where} has no docstring"]
    given = documented(doc)
    out = [f"{where}: parameter {p!r} not in its Parameters section" for p in params
           if p not in given]
    out += [f"{where}: physical parameter {p!r} gives no unit [..]" for p in params
            if p in given and p in PHYSICAL and "[" not in given[p]]
    return out


def _functions():
    for path in _modules():
        for node in ast.walk(_tree(path)):
            if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef):
                yield path, node


def test_the_parser_reads_numpy_sections():
    doc = """Summary.

    Parameters
    ----------
    x, y : float
        positions [m]
    speed : v [m/s]

    Returns
    -------
    out : float
    """
    assert documented(ast.get_docstring(ast.parse(f'def f():\n    """{doc}"""').body[0])) == {
        "x": " float positions [m]", "y": " float positions [m]", "speed": " v [m/s]"}


def test_every_public_parameter_is_documented():
    problems = _undocumented()
    by_file: dict[str, list[str]] = {}
    for problem in problems:
        by_file.setdefault(problem.split(":")[0], []).append(problem)
    over = [p for f, found in by_file.items() if len(found) > UNDOCUMENTED.get(f, 0)
            for p in found]
    assert not over, f"{len(over)} undocumented:\n" + "\n".join(over)


def _pending(path: Path, name: str) -> bool:
    return (_rel(path), name) in PENDING


def test_no_function_is_80_lines_or_longer():
    long = [f"{_rel(p)}:{f.lineno} {f.name}: {f.end_lineno - f.lineno + 1} lines"
            for p, f in _functions() if f.end_lineno - f.lineno + 1 >= MAX_LINES
            and not _pending(p, f.name)]
    assert not long, "\n".join(long)


def test_no_function_outside_the_kernels_takes_more_than_12_parameters():
    many = [f"{_rel(p)}:{f.lineno} {f.name}: {len(_parameters(f))} parameters"
            for p, f in _functions() if len(_parameters(f)) > MAX_PARAMETERS
            and f.name not in NUMBA_KERNELS and not _pending(p, f.name)]
    assert not many, "\n".join(many)


def test_the_exempt_kernels_are_numba_kernels_of_the_engine():
    found = {f.name: (p, f) for p, f in _functions() if f.name in NUMBA_KERNELS}
    assert set(found) == NUMBA_KERNELS
    for name, (path, f) in found.items():
        assert path.parent.name == "engine", name
        assert any("njit" in ast.unparse(d) for d in f.decorator_list), name


@pytest.mark.parametrize("key", sorted(PENDING))
def test_pending_failures_still_fail(key):
    """A fixed one must leave PENDING (the list only shrinks)."""
    path, name = key
    (f,) = [f for p, f in _functions() if _rel(p) == path and f.name == name]
    assert (f.end_lineno - f.lineno + 1 >= MAX_LINES
            or len(_parameters(f)) > MAX_PARAMETERS), key
