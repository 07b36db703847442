"""Re-simulation of a node recording: the recorded applied inputs, tick by tick, through the
same stepper the node built; the result is compared with the recorded bounds."""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from fuzzy_hdc_ros.errors import InvalidInputError
from fuzzy_hdc_ros.interface import topics

#: bag topics by their last name component
CONFIG, VOLTAGE = topics.MODEL_CONFIG, topics.APPLIED_VALVE_VOLTAGE
FORCE = topics.APPLIED_DISTURBANCE_FORCE


@dataclass
class Resimulation:
    """Re-simulated states at the recorded bounds messages, and how far they are off."""

    model: str
    state_names: tuple[str, ...]
    levels: np.ndarray
    t: list[float] = field(default_factory=list)  # model time of each compared tick, s
    x: list[np.ndarray] = field(default_factory=list)  # (n, K, 2) per compared tick
    ticks: int = 0
    compared: int = 0
    #: the divergences met, as the node met them (it held its model until the next reset)
    faults: list[str] = field(default_factory=list)
    max_abs_diff: float = 0.0


def resimulate(path: str | Path) -> Resimulation:
    """Replay the applied U (and F_d) of a bag written by ``hdc_node`` with ``record_path``."""
    from fuzzy_hdc_ros.bag.reader import BagReader
    from fuzzy_hdc_ros.device import config as configs
    from fuzzy_hdc_ros.device.spec import all_specs
    from fuzzy_hdc_ros.models import registry

    with BagReader(path) as reader:
        names = {topics.last_name(name): name for name in reader.topics}
        if CONFIG not in names or VOLTAGE not in names:
            raise InvalidInputError(
                f"{path}: not a hdc_node recording (needs the topics {CONFIG} and {VOLTAGE})"
            )
        first = json.loads(next(reader.messages([names[CONFIG]])).msg.data)
        model = registry.get(first["model"])
        specs = all_specs(model)
        states = topics.bounds_topics(model.state_names)
        bounds = {names[s]: i for i, s in enumerate(states) if s in names}
        force = names.get(FORCE)
        n_in = len(model.inputs)
        res = Resimulation(model.name, model.state_names, np.array([]))
        st, inputs, substeps, held = None, [], 0, False
        wanted = [names[CONFIG], names[VOLTAGE], *bounds, *([force] if force else [])]
        for m in reader.messages(wanted):
            if m.topic == names[CONFIG]:
                desc = json.loads(m.msg.data)
                cfg = configs.build(model, specs, desc["parameters"])
                if desc["event"] in ("start", "reset") or st is None:
                    st, held = cfg.make_stepper(), False
                else:  # live parameter change: same state, same model time
                    st = cfg.continue_stepper(st)
                substeps, res.levels = cfg.substeps, st.levels
                continue  # a configuration is no tick
            if m.topic == names[VOLTAGE]:
                inputs = [m.msg.data]
            elif m.topic == force:
                inputs.append(m.msg.data)
            else:
                got = np.asarray(m.msg.data).reshape(st.x.shape[1:])
                i = bounds[m.topic]
                if i == 0:
                    res.t.append(st.t)
                    res.x.append(st.x.copy())
                res.compared += 1
                res.max_abs_diff = max(res.max_abs_diff, float(np.abs(got - st.x[i]).max()))
                continue
            tick_done = m.topic == force or force is None or n_in == 1
            if st is not None and tick_done and not held:
                # a tick publishes its inputs before its step: the inputs of a tick that
                # diverged are recorded, its state is not
                err = st.advance_held(substeps, inputs + [0.0] * (n_in - len(inputs)))
                if err is not None:
                    res.faults.append(str(err))
                    held = True
                    continue
                res.ticks += 1
    if res.ticks == 0:
        raise InvalidInputError(f"{path}: the recording has no ticks")
    return res


def as_solution(res: Resimulation):
    """The re-simulated samples as a :class:`~fuzzy_hdc_ros.solver.integrate.Solution`."""
    from fuzzy_hdc_ros.solver.integrate import Solution

    x = np.array(res.x)
    n = len(res.state_names)
    return Solution(
        np.array(res.t),
        x,
        np.full((len(x), n), -1, dtype=np.int8),
        np.zeros((n, 3), dtype=np.int64),
        res.levels,
        res.state_names,
    )
