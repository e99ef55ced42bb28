import math

import numpy as np
import pytest

from cosim.physics.thermal import resistance_at, steady_winding_temperature, winding_temperature

# maxon RE 40 (48 V sheet) thermal values: R_th1 1.93, R_th2 4.65 K/W, tau_w1 41.5 s, tau_w2 809 s
R_TH1, R_TH2, TAU1, TAU2 = 1.93, 4.65, 41.5, 809.0


def step_response(t, power):
    """Closed form of the two-node network for a loss step ``power`` [W] at t = 0, both nodes at 0 K rise."""
    C_w, C_h = TAU1 / R_TH1, TAU2 / R_TH2
    a, b = 1 / (R_TH1 * C_w), 1 / (R_TH1 * C_h)
    c = (1 / R_TH1 + 1 / R_TH2) / C_h
    # characteristic polynomial s^2 + (a + c) s + a c - a b = 0
    disc = math.sqrt((a + c) ** 2 - 4 * (a * c - a * b))
    s1, s2 = (-(a + c) + disc) / 2, (-(a + c) - disc) / 2
    steady = power * (R_TH1 + R_TH2)
    # x_w(t) = steady + k1 e^{s1 t} + k2 e^{s2 t}, x_w(0) = 0, x_w'(0) = power / C_w
    k1 = (power / C_w + s2 * steady) / (s1 - s2)
    k2 = -steady - k1
    return steady + k1 * np.exp(s1 * t) + k2 * np.exp(s2 * t)


def test_constant_current_gives_the_closed_form_step_response():
    t = np.linspace(0.0, 3000.0, 301)
    current = np.full_like(t, 3.0)
    T_w, T_h = winding_temperature(t, current, 1.0, R_TH1, R_TH2, TAU1, TAU2, 300.0, alpha=0.0)
    expected = 300.0 + step_response(t, 9.0)
    assert np.max(np.abs(T_w - expected)) < 1e-9 * 9.0 * (R_TH1 + R_TH2)
    assert 0.9 * 9.0 * (R_TH1 + R_TH2) < T_w[-1] - 300.0 < 9.0 * (R_TH1 + R_TH2)   # rising to the steady state
    assert np.all(T_h <= T_w) and T_h[0] == T_w[0] == 300.0


def test_resistance_rise_heats_more_and_matches_the_steady_state():
    t = np.linspace(0.0, 20000.0, 2001)
    current = np.full_like(t, 3.0)
    hot, _ = winding_temperature(t, current, 1.0, R_TH1, R_TH2, TAU1, TAU2, 300.0)
    cold, _ = winding_temperature(t, current, 1.0, R_TH1, R_TH2, TAU1, TAU2, 300.0, alpha=0.0)
    assert hot[-1] > cold[-1]
    assert hot[-1] == pytest.approx(steady_winding_temperature(3.0, 1.0, R_TH1, R_TH2, 300.0), rel=1e-4)


def test_steady_state_and_runaway():
    T = steady_winding_temperature(2.0, 0.5, 2.0, 4.0, 298.15)
    assert pytest.approx(298.15 + 6.0 * resistance_at(T, 0.5) * 4.0) == T
    assert steady_winding_temperature(100.0, 0.5, 2.0, 4.0, 298.15) == math.inf
