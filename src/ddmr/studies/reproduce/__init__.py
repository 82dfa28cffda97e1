"""Reproduce thesis chapter 5: run every experiment, draw every result figure, check every claim.

``reproduce_thesis(out_dir)`` runs the open-loop torque tests (Figs 5.2-5.7), the circular
tracking runs from the thesis's starting poses (Figs 5.9-5.16), the disturbed run (Figs
5.17-5.22) and the extra runs the claims need (Ω = 2, matched uncertainty only, the printed eq
4.29, actuator saturation), then writes ``fig5_XX.png`` per thesis figure, ``cmp_*.png``
comparisons, ``claims.json`` and a self-contained ``report.html``, each file atomically.

Every verdict is a function of the measured results with a tolerance stated beside it
(``CLAIMS``); nothing is hard-coded.  Figs 5.1 and 5.8 are Simulink block diagrams and are not
reproduced.

Modules: ``experiments`` (the runs, the baselines, ``Runs``), ``measures`` (measurements the
claims share), ``claims_open_loop``, ``claims_tracking``, ``claims_finite_time``,
``claims_disturbance`` and ``claims_superiority`` (one function per claim), ``convergence``
(the finite-time-or-exponential rule), ``claims`` (their order, ``CLAIMS``), ``sensitivity``
(the verdicts at other guard floors and bands), ``figure_plots`` and ``figures`` (figure specs
and rendering), ``runner`` (``reproduce_thesis``). Importing the package selects no matplotlib backend.
"""

from ddmr.studies.reproduce.claims import CLAIMS, evaluate_claims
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
from ddmr.studies.reproduce.experiments import (BASELINE_INNER, BASELINE_SCENARIOS,
                                                HEAD_BAND_RAD, NOTES, POS_BAND_M, RUNS,
                                                SATURATION_NM, THESIS_DISTANCE_M, Runs,
                                                baseline_key, run_baselines, run_experiments,
                                                with_baseline_controller)
from ddmr.studies.reproduce.figures import COMPARISONS, DPI, FIGURES, FigureSpec, render_figures
from ddmr.studies.reproduce.measures import distance_travelled
from ddmr.studies.reproduce.runner import Reproduction, reproduce_thesis
from ddmr.studies.reproduce.sensitivity import GUARD_FLOORS, POS_BANDS, with_sensitivity

__all__ = ["RUNS", "FIGURES", "COMPARISONS", "CLAIMS", "NOTES", "Runs", "Reproduction",
           "run_experiments", "evaluate_claims", "render_figures", "reproduce_thesis",
           "THESIS_DISTANCE_M", "POS_BAND_M", "HEAD_BAND_RAD", "BASELINE_INNER",
           "BASELINE_SCENARIOS", "baseline_key", "run_baselines",
           "DPI", "SATURATION_NM", "FigureSpec", "distance_travelled", "with_baseline_controller",
           "claim_straight", "claim_distance", "claim_speed", "claim_backward", "claim_turning",
           "claim_tracking", "claim_velocity_2", "claim_two_metres", "claim_finite_time",
           "claim_posture_finite_time", "claim_torque_5_13", "claim_torque_5_20",
           "claim_saturation", "claim_disturbance_recovery", "claim_velocity_recovery",
           "claim_wheel_rejection", "claim_matched", "claim_chattering",
           "claim_superior_convergence", "claim_superior_precision", "claim_less_chattering",
           "GUARD_FLOORS", "POS_BANDS", "with_sensitivity"]
