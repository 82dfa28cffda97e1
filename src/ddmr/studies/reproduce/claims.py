"""Every claim of thesis chapter 5 checked, in report order.

Each claim is a small function of the ``Runs`` (in the ``claims_*`` modules) with its tolerance
written beside it; nothing is hard-coded, so the same function gives the other verdict on other
data.
"""

from __future__ import annotations

from collections.abc import Callable

from ddmr.analysis.report import Claim
from ddmr.studies.reproduce.claims_disturbance import (claim_chattering,
                                                       claim_disturbance_recovery, claim_matched,
                                                       claim_velocity_recovery,
                                                       claim_wheel_rejection)
from ddmr.studies.reproduce.claims_finite_time import claim_finite_time, claim_posture_finite_time
from ddmr.studies.reproduce.claims_open_loop import (claim_backward, claim_distance, claim_speed,
                                                     claim_straight, claim_turning)
from ddmr.studies.reproduce.claims_superiority import (claim_less_chattering,
                                                       claim_superior_convergence,
                                                       claim_superior_precision)
from ddmr.studies.reproduce.claims_tracking import (claim_saturation, claim_torque_5_13,
                                                    claim_torque_5_20, claim_tracking,
                                                    claim_two_metres, claim_velocity_2)
from ddmr.studies.reproduce.experiments import Runs

__all__ = ["CLAIMS", "evaluate_claims"]

CLAIMS: tuple[Callable[[Runs], Claim], ...] = (
    claim_straight, claim_distance, claim_speed, claim_backward, claim_turning,
    claim_tracking, claim_velocity_2, claim_two_metres, claim_finite_time,
    claim_posture_finite_time,
    claim_torque_5_13, claim_torque_5_20, claim_saturation,
    claim_disturbance_recovery, claim_velocity_recovery, claim_wheel_rejection, claim_matched,
    claim_chattering, claim_superior_convergence, claim_superior_precision,
    claim_less_chattering,
)


def evaluate_claims(runs: Runs) -> list[Claim]:
    """Every claim of ``CLAIMS`` evaluated on ``runs``."""
    return [fn(runs) for fn in CLAIMS]
