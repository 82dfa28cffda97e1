"""The generated library: ``ddmr_controller.h`` and ``ddmr_controller.c`` for one scenario's
controller, from the composed loop the simulator runs (``RunInputs.composition``).

The step function is the translation of that module's ``cascade_step`` (its laws' ``step``
and ``rates``, the wheel references, the computed torque and the torque limit, all inlined;
``ddmr.codegen.translate``), with the heading's cos/sin of the loop's controller stage. The
reference is the translation of ``ddmr.kernel.references.tracking_reference`` with the
scenario's kind and parameters, when that kind translates (not the waypoint spline, whose
piece search is a loop): the board may compute it or pass its own. The gains, the model, the
constants the laws prepare from their gains (computed here by the kernel's own ``prepare``)
and the cascade options are one ``static const`` struct.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from ddmr.codegen.prune import prune
from ddmr.codegen.translate import Translator
from ddmr.codegen.values import CodegenError, Const, Real, Scalar, Tup, as_expr, leaves
from ddmr.errors import UserError
from ddmr.kernel.actuators import MOTOR_NAMES
from ddmr.kernel.model.parameters import PARAM_NAMES

__all__ = ["REFERENCE_FIELDS", "STATE_FIELDS", "Generated", "generate"]

STATE_FIELDS = ("x", "y", "theta", "phi_r", "phi_l", "phi_r_dot", "phi_l_dot")
REFERENCE_FIELDS = ("x_d", "y_d", "theta_d", "v_d", "omega_d", "cos_d", "sin_d", "v_d_dot",
                    "omega_d_dot")
CASCADE_NAMES = ("guard_floor [rad]", "torque_limit [N m]", "derivative_filter [s]",
                 "analytic acceleration (0/1)")
MEMORY_BLOCKS = (("cascade", "cm"), ("outer", "om"), ("inner", "im"), ("sense", "sm"),
                 ("held", "hm"))
HEADER = "ddmr_controller.h"
SOURCE = "ddmr_controller.c"


@dataclass(frozen=True)
class Generated:
    """The files (name -> text) and what they hold."""

    files: dict[str, str]
    controller: str
    precision: str
    channels: tuple[str, ...]
    onboard_reference: bool
    sizes: dict[str, int]
    actuators: bool = False  # outputs the driver's voltages; inputs the motors' currents
    encoders: bool = False  # inputs the encoders' counts instead of the wheel angles


def _check_supported(inputs) -> None:
    if inputs.open_loop:
        raise UserError("codegen needs a cascade controller, the scenario runs an open loop")
    loop = inputs.composition(lanes=1)
    governor = loop.LIMITS and _limits(inputs, loop)[5] != 0.0
    features = ((governor, "a reference governor"),
                (inputs.delay > 0 or inputs.jittered, "[timing] delay or jitter"),
                (inputs.sensing > 1, "[sensing] with the EKF (odometry is)"))
    for flag, what in features:
        if flag:
            raise UserError(f"codegen does not translate {what} yet: remove it from the "
                            f"scenario (docs/codegen.md)")


def _array(name: str, n: int) -> Tup:
    return Tup(tuple(Scalar(f"{name}[{j}]") for j in range(n)))


def _read_memory(tr: Translator, sizes: dict[str, int]) -> dict[str, Tup]:
    tr.emit("/* the caller's memory, read before anything is written back */")
    memory = {}
    for block, key in MEMORY_BLOCKS:
        items = []
        for j in range(sizes[key]):
            var = tr.fresh(f"{block}_memory")
            tr.emit(f"const ddmr_real {var} = state->{block}[{j}];")
            items.append(Scalar(var))
        memory[block] = Tup(tuple(items))
    return memory


def _inputs(tr: Translator, loop) -> Tup:
    """The state the cascade's inputs stand for: with encoders, the counts (as reals) in
    place of the wheel angles."""
    fields = [Scalar(f"in->{f}") for f in STATE_FIELDS]
    if loop.SENSING:
        for j, wheel in ((3, "r"), (4, "l")):
            fields[j] = Scalar(f"(({tr.real.precision})in->count_{wheel})")
    return Tup(tuple(fields))


def _step_body(tr: Translator, loop, sizes: dict[str, int], inputs) -> tuple[list[str], list]:
    """The C body of ``ddmr_controller_step`` and the channel names."""
    from ddmr.codegen import board
    from ddmr.kernel import mvec

    memory = _read_memory(tr, sizes)
    X = _inputs(tr, loop)
    c = "DDMR_CONSTANTS"
    sense_channels, sense_next = [], Tup(())
    if loop.SENSING:
        X, sense_channels, sense_next = board.sense(tr, loop, sensing_constants(inputs),
                                                    memory["sense"], X, Scalar(f"{c}.T"))
    constants = {"lim": Tup(tuple(Const(v) for v in _limits(inputs, loop))),
                 "T": Scalar(f"{c}.T"), "motor": _array(f"{c}.motor", sizes["motor"]),
                 "torque_limit": Scalar(f"{c}.cascade[1]")}
    trig = tr.call(mvec.cos_sin, [X.items[2]])
    ref = Tup(tuple(Scalar(f"ref->{f}") for f in REFERENCE_FIELDS))
    args = [Scalar("in->t"), X, trig.items[0], trig.items[1], ref,
            _array(f"{c}.model", sizes["params"]), _array(f"{c}.outer_gains", sizes["og"]),
            _array(f"{c}.outer_prepared", sizes["ok"]), _array(f"{c}.inner_gains", sizes["ig"]),
            _array(f"{c}.inner_prepared", sizes["ik"]), _array(f"{c}.cascade", 4),
            memory["cascade"], memory["outer"], memory["inner"], Scalar(f"{c}.T"),
            constants["lim"]]
    result = tr.call(loop.cascade_step, args)
    _, _, channels, _, om, im, _ = result.items
    tau_r, tau_l, extra, cm, held = board.after_cascade(  # the driver at the speeds X shows
        tr, loop, constants, Scalar("in->t"), X, result, memory["held"],
        Tup((Scalar("in->i_r"), Scalar("in->i_l"))))
    values = leaves(channels) + extra + sense_channels
    names = [name for name, _ in loop.CHANNELS[:loop.CH_BODY]]  # not the plant's slip channels
    if len(values) != len(names):
        raise CodegenError(f"{len(values)} channels for the loop's {len(names)}")
    out = tr.emit
    out("/* outputs and the memory of the next step */")
    out(f"out->tau_r = {as_expr(tau_r, tr.real).expr};")
    out(f"out->tau_l = {as_expr(tau_l, tr.real).expr};")
    for j, value in enumerate(values):
        out(f"out->channels[{j}] = {as_expr(value, tr.real).expr};")
    for block, nxt in (("cascade", cm), ("outer", om), ("inner", im), ("sense", sense_next),
                       ("held", held)):
        for j, value in enumerate(leaves(nxt)):
            out(f"state->{block}[{j}] = {as_expr(value, tr.real).expr};")
    guard, cmd = names.index("guard_count"), names.index("tau_r_cmd")
    out(f"out->guard_count = (uint32_t)out->channels[{guard}];")
    out(f"out->saturated = (out->tau_r != out->channels[{cmd}]) || "
        f"(out->tau_l != out->channels[{cmd + 1}]);")
    if loop.ACTUATORS:
        v = names.index("V_r")
        out(f"out->V_r = out->channels[{v}];")
        out(f"out->V_l = out->channels[{v + 1}];")
        out(f"out->current_limited = out->channels[{names.index('limit_current')}] != 0;")
        out(f"out->voltage_limited = out->channels[{names.index('limit_voltage')}] != 0;")
    return prune(tr.lines), names


def _reference_body(real: Real, inputs) -> list[str] | None:
    """The C body of ``ddmr_reference``, or None when the reference's kind does not
    translate."""
    from ddmr.kernel.references import tracking_reference

    tr = Translator(real)
    params = _array("DDMR_CONSTANTS.reference", len(inputs.refp))
    try:
        result = tr.call(tracking_reference, [Const(int(inputs.ref_kind)), params,
                                              Scalar("t")])
    except CodegenError:
        return None
    for name, value in zip(REFERENCE_FIELDS, leaves(result)):
        tr.emit(f"ref->{name} = {as_expr(value, real).expr};")
    return prune(tr.lines)


def _constants(real: Real, inputs, loop) -> tuple[dict[str, list[float]], dict[str, int]]:
    og = tuple(float(x) for x in inputs.outer_gains)
    ig = tuple(float(x) for x in inputs.inner_gains)
    cfg = tuple(float(x) for x in inputs.cascade[:4])
    ok = tuple(loop.outer_prepare(og, (0.0, inputs.T)))
    ik = tuple(loop.inner_prepare(ig, (0.0, inputs.T, cfg[0], cfg[1])))
    values = {"model": [float(x) for x in inputs.Pn], "outer_gains": list(og),
              "outer_prepared": [float(x) for x in ok], "inner_gains": list(ig),
              "inner_prepared": [float(x) for x in ik], "cascade": list(cfg),
              "reference": [float(x) for x in inputs.refp]}
    if loop.ACTUATORS:
        values["motor"] = [float(x) for x in inputs.cascade[loop.N_CFG:loop.N_CFG + loop.N_MOT]]
    sizes = {"params": len(values["model"]), "og": len(og), "ok": len(ok), "ig": len(ig),
             "ik": len(ik), "cm": loop.N_CM, "om": loop.N_OM, "im": loop.N_IM,
             "motor": loop.N_MOT, "sm": loop.N_SEN + 1 if loop.SENSING else 0,
             "hm": 2 if loop.LIMITS else 0}
    return values, sizes


def _limits(inputs, loop) -> tuple[float, ...]:
    """The limits' constants (``ddmr.kernel.saturation.LIMIT_NAMES``), after the cascade's and
    the motors' in ``inputs.cascade``."""
    start = loop.N_CFG + loop.N_MOT
    return tuple(float(x) for x in inputs.cascade[start:start + loop.N_LIM])


def sensing_constants(inputs) -> tuple[float, ...]:
    """The sensing constants of ``ddmr.config.sensing.sensing_vector`` (after the cascade's,
    the motors' and the limits' in ``inputs.cascade``)."""
    loop = inputs.composition(lanes=1)
    start = loop.N_CFG + loop.N_MOT + loop.N_LIM
    return tuple(float(x) for x in inputs.cascade[start:start + loop.N_SCFG])


def generate(scenario, precision: str = "double") -> Generated:
    """The C library of ``scenario``'s controller in ``precision`` ("double" or "float")."""
    from ddmr.codegen import template
    from ddmr.sim.inputs import build_inputs

    real = Real(precision)
    inputs = build_inputs(scenario)
    _check_supported(inputs)
    loop = inputs.composition(lanes=1)
    values, sizes = _constants(real, inputs, loop)
    step, names = _step_body(Translator(real), loop, sizes, inputs)
    reference = _reference_body(real, inputs)
    controller = f"{inputs.outer.name}+{inputs.inner.name}"
    gain_names = {"outer_gains": inputs.outer.gain_names, "inner_gains": inputs.inner.gain_names,
                  "model": PARAM_NAMES, "cascade": CASCADE_NAMES, "motor": MOTOR_NAMES}
    files = template.render(real=real, controller=controller, scenario=scenario.name,
                            values=values, sizes=sizes, channels=names, step=step,
                            reference=reference, gain_names=gain_names, T=inputs.T,
                            board=_board_inputs(loop, inputs))
    return Generated(files=files, controller=controller, precision=precision,
                     channels=tuple(names), onboard_reference=reference is not None,
                     sizes=sizes, actuators=bool(loop.ACTUATORS), encoders=bool(loop.SENSING))


def _board_inputs(loop, inputs) -> dict:
    """What the header says of the board's inputs: the encoders' counts per revolution, and
    whether the motors have an inductance (their currents are then read)."""
    counts = int(sensing_constants(inputs)[0]) if loop.SENSING else 0
    inductance = bool(loop.ACTUATORS) and float(inputs.cascade[loop.N_CFG + 1]) > 0.0
    return {"encoders": counts, "actuators": bool(loop.ACTUATORS), "inductance": inductance}


_ = math
