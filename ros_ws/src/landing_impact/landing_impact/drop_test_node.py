"""Drop-test plant node (thesis Sec. 3.4): paces the landing graph and ends it at tyre lift-off.

    ros2 run landing_impact drop_test_node --ros-args -p m_p:=473.0 -p V_sink:=2.43 -p h:=5e-5
"""

from landing_impact import models
from mr_runtime.host import run
from mr_runtime.node_runtime import BlockNode
from mr_runtime.schedule import Role


class DropTestNode(BlockNode):
    MODELS = models.MODELS["drop_test"]
    ROLE = Role.PACER


def main(args=None):
    raise SystemExit(run(DropTestNode, "drop_test", args))
