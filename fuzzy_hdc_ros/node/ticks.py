"""The node's pacing clock and the thread that runs the device's ticks.

Ticks run in a dedicated thread that sleeps until the next tick is due (an rclpy timer at
the tick rate costs more executor time than the tick itself); with sim time every
``/clock`` update wakes it.
"""

from __future__ import annotations

import threading
import time
from typing import Any

from rclpy.clock import ClockChange, JumpThreshold
from rclpy.duration import Duration
from rclpy.node import Node

from fuzzy_hdc_ros.device.device import POLL_S, Device

#: how long close() waits for the tick thread (s)
JOIN_S = 5.0


class PacingClock:
    """The node clock as integer nanoseconds: the system clock, or ``/clock`` with
    ``use_sim_time`` (switchable at run time). ``on_switch`` runs when it switches."""

    def __init__(self, node: Node) -> None:
        self._clock = node.get_clock()
        self.sim_active = self._clock.ros_time_is_active
        self.wake = threading.Event()  # set on every /clock update
        self.on_switch: Any = None
        self._jump: Any = self._clock.create_jump_callback(
            JumpThreshold(
                min_forward=Duration(nanoseconds=1),
                min_backward=Duration(nanoseconds=-1),
                on_clock_change=True,
            ),
            post_callback=self._on_jump,
        )

    def now_ns(self) -> int:
        if not self.sim_active:  # the ROS clock without sim time is the system clock
            return time.time_ns()
        return self._clock.now().nanoseconds

    def _on_jump(self, jump: Any) -> None:
        """Runs inside the clock update: takes no lock."""
        change = jump["clock_change"] if isinstance(jump, dict) else jump.clock_change
        if change in (ClockChange.ROS_TIME_ACTIVATED, ClockChange.ROS_TIME_DEACTIVATED):
            self.sim_active = change == ClockChange.ROS_TIME_ACTIVATED
            if self.on_switch is not None:
                self.on_switch()
        self.wake.set()

    def close(self) -> None:
        if self._jump is not None:
            self._jump.unregister()
            self._jump = None
        self.wake.set()


class TickThread:
    """Takes the new commands (``intake.poll(device, now)``) and runs ``device.tick`` under
    ``lock``, then sleeps until the next tick is due (or, with sim time, until the next
    ``/clock`` update); ``on_fault(text)`` when a fault begins."""

    def __init__(
        self,
        device: Device,
        clock: PacingClock,
        lock: threading.RLock,
        on_fault: Any,
        intake: Any = None,
    ) -> None:
        self._device, self._clock, self._lock, self._on_fault = device, clock, lock, on_fault
        self._intake = intake
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name="hdc_ticks", daemon=True)
        self._thread.start()

    def _run(self) -> None:
        dev, clock = self._device, self._clock
        while not self._stop.is_set():
            with self._lock:
                try:
                    before = dev.fault
                    now = dev.now()
                    if self._intake is not None:
                        self._intake.poll(dev, now)
                    dev.tick(now)
                    if dev.fault is not None and before is None:
                        self._on_fault(dev.fault)
                    wait = dev.wait_s(dev.now())
                except Exception as exc:  # the clock or the logger: never die silently
                    self._on_fault(f"tick thread: {exc!r}")
                    wait = POLL_S
            if clock.sim_active:
                clock.wake.wait(wait)
                clock.wake.clear()
            elif wait > 0:
                time.sleep(wait)

    def stop(self) -> None:
        """Stop and join the thread (idempotent)."""
        self._stop.set()
        self._device.stopping = True  # a catch-up batch ends after its current tick
        self._clock.wake.set()
        if self._thread.is_alive() and self._thread is not threading.current_thread():
            self._thread.join(timeout=JOIN_S)
