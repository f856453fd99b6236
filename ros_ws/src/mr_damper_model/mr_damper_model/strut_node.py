"""Oleo-pneumatic (MR) shock strut node (thesis Sec. 3.3): strut motion and yield stress in, force out.

    ros2 run mr_damper_model strut_node --ros-args -p flow_element:=mr_valve -p h:=5e-5
"""

from mr_damper_model import models
from mr_runtime.host import run
from mr_runtime.node_runtime import BlockNode


class StrutNode(BlockNode):
    MODELS = models.MODELS["strut"]


def main(args=None):
    raise SystemExit(run(StrutNode, "strut", args))
