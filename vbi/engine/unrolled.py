"""The superposition's fine grid unrolled for one layout: the same arithmetic, faster.

:func:`vbi.engine.rough.superpose` loops over a batch's sizes (modes, TMDs, axles, output
points) at run time and keeps the state in scratch arrays. Here ``rough._crossing`` and
``rough._free_phase`` are written out as Python source for one layout (a batch's
:class:`Key`): every size is unrolled and the state lives in local variables across the time
loop. Each operation is the generic code's, in the same order, so the results are
bit-identical (``tests/test_unrolled.py``) and the fine grid takes about 0.55 of the time
(docs/roughness.md). The price is a numba compile per layout (one to a few minutes, cached
on disk like the others), so :func:`vbi.engine.rough.run_rough` takes this path only for
batches of at least :data:`BATCH` scenarios and layouts whose source :func:`fits`. The
generated modules are files in :func:`cache_dir`, named by the layout and by the digest of the sources they are built from
(:mod:`vbi.jit_cache`), so a changed source never loads an old one; old ones are removed
after :data:`STALE_DAYS`.
"""

from __future__ import annotations

import hashlib
import importlib.util
import inspect
import os
import sys
import time
from pathlib import Path
from typing import NamedTuple

from vbi import jit_cache

#: the smallest batch that takes the unrolled path (its compile is paid once per layout);
#: the environment's VBI_UNROLLED_BATCH overrides it (a huge value: never)
BATCH = int(os.environ.get("VBI_UNROLLED_BATCH", "500"))
#: generated modules loaded in this process, and their sources, by key
_LOADED: dict = {}
_SOURCES: dict = {}
#: a generated module from other sources is removed this many days after it was written
STALE_DAYS = 30.0
#: the largest generated source taken (lines): the paper's car with its TMDs is 925, four
#: modes without TMDs 874, the half car with three modes 1705; the half car with ten modes
#: and the paper's TMDs (5091) had not compiled after eleven minutes
MAX_LINES = 2000


class Key(NamedTuple):
    """What the generated source depends on: the batch's kernel.Layout, its kept deck
    eigen-coordinates, the contact's convective term and the vehicle's structure.

    Parameters
    ----------
    lay : the batch's kernel.Layout (sizes and channel offsets)
    nk : eigen-coordinates of the deck
    convective : the contact's convective term
    body_dofs, lower_is_contact, susp_axle : the vehicle's, as tuples
    """

    lay: tuple
    nk: int
    convective: bool
    body_dofs: tuple
    lower_is_contact: tuple
    susp_axle: tuple


def key_of(args) -> Key | None:
    """The :class:`Key` of :func:`vbi.engine.rough.superpose`'s arguments, or None when the
    batch's decks keep different numbers of eigen-coordinates.

    Parameters
    ----------
    args : the arguments of rough.superpose (rough.superpose_inputs)
    """
    lay, _, car, convective = args[:4]
    modes = args[8]
    kept = {int(k) for k in modes.n_keep}
    if len(kept) != 1:
        return None
    return Key(lay, kept.pop(), bool(convective),
               tuple(tuple(int(v) for v in row) for row in car.body_dofs),
               tuple(bool(v) for v in car.lower_is_contact), tuple(int(v) for v in car.susp_axle))


def fits(key: Key) -> bool:
    """True when the layout's generated source is at most :data:`MAX_LINES` long (its compile
    a few minutes at most); larger layouts keep the generic fine grid.

    Parameters
    ----------
    key : the layout (:class:`Key`)
    """
    return source(key).count("\n") <= MAX_LINES


def cache_dir() -> Path:
    """Where generated modules are written: ``$VBI_CACHE_DIR/unrolled``, else
    ``$XDG_CACHE_HOME/vbi/unrolled``, else ``~/.cache/vbi/unrolled``."""
    root = os.environ.get("VBI_CACHE_DIR")
    if root:
        return Path(root) / "unrolled"
    base = os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache"
    return Path(base) / "vbi" / "unrolled"


def source(key: Key) -> str:
    """The Python source of the generated module for ``key``.

    Parameters
    ----------
    key : the layout (:class:`Key`)
    """
    hit = _SOURCES.get(key)
    if hit is None:
        from vbi.engine import rough

        wrapper = inspect.getsource(rough.superpose.py_func)
        wrapper = wrapper.replace("_crossing(b,", "crossing(b,").replace("_free_phase(b,",
                                                                         "free_phase(b,")
        hit = "\n".join([_HEADER, _crossing_source(key), _free_source(key), wrapper])
        _SOURCES[key] = hit
    return hit


def module_for(key: Key):
    """The generated module for ``key``, written to :func:`cache_dir` if new, loaded once
    per process.

    Parameters
    ----------
    key : the layout (:class:`Key`)
    """
    hit = _LOADED.get(key)
    if hit is not None:
        return hit
    text = source(key)
    digest = jit_cache.package_digest()[:16]
    name = f"rough_{digest}_{hashlib.sha256(text.encode()).hexdigest()[:16]}"
    where = cache_dir()
    where.mkdir(parents=True, exist_ok=True)
    path = where / f"{name}.py"
    if not path.exists():
        _remove_stale(where, digest)
        partial = where / f"{name}.py.{os.getpid()}"
        partial.write_text(text)
        os.replace(partial, path)  # atomic: concurrent workers write the same text
    if not any((where / "__pycache__").glob(f"{name}.superpose-*.nbi")):
        print(f"vbi: compiling the rough-road superposition for this layout (one to a few "
              f"minutes on the first run; cached in {where})", file=sys.stderr, flush=True)
    spec = importlib.util.spec_from_file_location(f"vbi_unrolled_{name}", path)
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module
    spec.loader.exec_module(module)
    _LOADED[key] = module
    return module


def _remove_stale(where: Path, digest: str) -> None:
    """Generated modules (and numba's caches of them) built from other sources and written
    more than :data:`STALE_DAYS` ago: another checkout sharing the directory keeps its own
    for a while instead of recompiling each time the two alternate."""
    cutoff = time.time() - STALE_DAYS * 86400.0
    for old in where.glob("rough_*.py"):
        if not old.name.startswith(f"rough_{digest}_") and old.stat().st_mtime < cutoff:
            old.unlink(missing_ok=True)
            for cached in (where / "__pycache__").glob(f"{old.stem}.*"):
                cached.unlink(missing_ok=True)


_HEADER = '''"""Generated by vbi.engine.unrolled for one layout: do not edit."""
import math

import numpy as np
from numba import njit

from vbi.engine.kernel import _copy_row, _track, _track_smooth
from vbi.engine.moving_force import _re as _re_dot
from vbi.engine.moving_force import linear_hold
from vbi.engine.rough import _cell_at, _free_deck, _free_deck_sample, _smooth_at, _track_even
from vbi.road import hermite_cell
'''


class _Lines:
    """Source lines at an indentation (4 spaces a level)."""

    def __init__(self):
        self.lines: list[str] = []

    def __call__(self, text: str, level: int = 1) -> None:
        self.lines.append("    " * level + text)

    def text(self) -> str:
        return "\n".join(self.lines) + "\n"


def _crossing_source(key: Key) -> str:
    """rough._crossing unrolled: the fine grid from the entry to the last exit."""
    e = _Lines()
    e.lines.append("@njit(cache=True, _nrt=False)")
    e.lines.append("def crossing(b, lay, deck, car, convective, coarse, fine, ride, roads, "
                   "modes, w):")
    _road_setup(e, key)
    _crossing_setup(e, key)
    e("for step in range(kx + 1):")
    e("t = step * hb", 2)
    _road_lookup(e, key, "step", 2)
    _shapes(e, key, 2)
    _road_part(e, key, 2)
    _smooth_or_exit(e, key, 2)
    _deck_outputs_unrolled(e, key, 2)
    _vehicle_outputs_unrolled(e, key, 2)
    _write_back(e, key)
    return e.text()


def _road_setup(e: _Lines, key: Key) -> None:
    """The scenario's road table, speed and the ride's coefficients as locals."""
    lay = key.lay
    for line in ("u = modes.index[b]", "row = roads.rows[b]", "values = roads.values",
                 "slopes = roads.slopes", "v = car.speed[b]", "ntab = row[5]", "rdx = row[2]",
                 "rfirst = int(row[4])", "rn = int(row[5])",
                 "peak, prev_s, prev_t, count = w.peak, w.prev_s, w.prev_t, w.count"):
        e(line)
    d2 = 2 * lay.d
    for i in range(d2):
        for j in range(d2):
            e(f"am_{i}_{j} = ride.a[b, {i}, {j}]")
        for a in range(lay.a):
            e(f"bd_{i}_{a} = ride.b_disp[b, {i}, {a}]")
            e(f"br_{i}_{a} = ride.b_rate[b, {i}, {a}]")


def _ride_coefficients(e: _Lines, key: Key, transition: str, hold: str) -> None:
    """The exact ride step's transition and hold as locals."""
    lay = key.lay
    d2 = 2 * lay.d
    for i in range(d2):
        for j in range(d2):
            e(f"tr_{i}_{j} = ride.{transition}[b, {i}, {j}]")
        for a in range(lay.a):
            for m in range(4):
                e(f"hd_{m}_{i}_{a} = ride.{hold}[b, {m}, {i}, {a}]")


def _crossing_setup(e: _Lines, key: Key) -> None:
    """The crossing's coefficients, gains and starting state as locals."""
    lay, nk = key.lay, key.nk
    for line in ("hb = fine.h[b]", "kx = fine.to_exit[b]", "last = coarse.n_on[b]",
                 "i_coarse = 0", "beta = deck.beta[b]", "span = math.pi / beta",
                 "rate = car.speed[b] * hb / row[2]"):
        e(line)
    for kb in range(lay.nbody):
        e(f"rms0_{kb} = w.rms[0, {kb}]")
        e(f"rms1_{kb} = w.rms[1, {kb}]")
    _ride_coefficients(e, key, "transition", "hold")
    for a in range(lay.a):
        e(f"cell0_{a} = _cell_at(row, 0.0 - car.offset[b, {a}])")
        for line in (f"wrap_{a} = 0.0", f"off_{a} = car.offset[b, {a}]",
                     f"kc_{a} = car.kc[b, {a}]", f"cc_{a} = car.cc[b, {a}]", f"on_{a} = False",
                     f"e0_{a} = w.e0[{a}]", f"ev0_{a} = w.ev0[{a}]"):
            e(line)
        for i in range(lay.d):
            e(f"ct_{a}_{i} = car.contact[b, {a}, {i}]")
        for j in range(lay.n):
            e(f"shape_{a}_{j} = 0.0")
            e(f"slope_{a}_{j} = 0.0")
        for name in ("r0", "v0", "r1", "v1", "e1", "ev1"):
            e(f"{name}_{a} = 0.0")
    for i in range(2 * lay.d):
        e(f"xr_{i} = w.xr[{i}]")
        e(f"xc_{i} = w.xc[{i}]")
    for k in range(nk):
        for line in (f"el_{k} = w.el[{k}]", f"qr_{k} = w.qr[{k}]", f"qc_{k} = w.qc[{k}]",
                     f"car_r_{k} = w.carry_r[{k}]", f"car_c_{k} = w.carry_c[{k}]",
                     f"q_{k} = 0j"):
            e(line)
        for j in range(lay.n):
            for part in ("real", "imag"):
                tag = part[0]
                e(f"h0{tag}_{k}_{j} = w.hold0[{k}, {j}].{part}")
                e(f"h1{tag}_{k}_{j} = w.hold1[{k}, {j}].{part}")
    _gains(e, key)


def _gains(e: _Lines, key: Key) -> None:
    """The deck's output gains (complex, as real and imaginary parts) and mode shapes."""
    lay, nk = key.lay, key.nk
    for name, rows, array in (("gs", 2 * lay.n + 2 * lay.m, "modes.state[u]"),
                              ("gd", lay.p, "modes.disp[u]"), ("gr", lay.p, "modes.rate[u]"),
                              ("ga", lay.p, "modes.acc[u]"), ("st", lay.m, "modes.stroke[u]"),
                              ("sr", lay.m, "modes.stroke_rate[u]")):
        for r in range(rows):
            for k in range(nk):
                e(f"{name}r_{r}_{k} = {array}[{r}, {k}].real")
                e(f"{name}i_{r}_{k} = {array}[{r}, {k}].imag")
    for pt in range(lay.p):
        for j in range(lay.n):
            e(f"gf_{pt}_{j} = modes.force_acc[u][{pt}, {j}]")
            e(f"phi_{pt}_{j} = deck.phi_pts[b][{pt}, {j}]")
    for i in range(lay.m):
        for j in range(lay.n):
            e(f"pht_{i}_{j} = deck.phi_t[b][{i}, {j}]")
    for s in range(lay.s):
        for i in range(lay.d):
            e(f"up_{s}_{i} = car.upper[b, {s}, {i}]")
            e(f"lw_{s}_{i} = car.lower[b, {s}, {i}]")


def _road_lookup(e: _Lines, key: Key, step: str, level: int) -> None:
    """rough._road_cells: the road under each axle ``step`` fine steps on."""
    for a in range(key.lay.a):
        e(f"p = cell0_{a} + {step} * rate - wrap_{a}", level)
        e("while p >= ntab:", level)
        e(f"wrap_{a} += ntab", level + 1)
        e("p -= ntab", level + 1)
        e("jc = int(p)", level)
        e(f"r1_{a}, dr = hermite_cell(rdx, rfirst, rn, values, slopes, jc, p - jc)", level)
        e(f"v1_{a} = dr * v", level)


def _shapes(e: _Lines, key: Key, level: int) -> None:
    """rough._road_inputs' axles on the span, mode shapes and slopes (Chebyshev)."""
    for a in range(key.lay.a):
        e(f"xa = v * t - off_{a}", level)
        e(f"on_{a} = step <= kx and 0.0 <= xa <= span", level)
        e(f"if on_{a}:", level)
        for line in ("s1 = math.sin(beta * xa)", "c1 = math.cos(beta * xa)",
                     "s_prev, c_prev, s_j, c_j = 0.0, 1.0, s1, c1"):
            e(line, level + 1)
        for j in range(key.lay.n):
            e(f"shape_{a}_{j} = s_j", level + 1)
            e(f"slope_{a}_{j} = ({j} + 1) * beta * c_j", level + 1)
            e("s_prev, s_j = s_j, 2.0 * c1 * s_j - s_prev", level + 1)
            e("c_prev, c_j = c_j, 2.0 * c1 * c_j - c_prev", level + 1)


def _ride_step(e: _Lines, key: Key, x: str, inputs: tuple, level: int, guard: bool) -> None:
    """rough._ride_step on the locals ``x``_i with inputs (u0, du0, u1, du1)."""
    lay = key.lay
    d2 = 2 * lay.d
    u0, du0, u1, du1 = inputs
    if guard:
        e("if step > 0:", level)
        level += 1
    for i in range(d2):
        e("acc = 0.0", level)
        for j in range(d2):
            e(f"acc += tr_{i}_{j} * {x}_{j}", level)
        for a in range(lay.a):
            e(f"acc += hd_0_{i}_{a} * {u0}_{a} + hd_1_{i}_{a} * {du0}_{a} + hd_2_{i}_{a} * "
              f"{u1}_{a} + hd_3_{i}_{a} * {du1}_{a}", level)
        e(f"tmp_{i} = acc", level)
    for i in range(d2):
        e(f"{x}_{i} = tmp_{i}", level)


def _deck_forces(e: _Lines, key: Key, x: str, u: str, du: str, force: str, level: int) -> None:
    """rough._deck_forces into the locals ``force``_j."""
    lay = key.lay
    for j in range(lay.n):
        e(f"{force}_{j} = 0.0", level)
    for a in range(lay.a):
        e(f"if on_{a} and kc_{a} != 0.0:", level)
        e("pp = 0.0", level + 1)
        e("pd = 0.0", level + 1)
        for i in range(lay.d):
            e(f"pp += ct_{a}_{i} * {x}_{i}", level + 1)
            e(f"pd += ct_{a}_{i} * {x}_{lay.d + i}", level + 1)
        e(f"fa = kc_{a} * (pp - {u}_{a}) + cc_{a} * (pd - {du}_{a})", level + 1)
        for j in range(lay.n):
            e(f"{force}_{j} += shape_{a}_{j} * fa", level + 1)


def _deck_step(e: _Lines, key: Key, q: str, carry: str, force: str, level: int) -> None:
    """rough._deck_step on the locals ``q``_k."""
    for k in range(key.nk):
        for line in ("p_re = 0.0", "p_im = 0.0", "c_re = 0.0", "c_im = 0.0"):
            e(line, level)
        for j in range(key.lay.n):
            e(f"p_re += h1r_{k}_{j} * {force}_{j}", level)
            e(f"p_im += h1i_{k}_{j} * {force}_{j}", level)
            e(f"c_re += h0r_{k}_{j} * {force}_{j}", level)
            e(f"c_im += h0i_{k}_{j} * {force}_{j}", level)
        e("if step > 0:", level)
        e(f"{q}_{k} = el_{k} * {q}_{k} + {carry}_{k} + complex(p_re, p_im)", level + 1)
        e(f"{carry}_{k} = complex(c_re, c_im)", level)


def _re_dot(e: _Lines, key: Key, gain: str, row: int, q: str, level: int) -> None:
    """moving_force._re into the local ``acc``."""
    e("acc = 0.0", level)
    for k in range(key.nk):
        e(f"acc += {gain}r_{row}_{k} * {q}_{k}.real - {gain}i_{row}_{k} * {q}_{k}.imag", level)


def _road_part(e: _Lines, key: Key, level: int) -> None:
    """rough._road_part: the ride, the deck it drives, the first feedback term."""
    lay = key.lay
    _ride_step(e, key, "xr", ("r0", "v0", "r1", "v1"), level, True)
    _deck_forces(e, key, "xr", "r1", "v1", "fr", level)
    _deck_step(e, key, "qr", "car_r", "fr", level)
    for j in range(lay.n):
        _re_dot(e, key, "gs", j, "qr", level)
        e(f"etar_{j} = acc", level)
        _re_dot(e, key, "gs", lay.n + j, "qr", level)
        e(f"etard_{j} = acc", level)
    for a in range(lay.a):
        e(f"e1_{a} = 0.0", level)
        e(f"ev1_{a} = 0.0", level)
        e(f"if on_{a}:", level)
        for j in range(lay.n):
            e(f"e1_{a} += shape_{a}_{j} * etar_{j}", level + 1)
            e(f"ev1_{a} += shape_{a}_{j} * etard_{j}", level + 1)
            if key.convective:
                e(f"ev1_{a} += v * slope_{a}_{j} * etar_{j}", level + 1)
    _ride_step(e, key, "xc", ("e0", "ev0", "e1", "ev1"), level, True)
    _deck_forces(e, key, "xc", "e1", "ev1", "fc", level)
    _deck_step(e, key, "qc", "car_c", "fc", level)
    for a in range(lay.a):
        for now, then in (("r0", "r1"), ("v0", "v1"), ("e0", "e1"), ("ev0", "ev1")):
            e(f"{now}_{a} = {then}_{a}", level)


def _smooth_or_exit(e: _Lines, key: Key, level: int) -> None:
    """The smooth state at t, or at the exit the smooth run's state joining the road part."""
    lay = key.lay
    e("if step < kx:", level)
    e("i_coarse = _smooth_at(b, t, i_coarse, coarse, w)", level + 1)
    e("else:", level)
    for k in range(key.nk):
        e(f"qc_{k} += modes.q_exit[b, {k}]", level + 1)
    for i in range(2 * lay.d):
        e(f"xr_{i} += coarse.state[coarse.row[b], last, {lay.q + i}]", level + 1)
    e("w.sm[:] = 0.0", level + 1)
    e("w.smd[:] = 0.0", level + 1)
    e("sm = w.sm", level)
    e("smd = w.smd", level)
    for k in range(key.nk):
        e(f"q_{k} = qr_{k} + qc_{k}", level)


def _deck_outputs_unrolled(e: _Lines, key: Key, level: int) -> None:
    """rough._deck_outputs with the forces' direct term."""
    lay = key.lay
    n = lay.n
    for pt in range(lay.p):
        for name in ("smooth_d", "smooth_r", "smooth_a"):
            e(f"{name} = 0.0", level)
        for j in range(n):
            e(f"smooth_d += phi_{pt}_{j} * sm[{j}]", level)
            e(f"smooth_r += phi_{pt}_{j} * sm[{n + j}]", level)
            e(f"smooth_a += phi_{pt}_{j} * smd[{n + j}]", level)
        for gain, name, smooth in (("gd", "disp", " + smooth_d"), ("gr", "rate_", " + smooth_r"),
                                   ("ga", "dacc", "")):
            _re_dot(e, key, gain, pt, "q", level)
            e(f"{name} = acc{smooth}", level)
        for j in range(n):
            e(f"dacc += gf_{pt}_{j} * (fr_{j} + fc_{j})", level)
        e("dacc += smooth_a", level)
        e(f"_track_smooth({lay.c_disp + pt}, disp, rate_, t, peak, prev_s, prev_t, count)", level)
        e(f"_track({lay.c_acc + pt}, dacc, t, peak, prev_s, prev_t, count)", level)
    for i in range(lay.m):
        e(f"smooth_s = sm[{lay.z + i}]", level)
        e(f"smooth_v = sm[{lay.zd + i}]", level)
        for j in range(n):
            e(f"smooth_s -= pht_{i}_{j} * sm[{j}]", level)
            e(f"smooth_v -= pht_{i}_{j} * sm[{n + j}]", level)
        _re_dot(e, key, "st", i, "q", level)
        e("stroke = acc + smooth_s", level)
        _re_dot(e, key, "sr", i, "q", level)
        e("srate = acc + smooth_v", level)
        e(f"_track_smooth({lay.c_tmd + i}, stroke, srate, t, peak, prev_s, prev_t, count)", level)


def _rates(e: _Lines, key: Key, out: str, x: str, u: str, du: str, level: int) -> None:
    """rough._rate's acceleration rows (the only ones read) into ``out``_i."""
    lay = key.lay
    for i in range(lay.d, 2 * lay.d):
        e("acc = 0.0", level)
        for j in range(2 * lay.d):
            e(f"acc += am_{i}_{j} * {x}_{j}", level)
        for a in range(lay.a):
            e(f"acc += bd_{i}_{a} * {u}_{a} + br_{i}_{a} * {du}_{a}", level)
        e(f"{out}_{i} = acc", level)


def _vehicle_outputs_unrolled(e: _Lines, key: Key, level: int) -> None:
    """rough._vehicle_outputs and the crossing's rms integral."""
    lay = key.lay
    d = lay.d
    for i in range(d, 2 * d):  # the rate of both rides' sum under their inputs' sums
        e("acc = 0.0", level)
        for j in range(2 * d):
            e(f"acc += am_{i}_{j} * (xr_{j} + xc_{j})", level)
        for a in range(lay.a):
            e(f"acc += bd_{i}_{a} * (r1_{a} + e1_{a}) + br_{i}_{a} * (v1_{a} + ev1_{a})", level)
        e(f"xd_{i} = acc", level)
    for i in range(d):
        e(f"veh_{i} = xr_{i} + xc_{i} + sm[{lay.q + i}]", level)
        e(f"veh_{d + i} = xr_{d + i} + xc_{d + i} + sm[{lay.qd + i}]", level)
        e(f"vacc_{i} = xd_{d + i} + smd[{lay.qd + i}]", level)
    for dof, channel in _body_channels(key):
        e(f"_track_smooth({channel}, veh_{dof}, veh_{d + dof}, t, peak, prev_s, prev_t, count)",
          level)
        e(f"_track({channel + 1}, vacc_{dof}, t, peak, prev_s, prev_t, count)", level)
    for s in range(lay.s):
        e("y = 0.0", level)
        e("lo = 0.0", level)
        for i in range(d):
            e(f"y += up_{s}_{i} * veh_{i}", level)
            e(f"lo += lw_{s}_{i} * veh_{i}", level)
        if key.lower_is_contact[s]:
            a = key.susp_axle[s]
            e(f"lo = r1_{a}", level)
            e(f"if on_{a}:", level)
            _deck_under(e, key, a, level + 1)
            e("lo += acc + smooth", level + 1)
        e(f"_track({lay.c_stroke + s}, y - lo, t, peak, prev_s, prev_t, count)", level)
    for kb in range(lay.nbody):
        e(f"sq = vacc_{key.body_dofs[kb][0]} ** 2", level)
        e("if step > 0:", level)
        e(f"rms0_{kb} += 0.5 * (rms1_{kb} + sq) * hb", level + 1)
        e(f"rms1_{kb} = sq", level)


def _deck_under(e: _Lines, key: Key, a: int, level: int) -> None:
    """rough._deck_under for axle a: its q part into ``acc``, its smooth part ``smooth``."""
    n = key.lay.n
    e("acc = 0.0", level)
    for k in range(key.nk):
        e("g_re = 0.0", level)
        e("g_im = 0.0", level)
        for j in range(n):
            e(f"g_re += shape_{a}_{j} * gsr_{j}_{k}", level)
            e(f"g_im += shape_{a}_{j} * gsi_{j}_{k}", level)
        e(f"acc += g_re * q_{k}.real - g_im * q_{k}.imag", level)
    e("smooth = 0.0", level)
    for j in range(n):
        e(f"smooth += shape_{a}_{j} * sm[{j}]", level)


def _body_channels(key: Key) -> list[tuple[int, int]]:
    """(degree of freedom, displacement channel) of each body's bounce and pitch."""
    lay = key.lay
    return [(dof, lay.c_body + 4 * kb + 2 * side)
            for kb in range(lay.nbody) for side in range(2)
            if (dof := key.body_dofs[kb][side]) >= 0]


def _write_back(e: _Lines, key: Key) -> None:
    """What the free phase and the wrapper read from the scratch after the crossing."""
    lay = key.lay
    for i in range(2 * lay.d):
        e(f"w.xr[{i}] = xr_{i}")
        e(f"w.xc[{i}] = xc_{i}")
    for k in range(key.nk):
        e(f"w.q[{k}] = q_{k}")
        e(f"w.qr[{k}] = qr_{k}")
        e(f"w.qc[{k}] = qc_{k}")
    for a in range(lay.a):
        for name in ("r0", "v0", "r1", "v1"):
            e(f"w.{name}[{a}] = {name}_{a}")
    for kb in range(lay.nbody):
        e(f"w.rms[0, {kb}] = rms0_{kb}")
        e(f"w.rms[1, {kb}] = rms1_{kb}")


def _free_source(key: Key) -> str:
    """rough._free_phase unrolled: after the last exit, the vehicle rides the road alone."""
    lay = key.lay
    e = _Lines()
    e.lines.append("@njit(cache=True, _nrt=False)")
    e.lines.append("def free_phase(b, lay, deck, car, fine, ride, roads, modes, w):")
    _road_setup(e, key)
    _ride_coefficients(e, key, "transition_free", "hold_free")
    for line in ("hb = fine.h_free[b]", "kx = fine.to_exit[b]", "t_exit = kx * fine.h[b]",
                 "stride = max(1, int(fine.dt_free[b] / hb))", "since = 0",
                 "rate = v * hb / row[2]", "last = fine.n_total[b]"):
        e(line)
    for i in range(2 * lay.d):
        e(f"xr_{i} = w.xr[{i}] + w.xc[{i}]")
    for a in range(lay.a):
        e(f"cell0_{a} = _cell_at(row, v * t_exit - car.offset[b, {a}])")
        e(f"wrap_{a} = 0.0")
        e(f"r0_{a} = w.r0[{a}]")
        e(f"v0_{a} = w.v0[{a}]")
    e("for step in range(kx + 1, last + 1):")
    e("t = t_exit + (step - kx) * hb", 2)
    e("k = step - kx", 2)
    _road_lookup(e, key, "k", 2)
    _ride_step(e, key, "xr", ("r0", "v0", "r1", "v1"), 2, False)
    for a in range(lay.a):
        e(f"r0_{a} = r1_{a}", 2)
        e(f"v0_{a} = v1_{a}", 2)
    _rates(e, key, "xd", "xr", "r1", "v1", 2)
    for dof, channel in _body_channels(key):
        e(f"_track_smooth({channel}, xr_{dof}, xr_{lay.d + dof}, t, peak, prev_s, prev_t, "
          "count)", 2)
        e("if step > kx + 1:", 2)  # the exit's three samples are unevenly spaced
        e(f"_track_even({channel + 1}, xd_{lay.d + dof}, peak, prev_s)", 3)
        e("else:", 2)
        e(f"_track({channel + 1}, xd_{lay.d + dof}, t, peak, prev_s, prev_t, count)", 3)
    e("since += 1", 2)
    e("if since == stride or step == last:", 2)
    e("_free_deck_sample(b, u, t, since * hb, lay, deck, modes, w)", 3)
    e("since = 0", 3)
    for i in range(2 * lay.d):
        e(f"w.xr[{i}] = xr_{i}")
    return e.text()
