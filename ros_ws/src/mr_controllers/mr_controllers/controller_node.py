"""Controller node: velocities and damper force in, current command and force demand out.

Gains and the strategy can be changed while running::

    ros2 param set /controller I_max 0.5
"""

from mr_controllers import models
from mr_runtime.host import run
from mr_runtime.node_runtime import BlockNode


class ControllerNode(BlockNode):
    MODELS = models.MODELS["controller"]


def main(args=None):
    raise SystemExit(run(ControllerNode, "controller", args))
