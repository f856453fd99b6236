"""The graph seen by an independent rclpy client: the same nodes and topics whether the nodes are composed in
the graph container (one process) or run one process per node."""

import subprocess
import sys
import time

import pytest
import rclpy

from mr_core import topics
from mrs_testing.graph_util import NOT_QUARTER_CAR, isolated_env, needs_install

pytestmark = [needs_install, pytest.mark.graph]
NODES = {"road", "plant", "damper", "controller", "recorder"}
QUARTER_CAR_TOPICS = {t: spec for t, spec in topics.TOPICS.items() if not t.startswith(NOT_QUARTER_CAR)}


@pytest.mark.timeout(180)
@pytest.mark.parametrize("process", ["composed", "per-node"])
def test_independent_client_sees_graph(domain, tmp_path, process):
    # the run outlasts discovery of five processes on a loaded machine
    proc = subprocess.Popen([sys.executable, "-m", "mr_bringup.cli", "run", "quarter_car_onoff", "--mode",
                             "realtime", "--duration", "20", "--bag", str(tmp_path / "bag"), "--no-plots",
                             "--process", process],
                            env=isolated_env(domain), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=domain)
    node = rclpy.create_node("observer", context=ctx)
    try:
        seen_nodes, seen_topics, pubs = set(), {}, {}
        deadline = time.monotonic() + 60
        # a topic is listed as soon as any endpoint on it is discovered (e.g. the recorder's subscription), its
        # publisher possibly later on a loaded machine: wait for both, within the deadline
        while time.monotonic() < deadline and proc.poll() is None:
            seen_nodes = {name for name, _ in node.get_node_names_and_namespaces()}
            seen_topics = dict(node.get_topic_names_and_types())
            pubs = {t: {i.node_name for i in node.get_publishers_info_by_topic(topics.absolute(t))}
                    for t in QUARTER_CAR_TOPICS}
            if (NODES <= seen_nodes and all(topics.absolute(t) in seen_topics for t in QUARTER_CAR_TOPICS)
                    and all(pubs.values())):
                break
            time.sleep(0.2)
        print("nodes:", sorted(seen_nodes))
        assert NODES <= seen_nodes
        for topic, (typ, _, _) in QUARTER_CAR_TOPICS.items():
            assert seen_topics[topics.absolute(topic)] == [typ], topic
        for topic in QUARTER_CAR_TOPICS:
            assert len(pubs[topic]) == 1, (topic, pubs[topic])
        pids = {n: _pids(f"__node:={n} ", domain) for n in NODES}
        container = _pids("graph_container", domain)
        print("pids:", pids, "container:", container)
        if process == "per-node":
            assert all(len(p) == 1 for p in pids.values()) and not container
            assert len({p[0] for p in pids.values()}) == len(NODES)  # one OS process per node
        else:
            assert len(container) == 1 and not any(pids.values())  # every node in the one container
    finally:
        node.destroy_node()
        rclpy.shutdown(context=ctx)
        out, err = proc.communicate(timeout=120)
    assert proc.returncode == 0, err[-2000:]


def _pids(pattern: str, domain: int) -> list[int]:
    """The processes whose command line holds ``pattern`` and that run in ``domain``."""
    found = []
    for pid in map(int, subprocess.run(["pgrep", "-f", pattern], capture_output=True, text=True).stdout.split()):
        try:
            env = open(f"/proc/{pid}/environ", "rb").read().split(b"\0")
            cmd = open(f"/proc/{pid}/cmdline", "rb").read()
        except OSError:
            continue
        if f"ROS_DOMAIN_ID={domain}".encode() in env and b"python" in cmd.split(b"\0")[0]:
            found.append(pid)
    return found
