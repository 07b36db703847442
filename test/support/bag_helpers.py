"""Helpers for the bag tests: reference bags, the CLI without sibling sub-commands, the
environment of a process on a test graph, and message sets of a bag by three readers."""

from __future__ import annotations

import contextlib
import importlib
import os
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from fuzzy_hdc_ros.testing.graph import ProbeGraph, process_env
from fuzzy_hdc_ros.testing.graph import spin_until as spin_until  # for the tests

REPO = Path(__file__).resolve().parents[2]
REFERENCE_NAMES = {
    "only_topics": "rosbag2_cpp_test_rosbag2_cpp_bags_only_topics.mcap",
    "services": "rosbag2_cpp_test_rosbag2_cpp_bags_topics_and_services.mcap",
    "talker": "rosbag2_py_test_resources_mcap_talker_talker.mcap",
    "wbag": "rosbag2_py_test_resources_mcap_wbag_wbag_0.mcap",
    "seek": "rosbag2_transport_test_resources_mcap_test_bag_for_seek_test_bag_for_seek_0.mcap",
}


def reference_dir() -> Path:
    """``$FUZZY_HDC_REFERENCE_BAGS``, else the copies in test/support/data (bags written by
    rosbag2)."""
    env = os.environ.get("FUZZY_HDC_REFERENCE_BAGS")
    path = Path(env) if env else REPO / "test" / "support" / "data" / "rosbag2-reference-bags"
    assert path.is_dir() and any(path.glob("*.mcap")), f"rosbag2 reference bags missing: {path}"
    return path


def reference_bag(key: str) -> Path:
    path = reference_dir() / REFERENCE_NAMES[key]
    assert path.exists(), f"reference bag {path.name} missing"
    return path


def cli(argv: list[str]) -> int:
    """Run ``fuzzy-hdc`` in-process, dropping sub-commands whose modules are not there yet."""
    from fuzzy_hdc_ros.cli import main as m

    commands = {}
    for name, entry in m.COMMANDS.items():
        try:
            importlib.import_module(f"fuzzy_hdc_ros.cli.{entry[0]}")
        except ImportError:
            continue
        commands[name] = entry
    saved = dict(m.COMMANDS)
    m.COMMANDS.clear()
    m.COMMANDS.update(commands)
    try:
        return m.main(argv)
    except SystemExit as exc:  # argparse
        return int(exc.code or 0)
    finally:
        m.COMMANDS.clear()
        m.COMMANDS.update(saved)


CLI_SCRIPT = (
    "import sys, runpy; sys.path.insert(0, {test_dir!r}); import bag_helpers; "
    "sys.exit(bag_helpers.cli(sys.argv[1:]))"
)


def cli_command(*argv: str) -> list[str]:
    """argv for a subprocess running the CLI (see :func:`cli`)."""
    import sys

    return [sys.executable, "-c", CLI_SCRIPT.format(test_dir=str(Path(__file__).parent)), *argv]


def ros_env(domain: int) -> dict[str, str]:
    """The environment of a process on ``domain`` that imports the package from this tree."""
    env = process_env(domain)
    env["PYTHONPATH"] = str(REPO) + os.pathsep + env.get("PYTHONPATH", "")
    env.setdefault("AMENT_PREFIX_PATH", os.environ.get("VIRTUAL_ENV", ""))
    return env


@contextlib.contextmanager
def probe_graph(domain: int, name: str = "probe") -> Iterator[tuple[Any, Any]]:
    """``(probe node, executor)`` of a :class:`ProbeGraph` on ``domain``; closed on exit."""
    with ProbeGraph(name, domain_id=domain) as graph:
        yield graph.probe, graph.executor


def writer_sink(w: Any) -> Any:
    """A device's message sink (``Device.start``) that writes every message to the bag
    writer ``w`` on ``/<topic>`` at the tick's stamp (the topics added to ``w`` first)."""

    def sink(t_ns: int, names: Any, msgs: Any) -> None:
        for name, data in zip(names, msgs, strict=True):
            w.write(f"/{name}", data, t_ns)

    return sink


def raw_set(path: Path) -> set[tuple[str, int, int, bytes]]:
    """``(topic, log time, publish time, bytes)`` of every message our reader finds (a
    damaged or truncated file's warnings silenced)."""
    import warnings

    from fuzzy_hdc_ros.bag.reader import BagReader

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        with BagReader(path) as r:
            return {
                (m.topic, m.log_time_ns, m.publish_time_ns, m.data) for m in r.messages(raw=True)
            }


def mcap_reader_set(path: Path) -> set[tuple[str, int, int, bytes]]:
    """The same through mcap's own reader (summary required, every CRC checked)."""
    from mcap.reader import make_reader

    with open(path, "rb") as fh:
        reader = make_reader(fh, validate_crcs=True)
        summary = reader.get_summary()
        assert summary is not None and summary.statistics is not None
        got = [
            (c.topic, m.log_time, m.publish_time, bytes(m.data))
            for _s, c, m in reader.iter_messages()
        ]
    assert summary.statistics.message_count == len(got)
    return set(got)


def rosbags_values(path: Path) -> dict[str, list]:
    """Decoded values per topic, by rosbags (an independent reader and deserializer)."""
    import numpy as np
    from rosbags.highlevel import AnyReader

    out: dict[str, list] = {}
    with AnyReader([path]) as reader:
        for conn, _t, raw in reader.messages():
            msg = reader.deserialize(raw, conn.msgtype)
            out.setdefault(conn.topic, []).append(np.asarray(msg.data).tolist())
    return out


def small_bag(path: Path, compression: str) -> Path:
    """A synthetic device bag of 0.4 s at 200 Hz, K = 3, in chunks of 3000 bytes."""
    from fuzzy_hdc_ros.testing.synthetic_bags import write_synthetic_bag

    write_synthetic_bag(
        path, duration=0.4, rate_hz=200, k=3, chunk_size=3000, compression=compression
    )
    return path


def summary_start(data: bytes) -> int:
    """The summary section's offset, from the footer of an MCAP file's bytes."""
    import struct

    return struct.unpack_from("<Q", data, len(data) - 8 - 29 + 9)[0]


@contextlib.contextmanager
def small_tmpfs(where: Path, size: str) -> Iterator[Path]:
    """A tmpfs of ``size`` (mount's syntax, e.g. ``256k``) mounted at the new directory
    ``where`` for the block; skips the test where mounting is not allowed."""
    import subprocess

    import pytest

    where.mkdir()
    res = subprocess.run(
        ["mount", "-t", "tmpfs", "-o", f"size={size}", "tmpfs", str(where)], capture_output=True
    )
    if res.returncode != 0:
        pytest.skip(f"cannot mount a tmpfs here ({res.stderr.decode().strip() or res.returncode})")
    try:
        yield where
    finally:
        subprocess.run(["umount", "-l", str(where)], capture_output=True)
