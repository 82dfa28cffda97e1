"""Strict validation: every reproduction of issue 12 is refused with one line naming the field
(ScenarioError in process, exit 2 from the CLI, never a traceback); valid inputs are unchanged."""

from __future__ import annotations

import io
import math

import numpy as np
import pytest
from typer.testing import CliRunner

from ddmr.cli import app
from ddmr.config import load_scenario, load_scenario_text, scenario_to_toml, validate_seed
from ddmr.config.limits import MAX_INPUT_BYTES, MAX_KEY_LENGTH, MAX_NESTING
from ddmr.config.params import RobotParams
from ddmr.config.variations import scenario_for, split_seed
from ddmr.errors import ScenarioError, UserError, shown

DIGITS_400 = "2" * 400  # an even integer of 400 digits
DIGITS_5000 = "1" * 5000


def _refused(source="thesis-circle", overrides=(), text=None) -> str:
    """The one-line message of the ScenarioError that loading raises."""
    with pytest.raises(ScenarioError) as info:
        if text is None:
            load_scenario(source, overrides)
        else:
            load_scenario_text(text, overrides, origin="t.toml")
    msg = str(info.value)
    assert "\n" not in msg and "\x1b" not in msg and len(msg) < 2000, msg
    return msg


# (override, text the one-line message must contain): each was accepted, or raised something
# other than a ScenarioError, before issue 12
REPRODUCTIONS = [
    ("robot.r=true", "robot.r: input should be a valid number, not a boolean, got True"),
    ('robot.r="0.06"', "robot.r: input should be a valid number, not a string, got '0.06'"),
    ("sim.substeps=true", "sim.substeps: input should be a valid integer, not a boolean"),
    ("controller.inner.k1=true", "controller.inner.k1: input should be a valid number, not a"),
    ("robot.r=1e-200", "robot.r: must be between 0.0001 and 1000 m, got 1e-200"),
    ("robot.D=1e-170", "robot.D: must be between 0.0001 and 1000 m, got 1e-170"),
    ("robot.a=1e200", "robot.a: must be between -1000 and 1000 m, got 1e+200"),
    ("robot.r=1e300", "robot.r: must be between 0.0001 and 1000 m, got 1e+300"),
    ("sim.t_final=1e308", "sim.t_final: input should be less than or equal to 1000000"),
    ("seed=18446744073709551616", "seed: input should be less than 9223372036854775808"),
    ("seed=9223372036854775808", "seed: input should be less than 9223372036854775808"),
    (f"controller.inner.rho={DIGITS_400}",
     "controller.inner.rho: input should be less than or equal to 1000000000, got <an integer"),
    (f"initial.x={DIGITS_5000}", "--set 'initial.x'=…: longer than 4096 characters"),
    (f"initial.x={'9' * 400}", "initial.x: input should be a valid number, got <an integer"),
    ("disturbance.external.hold_time=1e-300",
     "disturbance.external.hold_time: input should be greater than or equal to 0.000001"),
    ("disturbance.external.hold_time=1e-9",
     "disturbance.external.hold_time: input should be greater than or equal to 0.000001"),
    ("controller={type='open-loop', torque_right=1e300}",
     "controller.torque_right: input should be less than or equal to 1000000, got 1e+300"),
    ("controller.torque_limit=1e7", "controller.torque_limit: must be at most 1e+06 N m"),
    ("sim.control_period=1e-9", "sim.control_period: input should be greater than or equal"),
    ("sim.t_final=1e-10", "sim: t_final (1e-10) is shorter than one control period (0.001)"),
    ("sim.t_final=1000000", "sim: t_final / control_period = 1e+09 exceeds 5e+07 steps"),
    ("sim={t_final=40000, substeps=100}", "sim: 4e+07 steps of 100 substeps exceed 1e+09 RK4"),
    ("reference.omega=1e9", "reference.omega: input should be less than or equal to 10000"),
    ("initial.phi_r_dot=-1e13", "initial.phi_r_dot: input should be greater than or equal to"),
    ("name=''", "name: string should have at least 1 character"),
    ('name="a\\u001b[2Jb"', "name: must be printable text, without '\\x1b'"),
    ("robot={m_c=1e6, m_w=1e-6, D=1e3, r=1e-3, a=0, I_c=1e-9, I_m=1e-9, I_w=1e-9}",
     "robot: the mass matrix M̄ has eigenvalues"),
]


@pytest.mark.parametrize("override, expected", REPRODUCTIONS)
def test_reproductions_are_refused_naming_the_field(override, expected):
    assert expected in _refused(overrides=[override])


@pytest.mark.parametrize("override, expected", REPRODUCTIONS[:10])
def test_reproductions_exit_2_through_the_cli(override, expected):
    result = CliRunner().invoke(app, ["show", "thesis-circle", "--set", override])
    assert result.exit_code == 2, result.output
    assert result.stdout == "" and "Traceback" not in result.output
    assert result.stderr.startswith("error: thesis-circle: ") and expected in result.stderr


def test_mass_matrix_condition_is_bounded():
    # 1,000 t on gram wheels 2 km apart: every field within its bounds, M̄ hopelessly stiff
    with pytest.raises(ValueError, match="condition number of at most 1e\\+08"):
        RobotParams(m_c=1e6, m_w=1e-6, D=1e3, r=1e-3, a=0.0, I_c=1e-9, I_m=1e-9, I_w=1e-9)
    # the same with 1 µg m² wheels is fine (λ_min = I_w + r² I/(2D²) is I_w's)
    assert RobotParams(m_c=1e6, m_w=1e-6, D=1e3, r=1e-3, a=0.0, I_c=1e-9, I_m=1e-9, I_w=1e-6)
    assert RobotParams(m_c=4, I_w=1).m_c == 4.0  # ints are numbers


def test_held_samples_are_bounded_here_and_in_variations():
    base = load_scenario("thesis-disturbed")
    msg = _refused("thesis-disturbed", ["sim.t_final=100000", "sim.control_period=0.01",
                                         "disturbance.external.hold_time=0.001"])
    assert msg == ("thesis-disturbed: disturbance.external.hold_time: 0.001 s over t_final = "
                   "100000 s needs 1e+08 torque samples per wheel (at most 1e+07): raise "
                   "hold_time")
    long = load_scenario("thesis-disturbed", ["sim.t_final=100000", "sim.control_period=0.01"])
    with pytest.raises(ScenarioError, match="needs 1e\\+08 torque samples"):
        scenario_for(long, {"disturbance.external.hold_time": 0.001})  # the sectionwise path
    # switched off, no samples are drawn: any hold time within bounds is fine
    off = load_scenario("thesis-circle", ["disturbance.external.hold_time=1e-6"])
    assert off.disturbance.external.hold_time == 1e-6
    assert scenario_for(base, {"disturbance.external.hold_time": 0.2}).disturbance \
        .external.hold_time == 0.2


def test_seed_range_is_int64():
    assert validate_seed(2**63 - 1) == 2**63 - 1 and validate_seed(0) == 0
    for bad in (2**63, -1, 1180591620717411303424):
        with pytest.raises(ScenarioError, match="^--seed: must be >= 0 and < 2\\*\\*63"):
            validate_seed(bad, "--seed")
    with pytest.raises(ScenarioError, match="^seed: expected an integer, got True"):
        validate_seed(True)
    assert load_scenario("thesis-circle", [f"seed={2**63 - 1}"]).seed == 2**63 - 1
    with pytest.raises(ScenarioError, match="variation seed: must be >= 0"):
        split_seed({"seed": 2**64, "initial.x": 0.1})
    assert split_seed({"seed": np.int64(5), "initial.x": 0.1}) == ({"initial.x": 0.1}, 5)


def test_sweep_seed_option_is_validated(tmp_path):
    out = tmp_path / "sweep"
    result = CliRunner().invoke(app, ["sweep", "open-loop-cw", "--runs", "2", "--seed",
                                      "1180591620717411303424", "--out", str(out)])
    assert result.exit_code == 2 and "Traceback" not in result.output
    assert result.stderr.startswith("error: --seed: must be >= 0 and < 2**63")
    assert not out.exists()


@pytest.mark.parametrize("text, expected", [
    ("a" + ".a" * 499 + " = 1\n", f"t.toml: a dotted key with more than {MAX_NESTING} parts "
                                  f"(at line 1)"),
    ("[" + "a." * 40 + "a]\nx = 1\n", f"a dotted key with more than {MAX_NESTING} parts"),
    ("x = " + "{a = " * 331 + "1" + "}" * 331 + "\n", "tables or arrays nested more than 32"),
    ("x = " + "[" * 495 + "]" * 495 + "\n", "tables or arrays nested more than 32 deep (at "
                                            "line 1)"),
    ("k" * (MAX_KEY_LENGTH + 1) + " = 1\n", "t.toml: key 'kkkkkkkkkkkkkkkkkkkkkkkkk"),
    ("x = " + "9" * 5000 + "\n", "t.toml: invalid TOML: Exceeds the limit (4300 digits)"),
    ("#" * (MAX_INPUT_BYTES + 1), f"t.toml: input larger than {MAX_INPUT_BYTES} bytes"),
    ('name = "\udce9"\n', "t.toml: not UTF-8 text (character '\\udce9' at offset 8)"),
])
def test_input_limits_are_checked_before_parsing(text, expected):
    assert expected in _refused(text=text)


def test_a_string_closed_by_extra_quotes_does_not_hide_what_follows():
    deep = "[" * 400 + "]" * 400
    for closing in ('description = """a""""\n', "description = '''a''''\n"):
        assert load_scenario_text(closing).description == "a" + closing[-5]
        assert "nested more than 32 deep (at line 2)" in _refused(text=f"{closing}x = {deep}\n")


def test_limits_skip_strings_and_comments():
    nested_text = '[' * 40
    text = (f'description = "{nested_text} a.b.c.d.e.f.g.h.i.j.k.l.m.n.o.p.q.r.s.t.u.v.w.x.y.z.'
            f'a.b.c.d.e.f.g"\n# {nested_text}\nname = \'\'\'{nested_text}\'\'\'\n')
    s = load_scenario_text(text)
    assert s.description.startswith(nested_text) and s.name == nested_text
    depth_32 = "x = " + "[" * 31 + "]" * 31 + "\n"  # 31 + the root table: allowed
    assert "x: unknown field" in _refused(text=depth_32)


def test_long_and_odd_keys_are_escaped_and_cut():
    msg = _refused(overrides=["\x1b[31mfoo\nbar=1"])
    assert msg == "thesis-circle: '\\x1b[31mfoo\\nbar': unknown field"
    key = "k" * MAX_KEY_LENGTH
    msg = _refused(text=f'"{key}" = 1\n"a\\nb" = 2\n')
    assert f"t.toml: {shown(key)}: unknown field; 'a\\nb': unknown field" == msg
    assert len(shown(key)) == 60 and shown(key).endswith("'")


def test_union_tags_do_not_leak_into_paths():
    assert "t.toml: reference: input should be a valid dictionary" in _refused(
        text="reference = 3\n")
    msg = _refused(text='[reference]\ntype = "waypoints"\npoints = [[0, 0], [0, 0]]\n')
    assert msg == "t.toml: reference: consecutive waypoints must differ"
    msg = _refused(overrides=["controller.inner={law='ntsmc', p=3, q=5, cascade=1}"])
    assert msg == "thesis-circle: controller.inner.cascade: unknown field"
    for which in ("outer", "inner"):  # a list used to raise TypeError (unhashable)
        assert f"controller.{which}: law must be the name of a law, got [1]" in _refused(
            overrides=[f"controller.{which}.law=[1]"])


def test_empty_and_odd_encodings(tmp_path, monkeypatch):
    monkeypatch.setattr("sys.stdin", io.StringIO(""))
    assert "<stdin>: empty input, expected a TOML scenario (did the command before the pipe " \
           "fail?)" == _refused("-")
    empty = tmp_path / "empty.toml"
    empty.write_text(" \n\t\n")
    assert _refused(empty) == f"{empty}: empty input, expected a TOML scenario"
    bom = tmp_path / "bom.toml"
    bom.write_bytes(b"\xef\xbb\xbfname = 'with-bom'\n")
    assert load_scenario(bom).name == "with-bom"
    assert load_scenario_text("\ufeffseed = 3\n").seed == 3
    latin = tmp_path / "latin.toml"
    latin.write_bytes(b"name = '\xe9'\n")
    assert _refused(latin) == f"{latin}: not UTF-8 text (byte 0xe9 at offset 8)"
    assert "not UTF-8 text" in _refused(overrides=["name=\udce9"])  # an undecodable argv byte


def test_cli_pipeline_of_a_failed_show_fails():
    runner = CliRunner()
    show = runner.invoke(app, ["show", "typo"])
    assert show.exit_code == 2 and show.stdout == ""
    run = runner.invoke(app, ["run", "-", "--no-figures"], input=show.stdout)
    assert run.exit_code == 2 and "Traceback" not in run.output
    assert run.stderr.startswith("error: <stdin>: empty input")


def test_valid_values_unchanged():
    s = load_scenario("thesis-disturbed", ["robot.m_c=7", "sim.substeps=8.0", "initial.x=-1"])
    assert (s.robot.m_c, s.sim.substeps, s.initial.x) == (7.0, 8, -1.0)
    assert type(s.robot.m_c) is float and type(s.sim.substeps) is int
    assert load_scenario_text(scenario_to_toml(s)) == s
    limit = load_scenario("thesis-circle", ["controller.torque_limit=inf"])
    assert math.isinf(limit.controller.torque_limit)
    edge = load_scenario("open-loop-cw", ["controller.torque_left=1e6", "initial.x=1e6",
                                          "robot.r=1e-3", "robot.D=1e3"])
    assert (edge.controller.torque_left, edge.initial.x) == (1e6, 1e6)


def test_user_error_is_the_base():
    assert issubclass(ScenarioError, UserError)


def _sci(x: float) -> str:
    """1e6 as the docs write it ("1e6", "1e-6")."""
    return f"{x:.0e}".replace("e+0", "e").replace("e-0", "e-").replace("e+", "e")


def test_docs_bounds_tables_state_the_code():
    from pathlib import Path

    from ddmr.config import limits, numbers, schema
    from ddmr.config.params import BOUNDS, MAX_MASS_CONDITION

    text = (Path(__file__).parents[1] / "docs" / "scenarios.md").read_text(encoding="utf-8")
    rows = [line for line in text.splitlines() if line.startswith("| ")]

    def row(key: str) -> str:
        found = [r for r in rows if f"`{key}`" in r.split(" | ")[0]]
        assert len(found) >= 1, key
        return found[0]

    for name, (low, high, unit) in BOUNDS.items():
        assert f"[{low:g}, {high:g}]" in row(f"robot.{name}") and unit.replace("^2", "²") in \
            row(f"robot.{name}")
    assert f"{MAX_MASS_CONDITION:.0e}".replace("e+0", "e") in text
    symmetric = {"initial.x": numbers.POSITION_LIMIT, "initial.theta": numbers.ANGLE_LIMIT,
                 "initial.phi_r_dot": numbers.INITIAL_SPEED_LIMIT,
                 "omega": numbers.RATE_LIMIT,
                 "controller.torque_right": numbers.TORQUE_LIMIT,
                 "disturbance.external.mean": numbers.TORQUE_LIMIT,
                 "disturbance.matched.amplitude": numbers.ACCELERATION_LIMIT,
                 "disturbance.matched.frequency": numbers.FREQUENCY_LIMIT}
    for key, limit in symmetric.items():
        assert f"[-{_sci(limit)}, {_sci(limit)}]" in row(key), key
    assert f"(0, {_sci(numbers.SPEED_LIMIT)}]" in row("speed")
    assert f"(0, {_sci(numbers.TIME_LIMIT)}]" in row("sim.t_final")
    assert f"[{_sci(schema.MIN_CONTROL_PERIOD)}, {_sci(numbers.TIME_LIMIT)}]" in row(
        "sim.control_period")
    hold = row("disturbance.external.hold_time")
    assert f"[{_sci(schema.MIN_HOLD_TIME)}, " in hold and f"≤ {_sci(numbers.MAX_HELD_SAMPLES)}" \
        in hold
    gains = [r for r in rows if r.startswith("| every gain")]
    assert f"[-{_sci(numbers.GAIN_LIMIT)}, {_sci(numbers.GAIN_LIMIT)}]" in gains[0]
    assert f"±{_sci(numbers.INTEGER_GAIN_LIMIT)}" in gains[0]
    assert f"| ≤ {_sci(numbers.MAX_STEPS)} |" in text
    assert f"| ≤ {_sci(numbers.MAX_TOTAL_SUBSTEPS)} |" in text
    assert f"≤ {numbers.MAX_LIST_ITEMS:,} items" in text
    assert limits.MAX_INPUT_BYTES == 1 << 20 and "| 1 MiB |" in text
    for value in (limits.MAX_NESTING, limits.MAX_OVERRIDE_LENGTH):
        assert f"| {value} " in text
    assert f"| {limits.MAX_KEY_LENGTH} characters |" in text
