"""Researched data for robot presets (issue 16, part 1): every number labelled and sourced.

Each entry is a :class:`Value` whose ``label`` says where it comes from: ``"cited"`` (a vendor
page or file, whose address is the ``source``), ``"derived"`` (computed here from other values;
the ``source`` is the formula) or ``"estimated"`` (the ``source`` is the reasoning). Derived
values are computed by the helpers below from the cited ones, never typed in, so that
tests/test_robot_data.py can recompute them. docs/robots.md tabulates every preset.

``PRESETS[name]`` has the sub-dicts ``robot`` (``RobotParams`` fields), ``motor`` (``DCMotor``),
``driver`` (``HBridge``), ``limits`` (``DriveLimits``), ``controller`` (``torque_limit``),
``sensing`` (``encoder_counts``); ``META[name]`` holds strings (name, description, URLs).
Motor constants are those of a brushed DC motor with gearbox: at the wheel, R = V/I_s,
N K = V/ω_0 (K = K_t = K_e at the motor shaft, no-load current neglected) and
η = τ_s/(N K I_s); docs/robots.md gives the reasoning.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

__all__ = ["Value", "LABELS", "PRESETS", "META", "cited", "estimated", "derived", "rpm",
           "motor_constants", "no_load_speed", "stall_torque", "reflected_inertia", "values"]

LABELS = ("cited", "derived", "estimated")


@dataclass(frozen=True)
class Value:
    """One number with its unit, its label (one of ``LABELS``) and its source."""

    value: float
    unit: str
    label: str
    source: str

    def __post_init__(self) -> None:
        if self.label not in LABELS:
            raise ValueError(f"label must be one of {LABELS}, got {self.label!r}")
        if not self.source:
            raise ValueError("a Value needs a source (URL, formula or reasoning)")


def cited(value: float, unit: str, source: str) -> Value:
    return Value(float(value), unit, "cited", source)


def estimated(value: float, unit: str, reasoning: str) -> Value:
    return Value(float(value), unit, "estimated", reasoning)


def derived(value: float, unit: str, formula: str) -> Value:
    return Value(float(value), unit, "derived", formula)


# --- the formulas (each returns a derived Value from Values) --------------------------------

def rpm(speed: Value) -> Value:
    """A speed given in rev/min, in rad/s: ω = 2π n / 60."""
    return derived(speed.value * 2.0 * math.pi / 60.0, "rad/s",
                   f"2π n/60 with n = {speed.value:g} rev/min ({speed.label})")


def half(length: Value, what: str) -> Value:
    return derived(length.value / 2.0, length.unit, f"{what} / 2 ({length.label})")


def body_mass(total: Value, wheel: Value) -> Value:
    """m_c = m_total − 2 m_w (the rotors ride in the body: their mass is part of it)."""
    return derived(total.value - 2.0 * wheel.value, "kg",
                   f"m_total − 2 m_w = {total.value:g} − 2·{wheel.value:g}")


def box_yaw_inertia(mass: Value, length: float, width: float) -> Value:
    """Uniform box about its vertical axis: m (l² + w²)/12 (estimated, since the mass is)."""
    return estimated(mass.value * (length**2 + width**2) / 12.0, "kg m^2",
                     f"uniform box m_c (l² + w²)/12 with l = {length:g} m, w = {width:g} m "
                     f"(the footprint), m_c = {mass.value:.4g} kg")


def motor_constants(voltage: Value, stall_torque_: Value, stall_current: Value,
                    no_load: Value, gear_ratio: Value) -> dict[str, Value]:
    """R, K_t (= K_e, motor shaft) and η of a brushed DC gearmotor from its datasheet point.

    At stall ω = 0, so i = V/R = I_s gives R = V/I_s. At no load the torque (and, neglecting
    the no-load current, the current) is 0, so V = K_e N ω_0: N K = V/ω_0 at the wheel and
    K = V/(N ω_0) at the motor. The wheel torque at stall is η N K I_s = τ_s, so
    η = τ_s/(N K I_s)."""
    R = voltage.value / stall_current.value
    NK = voltage.value / no_load.value
    K = NK / gear_ratio.value
    eta = stall_torque_.value / (NK * stall_current.value)
    return {
        "resistance": derived(R, "ohm", f"V/I_s = {voltage.value:g} V / {stall_current.value:g} A"),
        "torque_constant": derived(K, "N m/A", f"V/(N ω_0) = {voltage.value:g} V / "
                                   f"({gear_ratio.value:g} · {no_load.value:.6g} rad/s)"),
        "efficiency": derived(eta, "1", f"τ_s/(N K I_s) = {stall_torque_.value:g} N m / "
                              f"({NK:.6g} N m/A · {stall_current.value:g} A)"),
    }


def no_load_speed(motor: dict[str, Value], voltage: Value) -> Value:
    """Wheel speed at which the back-EMF cancels the supply: ω_0 = V/(N K_e)."""
    NK = motor["gear_ratio"].value * motor["torque_constant"].value
    return derived(voltage.value / NK, "rad/s", f"V/(N K_e) at V = {voltage.value:g} V")


def stall_torque(motor: dict[str, Value], voltage: Value) -> Value:
    """Wheel torque at stall: τ_s = η N K_t V/R."""
    m = {k: v.value for k, v in motor.items()}
    return derived(m["efficiency"] * m["gear_ratio"] * m["torque_constant"] * voltage.value
                   / m["resistance"], "N m", f"η N K_t V/R at V = {voltage.value:g} V")


def reflected_inertia(robot: dict[str, Value], motor: dict[str, Value]) -> float:
    """The inertia one wheel drives when both push the robot straight:
    J = I_w + N² J_m + (m_c + 2 m_w) r²/2 [kg m²]."""
    r, m = robot["r"].value, robot["m_c"].value + 2.0 * robot["m_w"].value
    return (robot["I_w"].value + motor["gear_ratio"].value**2 * motor["rotor_inertia"].value
            + m * r * r / 2.0)


def acceleration_limit(robot: dict[str, Value], motor: dict[str, Value],
                       torque: Value) -> Value:
    return derived(torque.value / reflected_inertia(robot, motor), "rad/s^2",
                   "τ_s/(I_w + N² J_m + m r²/2): stall torque over the inertia one wheel "
                   "drives in a straight-line start (a traction bound μ g/r may be lower)")


def values(section: dict[str, Value]) -> dict[str, float]:
    """The bare numbers of one sub-dict, e.g. ``RobotParams(**values(p["robot"]))``."""
    return {k: (int(v.value) if k in _INTEGERS else v.value) for k, v in section.items()}


_INTEGERS = ("pwm_bits", "encoder_counts")


# --- sources --------------------------------------------------------------------------------

EMANUAL = "https://emanual.robotis.com/docs/en/dxl/x/"
XL430 = EMANUAL + "xl430-w250/"
XM430 = EMANUAL + "xm430-w210/"
XDATA = ("https://github.com/ROBOTIS-GIT/emanual/blob/master/_data/dxl_x_info.yml "
         "(the data behind the e-Manual's spec tables)")
TB3_SPECS = "https://emanual.robotis.com/docs/en/platform/turtlebot3/specifications/"
TB3_DXL = "https://emanual.robotis.com/docs/en/platform/turtlebot3/appendix_dynamixel/"
OPENCR = ("https://github.com/ROBOTIS-GIT/OpenCR/blob/master/arduino/opencr_arduino/opencr/"
          "libraries/turtlebot3/examples/")
BURGER_H = OPENCR + "turtlebot3_burger/turtlebot3_core/turtlebot3_burger.h"
WAFFLE_H = OPENCR + "turtlebot3_waffle/turtlebot3_core/turtlebot3_waffle.h"
WAFFLE_URDF = ("https://github.com/ROBOTIS-GIT/turtlebot3/blob/master/turtlebot3_description/"
               "urdf/turtlebot3_waffle_pi.urdf.xacro")
BURGER_SDF = ("https://github.com/ROBOTIS-GIT/turtlebot3_simulations/blob/master/"
              "turtlebot3_gazebo/models/turtlebot3_burger/model.sdf")
WEBOTS_P3DX = ("https://github.com/cyberbotics/webots-doc/blob/master/guide/"
               "using-the-pioneer-3-dx-robot.md (quotes the Adept MobileRobots P3-DX page)")
P3DX_VENDOR = "https://www.mobilerobots.com/ResearchRobots/PioneerP3DX.aspx (offline)"
P3_MANUAL = "Pioneer 3 Operations Manual, MobileRobots Inc., version 3, January 2006"

NO_FRICTION = ("neglected: ROBOTIS publishes no no-load current, and the no-load-speed "
               "derivation already treats the no-load friction as zero")
QUASI_STATIC = ("0 (quasi-static i = (V − K_e N φ̇)/R): small DC motors have L/R of order "
                "0.1 ms, far below their mechanical time constant (ms) and a 1–10 ms control "
                "period; no inductance is published")


def _dynamixel(name: str, url: str, *, ratio: float, torque: float, volts: float, amps: float,
               speed_rpm: float, rotor: Value) -> tuple[dict[str, Value], Value]:
    """A DYNAMIXEL as a DC gearmotor, from its datasheet point at ``volts``."""
    src = f"{url} and {XDATA}, {name}"
    N = cited(ratio, "1", src + ": Gear Ratio")
    V = cited(volts, "V", src + ": Stall Torque / No Load Speed rows")
    tau = cited(torque, "N m", src + f": Stall Torque at {volts:g} V, {amps:g} A")
    I_s = cited(amps, "A", src + f": Stall Torque at {volts:g} V")
    w0 = rpm(cited(speed_rpm, "rev/min", src + f": No Load Speed at {volts:g} V"))
    motor = motor_constants(V, tau, I_s, w0, N)
    motor.update(gear_ratio=N, inductance=estimated(0.0, "H", QUASI_STATIC), rotor_inertia=rotor,
                 viscous_friction=estimated(0.0, "N m s/rad", NO_FRICTION),
                 coulomb_friction=estimated(0.0, "N m", NO_FRICTION),
                 stiction_speed=estimated(0.01, "rad/s", "ddmr's default; unused while the "
                                          "Coulomb friction is 0"))
    return {k: motor[k] for k in ("resistance", "inductance", "torque_constant", "gear_ratio",
                                  "efficiency", "rotor_inertia", "viscous_friction",
                                  "coulomb_friction", "stiction_speed")}, V


def _assemble(robot: dict[str, Value], motor: dict[str, Value], supply: Value,
              driver: dict[str, Value], counts: Value) -> dict[str, dict[str, Value]]:
    tau_s = stall_torque(motor, supply)
    return {
        "robot": robot, "motor": motor, "driver": {"supply_voltage": supply, **driver},
        "limits": {"torque_rate": estimated(math.inf, "N m/s", "none published: no limit"),
                   "wheel_speed": no_load_speed(motor, supply),
                   "wheel_acceleration": acceleration_limit(robot, motor, tau_s)},
        "controller": {"torque_limit": tau_s},
        "sensing": {"encoder_counts": counts},
    }


def _robot(m_c, m_w, a, D, r, I_c, I_m, I_w) -> dict[str, Value]:
    return dict(m_c=m_c, m_w=m_w, a=a, D=D, r=r, I_c=I_c, I_m=I_m, I_w=I_w)


# --- thesis Table 5.1 -----------------------------------------------------------------------

def _thesis() -> dict[str, dict[str, Value]]:
    t = "thesis Table 5.1"
    return {"robot": _robot(cited(6.0, "kg", t), cited(0.5, "kg", t), cited(0.1, "m", t),
                            cited(0.25, "m", t), cited(0.05, "m", t), cited(3.0, "kg m^2", t),
                            cited(0.5, "kg m^2", t), cited(0.01875, "kg m^2", t))}


# --- TurtleBot3 (wheel part common to Burger and Waffle Pi) --------------------------------

WHEEL_MASS_SRC = WAFFLE_URDF + ": wheel_left_link inertial mass 2.8498940e-02"
TB3_WHEEL_IW = 2.0712558e-05  # izz of wheel_left_link, the axle axis (WAFFLE_URDF)
TB3_WHEEL_IM = 1.1175580e-05  # ixx, a diameter (WAFFLE_URDF)
ENCODER_4096 = "4096 [pulse/rev] of the output shaft, which carries the wheel"


def _tb3_battery(rating: Value) -> Value:
    """The supply: the TurtleBot3's 3-cell LiPo, at the voltage of the datasheet point used."""
    battery = cited(11.1, "V", TB3_SPECS + ": Battery, Lithium polymer 11.1V 1800mAh")
    assert battery.value == rating.value, "the motor constants are for another voltage"
    return battery


def _burger() -> dict[str, dict[str, Value]]:
    m_w = cited(2.8498940e-02, "kg", BURGER_SDF + ": wheel_left_link mass 2.8498940e-02")
    sep = cited(0.160, "m", BURGER_H + ": WHEEL_SEPARATION")
    m_c = body_mass(cited(1.0, "kg", TB3_SPECS + ": Weight (+ SBC + Battery + Sensors) 1kg"), m_w)
    robot = _robot(
        m_c, m_w,
        estimated(-0.032, "m", "centre of the base collision box, x = −0.032 m behind the axle "
                  "(turtlebot3_burger.urdf.xacro): uniform-density body"),
        half(sep, "WHEEL_SEPARATION"),
        cited(0.033, "m", BURGER_H + ": WHEEL_RADIUS"),
        box_yaw_inertia(m_c, 0.140, 0.140),
        estimated(TB3_WHEEL_IM, "kg m^2", "the Waffle Pi URDF's wheel ixx (same tire part, "
                  "meshes/wheels/left_tire.stl); the Burger SDF's 1.8e-3 exceeds m r² "
                  "= 3.1e-5 and cannot be right"),
        estimated(TB3_WHEEL_IW, "kg m^2", "the Waffle Pi URDF's wheel izz (same tire part); "
                  "uniform disc m r²/2 = 1.55e-5 is a lower check"))
    rotor = estimated(1.0e-7, "kg m^2", "XL430 has a cored motor (e-Manual); iron-core motors "
                      "of 12–16 mm frame have about 0.5–2 g cm² rotors: 1 g cm² taken. "
                      "Not published; it dominates the wheel inertia (N² J_m ≈ 6.7e-3)")
    motor, V = _dynamixel("XL430-W250", XL430, ratio=258.5, torque=1.4, volts=11.1, amps=1.3,
                          speed_rpm=57.0, rotor=rotor)
    driver = {"current_limit": estimated(math.inf, "A", "XL430-W250 has no current control "
                                         "mode (e-Manual Operating Modes): no limit"),
              "pwm_bits": estimated(10, "1", "PWM Limit 885 steps of 0.113 % per direction "
                                    "(X-series control table); 2^10 − 1 = 1023 is the nearest "
                                    "ddmr level count at or above it")}
    return _assemble(robot, motor, _tb3_battery(V), driver, cited(4096, "counts/rev", XL430 + ": Resolution "
                                                    + ENCODER_4096))


def _waffle_pi() -> dict[str, dict[str, Value]]:
    m_w = cited(2.8498940e-02, "kg", WHEEL_MASS_SRC)
    sep = cited(0.287, "m", WAFFLE_H + ": WHEEL_SEPARATION (the URDF's wheel joints at "
                "y = ±0.144 give 0.288)")
    m_c = body_mass(cited(1.8, "kg", TB3_SPECS + ": Weight, Waffle Pi 1.8kg"), m_w)
    robot = _robot(
        m_c, m_w,
        estimated(-0.064, "m", "centre of the base collision box, x = −0.064 m behind the axle "
                  "(turtlebot3_waffle_pi.urdf.xacro): uniform-density body"),
        half(sep, "WHEEL_SEPARATION"),
        cited(0.033, "m", WAFFLE_H + ": WHEEL_RADIUS"),
        box_yaw_inertia(m_c, 0.266, 0.266),
        cited(TB3_WHEEL_IM, "kg m^2", WAFFLE_URDF + ": wheel_left_link ixx (a diameter)"),
        cited(TB3_WHEEL_IW, "kg m^2", WAFFLE_URDF + ": wheel_left_link izz (the axle)"))
    rotor = estimated(5.0e-8, "kg m^2", "XM430-W210 has a coreless motor (e-Manual); coreless "
                      "motors of 13–16 mm frame have about 0.2–0.9 g cm² rotors: 0.5 g cm² "
                      "taken. Not published")
    motor, V = _dynamixel("XM430-W210", XM430, ratio=212.6, torque=2.7, volts=11.1, amps=2.1,
                          speed_rpm=70.0, rotor=rotor)
    limit = cited(1193, "1", XM430 + ": Current Limit(38) initial value 1,193")
    step = cited(2.69e-3, "A", XM430 + ": Current Limit unit 2.69 [mA]")
    driver = {"current_limit": derived(limit.value * step.value, "A",
                                       "Current Limit 1,193 × 2.69 mA (current mode)"),
              "pwm_bits": estimated(10, "1", "PWM Limit(36) 885 steps of 0.113 % per "
                                    "direction (e-Manual); 2^10 − 1 = 1023 is the nearest ddmr "
                                    "level count at or above it")}
    return _assemble(robot, motor, _tb3_battery(V), driver, cited(4096, "counts/rev", XM430 + ": Resolution "
                                                    + ENCODER_4096))


# --- Pioneer 3-DX: the vendor's pages could not be read here; see docs/robots.md ------------

def _pioneer() -> dict[str, dict[str, Value]]:
    nv = f"the vendor datasheet ({P3DX_VENDOR}) and the {P3_MANUAL} could not be read here"
    m_w = estimated(0.5, "kg", "a 195 mm pneumatic-tyred wheel and hub (~0.4 kg) plus its "
                    "share of the gearmotor's rotating parts")
    total = estimated(9.0, "kg", "9 kg as remembered from the Adept datasheet; the Webots "
                      "guide's model says 10 kg; " + nv)
    m_c = body_mass(total, m_w)
    r = estimated(0.0975, "m", "195 mm wheel diameter (remembered datasheet value; " + WEBOTS_P3DX
                  + " says '19 cm wheels')")
    sep = estimated(0.330, "m", "wheel to wheel 33 cm, as B. Gerkey gives it for the Pioneer "
                    "2-DX base (playerstage mailing list, 2003-11-09), which the P3-DX keeps")
    robot = _robot(
        m_c, m_w,
        estimated(0.04, "m", "the centre of rotation is 4 cm behind the body centre (same "
                  "message: 'offset [-0.04 0.0]'), so the body's centre is 4 cm ahead"),
        half(sep, "wheel separation"), r,
        box_yaw_inertia(m_c, 0.485, 0.381),
        estimated(m_w.value * (3 * r.value**2 + 0.047**2) / 12.0, "kg m^2",
                  "uniform cylinder about a diameter m(3r² + h²)/12, h = 47 mm tyre width"),
        estimated(m_w.value * r.value**2 / 2.0, "kg m^2", "uniform disc m r²/2"))
    V = estimated(12.0, "V", "12 V sealed lead-acid batteries (remembered datasheet); " + nv)
    N = estimated(38.3, "1", "38.3:1 gearhead (remembered Pioneer 3 manual); " + nv)
    w0 = estimated(1.6 / r.value, "rad/s", "1.6 m/s, the top speed the vendor quotes ("
                   + WEBOTS_P3DX + "), over r: the no-load speed bounds every reachable speed")
    I_s = estimated(12.0, "A", "R ≈ 1 Ω, typical of a 12 V, 30–50 W brushed motor of 40–52 mm "
                    "frame, so I_s = V/R = 12 A")
    tau = estimated(7.0, "N m", "η N K I_s with an assumed spur-gear η ≈ 0.8 (N K = V/ω_0)")
    motor = motor_constants(V, tau, I_s, w0, N)
    motor = {"resistance": motor["resistance"], "inductance": estimated(0.0, "H", QUASI_STATIC),
             "torque_constant": motor["torque_constant"], "gear_ratio": N,
             "efficiency": motor["efficiency"],
             "rotor_inertia": estimated(2.0e-6, "kg m^2", "iron-core rotor of a 40–52 mm frame "
                                        "12 V motor: 10–40 g cm²; 20 g cm² taken"),
             "viscous_friction": estimated(0.0, "N m s/rad", "not published: neglected"),
             "coulomb_friction": estimated(0.0, "N m", "not published: neglected"),
             "stiction_speed": estimated(0.01, "rad/s", "ddmr's default; unused at zero "
                                         "Coulomb friction")}
    driver = {"current_limit": estimated(math.inf, "A", "no published driver current limit"),
              "pwm_bits": estimated(0, "1", "no published PWM resolution: none modelled")}
    ticks = estimated(500, "counts/rev", "500-tick motor encoders (" + WEBOTS_P3DX + ")")
    counts = derived(ticks.value * N.value, "counts/rev", "500 ticks × N (estimated N; ×4 if "
                     "the controller counts quadrature edges)")
    return _assemble(robot, motor, V, driver, counts)


PRESETS: dict[str, dict[str, dict[str, Value]]] = {
    "thesis": _thesis(),
    "turtlebot3-burger": _burger(),
    "turtlebot3-waffle-pi": _waffle_pi(),
    "pioneer-3dx": _pioneer(),
}

META: dict[str, dict[str, str]] = {
    "thesis": {"name": "thesis Table 5.1", "description": "the thesis's simulated robot; no "
               "actuators", "urls": ""},
    "turtlebot3-burger": {"name": "TurtleBot3 Burger", "description": "ROBOTIS TurtleBot3 "
                          "Burger, two XL430-W250 DYNAMIXELs on an 11.1 V LiPo",
                          "urls": " ".join((TB3_SPECS, TB3_DXL, XL430, BURGER_H, BURGER_SDF))},
    "turtlebot3-waffle-pi": {"name": "TurtleBot3 Waffle Pi", "description": "ROBOTIS "
                             "TurtleBot3 Waffle Pi, two XM430-W210 DYNAMIXELs (current mode) "
                             "on an 11.1 V LiPo",
                             "urls": " ".join((TB3_SPECS, TB3_DXL, XM430, WAFFLE_H,
                                               WAFFLE_URDF))},
    "pioneer-3dx": {"name": "Pioneer 3-DX", "description": "Adept MobileRobots Pioneer 3-DX; "
                    "vendor pages unreadable here, so mostly estimated",
                    "urls": " ".join((P3DX_VENDOR.split()[0], WEBOTS_P3DX.split()[0]))},
}

# --- footprints (docs/navigation.md): the radius [m] of a circle about the axle centre holding
# the robot; the maps' collision checks and the planner's inflation use it -------------------

FOOTPRINTS: dict[str, Value] = {
    "thesis": estimated(0.30, "m", "not in the thesis: D + r = 0.25 + 0.05 (the wheels' outer "
                        "edge plus a margin)"),
    "turtlebot3-burger": derived(0.1126, "m", "half the diagonal of the 138 × 178 mm (L × W) "
                                 "of " + TB3_SPECS + ", centred on the axle (estimated)"),
    "turtlebot3-waffle-pi": derived(0.2077, "m", "half the diagonal of the 281 × 306 mm (L × W)"
                                    " of " + TB3_SPECS + ", centred on the axle (estimated)"),
    "pioneer-3dx": estimated(0.30, "m", "half the diagonal of 455 × 381 mm (remembered "
                             "datasheet size), centred on the axle"),
}

# --- the wheel-ground contact's geometry (docs/traction.md): the caster's contact point x_k [m]
# ahead of the axle centre (negative: behind) and the centre of mass's height h [m]; the
# ``[traction]`` table takes them from the preset unless it gives them ------------------------

CASTERS: dict[str, dict[str, Value]] = {
    "thesis": {"caster_x": estimated(0.30, "m", "not in the thesis: ahead of its centre of "
                                     "mass (0.0857 m), 29 % of the weight on the caster"),
               "com_height": estimated(0.10, "m", "not in the thesis: a 7 kg base")},
    "turtlebot3-burger": {
        "caster_x": estimated(-0.081, "m", "the rear ball caster's joint, x = −0.081 m, as "
                              "remembered from turtlebot3_burger.urdf.xacro"),
        "com_height": estimated(0.07, "m", "a third of the 192 mm height: battery and boards "
                                "low in the stack")},
    "turtlebot3-waffle-pi": {
        "caster_x": estimated(-0.177, "m", "the two rear ball casters' joints, x = −0.177 m, "
                              "as remembered from turtlebot3_waffle_pi.urdf.xacro"),
        "com_height": estimated(0.05, "m", "a third of the 141 mm height")},
}
