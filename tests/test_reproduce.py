"""`ddmr reproduce thesis`: files, report, and claims checked against independent recomputation.

The reproduction runs once per module (through the CLI, into a temporary directory); the tests
read what it wrote.
"""

from __future__ import annotations

import base64
import io
import json
import math
import os
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from PIL import Image
from typer.testing import CliRunner

from ddmr.studies import reproduce as R
from ddmr.studies.reproduce.claims_finite_time import _bound
from ddmr.studies.reproduce.claims_tracking import _torque_claim
from ddmr.cli import app
from ddmr.config.params import RobotParams
from ddmr.analysis.report import ERRATA, VERDICTS
from ddmr.config import load_scenario
from ddmr.sim import simulate

EXPECTED_FIGURES = [f"fig5_{n:02d}.png" for n in (2, 3, 4, 5, 6, 7, *range(9, 23))]
PNG_MAGIC = b"\x89PNG\r\n\x1a\n"
TESTS_DIR = Path(__file__).parent


@pytest.fixture(scope="module")
def out(tmp_path_factory) -> Path:
    directory = tmp_path_factory.mktemp("reproduce") / "thesis"
    result = CliRunner().invoke(app, ["reproduce", "thesis", "--out", str(directory)])
    assert result.exit_code == 0, result.output
    assert "claims:" in result.output
    return directory


@pytest.fixture(scope="module")
def claims(out) -> dict[str, dict]:
    data = json.loads((out / "claims.json").read_text(encoding="utf-8"))
    return {c["id"]: c for c in data["claims"]}


@pytest.fixture(scope="module")
def html(out) -> str:
    return (out / "report.html").read_text(encoding="utf-8")


def test_every_thesis_figure_is_a_valid_png(out):
    assert [f.name for f in sorted(out.glob("fig5_*.png"))] == EXPECTED_FIGURES
    assert [f.file for f in R.FIGURES] == EXPECTED_FIGURES  # 5.1 and 5.8 are block diagrams
    for name in EXPECTED_FIGURES:
        data = (out / name).read_bytes()
        assert data[:8] == PNG_MAGIC
        with Image.open(io.BytesIO(data)) as img:
            img.verify()
        with Image.open(io.BytesIO(data)) as img:
            assert img.format == "PNG" and img.size[0] >= 400 and img.size[1] >= 300


def test_no_temporary_files_left(out):
    assert [p.name for p in out.iterdir() if p.name.startswith(".") or "tmp" in p.name] == [
        ".ddmr-output"]  # the marker that says ddmr made the directory


def test_report_embeds_every_figure_byte_for_byte(out, html):
    files = EXPECTED_FIGURES + [c[0] for c in R.COMPARISONS]
    assert html.count("data:image/png;base64,") == len(files) == 23
    embedded = re.findall(r'src="data:image/png;base64,([A-Za-z0-9+/=]+)"', html)
    assert sorted(embedded) == sorted(base64.b64encode((out / f).read_bytes()).decode()
                                      for f in files)


def test_report_is_self_contained(html):
    assert not re.search(r"https?://|ftp://|www\.", html)
    assert not re.search(r"<(link|script|iframe)\b", html, re.I)
    refs = re.findall(r'\b(?:src|href)="([^"]*)"', html)
    assert len(refs) == 23 and all(ref.startswith("data:image/png;base64,") for ref in refs)
    assert "url(" not in html


def test_report_has_captions_claims_verdicts_errata_and_provenance(html, claims):
    for spec in R.FIGURES:
        assert spec.caption.replace("'", "&#x27;") in html
    table = html[html.index('<table class="claims">'):]
    rows = re.findall(r'<tr class="([a-z-]+)" id="claim-([^"]+)">(.*?)</tr>', table)
    assert [r[1] for r in rows] == list(claims)
    for css, cid, body in rows:
        verdict = claims[cid]["verdict"]
        assert css == verdict.replace(" ", "-")
        assert f'<td class="verdict">{verdict}</td>' in body
    confirmed = sum(c["verdict"] == "confirmed" for c in claims.values())
    refuted = sum(c["verdict"] == "refuted" for c in claims.values())
    assert f"<b>{confirmed}</b> confirmed" in html and f"<b>{refuted}</b> refuted" in html
    for erratum in ERRATA:
        assert erratum.where in html
    for key in ("ddmr version", "git commit", "runtime", "ddmr reproduce thesis --out"):
        assert key in html


def test_claims_json_summary_matches_claims(out, claims):
    data = json.loads((out / "claims.json").read_text(encoding="utf-8"))
    assert {v: sum(c["verdict"] == v for c in claims.values()) for v in VERDICTS} == \
        data["summary"]
    assert len(claims) == len(R.CLAIMS) >= 10
    for c in claims.values():
        assert c["verdict"] in VERDICTS and c["tolerance"] and c["why"] and c["measured"]


def test_72_m_claim_equals_the_analytic_distance(claims):
    p = RobotParams()
    accel = 2 * 0.78 / (p.r * (p.m + 2 * p.I_w / p.r**2))  # [m/s²]
    distance = 0.5 * accel * 10.0**2
    assert distance == pytest.approx(70.909090909, rel=1e-9)
    c = claims["open-loop-distance"]
    assert c["measured"]["distance_m"] == pytest.approx(distance, rel=1e-9)
    # |70.909 − 72| / 72 = 1.5 % is inside the stated 3 % reading tolerance
    assert c["measured"]["relative_error"] == pytest.approx(abs(distance - 72) / 72, rel=1e-9)
    assert c["verdict"] == "confirmed"
    s = claims["open-loop-speed"]
    assert s["measured"]["speed_end_mps"] == pytest.approx(accel * 10.0, rel=1e-9)  # 14.18
    assert s["measured"]["mean_speed_mps"] == pytest.approx(distance / 10.0, rel=1e-9)
    assert s["verdict"] == "refuted"


def test_first_period_torque_equals_a_direct_simulation(claims):
    direct = simulate(load_scenario("thesis-circle-from-2-1-30deg"))
    first = float(np.max(np.abs(direct.tau[0])))
    after = float(np.max(np.abs(direct.tau[1:])))
    c = claims["initial-torque-150-fig5.13"]
    assert c["measured"]["first_period_torque_Nm"] == pytest.approx(first, rel=1e-12)
    assert c["measured"]["peak_after_first_Nm"] == pytest.approx(after, rel=1e-12)
    assert first > 200.0 and after < 100.0  # neither is ≈ 150 N m
    assert c["verdict"] == "refuted"
    disturbed = simulate(load_scenario("thesis-disturbed"))
    assert claims["initial-torque-150-fig5.20"]["measured"]["first_period_torque_Nm"] == \
        pytest.approx(float(np.max(np.abs(disturbed.tau[0]))), rel=1e-12)


def test_velocity_claim_reports_both_readings_of_table_5_2(claims):
    m = claims["velocity-2"]["measured"]
    assert m["v_omega1_mps"] == pytest.approx(1.0, abs=1e-3)  # x_d = 1 + cos t
    assert m["w_omega1_radps"] == pytest.approx(1.0, abs=1e-3)
    assert m["v_omega2_mps"] == pytest.approx(2.0, abs=1e-3)  # v_r = ω_r = 2
    assert m["w_omega2_radps"] == pytest.approx(2.0, abs=1e-3)
    assert claims["velocity-2"]["verdict"] == "refuted"


def test_matched_uncertainty_and_disturbance_claims(claims):
    assert claims["matched-insensitive"]["measured"]["max_path_difference_m"] < 1e-3
    assert claims["matched-insensitive"]["verdict"] == "confirmed"
    d = claims["disturbance-recovery"]["measured"]
    assert d["peak_head_5_10_rad"] > 0.01  # heading leaves the band while the torque acts
    assert claims["disturbance-recovery"]["verdict"] == "refuted"


def test_posture_error_decays_at_the_reference_turn_rate(claims):
    m = claims["finite-time-posture"]["measured"]
    for i in (0, 1):
        assert m[f"circle_origin:rate_{i}_per_s"] == pytest.approx(1.0, rel=0.01)
        assert m[f"circle_omega2:rate_{i}_per_s"] == pytest.approx(2.0, rel=0.01)
    assert claims["finite-time-posture"]["verdict"] == "refuted"
    assert claims["finite-time-surfaces"]["verdict"] == "confirmed"


def test_eq_2_40_bound_and_its_small_error_extension():
    surface = load_scenario("thesis-circle").controller.inner.surface  # α 5, β 1, ε 1, δ 0.6
    x0 = math.pi / 2
    assert _bound(x0, surface) == pytest.approx(math.log(x0) / 5 + 1 / 0.4, rel=1e-14)
    assert _bound(0.5, surface) == pytest.approx(0.5**0.4 / 0.4, rel=1e-14)
    assert _bound(0.0, surface) == 0.0


def test_verdicts_follow_the_measurements():
    """The same claim functions give the other verdict on other data: nothing is hard-coded."""
    runs = R.run_experiments(("forward", "circle_2_1_30", "circle_omega2", "saturated_origin"))
    assert R.claim_distance(runs).verdict == "confirmed"
    stronger = simulate(load_scenario("open-loop-forward", ["controller.torque_right=1.0",
                                                            "controller.torque_left=1.0"]))
    runs.results["forward"] = stronger  # 1 N m: 90.9 m
    assert R.claim_distance(runs).measured["distance_m"] == pytest.approx(70.909090909 / 0.78)
    assert R.claim_distance(runs).verdict == "refuted"
    assert R.claim_velocity_2(runs).verdict == "refuted"
    runs.results["circle_2_1_30"] = runs["circle_omega2"]
    assert R.claim_velocity_2(runs).verdict == "confirmed"
    # a 150 N m actuator limit makes the first-period torque exactly 150 N m
    saturated = _torque_claim(runs, "saturated_origin", "x", "5.13", "limited")
    assert saturated.measured["first_period_torque_Nm"] == pytest.approx(150.0, abs=1e-9)
    assert saturated.verdict == "confirmed"


def test_table_5_1_interpretation_is_the_default():
    """Table 5.1's d is the centre-of-mass offset a, its L = 0.5 m the full separation 2D."""
    p = RobotParams()
    assert (p.a, p.D, 2 * p.D) == (0.1, 0.25, 0.5)
    assert p.I == pytest.approx(2 * 0.5 * 0.25**2 + 6 * 0.1**2 + 2 * 0.5 + 3.0, rel=1e-15)
    assert p.I == pytest.approx(4.1225, rel=1e-12)


def test_errata_cite_tests_that_exist():
    for erratum in ERRATA:
        for ref in erratum.tests.split(", "):
            file, _, name = ref.partition("::")
            path = TESTS_DIR.parent / file
            assert path.is_file(), ref
            assert re.search(rf"^def {re.escape(name)}\(", path.read_text(encoding="utf-8"),
                             re.M), ref


def test_import_selects_no_backend_and_no_other_study():
    """Importing the reproduction leaves matplotlib's backend alone and loads no other study."""
    code = ("import sys, matplotlib\n"
            "before = matplotlib.rcParams._get_backend_or_none()\n"
            "import ddmr.studies.reproduce\n"
            "print(matplotlib.rcParams._get_backend_or_none() == before,"
            " 'matplotlib.pyplot' in sys.modules,"
            " [m for m in sys.modules if m.startswith('ddmr.studies.')"
            " and not m.startswith('ddmr.studies.reproduce')])\n")
    env = {k: v for k, v in os.environ.items() if k != "MPLBACKEND"}
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env,
                          check=True)
    assert done.stdout.strip() == "True False []"


def test_cli_unknown_target_is_one_line_exit_2(tmp_path):
    result = CliRunner().invoke(app, ["reproduce", "paper", "--out", str(tmp_path / "o")])
    assert result.exit_code == 2
    assert result.output.strip() == "error: unknown target 'paper'; known: thesis"
    assert "Traceback" not in result.output and not (tmp_path / "o").exists()


def test_cli_out_that_is_a_file_is_one_line_exit_2(tmp_path):
    target = tmp_path / "file"
    target.write_text("x")
    result = CliRunner().invoke(app, ["reproduce", "thesis", "--out", str(target)])
    assert result.exit_code == 2
    assert result.output.strip() == f"error: --out {target}: exists and is not a directory"


def test_superiority_claims_are_recomputed_and_flip_with_the_data(claims):
    """The baseline comparison: a table value equals a direct simulation of that pairing, and the
    same claim function confirms when the baselines are made no better than the thesis."""
    from ddmr.studies.compare import with_controller
    from ddmr.config.registry import controller_config
    from ddmr.analysis.metrics import compute_metrics

    chat = claims["less-chattering"]
    scenario = with_controller(load_scenario("thesis-circle"),
                               controller_config("thesis-gftsm+smc"))
    m = compute_metrics(simulate(scenario))
    direct = max(m["chattering_r_after_first"], m["chattering_l_after_first"])
    assert chat["measured"]["circle_origin|smc"] == pytest.approx(direct, rel=1e-12)
    for cid in ("superior-convergence", "superior-precision", "less-chattering"):
        assert claims[cid]["verdict"] in VERDICTS

    runs = R.Runs({}, {})
    for key in R.BASELINE_SCENARIOS:
        runs.metrics[key] = {"chattering_r_after_first": 10.0, "chattering_l_after_first": 5.0}
        for inner in R.BASELINE_INNER:
            runs.metrics[R.baseline_key(key, inner)] = {
                "chattering_r_after_first": 10.0, "chattering_l_after_first": 20.0}
    assert R.claim_less_chattering(runs).verdict == "confirmed"
    runs.metrics[R.baseline_key(R.BASELINE_SCENARIOS[0], "smc")]["chattering_l_after_first"] = 1.0
    runs.metrics[R.baseline_key(R.BASELINE_SCENARIOS[0], "smc")]["chattering_r_after_first"] = 1.0
    assert R.claim_less_chattering(runs).verdict == "refuted"


def test_verdicts_state_their_assumptions_and_the_sensitivity_marks_fig_5_13(out, claims, html):
    data = json.loads((out / "claims.json").read_text(encoding="utf-8"))
    assert "initial-torque-150-fig5.13" in data["depends_on_the_choice"]
    c = claims["initial-torque-150-fig5.13"]
    assert c["assumptions"]["guard floor"] == "0.0001 rad"
    assert c["sensitivity"]["guard floor [rad]"]["0.001"] == "confirmed"
    assert c["sensitivity"]["guard floor [rad]"]["0.0001"] == c["verdict"] == "refuted"
    assert c["depends_on"] == ["guard floor [rad]"]
    reach = claims["reach-after-2m"]
    assert reach["assumptions"]["position band"] == "0.01 m"
    assert set(reach["sensitivity"]["position band [m]"]) == {"0.01", "0.05", "0.1", "0.2"}
    for cid, claim in claims.items():
        assert claim["assumptions"], cid
        assert set(claim["sensitivity"]) == {"guard floor [rad]", "position band [m]"}, cid
    assert "Sensitivity of the verdicts to the choices" in html
    assert "depends on the choice: guard floor [rad]" in html


def test_the_report_has_the_thesis_cascade_on_real_robots(out, html):
    """robots.json's rows are the runs of ddmr.studies.reproduce.robots, each checked here by
    simulating its scenario again; the report shows the section."""
    from ddmr.analysis.metrics import compute_metrics
    rows = json.loads((out / "robots.json").read_text(encoding="utf-8"))["rows"]
    assert len(rows) == 12 and "On robots that exist" in html
    burger = next(r for r in rows if r["scenario"] == "turtlebot3-burger-circle"
                  and r["thesis cascade"] == "as published")
    m = compute_metrics(simulate(load_scenario("turtlebot3-burger-circle"), record=None))
    assert burger["final_position_error"] == m["final_position_error"] < 1e-4
    assert burger["peak_current"] <= 1.3  # the XL430-W250's stall current at 11.1 V
    assert all(0.0 <= r["share_any_limit"] <= 1.0 for r in rows)


def test_the_report_has_the_thesis_cascade_with_real_sensing(out, html):
    from ddmr.analysis.metrics import compute_metrics
    rows = json.loads((out / "robots.json").read_text(encoding="utf-8"))["sensing"]
    assert [r["feedback"] for r in rows][0] == "exact state" and len(rows) == 4
    assert "With real sensing" in html
    exact = compute_metrics(simulate(load_scenario("thesis-circle")))
    assert rows[0]["final_position_error"] == exact["final_position_error"]
    assert rows[0]["rms_estimation_error"] is None
    assert all(r["rms_estimation_error"] > 0 for r in rows[1:])
    # the estimate's error bounds how close the cascade gets
    for r in rows[1:]:
        assert r["final_position_error"] < 5 * r["rms_estimation_error"] + 1e-5


def test_the_report_has_the_thesis_cascade_on_planned_references(out, html):
    rows = json.loads((out / "robots.json").read_text(encoding="utf-8"))["navigation"]
    assert len(rows) == 8 and "With a planned reference" in html
    assert all(r["collided"] == 0.0 and r["min_clearance"] > 0.0 for r in rows)


def test_the_report_has_the_controllers_when_the_wheels_slip(out, html):
    """robots.json's slip rows: every slip scenario × controller; the thesis cascade's row
    re-simulated; slipping costs accuracy against rolling, most on the thesis robot."""
    from ddmr.analysis.metrics import compute_metrics
    from ddmr.studies.reproduce.slip_rows import SLIP_CONTROLLERS, slip_scenarios
    rows = json.loads((out / "robots.json").read_text(encoding="utf-8"))["slip"]
    assert len(rows) == len(slip_scenarios()) * len(SLIP_CONTROLLERS)
    assert "When the wheels slip" in html
    thesis = next(r for r in rows if r["scenario"] == "thesis-circle-slip"
                  and r["controller"] == "thesis")
    m = compute_metrics(simulate(load_scenario("thesis-circle-slip"), record=None))
    assert thesis["final_position_error"] == m["final_position_error"]
    assert thesis["rolling_final_position_error"] < 1e-4 < 1.0 < thesis["final_position_error"]
    assert thesis["sliding_share"] > 0.9  # 1,041 N m at the start: the wheels spin at once
    assert all(0.0 <= r["sliding_share"] <= 1.0 and r["peak_slip"] >= 0.0 for r in rows)
    burger = next(r for r in rows if r["scenario"] == "turtlebot3-burger-slip"
                  and r["controller"] == "thesis")
    assert burger["final_position_error"] < 1e-3 and burger["sliding_share"] < 0.05
