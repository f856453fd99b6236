"""Helpers for whole-graph tests: an isolated ROS domain's environment, the mrs CLI, service calls.

The ``domain`` fixture (a free ROS domain id per test) is in tests/conftest.py.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys

import pytest
from rclpy.executors import SingleThreadedExecutor

needs_install = pytest.mark.skipif(
    not os.environ.get("MRS_INSTALL"), reason="needs the colcon install space: run through ./mrs test")


def isolated_env(domain: int) -> dict:
    """Environment of a graph test: its own ROS_DOMAIN_ID, discovery on localhost only."""
    return dict(os.environ, ROS_DOMAIN_ID=str(domain), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")


def mrs(args: list[str], domain: int, timeout: float = 300.0, check: bool = True) -> subprocess.CompletedProcess:
    """Run ``mrs <args>`` (the CLI module) in an isolated domain."""
    proc = subprocess.run([sys.executable, "-m", "mr_bringup.cli", *args], env=isolated_env(domain),
                          capture_output=True, text=True, timeout=timeout)
    if check and proc.returncode != 0:
        raise AssertionError(f"mrs {' '.join(args)} failed ({proc.returncode}):\n{proc.stderr[-3000:]}")
    return proc


def mrs_json(args: list[str], domain: int, timeout: float = 300.0) -> dict:
    return json.loads(mrs([*args, "--json"], domain, timeout).stdout)


def call(node, srv_type, name, request, timeout=20.0):
    """Call service ``name`` from ``node`` and return the response (asserting it came)."""
    client = node.create_client(srv_type, name)
    assert client.wait_for_service(timeout_sec=timeout), f"service {name} not available"
    future = client.call_async(request)
    executor = SingleThreadedExecutor(context=node.context)
    executor.add_node(node)
    executor.spin_until_future_complete(future, timeout_sec=timeout)
    executor.remove_node(node)
    assert future.done(), f"no answer from {name}"
    return future.result()


#: Prefixes of the contract topics that a plain quarter-car graph does not have (the landing gear's, the sensors' and
#: the estimator's).
NOT_QUARTER_CAR = ("landing/", "sensors/", "estimator/")
