"""The paper's Section 4 scenario (data), its readings of the 12.64 N.m disturbance, and the sizing
cases: a misalignment of the paper's size applied four ways in any direction, at the mass
properties of ignition or burnout."""

from __future__ import annotations

import math
from dataclasses import replace
from pathlib import Path

from cosim.catalog.load import CATALOG_PATH, PAPER_MOTOR, load_motor
from cosim.physics.mass_properties import after_burn, propellant_burned
from cosim.physics.params import PAPER_DISTURBANCE_TORQUE, Scenario, SolidMotorParams, SpacecraftParams
from cosim.physics.spacecraft import offset_disturbance

MISALIGNMENT = 0.04          # [m]
READINGS = ("couple-x", "couple-y", "offset-x", "offset-y", "thrust-offset-x", "thrust-offset-y")
#: How a misalignment is applied (``misalignment``); "none" applies nothing.
DISTURBANCES = ("couple", "body", "thrust-point", "thrust-angle")
CORNERS = ("ignition", "burnout")


def disturbance_geometry(reading: str, sc: SpacecraftParams) -> SpacecraftParams:
    """The spacecraft with the paper's disturbance applied as ``reading``.

    couple-x / couple-y: a pure couple of +12.64 N.m on body x / y (what Eq 10's D assumes).
    offset-x / offset-y: body C.M. offset x_s / y_s (Eq 8) putting the thrust line 4 cm from the
      system C.M.: x_s = 0.04 m_total / m_s, so Eq 9 gives tau_dy = -12.64 / tau_dx = +12.64 N.m.
    thrust-offset-x / -y: the thrust point 4 cm off the nozzle C.M. along nozzle x / y, giving
      -12.64 N.m about y / +12.64 N.m about x, the latter also loading the gimbal axis.
    """
    offset = MISALIGNMENT * sc.m_total / sc.m_s
    variants = {
        "couple-x": dict(tau_couple_B=(PAPER_DISTURBANCE_TORQUE, 0.0, 0.0)),
        "couple-y": dict(tau_couple_B=(0.0, PAPER_DISTURBANCE_TORQUE, 0.0)),
        "offset-x": dict(x_s=offset),
        "offset-y": dict(y_s=offset),
        "thrust-offset-x": dict(rho_nT=(MISALIGNMENT, 0.0, 0.0)),
        "thrust-offset-y": dict(rho_nT=(0.0, MISALIGNMENT, 0.0)),
    }
    if reading not in variants:
        raise ValueError(f"unknown disturbance reading {reading!r}; choose one of {', '.join(READINGS)}")
    return replace(sc, **variants[reading])


def paper_scenario(reading: str = "couple-x", rw_disturbance: str = "known",
                   catalog: str | Path = CATALOG_PATH) -> Scenario:
    """Section 4 with the paper's disturbance applied as ``reading``.

    The defaults of ``Scenario`` and its parts are the paper's values (T_b = 50 s, spin 6 rad/s,
    N_g = 10, tau_Rm = 0.2 N.m, the paper's K, V limit 18 V); this adds the motor (the FAULHABER
    3890 CR of ``catalog``), the thrust F_T = (m_s + m_n) dv_d / T_b = 316 N and the disturbance.
    Eq 12 uses the true disturbance (couple + Eq 9 + thrust-point offset) when ``rw_disturbance``
    is "known", else an observer.
    """
    base = Scenario()
    sc = base.spacecraft
    sc = disturbance_geometry(reading, replace(sc, F_T=sc.m_total * base.delta_v_d / base.T_b))
    ctrl = replace(base.controller, tau_d=offset_disturbance(sc), disturbance=rw_disturbance)
    return replace(base, spacecraft=sc, motor=load_motor(PAPER_MOTOR, catalog), controller=ctrl)


def reading_description(scenario: Scenario, reading: str) -> dict:
    """Every assumption behind a run, for the ``reading`` field of ``tvc-cosim paper --json``."""
    sc, ctrl, motor = scenario.spacecraft, scenario.controller, scenario.motor
    return {
        "disturbance": reading,
        "disturbance_note": disturbance_geometry.__doc__.split("\n\n")[1].strip().replace("\n", " "),
        "tau_couple_B_Nm": list(sc.tau_couple_B), "x_s_m": sc.x_s, "y_s_m": sc.y_s,
        "rho_nT_m": list(sc.rho_nT),
        "reduced_mass_M_kg": sc.M,
        "nozzle_mass_kg": sc.m_n, "body_mass_kg": sc.m_s,
        "body_inertia_kgm2": [sc.I_s2, sc.I_s2, sc.I_s1], "nozzle_inertia_kgm2": [sc.I_n2, sc.I_n2, sc.I_n1],
        "z_s_m": sc.z_s, "z_n_m": sc.z_n, "thrust_N": sc.F_T, "burn_time_s": scenario.T_b,
        "initial_state": {f: getattr(scenario.initial, f) for f in ("phi", "theta", "psi", "omega_BN_B",
                                                                      "beta", "beta_dot", "h_rw")},
        "motor": motor.name, "gear_ratio": scenario.N_g,
        "c_f_Nms_per_rad": motor.c_f, "rotor_inertia_kgm2": motor.J_rotor,
        "K": list(ctrl.K), "gamma": ctrl.gamma, "tau_Rm_Nm": ctrl.tau_Rm, "V_limit_V": ctrl.V_max,
        "rw_law_disturbance_Nm": list(ctrl.tau_d) if ctrl.disturbance == "known" else None,
        "rw_law_disturbance_source": (
            "true disturbance (configured couple + Eq 9 + thrust-point offset)" if ctrl.disturbance == "known"
            else f"disturbance observer on Eq 10 (body couple x, y and gimbal-axis torque), "
                 f"bandwidth {ctrl.observer_bandwidth} rad/s"),
        "current": "I = k2 (V - k1 omega_em) / k_t, k_t = stall torque / stall current",
        "tau_em": "k2 (V - k1 omega_em) - c_f omega_em (rotor inertia carried on the beta axis)",
        "beta_ddot_m": "Table 2's 'u_m (rad/s^2)' read as max |beta_ddot|",
        "thrust": "constant over the burn; the run ends at T_b",
    }


def misalignment(sc: SpacecraftParams, kind: str, angle_deg: float,
                 magnitude: float = MISALIGNMENT) -> SpacecraftParams:
    """``sc`` with a misalignment that puts the thrust line ``magnitude`` [m] from the system C.M.,
    in direction ``angle_deg`` of body x-y (0 = +x_s; at 90 deg every kind gives +12.64 N.m about x
    for the paper's 4 cm):

    body: body C.M. offset (x_s, y_s) = magnitude m_total / m_s (cos, sin);
    thrust-point: the thrust point magnitude (cos, sin, 0) off the nozzle C.M. (loads the gimbal);
    thrust-angle: the thrust line tilted at the nozzle C.M. by asin(magnitude / L), L the distance
      from the nozzle C.M. to the system C.M., towards nozzle (cos, sin): a hinge torque too;
    couple: the torque Eq 9 gives for that body offset, as a pure couple (the paper's D); none.
    """
    if kind not in (*DISTURBANCES, "none"):
        raise ValueError(f"unknown disturbance {kind!r}; choose one of {', '.join(DISTURBANCES)} or none")
    angle = math.radians(angle_deg)
    cos_a, sin_a = math.cos(angle), math.sin(angle)
    sc = replace(sc, tau_couple_B=(0.0, 0.0, 0.0))
    if kind in ("body", "couple"):
        offset = magnitude * sc.m_total / sc.m_s
        body = replace(sc, x_s=offset * cos_a, y_s=offset * sin_a)
        return body if kind == "body" else replace(sc, tau_couple_B=(*offset_disturbance(body), 0.0))
    if kind == "thrust-point":
        return replace(sc, rho_nT=(magnitude * cos_a, magnitude * sin_a, 0.0))
    if kind == "thrust-angle":
        lever = (sc.z_s + sc.z_n) * sc.m_s / sc.m_total     # nozzle C.M. to system C.M. [m]
        if not magnitude < lever:
            raise ValueError(f"misalignment {magnitude} m must be below the lever {lever:.3g} m for an angle error")
        tilt = magnitude / lever                             # sin of the angle error
        return replace(sc, thrust_dir_xy=(tilt * cos_a, tilt * sin_a))
    return sc


def mass_corner(sc: SpacecraftParams, corner: str, T_b: float, srm: SolidMotorParams | None = None) -> SpacecraftParams:
    """``sc`` at ignition (as given) or at burnout: the propellant F_T T_b / (Isp g0) burned
    (``cosim.physics.mass_properties.after_burn``)."""
    if corner not in CORNERS:
        raise ValueError(f"unknown mass corner {corner!r}; choose one of {', '.join(CORNERS)}")
    if corner == "ignition":
        return sc
    srm = srm or SolidMotorParams()
    return after_burn(sc, propellant_burned(sc.F_T, T_b, srm.Isp), srm)
