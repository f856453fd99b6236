"""Oleo-pneumatic (MR) shock strut node (thesis Sec. 3.3): strut motion and yield stress in, force out.

    ros2 run mr_damper_model strut_node --ros-args -p flow_element:=mr_valve -p h:=5e-5
"""

from mr_core.host import run
from mr_core.node_runtime import BlockNode
from mr_damper_model.models import STRUT_MODELS


class StrutNode(BlockNode):
    MODELS = STRUT_MODELS


def main(args=None):
    raise SystemExit(run(StrutNode, "strut", args))
