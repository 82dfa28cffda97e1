"""Robot parameters: derived quantities, the kernel vector layout, validation."""

from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np
import pytest
from pydantic import ValidationError

import ddmr.kernel.model.dynamics as dynamics
from ddmr.config.params import PARAM_INDEX, RobotParams

DEFAULTS = RobotParams()
OTHER = RobotParams(m_c=4.0, m_w=0.3, a=-0.07, D=0.2, r=0.08, I_c=1.2, I_m=0.05, I_w=0.004)


def test_table_5_1_defaults():
    p = DEFAULTS
    assert (p.m_c, p.m_w, p.a, p.D, p.r, p.I_c, p.I_m, p.I_w) == \
        (6.0, 0.5, 0.1, 0.25, 0.05, 3.0, 0.5, 0.01875)


@pytest.mark.parametrize("p", [DEFAULTS, OTHER], ids=["table-5.1", "other"])
def test_total_mass_and_inertia(p):
    assert p.m == p.m_c + 2 * p.m_w
    # I about the axle centre: body about its CoM + m_c a² (parallel axis), wheel masses at ±D,
    # wheels' diametral inertias
    assert p.I == pytest.approx(p.I_c + p.m_c * p.a**2 + 2 * p.m_w * p.D**2 + 2 * p.I_m,
                                rel=1e-15)


def test_defaults_numbers_from_design():
    # 2·0.5·0.25² + 6·0.1² + 2·0.5 + 3 = 0.0625 + 0.06 + 1 + 3
    assert DEFAULTS.I == pytest.approx(0.0625 + 0.06 + 1.0 + 3.0, rel=1e-15)
    assert DEFAULTS.I == pytest.approx(4.1225, rel=1e-15)
    assert DEFAULTS.m == 7.0


@pytest.mark.parametrize("p", [DEFAULTS, OTHER], ids=["table-5.1", "other"])
def test_mass_matrix_is_the_hessian_of_the_kinetic_energy(p):
    """M̄_ij by polarisation of T(η) = ½ m v² + ½ I ω² + ½ I_w (φ̇_r² + φ̇_l²) with
    v = r(φ̇_r + φ̇_l)/2, ω = r(φ̇_r − φ̇_l)/(2D) (a second formulation of eq 3.51)."""
    def T(wr, wl):
        v = p.r * (wr + wl) / 2
        w = p.r * (wr - wl) / (2 * p.D)
        return 0.5 * p.m * v**2 + 0.5 * p.I * w**2 + 0.5 * p.I_w * (wr**2 + wl**2)

    M11 = 2 * T(1.0, 0.0)
    M22 = 2 * T(0.0, 1.0)
    M12 = T(1.0, 1.0) - T(1.0, 0.0) - T(0.0, 1.0)
    np.testing.assert_allclose(p.mass_matrix, [[M11, M12], [M12, M22]], rtol=1e-13)
    M = p.mass_matrix
    assert M[0, 1] == M[1, 0] and M[0, 0] == M[1, 1]
    assert np.all(np.linalg.eigvalsh(M) > 0)


@pytest.mark.parametrize("p", [DEFAULTS, OTHER], ids=["table-5.1", "other"])
def test_body_form_inertias_diagonalise_the_mass_matrix(p):
    """Jᵀ M̄ J = diag(m_v, I_ω) with η = J (v, ω)ᵀ, J = [[1/r, D/r], [1/r, −D/r]]."""
    J = np.array([[1 / p.r, p.D / p.r], [1 / p.r, -p.D / p.r]])
    body = J.T @ p.mass_matrix @ J
    np.testing.assert_allclose(body, np.diag([p.translational_inertia, p.rotational_inertia]),
                               rtol=1e-13, atol=1e-12 * body.max())
    assert p.translational_inertia == pytest.approx(p.m + 2 * p.I_w / p.r**2, rel=1e-15)
    assert p.rotational_inertia == pytest.approx(p.I + 2 * p.I_w * p.D**2 / p.r**2, rel=1e-15)


@pytest.mark.parametrize("p", [DEFAULTS, OTHER], ids=["table-5.1", "other"])
def test_coriolis_coefficient_gives_the_body_form_centripetal_term(p):
    """Jᵀ V̄ η in body coordinates is (−c (2D/r²) ω², + c (2D/r²) ω v): c (2D/r²) must be m_c a."""
    c = p.coriolis_coefficient
    rng = np.random.default_rng(0)
    J = np.array([[1 / p.r, p.D / p.r], [1 / p.r, -p.D / p.r]])
    for v, w in rng.uniform(-3, 3, size=(20, 2)):
        eta = J @ [v, w]
        V = np.array([[0, c * w], [-c * w, 0]])
        body = J.T @ V @ eta
        np.testing.assert_allclose(body, [-p.m_c * p.a * w * w, p.m_c * p.a * w * v],
                                   rtol=1e-12, atol=1e-14)


@pytest.mark.parametrize("p", [DEFAULTS, OTHER], ids=["table-5.1", "other"])
def test_as_array_layout(p):
    arr = p.as_array()
    assert arr.dtype == np.float64 and arr.shape == (len(PARAM_INDEX),)
    assert sorted(PARAM_INDEX.values()) == list(range(len(PARAM_INDEX)))
    M = p.mass_matrix
    Minv = np.linalg.inv(M)
    expected = {
        "m_c": p.m_c, "m_w": p.m_w, "a": p.a, "D": p.D, "r": p.r, "I_c": p.I_c, "I_m": p.I_m,
        "I_w": p.I_w, "m": p.m, "I": p.I, "M11": M[0, 0], "M12": M[0, 1],
        "c": p.coriolis_coefficient, "m_v": p.translational_inertia,
        "I_omega": p.rotational_inertia, "Minv11": Minv[0, 0], "Minv12": Minv[0, 1],
        "k_c": p.r**3 * p.m_c * p.a / (4.0 * p.D**2),
    }
    assert set(PARAM_INDEX) <= set(expected), set(PARAM_INDEX) - set(expected)
    for name, idx in PARAM_INDEX.items():
        assert arr[idx] == pytest.approx(expected[name], rel=1e-13), name


def test_kernel_index_literals_agree_with_param_index():
    """The compiled code indexes the parameter vector with module-level integer literals
    (``ddmr.kernel.model.parameters``); each one must name the same slot as PARAM_INDEX."""
    from ddmr.kernel.model import parameters

    by_upper = {k.upper(): k for k in PARAM_INDEX}
    checked = 0
    for lit, key in by_upper.items():
        assert getattr(parameters, lit) == PARAM_INDEX[key], (lit, key)
        checked += 1
    assert checked == len(PARAM_INDEX) == parameters.N_PARAMS


POSITIVE_FIELDS = ["m_c", "m_w", "D", "r", "I_c", "I_m", "I_w"]


@pytest.mark.parametrize("field", POSITIVE_FIELDS)
@pytest.mark.parametrize("bad", [0.0, -1.0, math.nan, math.inf, -math.inf])
def test_non_positive_or_non_finite_rejected_with_field_name(field, bad):
    with pytest.raises(ValidationError) as info:
        RobotParams(**{field: bad})
    errors = info.value.errors()
    assert len(errors) == 1 and errors[0]["loc"] == (field,)
    assert field in str(info.value)


@pytest.mark.parametrize("value", [0.0, -0.1, 0.3])
def test_offset_a_may_be_zero_or_negative(value):
    p = RobotParams(a=value)
    assert p.a == value
    assert p.coriolis_coefficient == pytest.approx(p.r**2 * p.m_c * value / (2 * p.D), abs=0)


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
def test_offset_a_must_be_finite(bad):
    with pytest.raises(ValidationError) as info:
        RobotParams(a=bad)
    assert info.value.errors()[0]["loc"] == ("a",)


def test_unknown_field_rejected_and_frozen():
    with pytest.raises(ValidationError) as info:
        RobotParams(L=0.5)
    assert info.value.errors()[0]["loc"] == ("L",)
    with pytest.raises(ValidationError):
        DEFAULTS.m_c = 3.0  # type: ignore[misc]
