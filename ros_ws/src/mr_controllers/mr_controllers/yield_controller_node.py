"""Landing-gear yield-stress controller node: open-loop constant yield stress (thesis Sec. 3.6.5).

    ros2 param set /strut_controller tau_y 6000.0
"""

from mr_controllers import models
from mr_runtime.host import run
from mr_runtime.node_runtime import BlockNode


class YieldControllerNode(BlockNode):
    MODELS = models.MODELS["strut_controller"]


def main(args=None):
    raise SystemExit(run(YieldControllerNode, "strut_controller", args))
