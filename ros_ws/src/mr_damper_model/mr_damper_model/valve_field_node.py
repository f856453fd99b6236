"""MR valve field node (thesis Secs. 3.5, 4.4, 4.5.4): coil current in, lagged yield stress out.

    ros2 run mr_damper_model valve_field_node --ros-args -p tau_y_1A:=43000.0 -p tau:=0.0018 -p h:=1e-4
"""

from mr_damper_model import models
from mr_runtime.host import run
from mr_runtime.node_runtime import BlockNode


class ValveFieldNode(BlockNode):
    MODELS = models.MODELS["valve_field"]


def main(args=None):
    raise SystemExit(run(ValveFieldNode, "valve_field", args))
