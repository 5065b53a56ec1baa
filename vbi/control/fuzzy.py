"""The paper's fuzzy logic controller (Section 3, Table 2) as a fast, verified surface.

Everything here lives on **normalised universes** [-1, 1]. The engine scales physical
signals in and out::

    U = force_scale * S(clip(e / error_scale), clip(de / rate_scale)),  |U| <= force_limit

where ``S`` is the Mamdani surface of this module. Three layers, each checked against the
one before it (``tests/test_fuzzy.py``):

1. :func:`build_control_system` - the reference, a ``skfuzzy.control.ControlSystem``
   (Mamdani: min AND, min implication, max aggregation, centroid defuzzification).
2. :func:`mamdani_surface` - the same inference vectorised with numpy, using the same
   universe discretisation and the same output-universe upsampling as scikit-fuzzy, so it
   agrees with ``ControlSystemSimulation.compute()`` to rounding (~1e-15).
3. :func:`tabulate` / :meth:`FuzzySurface.evaluate` - a cached table of (2) on a uniform
   grid and its bilinear interpolant; this is what the numba engine copies.
"""

from __future__ import annotations

import functools
import itertools
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from vbi.errors import ConfigError, check_keys

if TYPE_CHECKING:  # skfuzzy is imported lazily: the fast path does not need it
    from skfuzzy.control import ControlSystem

__all__ = [
    "DEFAULT_N_ERROR",
    "DEFAULT_N_RATE",
    "DEFAULT_RESOLUTION",
    "ERROR_TERMS",
    "FORCE_TERMS",
    "RATE_TERMS",
    "RULE_TABLE",
    "UNUSED_FORCE_TERMS",
    "FuzzyMembership",
    "FuzzySurface",
    "build_control_system",
    "mamdani_surface",
    "surface_max_slopes",
    "tabulate",
]

Triple = tuple[float, float, float]

ERROR_TERMS: tuple[str, ...] = ("XNB", "XNS", "XZ", "XPS", "XPB")
RATE_TERMS: tuple[str, ...] = ("VN", "VZ", "VP")
# Nine output MFs in ascending order. Table 2 uses seven; UNVS / UPVS ("very small")
# sit between UNS and UZ / UZ and UPS and are defined but fired by no rule.
FORCE_TERMS: tuple[str, ...] = (
    "UNB", "UNM", "UNS", "UNVS", "UZ", "UPVS", "UPS", "UPM", "UPB",
)  # fmt: skip
UNUSED_FORCE_TERMS: tuple[str, ...] = ("UNVS", "UPVS")

# Paper Table 2: rows e = XNB..XPB, columns de/dt = VN, VZ, VP.
RULE_TABLE: dict[str, tuple[str, str, str]] = {
    "XNB": ("UNB", "UNM", "UNS"),
    "XNS": ("UNM", "UNS", "UZ"),
    "XZ": ("UNS", "UZ", "UPS"),
    "XPS": ("UZ", "UPS", "UPM"),
    "XPB": ("UPS", "UPM", "UPB"),
}

# Samples per universe in the scikit-fuzzy system (step 0.01; multiples of 0.01 are nodes).
DEFAULT_RESOLUTION = 201
# Table nodes per axis: h = 1/300, so every multiple of 0.01 (the default breakpoints at
# multiples of 0.25 / 0.5, and any two-decimal breakpoint) is a node. Bilinear error vs
# scikit-fuzzy <= 0.09 % of the output range (measured, docs/fuzzy.md); 2.9 MB table.
DEFAULT_N_ERROR = 601
DEFAULT_N_RATE = 601

_VARIABLES: dict[str, tuple[str, ...]] = {
    "error": ERROR_TERMS,
    "rate": RATE_TERMS,
    "force": FORCE_TERMS,
}


def _even_triangles(n: int) -> tuple[Triple, ...]:
    """``n`` evenly spaced triangles on [-1, 1] with shoulders at the universe edges."""
    peaks = [-1.0 + 2.0 * i / (n - 1) for i in range(n)]
    out = []
    for i, b in enumerate(peaks):
        a = peaks[max(i - 1, 0)]
        c = peaks[min(i + 1, n - 1)]
        out.append((float(a), float(b), float(c)))
    return tuple(out)


_DEFAULTS: dict[str, tuple[Triple, ...]] = {
    "error": _even_triangles(len(ERROR_TERMS)),  # XNB = (-1, -1, -0.5), XNS = (-1, -0.5, 0), ...
    "rate": _even_triangles(len(RATE_TERMS)),  # VN = (-1, -1, 0), VZ = (-1, 0, 1), VP
    "force": _even_triangles(len(FORCE_TERMS)),  # UNB = (-1, -1, -0.75), ..., UPB
}


def _check_triple(key: str, value: object) -> Triple:
    """Validate one MF triple (a, b, c); return it as floats."""
    if isinstance(value, np.ndarray):
        value = value.tolist()
    if not isinstance(value, Sequence) or isinstance(value, str | bytes):
        raise ConfigError(key, value, "must be a triple [a, b, c]")
    if len(value) != 3:
        raise ConfigError(key, value, f"must have exactly 3 entries (a, b, c), got {len(value)}")
    if any(isinstance(v, bool) or not isinstance(v, int | float | np.number) for v in value):
        raise ConfigError(key, value, "entries must be numbers")
    a, b, c = (float(v) for v in value)
    if not all(math.isfinite(v) and -1.0 <= v <= 1.0 for v in (a, b, c)):
        raise ConfigError(key, value, "entries must lie in the normalised universe [-1, 1]")
    if not (a <= b <= c):
        raise ConfigError(key, value, "must be ordered a <= b <= c")
    if not a < c:
        raise ConfigError(key, value, "must have non-zero width (a < c)")
    return (a, b, c)


def _check_coverage(key: str, triples: tuple[Triple, ...]) -> None:
    """Raise unless some MF of an input variable is > 0 everywhere on [-1, 1].

    A gap would leave a region where no rule fires and the Mamdani output is undefined.
    The max of triangles is piecewise linear with kinks at the breakpoints, so checking the
    breakpoints and the midpoints between consecutive breakpoints is exhaustive.
    """
    pts = sorted({-1.0, 1.0, *(v for t in triples for v in t)})
    probe = pts + [0.5 * (p + q) for p, q in itertools.pairwise(pts)]
    for x in probe:
        if not any(_tri(x, t) > 0.0 for t in triples):
            raise ConfigError(
                key,
                {n: list(t) for n, t in zip(_names_for(key), triples, strict=True)},
                f"membership functions leave x = {x:g} uncovered (no rule would fire)",
            )


def _names_for(key: str) -> tuple[str, ...]:
    return _VARIABLES[key.rsplit(".", 1)[-1]]


def _tri(x: float, t: Triple) -> float:
    """Continuous triangle, with scikit-fuzzy's convention mu(b) = 1 for shoulders."""
    a, b, c = t
    if x == b:
        return 1.0
    if a < x < b:
        return (x - a) / (b - a)
    if b < x < c:
        return (c - x) / (c - b)
    return 0.0


@dataclass(frozen=True)
class FuzzyMembership:
    """Triangular MF parameters on normalised universes [-1, 1].

    Each field is a tuple of (a, b, c) triples in the fixed term order of
    :data:`ERROR_TERMS`, :data:`RATE_TERMS` and :data:`FORCE_TERMS`. Hashable, so it can key
    caches. Defaults: evenly spaced triangles with shoulders at the universe edges.

    Parameters
    ----------
    error : five MFs XNB, XNS, XZ, XPS, XPB of the normalised error e.
    rate : three MFs VN, VZ, VP of the normalised error rate de/dt.
    force : nine MFs UNB, UNM, UNS, UNVS, UZ, UPVS, UPS, UPM, UPB of the output [-1, 1];
        UNVS and UPVS are not used by Table 2.
    """

    error: tuple[Triple, ...] = _DEFAULTS["error"]
    rate: tuple[Triple, ...] = _DEFAULTS["rate"]
    force: tuple[Triple, ...] = _DEFAULTS["force"]

    def __post_init__(self) -> None:
        self._validate("controller.membership")

    def _validate(self, prefix: str) -> None:
        for var, names in _VARIABLES.items():
            triples = getattr(self, var)
            key = f"{prefix}.{var}"
            if len(triples) != len(names):
                raise ConfigError(key, triples, f"needs {len(names)} MFs {list(names)}")
            checked = tuple(
                _check_triple(f"{key}.{n}", t) for n, t in zip(names, triples, strict=True)
            )
            object.__setattr__(self, var, checked)
            if var != "force":
                _check_coverage(key, checked)

    @classmethod
    def from_mapping(
        cls, mapping: Mapping[str, object] | None, prefix: str = "controller.membership"
    ) -> FuzzyMembership:
        """Build from a nested mapping ``{"error": {"XNS": [-1, -0.5, 0]}, ...}``.

        Parameters
        ----------
        mapping : variable -> term -> [a, b, c]; None or empty for the defaults
        prefix : config key named in errors

        Missing variables / terms take the defaults. Unknown variable or term names and
        malformed triples raise :class:`~vbi.errors.ConfigError` naming ``prefix.var.TERM``.
        """
        if mapping is None:
            mapping = {}
        if not isinstance(mapping, Mapping):
            raise ConfigError(prefix, mapping, "must be a mapping of variable -> {term: [a, b, c]}")
        check_keys(prefix, mapping, _VARIABLES,
                   f"unknown variable; expected one of {list(_VARIABLES)}")
        fields: dict[str, tuple[Triple, ...]] = {}
        for var, names in _VARIABLES.items():
            given = mapping.get(var, {})
            key = f"{prefix}.{var}"
            if given is None:
                given = {}
            if not isinstance(given, Mapping):
                raise ConfigError(key, given, "must be a mapping of term -> [a, b, c]")
            check_keys(key, given, names, f"unknown MF name; expected one of {list(names)}")
            fields[var] = tuple(
                _check_triple(f"{key}.{n}", given[n]) if n in given else d
                for n, d in zip(names, _DEFAULTS[var], strict=True)
            )
            if var != "force":
                _check_coverage(key, fields[var])
        return cls(**fields)

    def term(self, variable: str, name: str) -> Triple:
        """The (a, b, c) triple of MF ``name`` of ``variable`` ("error", "rate", "force").

        Parameters
        ----------
        variable : ``error``, ``rate`` or ``force``
        name : the term (e.g. ``XNS``)
        """
        return getattr(self, variable)[_VARIABLES[variable].index(name)]

    def as_mapping(self) -> dict[str, dict[str, list[float]]]:
        """Nested plain dict, the inverse of :meth:`from_mapping`."""
        return {
            var: {n: list(t) for n, t in zip(names, getattr(self, var), strict=True)}
            for var, names in _VARIABLES.items()
        }


def _check_resolution(key: str, n: object) -> int:
    if isinstance(n, bool) or not isinstance(n, int | np.integer) or n < 3 or n % 2 == 0:
        raise ConfigError(key, n, "must be an odd integer >= 3 (so that 0 is a node)")
    return int(n)


def _universe(n: int) -> np.ndarray:
    """``n`` (odd) uniform nodes on [-1, 1]; exactly symmetric, 0 and +-1 exact."""
    m = (n - 1) // 2
    return (np.arange(n, dtype=np.float64) - m) / m


def _trimf(x: np.ndarray, abc: Triple) -> np.ndarray:
    """scikit-fuzzy's ``trimf`` (same arithmetic), without importing skfuzzy."""
    a, b, c = abc
    y = np.zeros(len(x))
    if a != b:
        idx = np.nonzero((a < x) & (x < b))[0]
        y[idx] = (x[idx] - a) / float(b - a)
    if b != c:
        idx = np.nonzero((b < x) & (x < c))[0]
        y[idx] = (c - x[idx]) / float(c - b)
    y[np.nonzero(x == b)] = 1.0
    return y


def build_control_system(
    membership: FuzzyMembership,
    resolution: int = DEFAULT_RESOLUTION,
    include_unused: bool = True,
) -> ControlSystem:
    """The reference scikit-fuzzy Mamdani controller of Table 2.

    Parameters
    ----------
    membership : MF parameters on [-1, 1].
    resolution : samples per universe (odd); all three universes are
        ``linspace(-1, 1, resolution)`` (built so that 0 and +-1 are exact).
    include_unused : also define the output MFs UNVS / UPVS that no rule uses. They never
        change the result, but scikit-fuzzy 0.5 crashes on *array* inputs when a
        consequent has a term no rule fires (``TypeError: 'NoneType' object is not
        subscriptable`` in ``find_memberships_nd``; upstream PR #341). Pass ``False`` to
        batch-evaluate ``ControlSystemSimulation`` with numpy arrays.

    Returns
    -------
    skfuzzy.control.ControlSystem
        Antecedents ``"error"``, ``"rate"``; consequent ``"force"``. Inference is spelled
        out rather than left to defaults: AND = ``np.fmin``, OR = ``np.fmax``, implication
        = min (clipping; scikit-fuzzy's only choice), aggregation = ``np.fmax``,
        defuzzification = ``"centroid"``.
    """
    import skfuzzy as fuzz
    from skfuzzy import control as ctrl
    from skfuzzy.control.antecedent_consequent import accumulation_max

    n = _check_resolution("controller.resolution", resolution)
    u = _universe(n)
    error = ctrl.Antecedent(u, "error")
    rate = ctrl.Antecedent(u, "rate")
    force = ctrl.Consequent(u, "force", defuzzify_method="centroid")
    force.accumulation_method = accumulation_max
    for var, names in ((error, ERROR_TERMS), (rate, RATE_TERMS), (force, FORCE_TERMS)):
        triples = getattr(membership, var.label)
        for name, abc in zip(names, triples, strict=True):
            if include_unused or name not in UNUSED_FORCE_TERMS:
                var[name] = fuzz.trimf(u, list(abc))
    rules = [
        ctrl.Rule(
            error[e_name] & rate[r_name],
            force[out],
            label=f"{e_name}_{r_name}",
            and_func=np.fmin,
            or_func=np.fmax,
        )
        for e_name, row in RULE_TABLE.items()
        for r_name, out in zip(RATE_TERMS, row, strict=True)
    ]
    return ctrl.ControlSystem(rules)


@functools.lru_cache(maxsize=32)
def _compiled(membership: FuzzyMembership, resolution: int) -> tuple:
    """Sampled MFs and rule wiring, shared by every :func:`mamdani_surface` call."""
    u = _universe(_check_resolution("controller.resolution", resolution))
    mf_e = np.array([_trimf(u, t) for t in membership.error])
    mf_r = np.array([_trimf(u, t) for t in membership.rate])
    used = [n for n in FORCE_TERMS if n not in UNUSED_FORCE_TERMS]
    mf_u = np.array([_trimf(u, membership.term("force", n)) for n in used])
    # rules[k] = list of (error index, rate index) pairs whose consequent is used[k]
    rules: list[list[tuple[int, int]]] = [[] for _ in used]
    for i, e_name in enumerate(ERROR_TERMS):
        for j, out in enumerate(RULE_TABLE[e_name]):
            rules[used.index(out)].append((i, j))
    # Node range [lo, hi) outside which each output MF is zero.
    support = []
    for mf in mf_u:
        nz = np.nonzero(mf)[0]
        support.append((int(nz[0]), int(nz[-1]) + 1) if nz.size else (0, 0))
    # np.interp's per-cell slopes, and trapezoid weights such that for node values y the
    # piecewise-linear area is y @ w_area and the first moment y @ w_moment.
    dx = np.diff(u)
    slopes = np.diff(mf_u, axis=1) / dx
    w_area = np.zeros_like(u)
    w_moment = np.zeros_like(u)
    w_area[:-1] += 0.5 * dx
    w_area[1:] += 0.5 * dx
    w_moment[:-1] += 0.5 * dx * u[:-1] + dx * dx / 6.0
    w_moment[1:] += 0.5 * dx * u[:-1] + dx * dx / 3.0
    for arr in (u, mf_e, mf_r, mf_u, slopes, w_area, w_moment):
        arr.setflags(write=False)
    return u, mf_e, mf_r, mf_u, tuple(support), slopes, w_area, w_moment, rules


def _crossings(x: np.ndarray, mf: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Vectorised ``skfuzzy.fuzzymath.fuzzy_ops._interp_universe_fast`` for a unimodal MF.

    Returns shape (len(y), 2): the universe points where the sampled MF crosses level y
    (transitions of ``mf >= y``, or ``mf > y`` when y == 0), same formula as scikit-fuzzy.
    Missing crossings are filled with ``x[0]`` (already a node, so the union is unchanged).
    """
    m = len(x)
    p = int(np.argmax(mf))
    rise = mf[: p + 1]  # non-decreasing
    fall_rev = mf[p:][::-1]  # non-decreasing
    zero = y == 0.0
    lo = np.where(
        zero, np.searchsorted(rise, y, side="right"), np.searchsorted(rise, y, side="left")
    )
    cnt = len(fall_rev) - np.where(
        zero, np.searchsorted(fall_rev, y, side="right"), np.searchsorted(fall_rev, y, side="left")
    )
    hi = p + cnt - 1  # mask is the index interval [lo, hi] (empty if lo > hi)
    nonempty = lo <= hi
    out = np.full((len(y), 2), x[0])
    for col, idx, ok in ((0, lo - 1, nonempty & (lo > 0)), (1, hi, nonempty & (hi < m - 1))):
        i = np.clip(idx, 0, m - 2)
        xc = x[i] + (y - mf[i]) * (x[i + 1] - x[i]) / (mf[i + 1] - mf[i])
        out[:, col] = np.where(ok, xc, x[0])
    return out


def _segments(
    x1: np.ndarray, x2: np.ndarray, y1: np.ndarray, y2: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Area and first moment of the trapezoids under a piecewise-linear MF (exact)."""
    dx = x2 - x1
    area = 0.5 * dx * (y1 + y2)
    return area, x1 * area + dx * dx * (y1 + 2.0 * y2) / 6.0


def _mamdani_flat(e: np.ndarray, de: np.ndarray, compiled: tuple) -> np.ndarray:
    u, mf_e, mf_r, mf_u, support, slopes, w_area, w_moment, rules = compiled
    n_pts, m = e.size, len(u)
    # Fuzzify (np.interp on the sampled MFs, as skfuzzy's interp_membership).
    mu_e = np.array([np.interp(e, u, mf, left=0.0, right=0.0) for mf in mf_e])
    mu_r = np.array([np.interp(de, u, mf, left=0.0, right=0.0) for mf in mf_r])
    # Rule strengths (min AND), cut of each used output term (max over its rules).
    cuts = np.empty((len(rules), n_pts))
    for k, pairs in enumerate(rules):
        c = np.fmin(mu_e[pairs[0][0]], mu_r[pairs[0][1]])
        for i, j in pairs[1:]:
            c = np.fmax(c, np.fmin(mu_e[i], mu_r[j]))
        cuts[k] = c
    # Aggregated output MF = max over terms of min(cut, term) (min implication, max
    # aggregation), on skfuzzy's upsampled universe: the nodes plus the points where each
    # clipped term crosses its cut. At nodes the sampled MFs are exact and a term is zero
    # outside its support, so only the support is touched.
    xc = np.concatenate([_crossings(u, mf, cuts[k]) for k, mf in enumerate(mf_u)], axis=1)
    xc.sort(axis=1)
    cell = np.clip(np.searchsorted(u, xc, side="right") - 1, 0, m - 2)
    offset = xc - u[cell]
    agg_nodes = np.zeros((n_pts, m))
    agg_cross = np.zeros_like(xc)
    for k, (mf, (lo, hi)) in enumerate(zip(mf_u, support, strict=True)):
        ck = cuts[k][:, None]
        view = agg_nodes[:, lo:hi]
        np.maximum(view, np.minimum(ck, mf[None, lo:hi]), out=view)
        # np.interp's formula on the cell holding each crossing
        at_cross = slopes[k][cell] * offset + mf[cell]
        np.maximum(agg_cross, np.minimum(ck, at_cross), out=agg_cross)
    # Centroid of the piecewise-linear aggregate through all those points
    # (skfuzzy.defuzzify.centroid). Over the nodes alone, area and moment are linear in the
    # node values (trapezoid weights w_area, w_moment); in every cell holding crossings the
    # coarse trapezoid is then swapped for the refined ones.
    area = agg_nodes @ w_area
    mom = agg_nodes @ w_moment
    rows = np.arange(n_pts)[:, None]
    x_left, y_left = u[cell], agg_nodes[rows, cell]
    x_right, y_right = u[cell + 1], agg_nodes[rows, cell + 1]
    first = np.ones(cell.shape, dtype=bool)  # first crossing in its cell
    first[:, 1:] = cell[:, 1:] != cell[:, :-1]
    last = np.ones(cell.shape, dtype=bool)  # last crossing in its cell
    last[:, :-1] = first[:, 1:]
    x_prev = np.where(first, x_left, np.roll(xc, 1, axis=1))
    y_prev = np.where(first, y_left, np.roll(agg_cross, 1, axis=1))
    a1, m1 = _segments(x_prev, xc, y_prev, agg_cross)  # [previous point, crossing]
    a2, m2 = _segments(xc, x_right, agg_cross, y_right)  # [last crossing, right node]
    a3, m3 = _segments(x_left, x_right, y_left, y_right)  # coarse cell, removed
    area += a1.sum(axis=1) + (a2 * last).sum(axis=1) - (a3 * first).sum(axis=1)
    mom += m1.sum(axis=1) + (m2 * last).sum(axis=1) - (m3 * first).sum(axis=1)
    return mom / np.fmax(area, np.finfo(float).eps)


def mamdani_surface(
    membership: FuzzyMembership,
    e: np.ndarray | float,
    de: np.ndarray | float,
    resolution: int = DEFAULT_RESOLUTION,
    chunk: int = 512,
) -> np.ndarray:
    """Vectorised Mamdani output S(e, de) of the :func:`build_control_system` controller.

    Same discretisation as scikit-fuzzy (sampled MFs, output universe upsampled at every
    clip level, piecewise-linear centroid), so the two agree to rounding.

    Parameters
    ----------
    membership : MF parameters.
    e, de : normalised inputs (broadcast together), clipped to [-1, 1]; must not be NaN.
    resolution : samples per universe, as in :func:`build_control_system`.
    chunk : points evaluated per batch (bounds memory to ~ chunk * resolution * 80 bytes).

    Returns
    -------
    np.ndarray
        Normalised output in [-1, 1], shape ``broadcast(e, de).shape``. Where no rule fires
        (possible only for MFs narrower than the universe step) scikit-fuzzy raises;
        this returns 0.
    """
    compiled = _compiled(membership, resolution)
    e_b, de_b = np.broadcast_arrays(
        np.clip(np.asarray(e, dtype=np.float64), -1.0, 1.0),
        np.clip(np.asarray(de, dtype=np.float64), -1.0, 1.0),
    )
    shape = e_b.shape
    ef, df = e_b.ravel(), de_b.ravel()
    out = np.empty(ef.size)
    for s in range(0, ef.size, chunk):
        out[s : s + chunk] = _mamdani_flat(ef[s : s + chunk], df[s : s + chunk], compiled)
    return out.reshape(shape)


@dataclass(frozen=True, eq=False)
class FuzzySurface:
    """Mamdani surface tabulated on a uniform grid over [-1, 1]^2 (read-only arrays).

    Attributes
    ----------
    error_grid : (n_error,) uniform nodes of the normalised error, -1 .. 1
    rate_grid : (n_rate,) uniform nodes of the normalised rate, -1 .. 1
    table : (n_error, n_rate) surface values
    error_grid : (n_error,) uniform nodes of the normalised error, -1 .. 1.
    rate_grid : (n_rate,) uniform nodes of the normalised rate, -1 .. 1.
    table : (n_error, n_rate) surface values S(error_grid[i], rate_grid[j]).
    """

    error_grid: np.ndarray
    rate_grid: np.ndarray
    table: np.ndarray

    @property
    def h_error(self) -> float:
        """Grid step along e, 2 / (n_error - 1)."""
        return 2.0 / (len(self.error_grid) - 1)

    @property
    def h_rate(self) -> float:
        """Grid step along de, 2 / (n_rate - 1)."""
        return 2.0 / (len(self.rate_grid) - 1)

    def evaluate(self, e: np.ndarray | float, de: np.ndarray | float) -> np.ndarray:
        """Bilinear interpolation of the table at normalised (e, de), clipped to [-1, 1].

        Parameters
        ----------
        e : normalised error (clipped to [-1, 1])
        de : normalised rate (clipped to [-1, 1])

        NaN in either gives NaN there. The reference for the numba engine:
        i = min(int((x + 1) / h), n - 2), t = (x + 1) / h - i, per axis.
        """
        if (type(e) is type(de) is np.float64 or type(e) is type(de) is float) and \
                math.isfinite(e) and math.isfinite(de):
            return np.float64(self._evaluate_one(float(e), float(de)))
        x = np.clip(np.asarray(e, dtype=np.float64), -1.0, 1.0)
        y = np.clip(np.asarray(de, dtype=np.float64), -1.0, 1.0)
        x, y = np.broadcast_arrays(x, y)
        n, m = self.table.shape
        sx = (x + 1.0) / self.h_error
        sy = (y + 1.0) / self.h_rate
        # NaN (a diverged state) reads cell 0 and stays NaN through tx, ty
        i = np.minimum(np.where(np.isnan(sx), 0.0, sx).astype(np.intp), n - 2)
        j = np.minimum(np.where(np.isnan(sy), 0.0, sy).astype(np.intp), m - 2)
        tx = sx - i
        ty = sy - j
        t = self.table
        return (1.0 - tx) * ((1.0 - ty) * t[i, j] + ty * t[i, j + 1]) + tx * (
            (1.0 - ty) * t[i + 1, j] + ty * t[i + 1, j + 1]
        )

    def _evaluate_one(self, e: float, de: float) -> float:
        """:meth:`evaluate` at one finite point in plain floats, with the same operations
        in the same order (so the same bits): the reference right-hand side calls it at
        every step, where numpy's per-call overhead was most of a fuzzy law's cost."""
        plain = self.__dict__.get("_plain")
        if plain is None:  # the table as nested lists, once (the dataclass is frozen)
            plain = self.__dict__.setdefault("_plain", (
                self.table.tolist(), self.table.shape[0] - 2, self.table.shape[1] - 2,
                self.h_error, self.h_rate))
        rows, last_i, last_j, h_error, h_rate = plain
        sx = (min(max(e, -1.0), 1.0) + 1.0) / h_error
        sy = (min(max(de, -1.0), 1.0) + 1.0) / h_rate
        i = min(int(sx), last_i)
        j = min(int(sy), last_j)
        tx = sx - i
        ty = sy - j
        lo, hi = rows[i], rows[i + 1]
        return (1.0 - tx) * ((1.0 - ty) * lo[j] + ty * lo[j + 1]) + tx * (
            (1.0 - ty) * hi[j] + ty * hi[j + 1]
        )


def tabulate(
    membership: FuzzyMembership,
    n_error: int = DEFAULT_N_ERROR,
    n_rate: int = DEFAULT_N_RATE,
    resolution: int = DEFAULT_RESOLUTION,
) -> FuzzySurface:
    """Tabulate :func:`mamdani_surface` on a uniform ``n_error`` x ``n_rate`` grid (cached).

    Parameters
    ----------
    membership : the MFs
    n_error : grid nodes along the error
    n_rate : grid nodes along the rate
    resolution : samples of the output universe in the centroid

    Odd sizes keep 0 on a node; choose ``n - 1`` divisible by 8 so MF breakpoints at
    multiples of 0.25 are nodes (the surface has kinks along them). The default 601
    (h = 1/300) puts every multiple of 0.01 on a node. Results are cached on the hashable
    ``membership`` and the sizes (``tabulate.cache_clear()`` empties the cache); the
    returned arrays are read-only.
    """
    ne = _check_resolution("controller.table.n_error", n_error)
    nr = _check_resolution("controller.table.n_rate", n_rate)
    res = _check_resolution("controller.resolution", resolution)
    return _tabulate(membership, ne, nr, res)


@functools.lru_cache(maxsize=16)
def _tabulate(membership: FuzzyMembership, ne: int, nr: int, resolution: int) -> FuzzySurface:
    eg, rg = _universe(ne), _universe(nr)
    ee, rr = np.meshgrid(eg, rg, indexing="ij")
    table = mamdani_surface(membership, ee, rr, resolution=resolution)
    for arr in (eg, rg, table):
        arr.setflags(write=False)
    return FuzzySurface(error_grid=eg, rate_grid=rg, table=table)


tabulate.cache_clear = _tabulate.cache_clear  # type: ignore[attr-defined]


def surface_max_slopes(surface: FuzzySurface) -> tuple[float, float]:
    """(max |dS/de|, max |dS/dde|) of the table by forward differences (normalised units).

    Parameters
    ----------
    surface : the tabulated surface

    Multiply by force_scale / error_scale (resp. / rate_scale) for physical gains.
    """
    t = surface.table
    s_e = float(np.max(np.abs(np.diff(t, axis=0)))) / surface.h_error
    s_r = float(np.max(np.abs(np.diff(t, axis=1)))) / surface.h_rate
    return s_e, s_r
