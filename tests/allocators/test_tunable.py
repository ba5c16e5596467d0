"""Each allocator's declared tunable parameters (issue 15) and the TunableParameter checks."""

import math

import numpy as np
import pytest

from overact_pin.allocators import (
    DLSParams,
    EKFParams,
    GPParams,
    PinvParams,
    QPParams,
    allocator_class,
    available_allocators,
)
from overact_pin.allocators.sr_dither import SRDitherParams
from overact_pin.allocators.tunable import TunableParameter
from overact_pin.exceptions import InvalidInput, UnknownName
from overact_pin.tuning import SearchSpace

DECLARED = {
    "dls": (DLSParams(), ["damping"]),
    "dls_nakamura": (DLSParams(variant="nakamura"), ["damping", "w0"]),
    "gradient_projection": (GPParams(), ["gain"]),
    "qp": (QPParams(), ["damping"]),
    "sr_dither": (SRDitherParams(), ["lambda0", "mu", "eps0", "omega"]),
}


@pytest.mark.parametrize("key", sorted(DECLARED))
def test_every_classical_allocator_declares_its_parameters(robots, key):
    params, names = DECLARED[key]
    declared = params.tunable(robots)
    assert [p.name for p in declared] == names
    for p in declared:
        # the documented default is the field's value, inside the bounds
        assert p.default == getattr(params, p.name)
        assert p.lower <= p.default <= p.upper
        lo, hi = p.gene_bounds
        assert lo < hi and p.from_gene(p.to_gene(p.default)) == pytest.approx(p.default)


def test_bounds_of_the_classical_declarations(planar):
    (lam,) = DLSParams().tunable(planar)
    assert (lam.scale, lam.gene_bounds) == ("log", (-4.0, 0.0))  # λ = 0.01 m ± 2 decades
    (gain,) = GPParams().tunable(planar)
    assert (gain.scale, gain.lower, gain.upper) == ("linear", 0.0, 10.0)
    (rho,) = QPParams().tunable(planar)
    assert rho.gene_bounds == (-6.0, -2.0)
    lam0, mu, eps0, omega = SRDitherParams().tunable(planar)
    assert (lam0.scale, mu.scale, eps0.scale, omega.scale) == ("log", "log", "linear", "linear")
    assert eps0.upper == 0.5 and omega.upper == pytest.approx(2 * math.pi)


def test_sr_dither_eps0_bound_keeps_E_positive_definite(panda):
    eps0 = SRDitherParams().tunable(panda)[2]
    assert eps0.upper == pytest.approx(0.45)  # m = 3: 0.9/(m - 1) < 1/(m - 1)
    SRDitherParams(eps0=eps0.upper).resolve(panda)  # accepted


@pytest.mark.parametrize("form", ["full", "tied"])
def test_ekf_declaration_is_the_search_space(robots, form):
    declared = EKFParams().tunable(robots, form=form)
    space = SearchSpace.default(robots, form=form)
    assert tuple(p.name for p in declared) == space.names
    np.testing.assert_array_equal([p.gene_bounds for p in declared], space.bounds)
    np.testing.assert_array_equal([p.to_gene(p.default) for p in declared], space.center)


def test_pinv_has_nothing_to_tune(planar):
    assert PinvParams().tunable(planar) == ()
    assert "pinv" in available_allocators()
    assert allocator_class("pinv").Params is PinvParams


@pytest.mark.parametrize("kwargs, err, match", [
    ({"lower": 1.0, "upper": 1.0}, InvalidInput, "expected lower < upper"),
    ({"lower": 0.0, "upper": 1.0}, InvalidInput, "log scale"),
    ({"default": 5.0}, InvalidInput, "outside its bounds"),
    ({"upper": math.inf}, InvalidInput, "finite number"),
    ({"scale": "exp"}, UnknownName, "valid: 'log', 'linear'"),
])
def test_invalid_tunable_parameters(kwargs, err, match):
    base = {"name": "x", "default": 0.5, "lower": 0.1, "upper": 1.0, "scale": "log"}
    with pytest.raises(err, match=match):
        TunableParameter(**{**base, **kwargs})


def test_linear_parameter_genes_are_values():
    p = TunableParameter("gain", 1.0, 0.0, 10.0, "linear")
    assert p.gene_bounds == (0.0, 10.0) and p.to_gene(2.5) == 2.5 and p.from_gene(2.5) == 2.5
