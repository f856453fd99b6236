"""Blocks and node parameters of the HILS bridge (pure: the registry and the engine import them).

The bridge accepts every parameter of the damper node it replaces: ``model`` names the specimen
of the simulated rig (:data:`MODELS`), the specimen's own parameters and the damper node's
watchdog are the same, so swapping ``mr_damper_node`` for ``hils_bridge_node`` in a scenario
needs no other change.
"""

from hils_bridge.chain import BRIDGE_MODELS
from mr_core.block import ParamSpec
from mr_core.watchdog import WATCHDOG_PARAMS

MODELS = BRIDGE_MODELS

#: Node-level parameters: the damper node's watchdog plus the I/O backend and lifecycle start-up.
NODE_PARAMS = WATCHDOG_PARAMS + (
    ParamSpec("backend", "sim", "rig I/O backend", kind="str", choices=("sim", "udp"), batchable=False),
    ParamSpec("udp.bind", "127.0.0.1:47002", "local address the bridge binds to (host:port)", kind="str",
              batchable=False),
    ParamSpec("udp.peer", "127.0.0.1:47001", "the real-time target; datagrams from elsewhere are dropped",
              kind="str", batchable=False),
    ParamSpec("udp.timeout_s", 0.05, "wait for a measurement before retransmitting (lockstep) or failing",
              unit="s", lo=1e-4, hi=10.0, batchable=False),
    ParamSpec("udp.retries", 3, "retransmissions of a demand before the bridge fails", kind="int", lo=0, hi=100,
              batchable=False),
    ParamSpec("udp.key_file", "", "HMAC-SHA256 key file authenticating every packet ('' = none)", kind="str",
              batchable=False),
    ParamSpec("autostart", False, "configure and activate at start-up", kind="bool", batchable=False),
)
