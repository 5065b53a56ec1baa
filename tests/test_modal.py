"""Bridge modal properties: natural frequencies and both critical-speed definitions
against the closed forms of REFERENCES.md and the paper's printed values."""

import numpy as np
import pytest

from vbi.model import Bridge


def test_paper_frequencies():
    br = Bridge()
    # REFERENCES.md: f1 = 0.2108 Hz, f2 = 0.8432 Hz (4 significant figures)
    assert br.frequencies[0] == pytest.approx(0.2108, abs=5e-5)
    assert br.frequencies[1] == pytest.approx(0.8432, abs=5e-5)


def test_frequency_closed_form_scales_with_j_squared():
    br = Bridge(n_modes=8)
    omega1 = (np.pi / br.length) ** 2 * np.sqrt(br.flexural_rigidity / br.mass_per_length)
    np.testing.assert_allclose(br.angular_frequencies, omega1 * br.mode_numbers**2, rtol=1e-14)


def test_critical_speeds_both_definitions():
    br = Bridge()
    # paper's Eq. (5): 2 f_j L = 42.15, 168.62 m/s (paper rounds f first)
    np.testing.assert_allclose(br.critical_speeds_paper, [42.15, 168.62], rtol=5e-4)
    # resonance of mode j under one moving load: 2 f_j L / j = 42.16, 84.32 m/s
    np.testing.assert_allclose(br.critical_speeds_resonance, [42.16, 84.32], rtol=5e-4)
    assert br.critical_speeds_resonance[1] == pytest.approx(br.critical_speeds_paper[1] / 2)


def test_modal_mass_and_damping_ratio():
    br = Bridge()
    assert br.modal_mass == pytest.approx(br.mass_per_length * br.length / 2)
    assert br.modal_damping == pytest.approx(1750.0 * 100.0 / 2)
    # zeta_j = c_eq / (2 mu omega_j)
    np.testing.assert_allclose(
        br.damping_ratios, 1750.0 / (2 * 20000.0 * br.angular_frequencies), rtol=1e-14
    )
