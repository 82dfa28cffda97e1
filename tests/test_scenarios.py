"""Scenario files: the built-ins, --set overrides, TOML round trips and one-line errors."""

from __future__ import annotations

import io
import math
import re
import tomllib
import typing
from pathlib import Path

import pytest

from ddmr.errors import ScenarioError, UserError
from ddmr.config import (apply_overrides, builtin_description, builtin_names, load_scenario,
                            load_scenario_text, parse_override, scenario_to_toml)
from ddmr.config.schema import CascadeController, OpenLoopController

EXPECTED_BUILTINS = {
    # name: (controller type, (tau_r, tau_l) [N m] or circle omega [rad/s], (x, y, theta))
    "open-loop-forward": ("open-loop", (0.78, 0.78), (0.0, 0.0, 0.0)),
    "open-loop-backward": ("open-loop", (-0.78, -0.78), (0.0, 0.0, 0.0)),
    "open-loop-ccw": ("open-loop", (0.78, 0.0), (0.0, 0.0, 0.0)),
    "open-loop-cw": ("open-loop", (0.0, 0.78), (0.0, 0.0, 0.0)),
    "thesis-circle": ("cascade", 1.0, (0.0, 0.0, 0.0)),
    "thesis-circle-from-1-1-0": ("cascade", 1.0, (1.0, 1.0, 0.0)),
    "thesis-circle-from-2-1-30deg": ("cascade", 1.0, (2.0, 1.0, math.pi / 6)),
    "thesis-circle-from-1-0-60deg": ("cascade", 1.0, (1.0, 0.0, math.pi / 3)),
    "thesis-circle-omega2": ("cascade", 2.0, (0.0, 0.0, 0.0)),
    "thesis-disturbed": ("cascade", 1.0, (0.0, 0.0, 0.0)),
    "thesis-circle-encoders": ("cascade", 1.0, (0.0, 0.0, 0.0)),
    "thesis-circle-ekf": ("cascade", 1.0, (0.0, 0.0, 0.0)),
    "thesis-circle-slip": ("cascade", 1.0, (0.0, 0.0, 0.0)),
    "thesis-circle-split-mu": ("cascade", 1.0, (0.0, 0.0, 0.0)),
}
TABLE_5_1 = dict(m_c=6.0, m_w=0.5, a=0.1, D=0.25, r=0.05, I_c=3.0, I_m=0.5, I_w=0.01875)


def test_builtin_names_are_the_documented_set():
    from ddmr.config.robot_scenarios import all_names
    from ddmr.config.nav_scenarios import MAPS, ROBOTS, nav_name
    generated = set(all_names())  # test_presets.py
    generated |= {nav_name(m, r) for m in MAPS for r in ROBOTS}  # test_navigation.py
    assert [n for n in builtin_names() if n not in generated] == sorted(EXPECTED_BUILTINS)
    assert generated <= set(builtin_names())


@pytest.mark.parametrize("name", sorted(EXPECTED_BUILTINS))
def test_builtin_validates_with_stated_values(name):
    kind, drive, (x, y, theta) = EXPECTED_BUILTINS[name]
    s = load_scenario(name)
    assert s.name == name
    desc = builtin_description(name)
    assert desc == s.description and desc and "\n" not in desc
    assert s.controller.type == kind
    assert (s.initial.x, s.initial.y, s.initial.theta) == pytest.approx((x, y, theta), abs=1e-15)
    assert s.initial.as_tuple()[3:] == (0.0, 0.0, 0.0, 0.0)
    assert (s.sim.t_final, s.sim.control_period, s.sim.substeps) == (10.0, 1e-3, 4)
    assert s.seed == 0
    assert s.robot.model_dump(exclude={"preset"}) == TABLE_5_1
    if kind == "open-loop":
        assert isinstance(s.controller, OpenLoopController)
        assert (s.controller.torque_right, s.controller.torque_left) == drive
        assert s.controller.steps == []
    else:
        assert isinstance(s.controller, CascadeController)
        ref = s.reference
        assert (ref.center_x, ref.center_y, ref.radius, ref.omega) == (1.0, 1.0, 1.0, drive)
    disturbed = name == "thesis-disturbed"
    d = s.disturbance
    assert d.matched.amplitude == (1.0 if disturbed else 0.0)
    assert d.external.variance == (10.0 if disturbed else 0.0)
    assert (s.sensing is None) == (name not in ("thesis-circle-encoders", "thesis-circle-ekf"))
    slip = {"thesis-circle-slip": (0.3, None), "thesis-circle-split-mu": (0.8, 0.1)}
    assert (s.traction is None) == (name not in slip)
    if s.traction is not None:
        assert (s.traction.mu, s.traction.mu_left) == slip[name]


def test_disturbed_scenario_is_table_5_4():
    d = load_scenario("thesis-disturbed").disturbance
    assert (d.matched.amplitude, d.matched.frequency) == (1.0, 20.0)
    ext = d.external
    assert (ext.variance, ext.mean, ext.hold_time, ext.t_on_right, ext.t_on_left) == (
        10.0, 0.0, 0.1, 3.0, 5.0)


@pytest.mark.parametrize("name", sorted(EXPECTED_BUILTINS))
def test_resolved_toml_round_trips(name):
    s = load_scenario(name)
    text = scenario_to_toml(s)
    assert load_scenario_text(text) == s
    assert "model" not in tomllib.loads(text).get("controller", {})  # None is left out


def test_infinite_torque_limit_is_written_as_toml_inf():
    text = scenario_to_toml(load_scenario("thesis-circle"))
    assert "torque_limit = inf" in text
    assert math.isinf(load_scenario_text(text).controller.torque_limit)


@pytest.mark.parametrize("item, path, value", [
    ("robot.r=0.06", ["robot", "r"], 0.06),
    ("sim.substeps = 8", ["sim", "substeps"], 8),
    ("controller.torque_limit=inf", ["controller", "torque_limit"], math.inf),
    ("name=my run", ["name"], "my run"),  # not TOML: taken as a string
    ('name="quoted"', ["name"], "quoted"),
    ("x.y=[1, 2]", ["x", "y"], [1, 2]),
    ("flag=true", ["flag"], True),
])
def test_parse_override(item, path, value):
    assert parse_override(item) == (path, value)


def test_overrides_change_only_their_field_and_create_tables():
    base = load_scenario("open-loop-forward")
    s = load_scenario("open-loop-forward", [
        "robot.r=0.06", "disturbance.matched.amplitude=2", "sim.t_final=0.5",
        "controller.steps=[{t = 0.25, torque_right = -1.0}]"])
    assert s.robot.r == 0.06 and s.robot.m_c == base.robot.m_c
    assert s.disturbance.matched.amplitude == 2.0
    assert s.sim.t_final == 0.5
    assert [(st.t, st.torque_right, st.torque_left) for st in s.controller.steps] == [
        (0.25, -1.0, 0.0)]
    assert s.controller.torque_right == 0.78


def test_overrides_do_not_mutate_their_input():
    data = {"robot": {"r": 0.05}}
    apply_overrides(data, ["robot.r=0.07"])
    assert data == {"robot": {"r": 0.05}}


def test_later_override_wins_and_can_switch_controller():
    s = load_scenario("thesis-circle", ["robot.r=0.07", "robot.r=0.08"])
    assert s.robot.r == 0.08
    s = load_scenario("thesis-circle", ["controller={type = 'open-loop', torque_left = 1.5}"])
    assert (s.controller.type, s.controller.torque_left) == ("open-loop", 1.5)


def _error(source="thesis-circle", overrides=(), text=None) -> str:
    with pytest.raises(ScenarioError) as info:
        if text is None:
            load_scenario(source, overrides)
        else:
            load_scenario_text(text, overrides)
    msg = str(info.value)
    assert "\n" not in msg
    assert isinstance(info.value, UserError)
    return msg


@pytest.mark.parametrize("overrides, expected", [
    (["robot.r=-0.05"], "robot.r: must be positive and finite, got -0.05"),
    (["robot.r=nan"], "robot.r: must be positive and finite, got nan"),
    (["robot.r=fast"], "robot.r: input should be a valid number"),
    (["initial.x=inf"], "initial.x: input should be a finite number"),
    (["controller.inner.k9=1"], "controller.inner.k9: unknown field"),
    (["controller.inner.rho=3"], "controller.inner.rho: must be a positive even integer, got 3"),
    (["reference.omega=0"], "reference.omega: must be non-zero"),
    (["sim.t_final=0.0105"], "sim: t_final (0.0105) must be a whole number of control periods"),
    (["seed=-1"], "seed: input should be greater than or equal to 0, got -1"),
    (["controller.type=pid"], "controller: unknown type 'pid'"),
    (["controller.inner.law=foo"], "controller.inner: unknown inner law 'foo'; known:"),
    (["robot=3"], "robot: input should be a valid dictionary"),
    (["robot.r.x=1"], "robot.r is a value, not a table"),
    (["noequals"], "expected dotted.key=value"),
    (["=3"], "expected dotted.key=value"),
    (["robot..r=3"], "expected dotted.key=value"),
])
def test_bad_values_name_the_field(overrides, expected):
    assert expected in _error(overrides=overrides)


def test_unknown_key_in_text_and_missing_type_are_named():
    msg = _error(text="[robot]\nr = 0.05\nwheels = 2\n\n[controller]\ntorque_right = 1.0\n")
    assert "robot.wheels: unknown field" in msg
    assert "controller: needs a type (one of 'open-loop', 'cascade', 'mpc')" in msg


def test_nan_in_file_is_rejected():
    assert "robot.m_c: must be positive and finite, got nan" in _error(
        text="[robot]\nm_c = nan\n")


def test_broken_toml_reports_the_line():
    msg = _error(text='name = "x"\n\n[robot]\nr = 0.05 0.06\n')
    assert "invalid TOML" in msg and "line 4" in msg


def test_missing_file_and_unknown_builtin(tmp_path):
    assert f"{tmp_path / 'nope.toml'}: no such file" in _error(tmp_path / "nope.toml")
    assert "no such file" in _error("dir/typo.toml")
    msg = _error("thesis-cirle")
    assert "unknown scenario 'thesis-cirle'" in msg
    assert all(name in msg for name in EXPECTED_BUILTINS)
    assert "not a file" in _error(str(tmp_path))


def test_file_is_named_after_its_stem_unless_it_says(tmp_path):
    path = tmp_path / "my-robot.toml"
    path.write_text('[controller]\ntype = "open-loop"\ntorque_right = 0.5\n')
    s = load_scenario(path)
    assert (s.name, s.controller.torque_right) == ("my-robot", 0.5)
    assert load_scenario(str(path)).name == "my-robot"
    path.write_text('name = "given"\n')
    assert load_scenario(path).name == "given"
    assert load_scenario_text("").name == "custom"


def test_dash_reads_stdin(monkeypatch):
    text = scenario_to_toml(load_scenario("open-loop-ccw"))
    monkeypatch.setattr("sys.stdin", io.StringIO(text))
    assert load_scenario("-", ["robot.r=0.07"]) == load_scenario("open-loop-ccw", ["robot.r=0.07"])


def test_errors_from_a_file_name_it(tmp_path):
    path = tmp_path / "bad.toml"
    path.write_text("[sim]\nsubsteps = 0\n")
    msg = _error(path)
    assert msg.startswith(f"{path}: sim.substeps: input should be greater than or equal to 1")


def _models(annotation, seen):
    """Every pydantic model reachable from ``annotation`` (unions, lists, tuples included)."""
    from pydantic import BaseModel
    if isinstance(annotation, type) and issubclass(annotation, BaseModel):
        if annotation not in seen:
            seen.add(annotation)
            for field in annotation.model_fields.values():
                _models(field.annotation, seen)
    for arg in typing.get_args(annotation):
        _models(arg, seen)
    return seen


def test_docs_name_every_scenario_field():
    from ddmr.config.schema import Scenario
    text = (Path(__file__).parents[1] / "docs" / "scenarios.md").read_text(encoding="utf-8")
    spans = " ".join(re.findall(r"`([^`]*)`", text))
    missing = sorted({f"{model.__name__}.{name}" for model in _models(Scenario, set())
                      for name in model.model_fields
                      if not re.search(rf"(?<![\w]){re.escape(name)}(?![\w])", spans)})
    assert missing == [], f"document these fields in docs/scenarios.md: {missing}"
