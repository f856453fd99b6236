"""``mrs identify-actuator``: the actuator frequency response of thesis Sec. 6.3.1 (Fig. 6-5).

A broadband displacement demand (white noise through a 50 Hz Butterworth low-pass, 0.5 mm RMS)
drives the rig through the bridge's own signal chain (clamps, calibration, backend) at 0 A; the
measured actuator displacement gives the H1 frequency response, the delay from its phase,
dt = -phi / (360 f), and the -3 dB bandwidth (:mod:`hils_bridge.identification`).

``sim`` runs the simulated rig in-process; ``udp`` starts ``udp_rig_sim`` on loopback (free
ports) and identifies through the UDP protocol, or talks to a real target given ``target``.
The configured figures of the simulated rig (its effective delay 2 zeta / w_n + tau_t + h/2 and
its bandwidth) are reported beside the identified ones.
"""

from __future__ import annotations

import contextlib
import pathlib
import socket
import subprocess
import sys
import tempfile
import time

import numpy as np
import yaml

from hils_bridge import identification
from hils_bridge.backends import UdpBackend
from hils_bridge.chain import HilsBridge
from hils_bridge.servo_rig import effective_delay


def identify(backend: str = "sim", duration: float = 60.0, h: float = 1e-3, rms: float = 5e-4,
             params: dict | None = None, band_hz=(2.0, 40.0), seed: int = 0, target: str | None = None,
             plot: str | pathlib.Path | None = None) -> dict:
    """Identify the rig; ``params`` are bridge/rig parameters (e.g. ``{"rig.transport_delay_s": 0.002}``)."""
    if backend not in ("sim", "udp"):
        raise ValueError(f"backend = {backend!r} is invalid; allowed: sim, udp")
    block = HilsBridge()
    demand = identification.broadband_demand(duration, h, rms=rms, seed=seed)
    with _udp(backend, params or {}, h, target) as udp:
        block.attach(udp)
        block.reset(params or {}, 1)
        response = np.zeros_like(demand)
        zero = np.zeros(1)
        for k in range(demand.size - 1):  # response[k + 1] is measured at the end of step k
            block.step({"damper/displacement": demand[k:k + 1], "damper/velocity": zero,
                        "damper/current_cmd": zero}, h)
            response[k + 1] = block.measured["displacement"][0]
    fr = identification.frequency_response(demand, response, h, band_hz=band_hz)
    p = block.params
    model = identification.model_frequency_response(fr.f_hz, p["rig.bandwidth_hz"], p["rig.damping_ratio"],
                                                    p["rig.transport_delay_s"], h, band_hz)
    result = {"backend": backend, **fr.as_dict(),
              "configured_delay_ms": effective_delay(p, h) * 1e3, "configured_bandwidth_hz": p["rig.bandwidth_hz"],
              "model_delay_ms": model.delay_ms, "h": h, "duration_s": duration, "rms_m": rms,
              "clamped": {c: int(v[0]) for c, v in block.clamped.items()}, "rig_status_seen": block.status_text(True)}
    if plot:
        from hils_bridge.identification_plots import plot_frequency_response

        plot_frequency_response(fr, plot, reference=model)
        result["plot"] = str(plot)
    return result


def _free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@contextlib.contextmanager
def _udp(backend: str, params: dict, h: float, target: str | None):
    """None for ``sim``; else an opened UdpBackend (to ``target``, or to a udp_rig_sim started here)."""
    if backend == "sim":
        yield None
        return
    bridge = f"127.0.0.1:{_free_port()}"
    proc = None
    if target is None:
        target = f"127.0.0.1:{_free_port()}"
        pfile = pathlib.Path(tempfile.mkdtemp(prefix="mrs-identify-")) / "rig.params.yaml"
        pfile.write_text(yaml.safe_dump({"identify": {"ros__parameters": {
            **params, "h": h, "mode": "lockstep", "udp.bind": bridge, "udp.peer": target}}}))
        proc = subprocess.Popen([sys.executable, "-m", "hils_bridge.udp_rig_sim", "--params-file", str(pfile)],
                                stderr=subprocess.PIPE, text=True)
        _wait_serving(proc)
    udp = UdpBackend(bridge, target, timeout_s=0.2, retries=5)
    udp.open()
    try:
        yield udp
    finally:
        udp.close()
        if proc is not None:
            proc.terminate()
            proc.wait(timeout=10)


def _wait_serving(proc: subprocess.Popen, timeout: float = 20.0) -> None:
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        line = proc.stderr.readline()
        if "serving" in line:
            return
        if proc.poll() is not None:
            raise RuntimeError(f"udp_rig_sim exited with code {proc.returncode}: {line.strip()}")
    proc.kill()
    raise RuntimeError("udp_rig_sim did not start serving within 20 s")
