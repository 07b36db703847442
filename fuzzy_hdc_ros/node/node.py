"""``HdcNode``: the ROS 2 wiring of the virtual device (``fuzzy_hdc_ros.device.device.Device``).

It declares the parameters (warning about unknown ones with the closest known name), and
runs the device with its publishers, subscriptions, services, diagnostics timer and tick
thread (:class:`~.runtime.Runtime`): at once, or with ``lifecycle:=true`` as a managed
(``rclpy.lifecycle``) node, where ``configure`` builds the model and its entities,
``activate`` starts the ticks, ``deactivate`` pauses them and ``cleanup`` releases
everything.

This module imports rclpy only: the device, the models and the solver (numba) import once
the rclpy node exists (inside ``prepare``, see :class:`HdcNode`), so that its DDS
participant is discovered while they load.
"""

from __future__ import annotations

import contextlib
import threading
from collections.abc import Callable, Iterator
from contextlib import AbstractContextManager
from typing import TYPE_CHECKING, Any

from rcl_interfaces.msg import SetParametersResult
from rclpy.lifecycle import LifecycleNodeMixin, LifecycleState, TransitionCallbackReturn
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.subscription import Subscription

from fuzzy_hdc_ros.errors import InvalidInputError, closest_hint

if TYPE_CHECKING:
    from fuzzy_hdc_ros.node.runtime import Runtime

NODE_NAME = "fuzzy_hdc"
#: parameters rclpy declares by itself besides the device's ROS-owned ones (``use_sim_time``)
RCLPY_EXTRA = frozenset({"start_type_description_service"})
QOS = "qos_overrides."


class HdcNode(LifecycleNodeMixin, Node):
    """The device on a ROS graph. Raises InvalidInputError for an invalid start
    configuration (without ``lifecycle``). Call :meth:`close` before ``destroy_node``.

    ``lifecycle:=true``: a managed node (rclpy.lifecycle), unconfigured after start.
    """

    #: ids of the subscriptions the tick thread takes (hidden from the executor)
    _polled: frozenset[int] = frozenset()
    #: a lifecycle node in the active state
    _active = False

    def __init__(
        self,
        node_name: str = NODE_NAME,
        tick_thread: bool = True,
        prepare: Callable[[], AbstractContextManager[Any]] | None = None,
        **kwargs: Any,
    ) -> None:
        """``tick_thread=False``: the caller runs the ticks (``hdc_multi``'s shared thread:
        ``intake.poll`` then ``device.tick`` under ``lock``). ``prepare``: the context that
        the device is built in, entered once the rclpy node exists (``hdc_node``'s: the
        numba kernels load, or compile with a notice)."""
        self._tick_thread = tick_thread
        # every override is declared first so that its name can be checked; the names this
        # node knows are then declared again with their descriptors (the override applies)
        kwargs.update(
            allow_undeclared_parameters=True,
            automatically_declare_parameters_from_overrides=True,
        )
        Node.__init__(self, node_name, **kwargs)
        sim = self.get_parameter("use_sim_time")
        if sim.type_ != Parameter.Type.BOOL:  # rclpy only logs it
            raise InvalidInputError(f"use_sim_time must be true or false, got {sim.value!r}")
        with prepare() if prepare is not None else contextlib.nullcontext():
            self._build()

    def _build(self) -> None:
        """The parameters checked and declared, and the device started (or, with
        ``lifecycle``, the managed node's state machine)."""
        from fuzzy_hdc_ros.device.spec import ROS_OWNED, all_specs
        from fuzzy_hdc_ros.models import registry
        from fuzzy_hdc_ros.node.params import declare_all, declare_model_choice

        owned = ROS_OWNED | RCLPY_EXTRA
        given = set(self.list_parameters([], 0).names) - owned
        for name in given:
            self.undeclare_parameter(name)
        self.model = registry.get(
            declare_model_choice(self, registry.DEFAULT, tuple(registry.names()))
        )
        self.specs = all_specs(self.model)
        self._device_names = {s.name for s in self.specs}
        declare_all(self, self.specs)
        self._known = {s.name for s in self.specs} | owned | self._qos_names()
        for name in sorted(given - self._known):
            self.get_logger().warn(
                f"unknown parameter {name!r} ignored{closest_hint(name, self._known)}"
            )
        self.lock = threading.RLock()
        self.runtime: Runtime | None = None
        self.lifecycle = bool(self.get_parameter("lifecycle").value)
        self.add_on_set_parameters_callback(self._on_set_parameters)
        if self.lifecycle:
            LifecycleNodeMixin.__init__(self)
        else:
            self.runtime = self._make_runtime(paused=False)

    # ------------------------------------------------------------------ the device
    @property
    def device(self) -> Any:
        """The running device (None while a lifecycle node is unconfigured)."""
        return self.runtime.device if self.runtime is not None else None

    @property
    def out(self) -> Any:
        return self.runtime.out if self.runtime is not None else None

    @property
    def pacing_clock(self) -> Any:
        return self.runtime.pacing_clock if self.runtime is not None else None

    @property
    def intake(self) -> Any:
        """The command intake the tick thread polls (None while unconfigured)."""
        return self.runtime.intake if self.runtime is not None else None

    def _values(self) -> dict[str, Any]:
        from fuzzy_hdc_ros.node.params import value_of

        return {n: value_of(self.get_parameter(n)) for n in self._device_names}

    def _make_runtime(self, paused: bool) -> Runtime:
        from fuzzy_hdc_ros.node.runtime import Runtime

        fqn = self.get_fully_qualified_name()
        hardware_id = str(self.get_parameter("hardware_id").value)
        name = self.model.name
        return Runtime(
            self,
            self.model,
            self._values(),
            self.lock,
            name=f"{fqn}: fuzzy {name}",
            hardware_id=hardware_id or f"fuzzy_hdc_ros/{name}{fqn}",
            paused=paused,
            hide=self._hide,
            tick_thread=self._tick_thread,
        )

    def _hide(self, subscriptions: list[Subscription]) -> None:
        self._polled = frozenset(id(s) for s in subscriptions)

    @property
    def subscriptions(self) -> Iterator[Subscription]:
        """Every subscription but the command subscriptions, which the tick thread takes
        (:mod:`.commands`): the executor never sees the command topics."""
        polled = self._polled
        return (s for s in Node.subscriptions.fget(self) if id(s) not in polled)

    def _qos_names(self) -> set[str]:
        """The ``qos_overrides`` parameters of every entity the device creates."""
        from fuzzy_hdc_ros.device.outputs import input_channels, output_channels
        from fuzzy_hdc_ros.node import qos

        names: set[str] = set()
        for c in output_channels(self.model, publish_clock=True):
            names |= qos.override_names(self.resolve_topic_name(c.topic), "publisher")
        for c in input_channels(self.model):
            topic = self.resolve_topic_name(c.topic)
            for entity_id, _p in qos.COMMANDS:
                names |= qos.override_names(topic, "subscription", entity_id)
        return names

    # ------------------------------------------------------------------ parameters
    def _on_set_parameters(self, params: list[Any]) -> SetParametersResult:
        # the qos overrides are declared (read-only) by rclpy while the entities are created
        unknown = [
            p.name for p in params if p.name not in self._known and not p.name.startswith(QOS)
        ]
        if unknown:
            hints = ", ".join(f"{n!r}{closest_hint(n, self._known)}" for n in unknown)
            return SetParametersResult(successful=False, reason=f"unknown parameter(s) {hints}")
        from fuzzy_hdc_ros.node.params import value_of

        # not for the device: rclpy's own (use_sim_time: its TimeSource switches the clock,
        # which PacingClock sees) and the qos overrides
        changes = {p.name: value_of(p) for p in params if p.name in self._device_names}
        if not changes:
            return SetParametersResult(successful=True)
        with self.lock:
            if self.runtime is None:  # an unconfigured lifecycle node: tried at configure
                reason = self._check_unconfigured(changes)
                return SetParametersResult(successful=not reason, reason=reason)
            change = self.runtime.device.set_parameters(changes)
        if change.later:
            self.get_logger().info(f"{', '.join(change.later)} will apply at the next ~/reset")
        return SetParametersResult(successful=change.ok, reason=change.reason)

    def _check_unconfigured(self, changes: dict[str, Any]) -> str:
        """The reason the whole set does not build ('' when it does)."""
        from fuzzy_hdc_ros.device import config as configs

        try:
            configs.build(self.model, self.specs, {**self._values(), **changes})
        except InvalidInputError as exc:
            return str(exc)
        return ""

    # ------------------------------------------------------------------ lifecycle
    def on_configure(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Build the model and its entities, ticks paused."""
        try:
            runtime = self._make_runtime(paused=True)
        except Exception as exc:
            self.get_logger().error(f"configure failed: {exc}")
            return TransitionCallbackReturn.FAILURE
        runtime.resume_refusal = self._resume_refusal
        with self.lock:
            self.runtime = runtime
        return TransitionCallbackReturn.SUCCESS

    def on_activate(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Start (or resume) the ticks."""
        with self.lock:
            self._active = True
            self.runtime.device.pause(False)
        return TransitionCallbackReturn.SUCCESS

    def on_deactivate(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Pause the ticks (the model keeps its state; ``~/pause`` cannot resume them)."""
        with self.lock:
            self._active = False
            self.runtime.device.pause(True)
        return TransitionCallbackReturn.SUCCESS

    def _resume_refusal(self) -> str:
        return "" if self._active else "the lifecycle node is inactive: activate it to run"

    def on_cleanup(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Release the model and every entity (the bag is finalized)."""
        self._release()
        return TransitionCallbackReturn.SUCCESS

    def on_shutdown(self, state: LifecycleState) -> TransitionCallbackReturn:
        self._release()
        return TransitionCallbackReturn.SUCCESS

    def on_error(self, state: LifecycleState) -> TransitionCallbackReturn:
        self._release()
        return TransitionCallbackReturn.SUCCESS

    def _release(self) -> None:
        with self.lock:
            runtime, self.runtime = self.runtime, None
            self._active = False
        if runtime is not None:
            runtime.close()
        self._polled = frozenset()

    # ------------------------------------------------------------------ shutdown
    def close(self) -> None:
        """Stop the tick thread and finalize the bag (idempotent); call before destroy_node."""
        self._release()
