import numpy as np
import pytest

from cosim.catalog.load import load_motor
from cosim.catalog.scenarios import paper_scenario
from cosim.physics.linear import paper_linear_model
from cosim.physics.params import ControllerParams
from cosim.sizing.design import UncontrollableError, controllability_rank, design_gains, paper_poles


def _sorted(eig):
    return eig[np.lexsort((eig.imag, eig.real))]


def test_pole_placement_reproduces_the_papers_K():
    s = paper_scenario()
    design = design_gains(s.spacecraft, s.motor, s.N_g, s.controller.spin)
    K_paper = np.array(ControllerParams().K)
    assert design.rank == 6
    np.testing.assert_allclose(design.K, K_paper, rtol=1e-6)


@pytest.mark.parametrize("motor, N_g", [("MAXON", 10.0), ("BUEHLER_EC_62x112", 5.0), ("BOSCH_F006B20092", 20.0)])
def test_pole_placement_places_the_paper_poles_for_another_motor(motor, N_g):
    s = paper_scenario()
    m = load_motor(motor)
    design = design_gains(s.spacecraft, m, N_g, s.controller.spin)
    model = paper_linear_model(s.spacecraft, m, N_g, s.controller.spin)
    eig = np.linalg.eigvals(model.A - model.B @ np.array(design.K)[None, :])
    np.testing.assert_allclose(_sorted(eig), _sorted(paper_poles()), rtol=1e-6)
    assert not np.allclose(design.K, ControllerParams().K)


def test_lqr_is_stabilizing():
    s = paper_scenario()
    design = design_gains(s.spacecraft, load_motor("MAXON"), 10.0, s.controller.spin, method="lqr")
    assert design.method == "lqr" and np.all(design.poles.real < 0)


def test_zero_gear_ratio_is_uncontrollable_with_a_clear_error():
    s = paper_scenario()
    with pytest.raises(UncontrollableError, match=r"FAULHABER_3890_CR.*N_g = 0.*rank 0 of 6"):
        design_gains(s.spacecraft, s.motor, 0.0, s.controller.spin)


def test_rank_of_constructed_pairs():
    A = np.diag([-1.0, -2.0, -3.0])
    assert controllability_rank(A, np.array([1.0, 1.0, 0.0]))[0] == 2       # third mode not reached
    assert controllability_rank(A, np.array([1.0, 1.0, 1.0]))[0] == 3
    assert controllability_rank(A, np.zeros(3))[0] == 0
    # widely spread eigenvalues: the raw controllability matrix is numerically singular, the
    # staircase rank is not fooled
    stiff = np.diag([-1.0, -1e4, -1e8])
    krylov = np.column_stack([np.ones(3), stiff @ np.ones(3), stiff @ stiff @ np.ones(3)])
    assert np.linalg.matrix_rank(krylov) == 2
    assert controllability_rank(stiff, np.ones(3))[0] == 3


def test_unknown_method():
    s = paper_scenario()
    with pytest.raises(ValueError, match="unknown gain design method 'pid'"):
        design_gains(s.spacecraft, s.motor, 10.0, 6.0, method="pid")
