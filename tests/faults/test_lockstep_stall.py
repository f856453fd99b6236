"""Fault: in a lockstep run a node stops answering (SIGSTOP). The run aborts within its timeout with an
error naming the node that waited, the topic and its publisher; no half-written bag is left as a good result.
Both process layouts (composed: the stopped controller in a process of its own)."""

from __future__ import annotations

import os
import signal
import time

import pytest

from mrs_testing.faults_util import finish, node_pid, record_fault, start_run, wait_recording
from mrs_testing.graph_util import needs_install

pytestmark = [needs_install, pytest.mark.graph]
TIMEOUT_S = 10.0  # lockstep.timeout_s, the node runtime's default


@pytest.mark.timeout(240)
@pytest.mark.parametrize("process", ["composed", "per-node"])
def test_stalled_controller_aborts_the_run_naming_node_and_topic(domain, tmp_path, process):
    bag = tmp_path / "bag"
    layout = ["--process", "per-node"] if process == "per-node" else ["--own-process", "controller"]
    proc = start_run(domain, "quarter_car_onoff", bag, "--duration", "60", *layout)
    pid = node_pid(domain, "controller", parent=proc)
    wait_recording(proc, bag)
    os.kill(pid, signal.SIGSTOP)
    t_stop = time.monotonic()
    try:
        code, result, err = finish(proc)
    finally:
        try:
            os.kill(pid, signal.SIGKILL)
        except ProcessLookupError:
            pass
    aborted_after = time.monotonic() - t_stop
    message = err.strip().splitlines()[-1]
    print(f"aborted {aborted_after:.1f} s after the stall (timeout {TIMEOUT_S:.0f} s):\n{message}")
    assert code == 2 and result is None
    assert message.startswith("error: lockstep run stalled: node 'controller' (nothing on 'damper/")
    assert "stopped answering" in message and f"did not complete within {TIMEOUT_S}" in message
    assert "'damper/current_cmd' from controller" in message  # the damper's wait names the topic and publisher
    assert aborted_after < TIMEOUT_S + 15.0  # the timeout, plus stopping the graph (SIGKILL of the stopped node)
    assert not bag.exists() and (tmp_path / "bag.failed").is_dir()  # nothing half-written looks good
    record_fault(f"SIGSTOP of the controller, lockstep ({process})",
                 f"run aborted {aborted_after:.1f} s after the stall (timeout "
                 f"{TIMEOUT_S:.0f} s) naming the controller and 'damper/current_cmd'", "partial bag kept as bag.failed")
