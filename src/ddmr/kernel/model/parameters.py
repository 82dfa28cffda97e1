"""The robot parameter vector the compiled code takes, and the derived quantities in it.

Base parameters (SI): m_c [kg] body mass without wheels, m_w [kg] each wheel with its rotor,
a [m] axle centre → centre of mass (forward), D [m] half the wheel separation, r [m] wheel radius,
I_c [kg m²] body yaw inertia about its centre of mass, I_m [kg m²] each wheel about a diameter,
I_w [kg m²] each wheel about its axle. Derived (docs/model.md):

    m = m_c + 2 m_w,   I = 2 m_w D² + m_c a² + 2 I_m + I_c,
    M̄ = [[M11, M12], [M12, M11]],  M11 = I_w + r²(mD² + I)/(4D²),  M12 = r²(mD² − I)/(4D²),
    c = r² m_c a/(2D) (V̄ = [[0, cθ̇], [−cθ̇, 0]]),  k_c = c r/(2D) (so that cθ̇ = k_c(φ̇_r − φ̇_l)),
    m_v = m + 2 I_w/r²,  I_ω = I + 2 I_w D²/r²,  M̄⁻¹ = [[Minv11, Minv12], [Minv12, Minv11]].
"""

from __future__ import annotations

import numpy as np

__all__ = ["PARAM_NAMES", "BASE_NAMES", "PARAM_INDEX", "N_PARAMS", "parameter_vector",
           "derived_parameters"]

BASE_NAMES = ("m_c", "m_w", "a", "D", "r", "I_c", "I_m", "I_w")
PARAM_NAMES = BASE_NAMES + ("m", "I", "M11", "M12", "c", "m_v", "I_omega", "Minv11", "Minv12",
                            "k_c")
PARAM_INDEX = {name: i for i, name in enumerate(PARAM_NAMES)}
N_PARAMS = len(PARAM_NAMES)

# indices as literals for the compiled code (tests check them against PARAM_INDEX)
M_C, M_W, A, D, R, I_C, I_M, I_W, M, I, M11, M12, C, M_V, I_OMEGA, MINV11, MINV12, K_C = range(18)


def derived_parameters(m_c: float, m_w: float, a: float, D: float, r: float, I_c: float,
                       I_m: float, I_w: float) -> dict[str, float]:
    """Every entry of ``PARAM_NAMES`` from the base parameters (SI units)."""
    m = m_c + 2.0 * m_w
    inertia = 2.0 * m_w * D**2 + m_c * a**2 + 2.0 * I_m + I_c
    m11 = I_w + r**2 * (m * D**2 + inertia) / (4.0 * D**2)
    m12 = r**2 * (m * D**2 - inertia) / (4.0 * D**2)
    c = r**2 * m_c * a / (2.0 * D)
    det = m11 ** 2 - m12 ** 2
    return {
        "m_c": m_c, "m_w": m_w, "a": a, "D": D, "r": r, "I_c": I_c, "I_m": I_m, "I_w": I_w,
        "m": m, "I": inertia, "M11": m11, "M12": m12, "c": c,
        "m_v": m + 2.0 * I_w / r**2, "I_omega": inertia + 2.0 * I_w * D**2 / r**2,
        "Minv11": m11 / det, "Minv12": -m12 / det, "k_c": c * r / (2.0 * D),
    }


def parameter_vector(**base: float) -> np.ndarray:
    """The float64 vector laid out by ``PARAM_INDEX`` for base parameters given by name."""
    values = derived_parameters(**base)
    return np.array([values[name] for name in PARAM_NAMES], dtype=np.float64)
