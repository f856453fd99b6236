"""Strut test machine node (thesis Sec. 4.3): paces the Ch. 4 graph, drives the strut and its valve current.

    ros2 run landing_impact test_machine_node --ros-args -p programme:=velocity_step -p velocity:=0.1 -p h:=1e-4
"""

from landing_impact import models
from mr_runtime.host import run
from mr_runtime.node_runtime import BlockNode
from mr_runtime.schedule import Role


class TestMachineNode(BlockNode):
    __test__ = False   # not a pytest class
    MODELS = models.MODELS["test_machine"]
    ROLE = Role.PACER


def main(args=None):
    raise SystemExit(run(TestMachineNode, "test_machine", args))
