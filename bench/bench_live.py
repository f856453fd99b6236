"""What the live view costs the realtime loop (issue 20): the same realtime 1 kHz quarter-car graph (composed, with
the recorder), alternately without and with ``--live`` and a Foxglove client subscribed to every channel (in a
process of its own, as Foxglove is; the SDK sends nothing on a channel nobody subscribed to), ``ROUNDS`` times.

* ``live_off_*`` and ``live_on_*`` (the mean of the rounds): skipped and late steps per due step, start lateness
  p99 [ms], the plant's step CPU [us] and the graph's CPU per step [us];
* ``live_cpu_ratio``: CPU per step with the view / without; ``live_msgs_per_s``: messages the client received per
  second (about 50 per topic); ``live_topic_rate_hz``: per topic, the median.
"""

from __future__ import annotations

import json
import os
import pathlib
import subprocess
import sys
import tempfile

import numpy as np

from bench_common import report

TESTS = pathlib.Path(__file__).resolve().parents[1] / "tests"
sys.path.insert(0, str(TESTS))

from mrs_testing.foxglove_client import free_tcp_port  # noqa: E402

MINUTES = 0.5
ROUNDS = 2
#: The client: subscribed to every channel until the server closes; prints each topic's arrival rate [Hz].
CLIENT = """
import json, sys
from mrs_testing.foxglove_client import FoxgloveClient
client = FoxgloveClient(sys.argv[1], timeout=180.0)
client.read_until(lambda c: c.server_info and len(c.channels) >= 14, timeout=120.0)
client.subscribe(*client.channels)
got = client.collect(float(sys.argv[2]), first_timeout=120.0)
client.close()
print(json.dumps({t: [len(s), (s[-1][2] - s[0][2]) if len(s) > 1 else 0.0] for t, s in got.items()}))
"""


def _figures(results: dict, prefix: str, runs: list[dict], label: str) -> None:
    def mean(f):
        return float(np.mean([f(rt) for rt in runs]))

    figures = {"late_rate": mean(lambda rt: rt["late"] / max(rt["steps_due"], 1)),
               "skipped": mean(lambda rt: rt["skipped"]),
               "start_lateness_p99_ms": mean(lambda rt: rt["start_lateness_ms"].get("p99", np.nan)),
               "step_cpu_us_plant": mean(lambda rt: rt["step_cpu_us"].get("plant", np.nan))}
    results.update({f"{prefix}_{k}": v for k, v in figures.items()})
    report(results, f"{prefix}_cpu_per_step_us", mean(lambda rt: rt["cpu_per_step_us"]),
           f"{label} (mean of {len(runs)}): skipped {figures['skipped']:.1f} of {runs[0]['steps_due']}, late "
           f"{100 * figures['late_rate']:.2f} %, start lateness p99 {figures['start_lateness_p99_ms']:.3f} ms, plant "
           f"step {figures['step_cpu_us_plant']:.0f} us, CPU per step {mean(lambda rt: rt['cpu_per_step_us']):.0f} us")


def run(results: dict) -> None:
    from mr_bringup.live_view import LiveOptions
    from mr_bringup.soak import soak

    print(f"live view: realtime 1 kHz quarter car, composed, {MINUTES * 60:.0f} s without and with the view",
          file=sys.stderr)
    tmp = pathlib.Path(tempfile.mkdtemp(prefix="mrs-bench-live-"))
    off, on, seen = [], [], {}
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(TESTS), os.environ.get("PYTHONPATH", "")]))
    for i in range(ROUNDS):
        off.append(soak(MINUTES, bag=tmp / f"off{i}", log=lambda *_: None))
        port = free_tcp_port()
        client = subprocess.Popen([sys.executable, "-c", CLIENT, f"ws://127.0.0.1:{port}", str(MINUTES * 60 + 60)],
                                  env=env, stdout=subprocess.PIPE, text=True)
        on.append(soak(MINUTES, bag=tmp / f"on{i}", log=lambda *_: None, live=LiveOptions(port=port)))
        seen = json.loads(client.communicate(timeout=180)[0])
    _figures(results, "live_off", off, "without the view")
    _figures(results, "live_on", on, "with the view and a client on every channel")
    ratio = results["live_on_cpu_per_step_us"] / results["live_off_cpu_per_step_us"]
    report(results, "live_cpu_ratio", ratio, f"CPU per step with the view / without: {ratio:.3f}")
    rates = [(n - 1) / span for n, span in seen.values() if n > 10 and span > 0]
    total = sum(n for n, _ in seen.values())
    results["live_topic_rate_hz"] = float(np.median(rates)) if rates else 0.0
    report(results, "live_msgs_per_s", total / on[-1]["wall_s"],
           f"client received {total} messages on {len(seen)} channels in the last round, per topic "
           f"{results['live_topic_rate_hz']:.1f} Hz (median)")
