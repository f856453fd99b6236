"""Plant node: paces the graph, publishes /clock in lockstep (DESIGN 4).

    ros2 run suspension_plant plant_node --ros-args -p model:=quarter_car -p steps:=30000
"""

from mr_core.host import run
from mr_core.node_runtime import BlockNode
from mr_core.schedule import Role
from suspension_plant.models import MODELS


class PlantNode(BlockNode):
    MODELS = MODELS
    ROLE = Role.PACER


def main(args=None):
    raise SystemExit(run(PlantNode, "plant", args))
