"""The node's pacing clock and the thread that runs the devices' ticks.

Ticks run in a dedicated thread that sleeps until the next tick is due (an rclpy timer at
the tick rate costs more executor time than the tick itself); with sim time every
``/clock`` update wakes it. One thread runs one device (``hdc_node``, ``hdc_multi --ticks
per-node``) or several (``hdc_multi --ticks shared``), at SCHED_FIFO priority
``thread_priority`` where the OS allows it (:mod:`.realtime`).
"""

from __future__ import annotations

import threading
import time
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

from rclpy.clock import ClockChange, JumpThreshold
from rclpy.duration import Duration
from rclpy.node import Node

from fuzzy_hdc_ros.device.device import POLL_S, Device
from fuzzy_hdc_ros.device.thread_names import name_os_thread
from fuzzy_hdc_ros.node import realtime

#: how long close() waits for the tick thread (s)
JOIN_S = 5.0
#: the tick thread's name, also its OS name (``top -H``)
TICK_THREAD = "hdc_ticks"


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


@dataclass
class Ticked:
    """One device as a tick thread runs it: under ``lock``, ``intake.poll(device, now)``
    then ``device.tick(now)``, which polls again before each further tick of a catch-up
    batch (the latest command wins there too); ``log.error`` when a fault begins."""

    device: Device
    clock: PacingClock
    lock: threading.RLock
    intake: Any
    log: Any


class TickThread:
    """Runs the due ticks of ``devices`` (each under its lock, the new commands taken right
    before), then sleeps until the earliest next tick is due (or, with sim time, until the
    next ``/clock`` update). It asks for SCHED_FIFO at ``priority`` first (0: normal
    scheduling; :mod:`.realtime`): :attr:`scheduling` is what it got, and a refusal is
    logged once as a warning on ``log``.

    The constructor returns once the scheduling is known and logs it there, in the caller's
    thread, while the ticks start: a process's first rclpy log call costs tens of
    milliseconds (rclpy finds the caller's file with ``inspect``, which resolves the file of
    every module loaded), which the tick thread would otherwise spend before its first tick.
    When the scheduling is not known within :data:`JOIN_S`, the tick thread logs it itself."""

    def __init__(self, devices: Sequence[Ticked], priority: int = 0, log: Any = None) -> None:
        self._devices = list(devices)
        self._priority = int(priority)
        self._log = log if log is not None else self._devices[0].log
        self._stop = threading.Event()
        self._started = threading.Event()
        self.scheduling: realtime.Scheduling | None = None
        #: who logs the scheduling: the constructor, unless it stopped waiting for it
        self._report_lock = threading.Lock()
        self._waiting = True
        self._thread = threading.Thread(target=self._run, name=TICK_THREAD, daemon=True)
        self._thread.start()
        self._started.wait(JOIN_S)  # the scheduling is known once the constructor returns
        with self._report_lock:
            self._waiting = False
            sched = self.scheduling
        if sched is not None:
            self._report(sched)

    def _report(self, sched: realtime.Scheduling) -> None:
        if sched.warning:
            self._log.warn(sched.warning)
        elif sched.realtime:
            self._log.info(f"tick thread: {sched.policy} with priority {sched.priority}")

    def _run(self) -> None:
        name_os_thread(TICK_THREAD)
        try:
            sched = realtime.configure_sched_fifo(self._priority)
        except Exception as exc:  # never keep the ticks from running
            sched = realtime.of_thread(warning=f"tick thread scheduling failed: {exc!r}")
        with self._report_lock:
            self.scheduling = sched
            late = not self._waiting  # the constructor gave up waiting: report it here
        self._started.set()
        if late:
            self._report(sched)
        devices, rt = self._devices, sched.realtime
        clock = devices[0].clock
        while not self._stop.is_set():
            woke = time.monotonic()
            wait = POLL_S
            for d in devices:
                wait = min(wait, self._pass(d))
            rest = realtime.rest_s(wait, time.monotonic() - woke, rt)
            if any(d.clock.sim_active for d in devices):
                clock.wake.wait(rest)
                clock.wake.clear()
            elif rest > 0:
                time.sleep(rest)

    @staticmethod
    def _pass(d: Ticked) -> float:
        """Run what is due of one device; the seconds until its next tick."""
        dev = d.device
        with d.lock:
            try:
                before = dev.fault
                now = dev.now()
                intake = d.intake
                if intake is None:
                    dev.tick(now)
                else:
                    intake.poll(dev, now)
                    dev.tick(now, lambda: intake.poll(dev, dev.now()))
                if dev.fault is not None and before is None:
                    d.log.error(dev.fault)
                return dev.wait_s(dev.now())
            except Exception as exc:  # the clock or the logger: never die silently
                d.log.error(f"tick thread: {exc!r}")
                return POLL_S

    def stop(self) -> None:
        """Stop and join the thread (idempotent)."""
        self._stop.set()
        for d in self._devices:
            d.device.stopping = True  # a catch-up batch ends after its current tick
            d.clock.wake.set()
        if self._thread.is_alive() and self._thread is not threading.current_thread():
            self._thread.join(timeout=JOIN_S)
