"""Validates vbi.control.fuzzy, the paper's Table 2 fuzzy controller.

Checks, against scikit-fuzzy's ``ControlSystemSimulation`` as the reference:

* the vectorised numpy Mamdani (``mamdani_surface``) reproduces it to rounding, for the
  default and for off-grid, asymmetric membership functions, including breakpoints,
  corners and out-of-range (clipped) inputs;
* the cached bilinear table (``tabulate`` / ``FuzzySurface.evaluate``) is within 0.5 % of
  the output range everywhere sampled (the measured maximum is printed);
* the default surface is odd, U(-e, -de) = -U(e, de), and monotone non-decreasing in e
  and de (PD shape); ``surface_max_slopes`` bounds the interpolant's slopes;
* the rule base is exactly Table 2 with Mamdani min / min / max / centroid inference;
* malformed membership parameters raise ``ConfigError`` naming the key and value.
"""

from __future__ import annotations

import numpy as np
import pytest
from skfuzzy import control as ctrl

from vbi.control.fuzzy import (
    ERROR_TERMS,
    FORCE_TERMS,
    RATE_TERMS,
    RULE_TABLE,
    UNUSED_FORCE_TERMS,
    FuzzyMembership,
    FuzzySurface,
    build_control_system,
    mamdani_surface,
    surface_max_slopes,
    tabulate,
)
from vbi.errors import ConfigError

# scikit-fuzzy 0.5 calls np.maximum(a, b, out) positionally, deprecated in numpy 2.
pytestmark = pytest.mark.filterwarnings(
    "ignore:Passing more than 2 positional arguments:DeprecationWarning"
)

N_POINTS = 1000
DEFAULT = FuzzyMembership()

# Asymmetric MFs with breakpoints off every grid, to exercise the generic code paths.
SKEWED = FuzzyMembership.from_mapping(
    {
        "error": {
            "XNS": [-0.93, -0.417, 0.071],
            "XZ": [-0.333, 0.05, 0.6],
            "XPS": [0.0, 0.55, 0.987],
        },
        "rate": {"VZ": [-0.777, 0.123, 1.0], "VP": [-0.05, 1.0, 1.0]},
        "force": {
            "UNS": [-0.81, -0.456, -0.1],
            "UZ": [-0.3, 0.02, 0.2],
            "UPM": [0.333, 0.61, 0.97],
        },
    }
)


def skfuzzy_reference(membership: FuzzyMembership, e: np.ndarray, de: np.ndarray) -> np.ndarray:
    """Batch-evaluate ControlSystemSimulation with numpy array inputs.

    scikit-fuzzy 0.5 cannot take arrays when the consequent has terms no rule uses
    (upstream PR #341), so the batch system leaves out UNVS / UPVS; see
    ``test_unused_terms_do_not_change_output`` for why that is the same system.
    """
    sim = ctrl.ControlSystemSimulation(build_control_system(membership, include_unused=False))
    sim.input["error"] = np.asarray(e, dtype=float)
    sim.input["rate"] = np.asarray(de, dtype=float)
    sim.compute()
    return np.asarray(sim.output["force"])


def skfuzzy_scalar(membership: FuzzyMembership, e: np.ndarray, de: np.ndarray) -> np.ndarray:
    """One ``compute()`` per point on the full nine-MF system (slow: ~10 ms per call)."""
    sim = ctrl.ControlSystemSimulation(build_control_system(membership), cache=False)
    out = []
    for a, b in zip(e, de, strict=True):
        sim.input["error"] = float(a)
        sim.input["rate"] = float(b)
        sim.compute()
        out.append(sim.output["force"])
    return np.array(out)


@pytest.fixture(scope="module")
def random_points() -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(20240611)
    return rng.uniform(-1.0, 1.0, N_POINTS), rng.uniform(-1.0, 1.0, N_POINTS)


@pytest.fixture(scope="module")
def reference(random_points) -> np.ndarray:
    return skfuzzy_reference(DEFAULT, *random_points)


@pytest.fixture(scope="module")
def surface() -> FuzzySurface:
    return tabulate(DEFAULT)


def output_range(surface: FuzzySurface) -> float:
    """Range actually attained by the controller output (1.833 for the defaults)."""
    return float(surface.table.max() - surface.table.min())


# --- rule base and inference -------------------------------------------------------------


def test_rule_table_is_paper_table_2():
    assert tuple(RULE_TABLE) == ERROR_TERMS == ("XNB", "XNS", "XZ", "XPS", "XPB")
    assert RATE_TERMS == ("VN", "VZ", "VP")
    assert RULE_TABLE == {
        "XNB": ("UNB", "UNM", "UNS"),
        "XNS": ("UNM", "UNS", "UZ"),
        "XZ": ("UNS", "UZ", "UPS"),
        "XPS": ("UZ", "UPS", "UPM"),
        "XPB": ("UPS", "UPM", "UPB"),
    }
    used = {out for row in RULE_TABLE.values() for out in row}
    assert len(FORCE_TERMS) == 9
    assert used == set(FORCE_TERMS) - set(UNUSED_FORCE_TERMS)
    assert len(used) == 7


def test_control_system_is_mamdani_min_min_max_centroid():
    system = build_control_system(DEFAULT)
    rules = list(system.rules)
    assert len(rules) == 15
    for rule in rules:
        assert rule.and_func is np.fmin
        assert rule.or_func is np.fmax
        for wt in rule.consequent:  # implication: cut at firing strength, weight 1
            assert wt.weight == 1.0
    (force,) = system.consequents
    assert force.label == "force"
    assert force.defuzzify_method == "centroid"
    assert force.accumulation_method(np.array([0.2]), np.array([0.7]))[0] == 0.7
    assert list(force.terms) == list(FORCE_TERMS)
    labels = {
        f"{e}_{r}": out
        for e, row in RULE_TABLE.items()
        for r, out in zip(RATE_TERMS, row, strict=True)
    }
    for rule in rules:
        (wt,) = rule.consequent
        assert wt.term.label == labels[rule.label]


def test_unused_terms_do_not_change_output(random_points):
    e, de = (x[:25] for x in random_points)
    full = skfuzzy_scalar(DEFAULT, e, de)
    batch = skfuzzy_reference(DEFAULT, e, de)
    np.testing.assert_allclose(full, batch, rtol=0, atol=1e-12)


# --- vectorised Mamdani vs scikit-fuzzy ----------------------------------------------------


def test_mamdani_matches_skfuzzy_random(random_points, reference, surface):
    mine = mamdani_surface(DEFAULT, *random_points)
    err = float(np.max(np.abs(mine - reference)))
    print(f"\nvectorised Mamdani vs skfuzzy, {N_POINTS} points: max |diff| = {err:.2e}")
    assert err <= 1e-6 * output_range(surface)
    assert err <= 1e-9


def test_mamdani_matches_skfuzzy_breakpoints_and_clipping():
    nodes = np.array([-3.0, -1.0, -0.75, -0.5, -0.25, 0.0, 0.25, 0.5, 0.75, 1.0, 2.5])
    e, de = (g.ravel() for g in np.meshgrid(nodes, nodes, indexing="ij"))
    np.testing.assert_allclose(
        mamdani_surface(DEFAULT, e, de), skfuzzy_reference(DEFAULT, e, de), atol=1e-9
    )


def test_mamdani_matches_skfuzzy_off_grid_membership():
    rng = np.random.default_rng(7)
    e, de = rng.uniform(-1.1, 1.1, 500), rng.uniform(-1.1, 1.1, 500)
    err = np.max(np.abs(mamdani_surface(SKEWED, e, de) - skfuzzy_reference(SKEWED, e, de)))
    assert err <= 1e-9


def test_mamdani_shapes_and_resolution():
    assert mamdani_surface(DEFAULT, 0.3, -0.2).shape == ()
    out = mamdani_surface(DEFAULT, np.zeros((3, 1)), np.linspace(-1, 1, 4))
    assert out.shape == (3, 4)
    coarse = mamdani_surface(DEFAULT, [0.37], [0.11], resolution=51)
    sim = ctrl.ControlSystemSimulation(build_control_system(DEFAULT, resolution=51))
    sim.input["error"], sim.input["rate"] = 0.37, 0.11
    sim.compute()
    assert abs(coarse[0] - sim.output["force"]) <= 1e-9


# --- tabulated surface ---------------------------------------------------------------------


def test_table_bilinear_matches_skfuzzy(random_points, reference, surface):
    approx = surface.evaluate(*random_points)
    err = float(np.max(np.abs(approx - reference)))
    rng_out = output_range(surface)
    print(
        f"\nbilinear {surface.table.shape} table vs skfuzzy, {N_POINTS} points: max |diff| = "
        f"{err:.2e} = {100 * err / rng_out:.3f} % of output range {rng_out:.4f} "
        f"({100 * err / 2:.3f} % of universe width 2)"
    )
    assert err <= 0.005 * rng_out


def test_table_grid_and_nodes(surface):
    n_e, n_r = surface.table.shape
    assert surface.error_grid.shape == (n_e,) and surface.rate_grid.shape == (n_r,)
    for g in (surface.error_grid, surface.rate_grid):
        assert g[0] == -1.0 and g[-1] == 1.0
        np.testing.assert_allclose(np.diff(g), 2.0 / (len(g) - 1), rtol=1e-12)
        for bp in (-0.75, -0.5, -0.25, 0.0, 0.25, 0.5, 0.75):  # breakpoints are nodes
            assert np.min(np.abs(g - bp)) == 0.0
    ee, rr = np.meshgrid(surface.error_grid, surface.rate_grid, indexing="ij")
    np.testing.assert_allclose(surface.evaluate(ee, rr), surface.table, atol=1e-12)
    # clipping to [-1, 1]
    assert surface.evaluate(5.0, -7.0) == pytest.approx(surface.table[-1, 0], abs=1e-15)
    assert not surface.table.flags.writeable


def test_tabulate_is_cached(surface):
    assert tabulate(DEFAULT) is surface
    assert tabulate(FuzzyMembership.from_mapping({})) is surface  # equal memberships hash alike


def test_surface_max_slopes_bound_interpolant(surface):
    s_e, s_r = surface_max_slopes(surface)
    assert 0.0 < s_e < 10.0 and 0.0 < s_r < 10.0
    rng = np.random.default_rng(11)
    e, de = rng.uniform(-1, 1, 20000), rng.uniform(-1, 1, 20000)
    d = 1e-4
    base = surface.evaluate(e, de)
    assert np.all(np.abs(surface.evaluate(e + d, de) - base) <= s_e * d * (1 + 1e-9) + 1e-15)
    assert np.all(np.abs(surface.evaluate(e, de + d) - base) <= s_r * d * (1 + 1e-9) + 1e-15)


# --- symmetry and shape of the default controller ------------------------------------------


def test_oddness(random_points, surface):
    t = surface.table
    assert np.max(np.abs(t + t[::-1, ::-1])) <= 1e-9
    e, de = random_points
    assert (
        np.max(np.abs(mamdani_surface(DEFAULT, e, de) + mamdani_surface(DEFAULT, -e, -de))) <= 1e-9
    )
    assert np.max(np.abs(surface.evaluate(e, de) + surface.evaluate(-e, -de))) <= 1e-9
    assert abs(float(surface.evaluate(0.0, 0.0))) <= 1e-12


def test_monotone_pd_shape(surface):
    t = surface.table
    assert np.min(np.diff(t, axis=0)) >= -1e-12
    assert np.min(np.diff(t, axis=1)) >= -1e-12
    assert t[-1, -1] > 0.9 and t[0, 0] < -0.9  # centroid of a full shoulder MF: 11/12


# --- membership parameters -----------------------------------------------------------------


def test_default_membership_layout():
    m = DEFAULT
    assert m.term("error", "XNB") == (-1.0, -1.0, -0.5)
    assert m.term("error", "XZ") == (-0.5, 0.0, 0.5)
    assert m.term("rate", "VN") == (-1.0, -1.0, 0.0)
    assert m.term("rate", "VZ") == (-1.0, 0.0, 1.0)
    assert m.term("force", "UNVS") == (-0.5, -0.25, 0.0)
    assert m.term("force", "UPB") == (0.75, 1.0, 1.0)
    assert FuzzyMembership.from_mapping(m.as_mapping()) == m
    hash(m)


def test_from_mapping_partial_override():
    m = FuzzyMembership.from_mapping({"error": {"XNS": [-1, -0.6, 0]}})
    assert m.term("error", "XNS") == (-1.0, -0.6, 0.0)
    assert m.term("error", "XPS") == DEFAULT.term("error", "XPS")
    assert m.rate == DEFAULT.rate and m.force == DEFAULT.force


@pytest.mark.parametrize(
    ("mapping", "key", "value"),
    [
        (
            {"error": {"XNS": [0.5, -0.5, 0.0]}},
            "controller.membership.error.XNS",
            "[0.5, -0.5, 0.0]",
        ),
        ({"rate": {"VZ": [-1.5, 0.0, 1.0]}}, "controller.membership.rate.VZ", "[-1.5, 0.0, 1.0]"),
        (
            {"force": {"UPB": [0.75, 1.0, 1.2]}},
            "controller.membership.force.UPB",
            "[0.75, 1.0, 1.2]",
        ),
        ({"error": {"XFOO": [-1, 0, 1]}}, "controller.membership.error.XFOO", "[-1, 0, 1]"),
        ({"force": {"UZ": [-0.25, 0.25]}}, "controller.membership.force.UZ", "[-0.25, 0.25]"),
        (
            {"force": {"UZ": [-0.25, 0, 0.1, 0.25]}},
            "controller.membership.force.UZ",
            "[-0.25, 0, 0.1, 0.25]",
        ),
        ({"force": {"UZ": "wide"}}, "controller.membership.force.UZ", "'wide'"),
        ({"force": {"UZ": [0.1, 0.1, 0.1]}}, "controller.membership.force.UZ", "[0.1, 0.1, 0.1]"),
        ({"error": {"XZ": [-0.5, float("nan"), 0.5]}}, "controller.membership.error.XZ", "nan"),
        ({"speed": {"X": [0, 0, 1]}}, "controller.membership.speed", "{'X': [0, 0, 1]}"),
    ],
)
def test_bad_membership_raises_config_error(mapping, key, value):
    with pytest.raises(ConfigError) as info:
        FuzzyMembership.from_mapping(mapping)
    msg = str(info.value)
    assert key in msg and value in msg
    assert info.value.key == key


def test_bad_membership_custom_prefix():
    with pytest.raises(ConfigError, match=r"ctl\.mf\.rate\.VN"):
        FuzzyMembership.from_mapping({"rate": {"VN": [0, -1, -1]}}, prefix="ctl.mf")


def test_uncovered_input_universe_raises():
    with pytest.raises(ConfigError, match=r"controller\.membership\.error=.*uncovered"):
        FuzzyMembership.from_mapping({"error": {"XNS": [-1, -0.5, -0.2], "XZ": [-0.1, 0, 0.5]}})


def test_direct_construction_is_validated():
    bad = ((-1, -1, -0.5), (-1, -0.5, 0), (0.5, 0, -0.5), (0, 0.5, 1), (0.5, 1, 1))
    with pytest.raises(ConfigError, match=r"controller\.membership\.error\.XZ"):
        FuzzyMembership(error=bad)
    with pytest.raises(ConfigError, match=r"controller\.membership\.rate"):
        FuzzyMembership(rate=DEFAULT.rate[:2])


def test_bad_grid_sizes():
    with pytest.raises(ConfigError, match=r"controller\.table\.n_error"):
        tabulate(DEFAULT, n_error=100)
    with pytest.raises(ConfigError, match=r"controller\.resolution"):
        build_control_system(DEFAULT, resolution=2)
