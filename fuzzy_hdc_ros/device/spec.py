"""The node's parameter table: names, defaults, descriptions, ranges and when they apply.

Pure Python (no rclpy): :mod:`.params` turns it into ROS declarations and ``docs/NODE.md``
is checked against it. ``apply`` is one of

- ``live``: takes effect at the next tick;
- ``reset``: validated at once, takes effect at the next ``~/reset``;
- ``restart``: read-only after start (give it with ``-p`` or ``--params-file``).
"""

from __future__ import annotations

import dataclasses
import importlib
import math
import sys
from dataclasses import dataclass
from typing import Any

from fuzzy_hdc_ros.errors import InvalidInputError
from fuzzy_hdc_ros.fuzzy.number import as_trapezoid
from fuzzy_hdc_ros.models import registry
from fuzzy_hdc_ros.models.base import ModelSpec
from fuzzy_hdc_ros.solver import choice as choices
from fuzzy_hdc_ros.solver import factory

LIVE, RESET, RESTART = "live", "reset", "restart"
BIG = sys.float_info.max
#: node parameters that rclpy declares and handles itself (not in this table)
ROS_OWNED = frozenset({"use_sim_time"})
#: the most alpha levels K (the node's and the command line's bound)
MAX_ALPHA_LEVELS = 101
#: default command timeout (s): half a period longer than the 1 Hz at which ``ros2 topic
#: pub`` republishes by default, so that a command repeated at 1 Hz or faster never lapses
COMMAND_TIMEOUT = 1.5
#: default SCHED_FIFO priority of the tick thread (ros2_control's controller_manager's)
THREAD_PRIORITY = 50


@dataclass(frozen=True)
class ParamSpec:
    """One ROS parameter. ``kind``: bool, int, float, str, ``fuzzy`` (a model parameter that
    may be a fuzzy number: a double, or a double array of 1, 3 or 4 numbers) or ``initial``
    (the same for an initial value)."""

    name: str
    default: Any
    kind: str
    description: str
    apply: str
    lo: float | None = None
    hi: float | None = None
    unit: str = ""
    choices: tuple[str, ...] = ()
    group: str = "node"

    def check(self, value: Any) -> Any:
        """``value`` as this parameter holds it (floats as float), or InvalidInputError with
        the reason: the device's one check of a value against its declaration. The ranges
        of ``group == "model"`` parameters are the model's own (its params dataclass checks
        them when the parameters are built); their ``lo``/``hi`` here only describe them."""
        v = value
        if self.kind == "fuzzy":
            abcd = as_trapezoid(v, self.name)
            return abcd[0] if abcd[0] == abcd[3] else list(abcd)
        if self.kind == "float":
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                raise InvalidInputError(f"{self.name} must be a finite number, got {v!r}")
            v = float(v)
        elif self.kind == "int" and (isinstance(v, bool) or not isinstance(v, int)):
            raise InvalidInputError(f"{self.name} must be an integer, got {v!r}")
        if (
            self.kind in ("float", "int")
            and self.group != "model"
            and ((self.lo is not None and v < self.lo) or (self.hi is not None and v > self.hi))
        ):
            raise InvalidInputError(f"{self.name} = {v} is outside [{self.lo}, {self.hi}]")
        # choice also takes the paper's numbers: the choice registry checks it
        if self.choices and self.name != "choice" and v not in self.choices:
            raise InvalidInputError(
                f"{self.name} must be one of {', '.join(self.choices)}, got {v!r}"
            )
        return v


#: shared by hdc_node and hdc_position_controller
DIAGNOSTICS_PERIOD = ParamSpec(
    "diagnostics_period", 1.0, "float", "seconds between /diagnostics messages", RESTART,
    0.1, 60.0, "s",
)  # fmt: skip


def model_module(name: str) -> Any:
    return importlib.import_module(registry.MODULES[name])


def default_initial(model: ModelSpec, params: Any) -> dict[str, Any]:
    """Initial values per state (the model's ``default_initial``), as parameter values."""
    raw = factory.default_initial(model, params)
    out: dict[str, Any] = {}
    for name in model.state_names:
        v = raw.get(name, 0.0)
        out[name] = float(v) if not hasattr(v, "__len__") else [float(a) for a in v]
    return out


def model_specs(model: ModelSpec) -> list[ParamSpec]:
    """Physical parameters from the model's :func:`~fuzzy_hdc_ros.models.base.param` fields
    (live: the stepper is rebuilt between ticks with the same state)."""
    out = []
    for f in dataclasses.fields(model.params_type):
        m = f.metadata
        lo, hi = m.get("min"), m.get("max")
        rng = ""
        if lo is not None or hi is not None:
            left = "(" if m.get("lo_open") else "["
            rng = f" {left}{'-inf' if lo is None else lo}, {'inf' if hi is None else hi}]"
        desc = f"{m.get('description', f.name)} ({m.get('unit', '')}){rng}"
        fuzzy = bool(m.get("fuzzy"))
        if fuzzy:
            desc += "; a number or a fuzzy [a, b, c] / [a, b, c, d]"
        out.append(
            ParamSpec(
                f.name,
                float(f.default),
                "fuzzy" if fuzzy else "float",
                desc,
                LIVE,
                lo,
                hi,
                m.get("unit", ""),
                group="model",
            )
        )
    return out


def node_specs(model: ModelSpec) -> list[ParamSpec]:
    """The node's own parameters for ``model`` (defaults from the model spec)."""
    rate = 100.0
    specs = [
        ParamSpec(
            "model",
            model.name,
            "str",
            "model to run: " + " or ".join(registry.names()),
            RESTART,
            choices=tuple(registry.names()),
        ),
        ParamSpec(
            "alpha_levels",
            11,
            "int",
            "number K of alpha levels (0 = support .. 1 = core)",
            RESET,
            2,
            MAX_ALPHA_LEVELS,
        ),
        ParamSpec(
            "choice",
            model.default_choice,
            "str",
            "choice function (Euler branch rule): "
            + ", ".join(choices.names())
            + " or the paper's number 1..5",
            LIVE,
            choices=tuple(choices.names()),
        ),
        ParamSpec(
            "method",
            model.default_method,
            "str",
            "integration method: explicit | semi-implicit",
            RESET,
            choices=("explicit", "semi-implicit"),
        ),
        ParamSpec(
            "solution",
            "gh",
            "str",
            "gh: the fuzzy Euler method with the choice rule; extension: the attainable set "
            "(envelope of crisp trajectories over each alpha-cut, sampled)",
            RESET,
            choices=("gh", "extension"),
        ),
        ParamSpec(
            "extension_samples",
            0,
            "int",
            "extension: Sobol samples per level besides the box vertices and edge points",
            RESET,
            0,
            4096,
        ),
        ParamSpec(
            "extension_seed",
            0,
            "int",
            "extension: seed of the scrambled Sobol set",
            RESET,
            0,
            2**31 - 1,
        ),
        ParamSpec(
            "extension_edge_points",
            1,
            "int",
            "extension: points on every edge of each level's cut box along an uncertain "
            "parameter, the other coordinates (signum picks included) at a vertex: 0, 1, 3, "
            "7 or 15",
            RESET,
            0,
            15,
        ),
        ParamSpec(
            "extension_refine_samples",
            1024,
            "int",
            "extension: live local refinement: at most this many samples added around the "
            "samples that hold a bound, each caught up from the start in the background "
            "(0: none)",
            RESET,
            0,
            65536,
        ),
        ParamSpec(
            "extension_dt",
            model.crisp.default_dt if model.crisp is not None else 1e-3,
            "float",
            "extension: the samples' integration step (dt is the gH solution's); "
            "1/(rate_hz*extension_dt) must be an integer",
            RESET,
            1e-7,
            1.0,
            "s",
        ),
        ParamSpec(
            "extension_threads",
            0,
            "int",
            "extension: threads that advance the samples (0: one when the calibration at "
            "start finds that it keeps real time, else one per core the process may use; "
            "calls too small to pay for a hand-off run on one)",
            RESET,
            0,
            64,
        ),
        ParamSpec(
            "rate_hz",
            rate,
            "float",
            "ticks per second (model time advances 1/rate_hz per "
            "tick); 1/(rate_hz*dt) must be an integer",
            RESET,
            1.0,
            10000.0,
            "Hz",
        ),
        ParamSpec(
            "dt",
            model.default_dt,
            "float",
            "integration step (s); substeps per tick = 1/(rate_hz*dt)",
            RESET,
            1e-9,
            1.0,
            "s",
        ),
        ParamSpec(
            "publish_every",
            1,
            "int",
            "publish bounds and joint_states every N ticks "
            "(applied inputs are published every tick)",
            RESET,
            1,
            1000,
        ),
        ParamSpec(
            "max_catch_up_ticks",
            20,
            "int",
            "at most this many missed ticks are run in one timer callback",
            LIVE,
            1,
            10000,
        ),
        ParamSpec(
            "max_lag",
            0.5,
            "float",
            "when the model lags the clock by more than this (s) "
            "the backlog is dropped (counted as dropped ticks)",
            LIVE,
            0.001,
            3600.0,
            "s",
        ),
        ParamSpec(
            "command_timeout",
            COMMAND_TIMEOUT,
            "float",
            "s without a valve_voltage command before U falls back to 0 (0: never)",
            LIVE,
            0.0,
            3600.0,
            "s",
        ),
        ParamSpec(
            "max_valve_voltage",
            1.0,
            "float",
            "commands are clamped to +-this value",
            LIVE,
            0.0,
            1e6,
        ),
        ParamSpec(
            "max_disturbance_force",
            1e5,
            "float",
            "disturbance_force is clamped to +-this value (N; models with a force input)",
            LIVE,
            0.0,
            1e9,
            "N",
        ),
        ParamSpec(
            "record_path",
            "",
            "str",
            "bag to write: NAME.mcap one MCAP file, another NAME rosbag2's bag directory "
            "(NAME/NAME_0.mcap, NAME/metadata.yaml; empty: no recording)",
            RESTART,
        ),
        ParamSpec(
            "record_overwrite",
            False,
            "bool",
            "replace an existing record_path bag (false: the node refuses it and runs "
            "without recording, as ros2 bag record refuses an existing bag)",
            RESTART,
        ),
        ParamSpec(
            "record_compression",
            "none",
            "str",
            "bag chunk compression: zstd | lz4 | none",
            RESTART,
            choices=("zstd", "lz4", "none"),
        ),
        ParamSpec(
            "publish_clock",
            False,
            "bool",
            "publish /clock (model time) and pace the "
            "model by a steady clock times real_time_factor",
            RESTART,
        ),
        ParamSpec(
            "real_time_factor",
            1.0,
            "float",
            "model seconds per wall second when publish_clock is true",
            LIVE,
            0.01,
            100.0,
        ),
        DIAGNOSTICS_PERIOD,
        ParamSpec(
            "joint_name", "piston", "str", "name of the prismatic joint in joint_states", RESTART
        ),
        ParamSpec(
            "lifecycle",
            False,
            "bool",
            "run as a managed lifecycle node: configure builds the model, activate starts "
            "the ticks, deactivate pauses them, cleanup releases everything",
            RESTART,
        ),
        ParamSpec(
            "hardware_id",
            "",
            "str",
            "hardware_id of the diagnostics status (empty: fuzzy_hdc_ros/<model> followed "
            "by the fully qualified node name)",
            RESTART,
        ),
        ParamSpec(
            "executor",
            "events",
            "str",
            "executor of hdc_node's main loop: events (rclpy's C++ EventsExecutor; "
            "single_threaded when it is not available) or single_threaded",
            RESTART,
            choices=("events", "single_threaded"),
        ),
        ParamSpec(
            "thread_priority",
            THREAD_PRIORITY,
            "int",
            "SCHED_FIFO priority of the tick thread (0: normal scheduling); when the OS "
            "refuses it (no CAP_SYS_NICE or rtprio limit, not Linux) the node warns once and "
            "runs on with normal scheduling",
            RESTART,
            0,
            99,
        ),
    ]
    for s in model.state_names:
        floor = float(model.default_floors.get(s, 0.0))
        specs.append(
            ParamSpec(
                f"uncertainty_floor_{s}",
                floor,
                "float",
                f"choice rules floor/friction: smallest support width of {s} (state unit)",
                LIVE,
                0.0,
                BIG,
                group="choice",
            )
        )
    specs.append(
        ParamSpec(
            "small_velocity",
            float(model.default_v_small),
            "float",
            "choice rule friction: the velocity's uncertainty grows while |core v| < this (m/s)",
            LIVE,
            0.0,
            BIG,
            "m/s",
            group="choice",
        )
    )
    params = model.make_params()
    init = default_initial(model, params)
    for s in model.state_names:
        specs.append(
            ParamSpec(
                f"initial_{s}",
                init[s],
                "initial",
                f"initial {s}: a crisp value or a trapezoid [a, b, c, d] (state unit)",
                RESET,
                group="initial",
            )
        )
    return specs


def all_specs(model: ModelSpec) -> list[ParamSpec]:
    """Node parameters, the position controller's (:mod:`.control_spec`), then the model's
    (a model field shadows nothing: names differ)."""
    from fuzzy_hdc_ros.device.control_spec import device_specs  # it imports this module

    node = node_specs(model) + device_specs()
    names = {s.name for s in node}
    return node + [s for s in model_specs(model) if s.name not in names]


def markdown_table(model: ModelSpec) -> str:
    """The parameter table of ``docs/NODE.md`` for ``model`` (a test keeps them in sync)."""
    return specs_table(all_specs(model))


def specs_table(specs: list[ParamSpec]) -> str:
    """A markdown table of parameters (name, default, range, applies, description)."""
    rows = [
        "| parameter | default | range | applies | description |",
        "| --- | --- | --- | --- | --- |",
    ]
    for s in specs:
        if s.lo is None and s.hi is None:
            rng = " / ".join(s.choices) if s.choices else ""
        else:
            lo = "" if s.lo is None else f"{s.lo:g}"
            hi = "" if s.hi is None or s.hi == BIG else f"{s.hi:g}"
            rng = f"[{lo}, {hi}]"
        default = f"`{s.default!r}`" if not isinstance(s.default, str) else f"`{s.default}`"
        desc = s.description.replace("|", "\\|")  # a literal | would split the cell
        rows.append(f"| `{s.name}` | {default} | {rng} | {s.apply} | {desc} |")
    return "\n".join(rows)
