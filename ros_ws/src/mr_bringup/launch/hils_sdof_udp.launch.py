"""ros2 launch mr_bringup hils_sdof_udp.launch.py

Arguments: bag:=DIR mode:=lockstep|realtime duration:=S (defaults: the scenario file's).
"""

from mr_bringup.launch_description import generate


def generate_launch_description():
    return generate("hils_sdof_udp")
