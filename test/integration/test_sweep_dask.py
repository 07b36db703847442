"""Sweeps on a local Dask cluster (2 worker processes on loopback): the same table, bit for
bit, as in this process, with scenarios batched or one per task; a worker killed mid-batch
loses nothing; a scenario that keeps killing workers or raising is lost alone; a rerun
computes nothing; failing scenarios are rows like the others."""

import os
import signal
import sys
import time
from pathlib import Path

import cloudpickle
import dask
import pytest
import study_specs as studies

from fuzzy_hdc_ros.offline.sweep import spec
from fuzzy_hdc_ros.offline.sweep.batches import batch_sizes
from fuzzy_hdc_ros.offline.sweep.run import dask_client, run_sweep
from fuzzy_hdc_ros.offline.sweep.scenario import run_task
from fuzzy_hdc_ros.offline.sweep.table import same_table

# the task wrapper below is shipped to the workers by value (they cannot import this file)
cloudpickle.register_pickle_by_value(sys.modules[__name__])

SWEEP = {
    "base": {"model": "dry_friction", "K": 5, "dt": 1e-3, "t_end": 3.0, "sample_period": 0.05},
    "axes": {
        "choice": ["hukuhara", "core_growth", "certain", "floor", "friction"],
        "params.mu": [0.0, 0.4, -1.0],  # -1: a bad parameter, recorded as an error
        "initial.position": [0.0, [-0.01, 0.0, 0.01]],
    },
    "reference": {"dt": 1e-4},
}
KILL = "kill-once:"
KILL_ALWAYS = "kill-always"
FLAKY = "raise-into:"
FLAKY_ONCE = "raise-once:"
SLEEP = "sleep:"


def kill_once(scenario, bands, version):
    """The sweep's task, except that a scenario labelled ``kill-once:MARKER`` kills its own
    worker process (SIGKILL, mid-task) the first time, when MARKER does not exist yet."""
    label = scenario.get("label", "")
    if label.startswith(KILL):
        marker = Path(label[len(KILL) :])
        if not marker.exists():
            marker.write_text(str(os.getpid()))
            os.kill(os.getpid(), signal.SIGKILL)
    if label == KILL_ALWAYS:
        os.kill(os.getpid(), signal.SIGKILL)
    if label.startswith(FLAKY_ONCE):
        marker = Path(label[len(FLAKY_ONCE) :])
        if not marker.exists():
            marker.write_text("")
            raise RuntimeError("disk on fire, once")
    if label.startswith(FLAKY):  # an error that is not the scenario's: Dask retries it
        attempts = Path(label[len(FLAKY) :])
        (attempts / str(len(list(attempts.iterdir())))).write_text("")
        raise RuntimeError("disk on fire")
    if label.startswith(SLEEP):
        time.sleep(float(label[len(SLEEP) :]))
    return run_task(scenario, bands, version)


def worker_settings(dask_worker):
    """What LOCAL_CLUSTER_CONFIG sets, as a worker sees it."""
    return (
        dask.config.get("distributed.worker.profile.enabled"),
        dask.config.get("distributed.admin.tick.interval"),
        "profile" in dask_worker.periodic_callbacks,
        dask_worker.periodic_callbacks["tick"].callback_time,
    )


@pytest.fixture(scope="module")
def client():
    with dask_client(workers=2, models=["dry_friction"]) as c:
        yield c


@pytest.fixture(scope="module")
def sequential(tmp_path_factory):
    out = tmp_path_factory.mktemp("seq")
    return run_sweep(spec.parse(SWEEP), out, sequential=True, progress=False)


def test_the_cluster_gives_the_sequential_table_bit_for_bit_and_reruns_compute_nothing(
    client, sequential, tmp_path
):
    sw = spec.parse(SWEEP)
    assert len(client.scheduler_info()["workers"]) == 2
    res = run_sweep(sw, tmp_path, client=client, progress=False)
    assert len(res.computed) == 60 and not res.lost  # 30 scenarios and their 30 references
    assert same_table(res.table, sequential.table)
    assert res.counts() == {"ok": 20, "error": 10}
    assert all("mu" in r["error"] for r in res.table.to_pylist() if r["status"] == "error")
    again = run_sweep(sw, tmp_path, client=client, progress=False)
    assert again.computed == [] and again.store.writes == 0 and len(again.cached) == 60
    assert same_table(again.table, sequential.table)


@pytest.mark.parametrize("max_batch", [1, 4])
def test_one_scenario_per_task_or_small_batches_give_the_same_table(
    client, sequential, tmp_path, max_batch
):
    """The default (batches of up to 15 of the 60 runs here) is the test above; here every
    scenario is a task of its own, and batches of at most 4 (many tasks of several)."""
    res = run_sweep(spec.parse(SWEEP), tmp_path, client=client, progress=False, max_batch=max_batch)
    assert len(res.computed) == 60 and not res.lost and res.store.writes == 60
    assert same_table(res.table, sequential.table)


def test_the_local_clusters_workers_run_without_the_statistical_profiler(client):
    """LOCAL_CLUSTER_CONFIG reaches the worker processes (through their nannies)."""

    assert list(client.run(worker_settings).values()) == [(False, "1s", False, 1000.0)] * 2


def test_a_study_spec_with_extension_runs_gives_the_sequential_table_on_the_cluster(
    client, tmp_path
):
    """config/sweeps/uncertainty_gap.yaml shortened (both models, the params files, every
    rule, each case paired with its extension run): the same table, enclosure columns
    included, bit for bit in this process and on the two workers."""
    doc = studies.read("uncertainty_gap")
    doc["base"]["K"] = 3
    doc["extension"]["samples"] = 4
    for case in doc["cases"]:
        case["t_end"] = 0.01 if case["label"] == "hdc_uncertain" else 2.0
    sw = studies.parse(doc, "uncertainty_gap")
    seq = run_sweep(sw, tmp_path / "seq", sequential=True, progress=False)
    par = run_sweep(sw, tmp_path / "dask", client=client, progress=False)
    assert len(par.computed) == len(sw.runs()) == 18 + 3 and not par.lost
    assert same_table(par.table, seq.table)
    rows = par.table.to_pylist()
    assert all(r["status"] == "ok" for r in rows)
    assert all(0.0 <= r["contain0.velocity"] <= 1.0 for r in rows)
    assert all(0.0 <= r["contain0.pressure_a"] <= 1.0 for r in rows if r["model"] == "hdc")


def test_a_worker_killed_mid_sweep_loses_nothing_and_its_scenario_is_retried(
    client, sequential, tmp_path
):
    marker = tmp_path / "killed"
    doc = {**SWEEP, "cases": [{}]}
    sw = spec.parse(doc)
    victim = 7  # a scenario in the middle: others finished before it, others come after
    first = batch_sizes(len(sw.runs()), 2)[0]
    assert first > victim + 1  # the victim's batch: scenarios before it and after it
    pids = set(client.run(os.getpid).values())
    sw.scenarios[victim]["label"] = f"{KILL}{marker}"
    res = run_sweep(sw, tmp_path / "r", client=client, progress=False, task=kill_once)
    assert marker.exists() and int(marker.read_text()) in pids  # a worker process died
    assert not res.lost and len(res.computed) == 60
    assert res.store.writes == 60  # every result stored once
    rows = res.table.to_pylist()
    assert rows[victim]["status"] == "ok"
    # the label aside, the same table as the undisturbed sequential run
    assert same_table(res.table.drop_columns(["label"]), sequential.table)


def test_cli_runs_on_an_existing_cluster_by_its_address(client, sequential, tmp_path):
    from fuzzy_hdc_ros.cli.main import main

    spec_path = tmp_path / "spec.yaml"
    spec_path.write_text(
        "base: {model: dry_friction, K: 5, dt: 1.0e-3, t_end: 3.0, sample_period: 0.05}\n"
        "axes:\n  choice: [hukuhara, friction]\n  params.mu: [0.0, 0.4]\n"
    )
    address = client.scheduler.address
    assert address.startswith("tcp://127.0.0.1:")
    out = tmp_path / "out"
    assert main(["sweep", str(spec_path), "-o", str(out), "--scheduler", address, "-q"]) == 0
    local = run_sweep(spec.load(spec_path), tmp_path / "seq", sequential=True, progress=False)
    import pyarrow.parquet as pq

    assert same_table(pq.read_table(out / "results.parquet"), local.table)


def test_a_task_error_is_retried_then_reported_lost_and_the_rest_complete(client, tmp_path):
    attempts = tmp_path / "attempts"
    attempts.mkdir()
    sw = spec.parse(
        {
            "base": {"model": "dry_friction", "K": 3, "dt": 1e-3, "t_end": 0.2},
            "axes": {"params.mu": [0.1, 0.2]},
        }
    )
    sw.scenarios[0]["label"] = f"{FLAKY}{attempts}"
    res = run_sweep(sw, tmp_path / "r", client=client, progress=False, task=kill_once, retries=2)
    assert len(list(attempts.iterdir())) == 3  # the first try and two retries
    first, second = res.table.to_pylist()
    assert first["status"] == "lost" and "RuntimeError: disk on fire" in first["error"]
    assert second["status"] == "ok" and len(res.computed) == 1
    sw.scenarios[0].pop("label")
    again = run_sweep(sw, tmp_path / "r", client=client, progress=False)
    assert len(again.computed) == 1 and again.counts() == {"ok": 2}  # the lost one, only


def test_a_task_error_inside_a_batch_runs_that_scenario_alone_and_spares_the_others(
    client, tmp_path
):
    """Scenario 0 always raises, scenario 1 raises once; both are in the first batch (of 3).
    Scenario 0 is tried 1 + retries times in all (in the batch, then alone) and lost;
    scenario 1 completes on its second try; the others are computed once, in their batches."""
    attempts = tmp_path / "attempts"
    attempts.mkdir()
    sw = spec.parse(
        {
            "base": {"model": "dry_friction", "K": 3, "dt": 1e-3, "t_end": 0.2},
            "axes": {"params.mu": [0.1 * i for i in range(1, 11)]},
        }
    )
    assert batch_sizes(10, 2)[0] == 3
    sw.scenarios[0]["label"] = f"{FLAKY}{attempts}"
    sw.scenarios[1]["label"] = f"{FLAKY_ONCE}{tmp_path / 'once'}"
    res = run_sweep(sw, tmp_path / "r", client=client, progress=False, task=kill_once, retries=2)
    assert len(list(attempts.iterdir())) == 3
    rows = res.table.to_pylist()
    assert rows[0]["status"] == "lost" and "RuntimeError: disk on fire" in rows[0]["error"]
    assert [r["status"] for r in rows[1:]] == ["ok"] * 9
    assert (tmp_path / "once").exists() and res.store.writes == 9 == len(res.computed)
    seq = run_sweep(sw, tmp_path / "seq", sequential=True, progress=False)
    assert same_table(res.table.slice(1), seq.table.slice(1))


@pytest.mark.slow
def test_a_scenario_that_kills_every_worker_it_runs_on_is_lost_alone(tmp_path):
    """With allowed-failures 0 a batch whose worker dies once is given up by Dask
    (KilledWorker); its scenarios run again one per task: the killer is lost, its
    batch-mates are computed, and the worker is restarted by its nanny each time. (Dask
    counts a worker's death against every task it was processing, so the worker here takes
    one task at a time: worker-saturation 1.)"""
    sw = spec.parse(
        {
            "base": {"model": "dry_friction", "K": 3, "dt": 1e-3, "t_end": 0.2},
            "axes": {"params.mu": [0.1 * i for i in range(1, 9)]},
        }
    )
    assert batch_sizes(8, 1)[0] == 4
    sw.scenarios[1]["label"] = KILL_ALWAYS  # the second of the first batch
    pids = []
    with (
        dask.config.set(
            {
                "distributed.scheduler.allowed-failures": 0,
                "distributed.scheduler.worker-saturation": 1.0,
            }
        ),
        dask_client(workers=1, models=["dry_friction"]) as own,
    ):
        pids.append(own.run(os.getpid))
        res = run_sweep(sw, tmp_path, client=own, progress=False, task=kill_once)
        own.wait_for_workers(1, timeout=60)
        pids.append(own.run(os.getpid))
        # the worker restarted by its nanny has the sweep's settings too
        assert list(own.run(worker_settings).values()) == [(False, "1s", False, 1000.0)]
    assert pids[0] != pids[1]
    rows = res.table.to_pylist()
    assert rows[1]["status"] == "lost" and "KilledWorker" in rows[1]["error"]
    assert [r["status"] for i, r in enumerate(rows) if i != 1] == ["ok"] * 7
    assert res.store.writes == 7 and set(res.lost) == {res.table["key"][1].as_py()}


def test_the_local_cluster_leaves_the_dashboard_port_alone(client):
    """No dashboard; the scheduler's HTTP routes listen on a free port of 127.0.0.1, so a
    sweep never takes 8787 from a dashboard the user runs (nor warns that it is taken)."""
    assert client.scheduler_info()["services"]["dashboard"] != 8787

    def dashboards(dask_scheduler) -> int:  # what the dashboard would add to the server
        return len(dask_scheduler.http_application.applications)

    assert client.run_on_scheduler(dashboards) == 0


def test_a_stalled_sweep_gives_up_after_the_stall_timeout(client, tmp_path):
    sw = spec.parse({"base": {"model": "dry_friction", "K": 3, "dt": 1e-3, "t_end": 0.2}})
    sw.scenarios[0]["label"] = f"{SLEEP}4"
    t = time.monotonic()
    res = run_sweep(sw, tmp_path, client=client, progress=False, task=kill_once, stall_timeout=1.0)
    assert time.monotonic() - t < 3.9  # not waiting for the task
    (row,) = res.table.to_pylist()
    assert row["status"] == "lost" and "no scenario finished for 1 s" in row["error"]


def test_a_worker_with_another_package_version_is_refused(client, tmp_path, monkeypatch):
    import fuzzy_hdc_ros
    from fuzzy_hdc_ros.offline.sweep import run as sweep_run
    from fuzzy_hdc_ros.offline.sweep.scenario import VersionMismatch

    with pytest.raises(VersionMismatch, match="has fuzzy_hdc_ros"):
        client.register_plugin(sweep_run._worker_setup_plugin("0.0.0", [], None))
    client.register_plugin(sweep_run._worker_setup_plugin(fuzzy_hdc_ros.__version__, [], None))
    monkeypatch.setattr(fuzzy_hdc_ros, "__version__", "0.0.0")  # as a client of another version
    sw = spec.parse({"base": {"model": "dry_friction", "K": 2, "dt": 1e-3, "t_end": 0.01}})
    res = run_sweep(sw, tmp_path, client=client, progress=False, retries=0)
    (row,) = res.table.to_pylist()
    assert row["status"] == "lost" and "install the same version" in row["error"]
    assert res.store.writes == 0
