"""The drive in the loop (cosim.physics.gimbal_motor.drive with DriveParams, cosim.physics.thermal):
current limit, gear efficiency, motor constants at the winding temperature, the thermal rates."""

import math
from dataclasses import replace

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from cosim.catalog.load import load_motor
from cosim.physics.gimbal_motor import EFFICIENCY_SWITCH_SPEED, armature_resistance, drive
from cosim.physics.params import DriveParams, ParameterError
from cosim.physics.thermal import resistance_at, thermal_rates, thermal_step, winding_temperature

MOTOR = load_motor("FAULHABER_3890_CR")          # the paper's motor (Table 1): I_stall and c_f known
N_G = 10.0
# a thermal network of the 3890's size (R_th1, R_th2 [K/W], tau_w1, tau_w2 [s])
NETWORK = {"R_th1": 1.6, "R_th2": 3.3, "tau_w1": 50.0, "tau_w2": 900.0}
HOT = DriveParams(current_limit=4.0, efficiency_forward=0.8, efficiency_back=0.6, R_ref=1.9, alpha_kt=-0.0011,
                  T_start=330.0, T_ambient=320.0, **NETWORK)


def paper_equations(V_command, beta_dot, motor, N_g):
    """Eq 3-5 as the paper writes them: the reference the drive must reproduce with everything off."""
    V = min(motor.V_max, max(-motor.V_max, V_command))
    omega_em = N_g * beta_dot
    tau_m = motor.k2 * (V - motor.k1 * omega_em)
    tau_em = tau_m - motor.c_f * omega_em
    return V, omega_em, tau_m, tau_em, tau_m / motor.k_t, N_g * tau_em


@pytest.mark.parametrize("V_command, beta_dot", [(3.7, 0.21), (-30.0, 0.5), (30.0, -2.0), (0.0, 0.0), (-11.1, -0.9)])
def test_everything_off_gives_the_paper_equations_bit_for_bit(V_command, beta_dot):
    expected = paper_equations(V_command, beta_dot, MOTOR, N_G)
    for y in (drive(V_command, beta_dot, MOTOR, N_G), drive(V_command, beta_dot, MOTOR, N_G, DriveParams()),
              drive(V_command, beta_dot, MOTOR, N_G, DriveParams(), T_winding=400.0)):
        assert tuple(y[:6]) == expected
        assert y.current_demand == y.current
        assert y.loss == armature_resistance(MOTOR) * y.current ** 2


def test_current_limit_saturates_current_and_torque_with_the_sign_of_the_demand():
    limit = 2.0
    stall_demand = MOTOR.V_max / armature_resistance(MOTOR)            # I_stall, far above the limit
    for sign in (1.0, -1.0):
        y = drive(sign * MOTOR.V_max, 0.0, MOTOR, N_G, DriveParams(current_limit=limit))
        assert y.current_demand == pytest.approx(sign * stall_demand, rel=1e-12)
        assert y.current == pytest.approx(sign * limit, rel=1e-14)
        assert y.tau_m == pytest.approx(sign * MOTOR.k_t * limit, rel=1e-14)
        assert y.M_ox == pytest.approx(N_G * y.tau_em, rel=1e-15)
        # the drive at its limit applies only the voltage of that current: R I at stall
        assert pytest.approx(sign * limit * armature_resistance(MOTOR), rel=1e-12) == y.V
        assert abs(y.V) < MOTOR.V_max
    moving = drive(20.0, 0.3, MOTOR, N_G, DriveParams(current_limit=limit))
    assert moving.current == pytest.approx(limit, rel=1e-14)
    assert pytest.approx(limit * armature_resistance(MOTOR) + MOTOR.k1 * N_G * 0.3, rel=1e-12) == moving.V
    # back-driven beyond the no-load speed (back EMF -2 V_max): the supply cannot hold the limit
    overspeed = drive(MOTOR.V_max, -2.0 * MOTOR.omega_max / N_G, MOTOR, N_G, DriveParams(current_limit=limit))
    assert overspeed.V + MOTOR.V_max == 0.0 and overspeed.current_demand > overspeed.current > limit
    assert overspeed.current == pytest.approx(MOTOR.V_max / armature_resistance(MOTOR), rel=1e-12)
    assert abs(drive(0.3, 0.0, MOTOR, N_G).current) < limit
    below = drive(0.3, 0.0, MOTOR, N_G, DriveParams(current_limit=limit))
    assert tuple(below) == tuple(drive(0.3, 0.0, MOTOR, N_G))                 # below the limit: untouched


def test_gear_efficiency_forward_when_the_motor_drives_and_back_when_the_load_drives():
    gear = DriveParams(efficiency_forward=0.7, efficiency_back=0.5)
    motoring = drive(12.0, 0.1, MOTOR, N_G, gear)                               # tau_em > 0, omega_em > 0
    assert motoring.tau_em > 0 and motoring.omega_em > 0
    assert motoring.M_ox == pytest.approx(0.7 * N_G * motoring.tau_em, rel=1e-15)
    assert motoring.M_ox * 0.1 == pytest.approx(0.7 * motoring.tau_em * motoring.omega_em, rel=1e-12)
    braking = drive(12.0, -0.4, MOTOR, N_G, gear)                               # tau_em > 0, omega_em < 0
    assert braking.tau_em > 0 and braking.omega_em < 0
    assert braking.M_ox == pytest.approx(N_G * braking.tau_em / 0.5, rel=1e-15)
    # back-driven: the motor absorbs eta_b of the power the load puts into the gear
    assert -braking.tau_em * braking.omega_em == pytest.approx(0.5 * braking.M_ox * 0.4, rel=1e-12)
    # across zero speed the factor passes linearly from 1 / eta_b to eta_f over +-EFFICIENCY_SWITCH_SPEED omega_max
    band = EFFICIENCY_SWITCH_SPEED * MOTOR.omega_max / N_G                      # [rad/s] of the gimbal
    holding = drive(-5.0, 0.0, MOTOR, N_G, gear)                                # no power: the mean
    assert holding.M_ox == pytest.approx(0.5 * (0.7 + 1 / 0.5) * N_G * holding.tau_em, rel=1e-15)
    edge = drive(-5.0, -band, MOTOR, N_G, gear)                                 # tau_em < 0: forward at -band
    assert edge.M_ox == pytest.approx(0.7 * N_G * edge.tau_em, rel=1e-15)
    rates = np.linspace(-2 * band, 2 * band, 401)
    torque = drive(np.full_like(rates, 12.0), rates, MOTOR, N_G, gear).M_ox
    assert np.max(np.abs(np.diff(torque))) < 0.02 * np.max(np.abs(torque))     # continuous: no jump at zero power


def test_resistance_and_torque_constant_follow_the_winding_temperature():
    warm = DriveParams(R_ref=armature_resistance(MOTOR), alpha_kt=-0.0012)
    T = warm.T_ref + 60.0
    R_T = armature_resistance(MOTOR) * (1 + warm.alpha_R * 60.0)
    k_t_T = MOTOR.k_t * (1 - 0.0012 * 60.0)
    stall = drive(MOTOR.V_max, 0.0, MOTOR, 1.0, warm, T_winding=T)
    assert stall.current == pytest.approx(MOTOR.V_max / R_T, rel=1e-12)         # I = V / R(T)
    assert stall.tau_m / stall.current == pytest.approx(k_t_T, rel=1e-12)       # tau_m = k_t(T) I
    assert stall.loss == pytest.approx(R_T * stall.current ** 2, rel=1e-12)
    no_load_speed = MOTOR.V_max / (MOTOR.k1 * (1 - 0.0012 * 60.0))             # back EMF k1(T) omega = V
    assert drive(MOTOR.V_max, no_load_speed, MOTOR, 1.0, warm, T_winding=T).tau_m == pytest.approx(0.0, abs=1e-12)
    at_reference = drive(MOTOR.V_max, 0.0, MOTOR, 1.0, warm, T_winding=warm.T_ref)
    assert tuple(at_reference[:6]) == tuple(drive(MOTOR.V_max, 0.0, MOTOR, 1.0)[:6])


def test_hot_winding_reaches_the_current_limit_with_a_weaker_torque():
    cold = drive(MOTOR.V_max, 0.0, MOTOR, N_G, HOT, T_winding=HOT.T_ref)
    hot = drive(MOTOR.V_max, 0.0, MOTOR, N_G, HOT, T_winding=HOT.T_ref + 100.0)
    assert cold.current == pytest.approx(HOT.current_limit, rel=1e-14)
    assert hot.current == pytest.approx(HOT.current_limit, rel=1e-14)
    assert hot.tau_m == pytest.approx(cold.tau_m * (1 + HOT.alpha_kt * 100.0), rel=1e-12)


def test_motor_constants_hold_above_t_constants_max_where_a_linear_k_t_would_turn_around():
    ferrite = DriveParams(R_ref=armature_resistance(MOTOR), alpha_kt=-0.002)       # k_t(T) = 0 at T_ref + 500 K
    held = replace(ferrite, T_constants_max=428.15)
    burnt = ferrite.T_ref + 600.0
    assert drive(MOTOR.V_max, 0.0, MOTOR, N_G, ferrite, T_winding=burnt).tau_m < 0    # the motor's torque reversed
    at_limit = drive(MOTOR.V_max, 0.0, MOTOR, N_G, held, T_winding=428.15)
    assert tuple(drive(MOTOR.V_max, 0.0, MOTOR, N_G, held, T_winding=burnt)) == tuple(at_limit)
    assert at_limit.tau_m > 0
    below = drive(MOTOR.V_max, 0.0, MOTOR, N_G, held, T_winding=400.0)
    assert tuple(below) == tuple(drive(MOTOR.V_max, 0.0, MOTOR, N_G, ferrite, T_winding=400.0))
    temperatures = np.array([400.0, 428.15, burnt])
    array = drive(MOTOR.V_max, 0.0, MOTOR, N_G, held, T_winding=temperatures)
    assert array.tau_m.tolist() == [below.tau_m, at_limit.tau_m, at_limit.tau_m]


def test_thermal_rates_integrated_equal_the_exact_two_node_solution():
    d = replace(HOT, T_start=HOT.T_ambient)
    current = 3.0
    t = np.linspace(0.0, 2000.0, 201)
    exact, exact_h = winding_temperature(t, np.full_like(t, current), 1.0, d.R_th1, d.R_th2, d.tau_w1, d.tau_w2,
                                         d.T_ambient, alpha=0.0)
    solution = solve_ivp(lambda _, T: thermal_rates(T[0], T[1], current ** 2, d), (0.0, t[-1]),
                         [d.T_start, d.T_start], t_eval=t, rtol=1e-11, atol=1e-9, method="LSODA")
    assert np.max(np.abs(solution.y[0] - exact)) < 1e-6
    assert np.max(np.abs(solution.y[1] - exact_h)) < 1e-6
    assert exact[-1] - d.T_ambient > 0.8 * current ** 2 * (d.R_th1 + d.R_th2)   # a real transient


def test_thermal_step_is_the_interval_update_of_winding_temperature_from_a_hot_start():
    t = np.linspace(0.0, 50.0, 501)
    current = 4.0 * np.sin(t) ** 2
    T_w, T_h = winding_temperature(t, current, HOT.R_ref, HOT.R_th1, HOT.R_th2, HOT.tau_w1, HOT.tau_w2, HOT.T_ambient,
                                   HOT.alpha_R, HOT.T_ref, T_start=HOT.T_start)
    assert T_w[0] == T_h[0] == HOT.T_start
    state = (HOT.T_start, HOT.T_start)
    for k in range(1, len(t)):
        loss = resistance_at(state[0], HOT.R_ref, HOT.alpha_R, HOT.T_ref) * current[k - 1] ** 2
        state = thermal_step(*state, loss, t[k] - t[k - 1], HOT)
        assert state == pytest.approx((T_w[k], T_h[k]), rel=1e-13)
    rates = thermal_rates(T_w[0], T_h[0], 0.0, HOT)
    assert rates[0] == 0.0 and rates[1] < 0       # both nodes above ambient, no loss: the housing cools first


def test_array_inputs_give_the_float_results_elementwise():
    rng = np.random.default_rng(7)
    V_command, beta_dot = rng.uniform(-30, 30, 64), rng.uniform(-2, 2, 64)
    T_winding = rng.uniform(250, 420, 64)
    batch = drive(V_command, beta_dot, MOTOR, N_G, HOT, T_winding)
    rates = thermal_rates(T_winding, T_winding - 5.0, batch.loss, HOT)
    assert np.any(np.abs(batch.current_demand) > HOT.current_limit) and np.any(batch.tau_em * batch.omega_em < 0)
    for i in range(64):
        single = drive(float(V_command[i]), float(beta_dot[i]), MOTOR, N_G, HOT, float(T_winding[i]))
        assert tuple(column[i] for column in batch) == tuple(single)
        assert (rates[0][i], rates[1][i]) == thermal_rates(float(T_winding[i]), float(T_winding[i]) - 5.0,
                                                           single.loss, HOT)
    # a batch of different drives (the limit per run) equals each run on its own
    limits = rng.uniform(1.0, 6.0, 64)
    per_run = drive(V_command, beta_dot, MOTOR, N_G, replace(HOT, current_limit=limits), T_winding)
    for i in range(0, 64, 7):
        own_drive = replace(HOT, current_limit=float(limits[i]))
        single = drive(float(V_command[i]), float(beta_dot[i]), MOTOR, N_G, own_drive, float(T_winding[i]))
        assert tuple(column[i] for column in per_run) == tuple(single)


def test_current_limit_without_torque_constant_and_bad_drive_values_are_named():
    no_stall_current = load_motor("MAXON")
    assert no_stall_current.I_stall is None
    assert math.isnan(drive(10.0, 0.0, no_stall_current, N_G, DriveParams()).current)
    with pytest.raises(ParameterError, match=r"MAXON.*current limit needs a stall current"):
        drive(10.0, 0.0, no_stall_current, N_G, DriveParams(current_limit=5.0))
    with pytest.raises(ParameterError, match=r"current_limit = -1.0 must be > 0.*efficiency_back = 1.2 must be in"):
        DriveParams(current_limit=-1.0, efficiency_back=1.2).validate()
    with pytest.raises(ParameterError, match=r"T_start = 0.0 K must be > 0"):
        DriveParams(T_start=0.0).validate()
    with pytest.raises(ParameterError, match=r"k_t\(T\) = k_t .* is not > 0 at T = 400.0 K \(alpha_kt = -0.01"):
        DriveParams(R_ref=0.2, alpha_kt=-0.01, T_start=400.0).validate()
    with pytest.raises(ParameterError, match=r"k_t\(T\) = k_t .* is not > 0 at T = 500.0 K"):
        DriveParams(R_ref=0.2, alpha_kt=-0.01, T_start=300.0, T_constants_max=500.0).validate()
    with pytest.raises(ParameterError, match=r"T_constants_max = -1.0 must be > 0"):
        DriveParams(T_constants_max=-1.0).validate()
    DriveParams(R_ref=0.2, alpha_kt=-0.01, T_start=400.0, T_constants_max=350.0).validate()   # held below 0 of k_t
    assert DriveParams(alpha_kt=-0.01, T_start=400.0).constant_problems(400.0) == []     # no temperature model
    assert HOT.constant_problems(HOT.T_ref + 1 / 0.0011 + 1.0) and not HOT.constant_problems(HOT.T_ref + 800.0)
    HOT.validate()
    assert HOT.thermal and not DriveParams().thermal and not DriveParams(R_ref=1.0, R_th1=1.0).thermal
