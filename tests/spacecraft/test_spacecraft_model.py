"""The free-flying spacecraft model: sizes, the bus inertia, the composite inertia, bad input."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from spacecraft_inertia import composite_inertia

from overact_pin.exceptions import InvalidInput, OveractError
from overact_pin.spacecraft.model import (
    DEFAULT_BUS_INERTIA,
    DEFAULT_BUS_MASS,
    build_spacecraft,
    rotation_angle,
    spd_inertia,
)
from overact_pin.systems import cmg


def test_sizes_and_indices(sc):
    assert (sc.model.nq, sc.model.nv) == (19, 14)
    assert sc.model.joints[1].shortname() == "JointModelFreeFlyer"
    assert np.all(sc.model.gravity.vector == 0.0)       # in orbit: free fall
    assert sc.h0 == pytest.approx(cmg.ROTOR_SPIN_INERTIA * cmg.ROTOR_SPEED, rel=1e-15)
    assert sc.gimbal_v.tolist() == [6, 8, 10, 12] and sc.rotor_v.tolist() == [7, 9, 11, 13]
    q = sc.configuration(delta=[0.1, 0.2, 0.3, 0.4], rotor_angles=[0.5, 0, 0, 0])
    assert q[sc.gimbal_q].tolist() == [0.1, 0.2, 0.3, 0.4]
    assert q[sc.rotor_q[0]] == pytest.approx(np.cos(0.5)) and q[sc.rotor_q[0] + 1] == \
        pytest.approx(np.sin(0.5))
    v = sc.velocity(omega=[0.1, 0.2, 0.3])
    assert v[3:6].tolist() == [0.1, 0.2, 0.3] and np.all(v[sc.rotor_v] == sc.rotor_speed)


def test_bus_inertia_and_mass_replace_the_urdf_values(sc):
    bus = sc.model.inertias[1]
    assert bus.mass == DEFAULT_BUS_MASS
    np.testing.assert_array_equal(np.asarray(bus.inertia), np.diag(DEFAULT_BUS_INERTIA))
    total = sum(sc.model.inertias[j].mass for j in range(1, sc.model.njoints))
    assert total == pytest.approx(DEFAULT_BUS_MASS + 4 * (cmg.ROTOR_MASS + cmg.GIMBAL_MASS))


@pytest.mark.parametrize("delta", [np.zeros(4), np.array([0.3, -1.2, 2.0, 0.7])])
def test_total_inertia_matches_a_hand_sum(sc, delta):
    J = sc.total_inertia(sc.configuration(delta=delta))
    np.testing.assert_allclose(J, composite_inertia(delta), rtol=0, atol=1e-12)


def test_centre_of_mass_at_the_bus_origin(sc):
    q = sc.configuration(delta=[0.3, -1.2, 2.0, 0.7])
    com = pin.centerOfMass(sc.model, sc.model.createData(), q)
    np.testing.assert_allclose(com, 0.0, atol=1e-15)


def test_full_inertia_matrix_and_symmetrisation():
    J = np.array([[10.0, 0.5, -0.2], [0.5, 11.0, 0.1], [-0.2, 0.1, 9.0]])
    sc = build_spacecraft(bus_inertia=J, bus_mass=80.0)
    np.testing.assert_array_equal(np.asarray(sc.model.inertias[1].inertia), J)
    assert spd_inertia([1.0, 1.0, 2.0]).diagonal().tolist() == [1.0, 1.0, 2.0]  # the limit


@pytest.mark.parametrize(("inertia", "match"), [
    ([10.0, -1.0, 9.0], "not positive definite"),
    ([[1.0, 2.0, 0.0], [2.0, 1.0, 0.0], [0.0, 0.0, 1.0]], "not positive definite"),
    ([[10.0, 1.0, 0.0], [0.0, 10.0, 0.0], [0.0, 0.0, 10.0]], "not symmetric"),
    ([1.0, 1.0, 3.0], "triangle inequality"),
    ([0.0, 0.0, 0.0], "not positive definite"),
    ([10.0, 11.0], r"shape \(2,\)"),
    ([10.0, np.nan, 9.0], "non-finite"),
])
def test_bad_bus_inertia(inertia, match):
    with pytest.raises(InvalidInput, match=match) as err:
        build_spacecraft(bus_inertia=inertia)
    assert isinstance(err.value, OveractError) and isinstance(err.value, ValueError)
    assert "bus_inertia" in str(err.value)


@pytest.mark.parametrize(("kwargs", "match"), [
    ({"bus_mass": 0.0}, "bus_mass"),
    ({"rotor_speed": -1.0}, "rotor_speed"),
    ({"beta": 2.0}, "beta"),
])
def test_bad_parameters(kwargs, match):
    with pytest.raises(InvalidInput, match=match):
        build_spacecraft(**kwargs)


def test_configuration_bad_attitude(sc):
    with pytest.raises(InvalidInput, match="non-zero quaternion"):
        sc.configuration(attitude=[0, 0, 0, 0])
    with pytest.raises(InvalidInput, match="delta"):
        sc.configuration(delta=[0.0, 0.0])


def test_rotation_angle():
    assert rotation_angle([0.0, 0.0, np.sin(0.25), np.cos(0.25)]) == pytest.approx(0.5)
    assert rotation_angle([0.0, 0.0, -np.sin(0.25), -np.cos(0.25)]) == pytest.approx(0.5)
