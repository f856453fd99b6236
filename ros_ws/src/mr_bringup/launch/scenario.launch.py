"""ros2 launch mr_bringup scenario.launch.py scenario:=NAME|PATH

Starts the graph of any scenario: scenario:=NAME (shipped, e.g. quarter_car_onoff; see ./mrs list)
or scenario:=PATH (a scenario YAML file).
Other arguments: bag:=DIR (default runs/<scenario>-launch) mode:=lockstep|realtime duration:=S
(defaults: the scenario file's) live:=PORT (the live view for Foxglove; default: none).
"""

from mr_bringup.launch_description import generate


def generate_launch_description():
    return generate()
