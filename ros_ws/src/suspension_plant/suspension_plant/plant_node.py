"""Plant node: paces the graph, publishes /clock in lockstep (DESIGN 4).

    ros2 run suspension_plant plant_node --ros-args -p model:=quarter_car -p steps:=30000
"""

from mr_runtime.host import run
from mr_runtime.node_runtime import BlockNode
from mr_runtime.schedule import Role
from suspension_plant import models


class PlantNode(BlockNode):
    MODELS = models.MODELS["plant"]
    ROLE = Role.PACER


def main(args=None):
    raise SystemExit(run(PlantNode, "plant", args))
