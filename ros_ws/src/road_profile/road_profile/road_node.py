"""Road node: publishes road/displacement and road/velocity, one sample ahead of /clock.

    ros2 run road_profile road_node --ros-args -p profile:=motorway -p seed:=1
"""

from mr_runtime.host import run
from mr_runtime.node_runtime import BlockNode
from mr_runtime.schedule import Role
from road_profile import models


class RoadNode(BlockNode):
    MODELS = models.MODELS["road"]
    ROLE = Role.SOURCE


def main(args=None):
    raise SystemExit(run(RoadNode, "road", args))
