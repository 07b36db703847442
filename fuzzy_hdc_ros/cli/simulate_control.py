"""``fuzzy-hdc simulate --controller pid:KP,KI,KD --setpoint PROFILE``: the closed loop
offline (:mod:`fuzzy_hdc_ros.offline.closed_loop`), at the node's tick rate."""

from __future__ import annotations

import argparse
from typing import Any

from fuzzy_hdc_ros.errors import InvalidInputError


def add_arguments(p: argparse.ArgumentParser) -> None:
    g = p.add_argument_group(
        "closed loop",
        "position control of the model at the node's tick rate, as hdc_node runs it with "
        "controller:=pid (docs/CONTROL.md); --input is not used",
    )
    g.add_argument(
        "--controller",
        metavar="pid[:KP[,KI[,KD]]]",
        help="PID position controller; gains U/m, U/(m s), U s/m (default: the params "
        "file's pid.* values, else docs/CONTROL.md's tuning)",
    )
    g.add_argument(
        "--setpoint",
        metavar="PROFILE",
        help="position setpoint in m, a profile as for --input (const:0.12, "
        "step:0.05,0.15,0.1, sine:0.02,1,0.1, ...); needed with --controller",
    )
    g.add_argument("--rate-hz", type=float, help="ticks (control periods) per second "
                   "(default: the params file's rate_hz, else hdc_node's default)")  # fmt: skip
    g.add_argument("--derivative-filter", type=float, metavar="S", help="derivative filter s")
    g.add_argument(
        "--feedback",
        metavar="core_mid|lower@R|upper@R",
        help="what is fed back: the core midpoint (default) or a bound of the cut at level R",
    )
    g.add_argument(
        "--controller-delay",
        type=int,
        metavar="TICKS",
        help="extra ticks between measurement and U (0; 1 models a controller node)",
    )


def _values(args: argparse.Namespace) -> dict[str, Any]:
    """Device parameter values of the loop: defaults, the params file, then the options."""
    from fuzzy_hdc_ros.device.control_spec import DEVICE_PREFIX as P
    from fuzzy_hdc_ros.device.control_spec import device_specs
    from fuzzy_hdc_ros.device.position_control import PidGains
    from fuzzy_hdc_ros.device.spec import node_specs
    from fuzzy_hdc_ros.models import registry

    node = {s.name: s.default for s in node_specs(registry.get(registry.DEFAULT))}
    vals: dict[str, Any] = {
        "rate_hz": node["rate_hz"],
        "max_valve_voltage": node["max_valve_voltage"],
        **{s.name: s.default for s in device_specs()},
    }
    if args.params_file:
        from fuzzy_hdc_ros.cli.simulate import _params_file

        other = _params_file(args.params_file).other
        vals.update({k: v for k, v in other.items() if k in vals})
    text = args.controller.strip()
    if text.lower() != "pid":
        g = PidGains.parse(text)
        vals.update({f"{P}kp": g.kp, f"{P}ki": g.ki, f"{P}kd": g.kd})
    if not args.setpoint:
        raise InvalidInputError("--controller needs --setpoint PROFILE (in m)")
    vals[f"{P}setpoint"] = args.setpoint
    if args.rate_hz is not None:
        vals["rate_hz"] = args.rate_hz
    if args.derivative_filter is not None:
        vals[f"{P}derivative_filter"] = args.derivative_filter
    if args.feedback:
        kind, _, level = args.feedback.partition("@")
        vals[f"{P}feedback"] = kind.strip()
        if level:
            try:
                vals[f"{P}feedback_level"] = float(level)
            except ValueError:
                raise InvalidInputError(
                    f"--feedback {args.feedback!r}: level must be a number"
                ) from None
    if args.controller_delay is not None:
        vals[f"{P}delay_ticks"] = args.controller_delay
    specs = {s.name: s for s in device_specs()}
    for name, spec in specs.items():
        vals[name] = spec.check(vals[name])
    return vals


def run_closed_loop(args: argparse.Namespace, stepper: Any, inputs: list) -> tuple[Any, Any]:
    """The closed-loop run of the options; (run, the input profiles for the writers)."""
    from fuzzy_hdc_ros.device.control_loop import ControlLoop, device_settings
    from fuzzy_hdc_ros.offline import closed_loop

    vals = _values(args)
    substeps = closed_loop.substeps_per_tick(float(vals["rate_hz"]), stepper.dt)
    stroke = getattr(stepper.params, "stroke", None)
    lo, hi = (0.0, float(stroke)) if stroke is not None else (-float("inf"), float("inf"))
    loop = ControlLoop(device_settings(vals), substeps * stepper.dt, lo, hi)
    every = max(1, round(args.sample_period / (substeps * stepper.dt)))
    res = closed_loop.run(
        stepper,
        loop,
        substeps,
        args.t_end,
        disturbance=inputs[1] if len(inputs) > 1 else None,
        u_limit=float(vals["max_valve_voltage"]),
        sample_every=every,
        progress=not args.quiet,
    )
    return res, [res.applied(), *inputs[1:]]
