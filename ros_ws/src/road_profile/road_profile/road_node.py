"""Road node: publishes road/displacement and road/velocity, one sample ahead of /clock.

    ros2 run road_profile road_node --ros-args -p profile:=motorway -p seed:=1
"""

from mr_core.host import run
from mr_core.node_runtime import BlockNode
from mr_core.schedule import Role
from road_profile.models import MODELS


class RoadNode(BlockNode):
    MODELS = MODELS
    ROLE = Role.SOURCE


def main(args=None):
    raise SystemExit(run(RoadNode, "road", args))
