"""Drop-test plant node (thesis Sec. 3.4): paces the landing graph and ends it at tyre lift-off.

    ros2 run landing_impact drop_test_node --ros-args -p m_p:=473.0 -p V_sink:=2.43 -p h:=5e-5
"""

from landing_impact.models import MODELS
from mr_core.host import run
from mr_core.node_runtime import BlockNode
from mr_core.schedule import Role


class DropTestNode(BlockNode):
    MODELS = MODELS
    ROLE = Role.PACER


def main(args=None):
    raise SystemExit(run(DropTestNode, "drop_test", args))
