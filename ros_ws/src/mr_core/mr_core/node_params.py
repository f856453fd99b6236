"""Parameters every block node declares (DESIGN 4), as pure specs (no rclpy): the node runtime declares them,
and a scenario's node section may set those that are not the graph's own (``mode``, ``h``, ``steps``)."""

from mr_core.block import ParamSpec

NODE_PARAMS = (
    ParamSpec("mode", "lockstep", "clock mode (DESIGN 4)", kind="str", choices=("lockstep", "realtime"),
              batchable=False),
    ParamSpec("h", 1e-3, "exchange step", unit="s", lo=1e-6, hi=1.0, batchable=False),
    ParamSpec("steps", 0, "steps of the run: lockstep, the pacer stops after them; realtime, the schedule "
              "ends at t0 + steps h (0: until stopped)", kind="int", lo=0, hi=10**10, batchable=False),
    ParamSpec("lockstep.timeout_s", 10.0, "abort when a step cannot complete within this time", unit="s",
              lo=0.1, hi=3600.0, batchable=False),
    ParamSpec("lockstep.settle_s", 0.2, "wait after all peers matched before the first message", unit="s",
              lo=0.0, hi=60.0, batchable=False),
    ParamSpec("realtime.stale_s", 0.1, "realtime: an input older than this is reported stale (its last value is "
              "held)", unit="s", lo=1e-3, hi=60.0, batchable=False),
    ParamSpec("realtime.max_catchup", 5, "realtime: most late steps run back to back to catch up; a larger "
              "backlog is skipped (the schedule and the road jump forward)", kind="int", lo=0, hi=10000,
              batchable=False),
    ParamSpec("test.slow_step_s", 0.0, "test hook: extra busy time added to every step of this node (to check "
              "that realtime catches up without drifting)", unit="s", lo=0.0, hi=1.0, batchable=False),
    ParamSpec("test.slow_every", 0, "test hook: add test.slow_step_s only to every n-th step (0: every step)",
              kind="int", lo=0, hi=10**9, batchable=False),
)

#: Set by the graph (``graph.mode``, ``graph.h``, ``graph.duration``), not in a node section.
GRAPH_LEVEL = ("mode", "h", "steps")
#: The node parameters a scenario's node section may set.
SCENARIO_NODE_PARAMS = tuple(s for s in NODE_PARAMS if s.name not in GRAPH_LEVEL)
