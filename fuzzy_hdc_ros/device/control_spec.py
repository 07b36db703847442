"""Parameters of the position controller, in the form of the device's table (:mod:`.spec`).

Two tables share the PID rows: ``hdc_position_controller`` (:func:`controller_specs`, the
separate node) and ``hdc_node`` with ``controller: pid`` (:func:`device_specs`, the
controller run inside the device's tick; names prefixed ``pid.``, a nested mapping ``pid:``
in a params file). The defaults are the tuning of docs/CONTROL.md.
"""

from __future__ import annotations

import dataclasses

from fuzzy_hdc_ros.device.spec import DIAGNOSTICS_PERIOD, LIVE, RESET, RESTART, ParamSpec

#: feedback: the core midpoint, or the lower / upper bound of the cut at ``feedback_level``
FEEDBACKS = ("core_mid", "lower", "upper")
#: the in-device controller: none (U from the valve_voltage topic) or pid
CONTROLLERS = ("none", "pid")
#: default gains (docs/CONTROL.md: P control, gain margin about 5)
KP, KI, KD, TF = 40.0, 0.0, 0.0, 0.002
DEVICE_PREFIX = "pid."


def pid_specs(prefix: str = "") -> list[ParamSpec]:
    """Gains, derivative filter, feedback and setpoint profile (all live)."""
    p = prefix
    return [
        ParamSpec(f"{p}kp", KP, "float", "proportional gain (U per m)", LIVE, 0.0, 1e6, "1/m"),
        ParamSpec(
            f"{p}ki", KI, "float", "integral gain (U per m s; 0: none)", LIVE, 0.0, 1e8, "1/(m s)"
        ),
        ParamSpec(
            f"{p}kd",
            KD,
            "float",
            "derivative gain on the measured position (U s per m; 0: none)",
            LIVE,
            0.0,
            1e4,
            "s/m",
        ),
        ParamSpec(
            f"{p}derivative_filter",
            TF,
            "float",
            "time constant of the derivative's first-order filter (s)",
            LIVE,
            0.0,
            10.0,
            "s",
        ),
        ParamSpec(
            f"{p}feedback",
            "core_mid",
            "str",
            "measured position: core_mid (midpoint of the core cut), lower or upper (bound of "
            "the cut at feedback_level)",
            LIVE,
            choices=FEEDBACKS,
        ),
        ParamSpec(
            f"{p}feedback_level",
            1.0,
            "float",
            "alpha level of the cut whose bound is fed back (lower/upper; linear between levels)",
            LIVE,
            0.0,
            1.0,
        ),
        ParamSpec(
            f"{p}setpoint",
            "",
            "str",
            "setpoint profile in m (const:X, step:T,AFTER[,BEFORE], sine:AMP,FREQ[,OFFSET], ...) "
            "on the controller's time since reset; empty: none until position_setpoint (U = 0); "
            "a position_setpoint message overrides it until the next reset",
            LIVE,
        ),
    ]


def controller_specs() -> list[ParamSpec]:
    """The parameters of ``hdc_position_controller``."""
    return [
        *pid_specs(),
        ParamSpec(
            "max_valve_voltage",
            1.0,
            "float",
            "output saturation: U is limited to +-this value",
            LIVE,
            1e-6,
            1e6,
        ),
        ParamSpec(
            "stale_timeout",
            0.1,
            "float",
            "s without a position message after which U = 0 is published (0: never)",
            LIVE,
            0.0,
            3600.0,
            "s",
        ),
        ParamSpec(
            "position_rate_hz",
            0.0,
            "float",
            "position messages per second (the control period is 1/position_rate_hz); 0: from "
            "the device's model_config (tick rate / publish_every). Not named rate_hz, so a "
            "params file keyed /** or a global -p rate_hz:= sets the device's tick rate only",
            LIVE,
            0.0,
            1e5,
            "Hz",
        ),
        ParamSpec(
            "min_setpoint",
            0.0,
            "float",
            "setpoints are clamped to [min_setpoint, max_setpoint] (m)",
            LIVE,
            unit="m",
        ),
        ParamSpec("max_setpoint", 0.2, "float", "upper setpoint limit (m)", LIVE, unit="m"),
        DIAGNOSTICS_PERIOD,
        ParamSpec(
            "executor",
            "events",
            "str",
            "executor: events (rclpy's C++ EventsExecutor) or single_threaded",
            RESTART,
            choices=("events", "single_threaded"),
        ),
    ]


def device_specs() -> list[ParamSpec]:
    """``hdc_node``'s controller parameters: ``controller`` and the ``pid.`` rows. The
    output limit is the device's ``max_valve_voltage``; setpoints are clamped to the stroke
    (models with one)."""
    return [
        ParamSpec(
            "controller",
            "none",
            "str",
            "none: U from valve_voltage; pid: a position controller inside the tick (U from "
            "the previous tick's position, pid.* parameters, setpoint from pid.setpoint or "
            "position_setpoint; valve_voltage is ignored)",
            RESTART,
            choices=CONTROLLERS,
            group="control",
        ),
        *[dataclasses.replace(s, group="control") for s in pid_specs(DEVICE_PREFIX)],
        ParamSpec(
            f"{DEVICE_PREFIX}delay_ticks",
            0,
            "int",
            "extra ticks before a U acts (0: U from the position at the start of a tick acts in "
            "that tick; 1 models a controller node whose U misses the device's next tick)",
            RESET,
            0,
            1000,
            group="control",
        ),
    ]
