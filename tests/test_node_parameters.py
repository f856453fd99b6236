"""Node parameters: declared with ranges and descriptions; gains change while running, bad values refused."""

import os
import signal
import subprocess
import time

import pytest
import rclpy
from rcl_interfaces.srv import DescribeParameters, GetParameters, SetParameters
from rclpy.parameter import Parameter

from mrs_testing.graph_util import call, isolated_env, needs_install

pytestmark = [needs_install]


@pytest.mark.timeout(120)
def test_controller_gains_at_runtime(domain):
    exe = os.path.join(os.environ["MRS_INSTALL"], "mr_controllers", "lib", "mr_controllers", "controller_node")
    proc = subprocess.Popen([exe, "--ros-args", "-r", "__node:=controller", "-p", "strategy:=onoff_skyhook",
                             "-p", "I_max:=0.08"], env=isolated_env(domain), stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True)
    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=domain)
    node = rclpy.create_node("tester", context=ctx)
    try:
        def set_(**values):
            req = SetParameters.Request(parameters=[Parameter(k, value=v).to_parameter_msg()
                                                    for k, v in values.items()])
            return call(node, SetParameters, "/controller/set_parameters", req).results[0]

        ok = set_(I_max=0.5)
        assert ok.successful, ok.reason
        bad = set_(alpha=1.5)
        print("refused:", bad.reason)
        assert not bad.successful and "alpha" in bad.reason and "1.0" in bad.reason
        ro = set_(model="semi_active")
        assert not ro.successful
        got = call(node, GetParameters, "/controller/get_parameters",
                   GetParameters.Request(names=["I_max", "alpha"])).values
        assert got[0].double_value == 0.5 and got[1].double_value == 0.0  # refused value not applied
        desc = call(node, DescribeParameters, "/controller/describe_parameters",
                    DescribeParameters.Request(names=["I_max"])).descriptors[0]
        print("I_max:", desc.description, desc.floating_point_range)
        assert "current" in desc.description and desc.floating_point_range[0].to_value == 2.0
    finally:
        node.destroy_node()
        rclpy.shutdown(context=ctx)
        proc.send_signal(signal.SIGINT)
        out = proc.communicate(timeout=15)[0]
    assert proc.returncode == 0, out
    assert "runtime parameters changed: {'I_max': 0.5}" in out


@pytest.mark.timeout(60)
def test_bad_override_refused_at_start(domain):
    exe = os.path.join(os.environ["MRS_INSTALL"], "mr_controllers", "lib", "mr_controllers", "controller_node")
    t0 = time.monotonic()
    proc = subprocess.run([exe, "--ros-args", "-p", "alpha:=2.0"], env=isolated_env(domain), capture_output=True,
                          text=True, timeout=30)
    print(proc.stderr, f"({time.monotonic() - t0:.1f} s)")
    assert proc.returncode == 2
    assert "alpha" in proc.stderr and "allowed" in proc.stderr
