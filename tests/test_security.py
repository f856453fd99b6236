"""Security posture (SECURITY.md): HMAC-authenticated UDP between bridge and target, rejected packets
counted; the UDP sockets bind only to their configured addresses; DDS stays on localhost by default."""

from __future__ import annotations

import os
import pathlib
import subprocess
import sys
import time

import numpy as np
import pytest
import yaml

from hils_bridge.backends import BackendError, UdpBackend
from hils_bridge.chain import HilsBridge
from mrs_testing.graph_util import isolated_env, needs_install
from mrs_testing.hils_util import drive, free_port
from mrs_testing.sockets import bound_addresses


def start_target(tmp_path: pathlib.Path, bridge: str, target: str, key: pathlib.Path | None) -> subprocess.Popen:
    params = {"udp.bind": bridge, "udp.peer": target, "h": 0.001, "mode": "lockstep"}
    if key is not None:
        params["udp.key_file"] = str(key)
    pfile = tmp_path / f"target-{free_port()}.params.yaml"
    pfile.write_text(yaml.safe_dump({"damper": {"ros__parameters": params}}))
    proc = subprocess.Popen([sys.executable, "-m", "hils_bridge.udp_rig_sim", "--params-file", str(pfile)],
                            stderr=subprocess.PIPE, text=True)
    assert "serving" in proc.stderr.readline()
    return proc


def key_file(path: pathlib.Path, text: str) -> pathlib.Path:
    path.write_text(text)
    path.chmod(0o600)
    return path


@pytest.mark.timeout(60)
def test_hmac_authenticated_link_and_wrong_key_rejected(tmp_path):
    key = key_file(tmp_path / "hils.key", "3f1c9a7e5b2d4f6a8c0e1b3d5f7a9c2e\n")
    bridge, target = f"127.0.0.1:{free_port()}", f"127.0.0.1:{free_port()}"
    rig = start_target(tmp_path, bridge, target, key)
    try:
        udp = UdpBackend(bridge, target, timeout_s=0.1, retries=1, key=key.read_bytes().strip())
        udp.open()
        block = HilsBridge()
        block.attach(udp)
        block.reset({}, 1)
        forces = drive(block, steps=100)
        ok = udp.health()
        udp.close()
        wrong = UdpBackend(bridge, target, timeout_s=0.05, retries=1, key=b"another key of 32 bytes, not it!")
        wrong.open()
        block.attach(wrong)
        block.reset({}, 1)
        with pytest.raises(BackendError, match="no valid answer"):
            drive(block, steps=3)
        wrong.close()
    finally:
        rig.terminate()
        log = rig.communicate(timeout=10)[1]
    reference = HilsBridge()
    reference.reset({}, 1)
    np.testing.assert_array_equal(forces, drive(reference, steps=100))
    print("authenticated:", {k: v for k, v in ok.items() if "rejected" in k or k == "udp.ok"}, "\ntarget:", log.strip())
    assert ok["udp.ok"] == "100" and ok["udp.rejected"] == "0"
    assert '"rejected_auth": 2' in log  # the wrong key's demand and its retransmission: refused, counted


def test_key_file_readable_by_others_is_refused(tmp_path):
    from hils_bridge.protocol import load_key

    key = key_file(tmp_path / "k", "0123456789abcdef0123")
    key.chmod(0o644)
    with pytest.raises(ValueError, match="chmod 600"):
        load_key(key)


@needs_install
@pytest.mark.timeout(60)
def test_nothing_listens_on_all_interfaces_by_default(domain, tmp_path):
    exe = os.path.join(os.environ["MRS_INSTALL"], "hils_bridge", "lib", "hils_bridge", "hils_bridge_node")
    bridge = subprocess.Popen([exe, "--ros-args", "-r", "__node:=damper", "-p", "backend:=udp", "-p", "autostart:=true",
                               "-p", "mode:=realtime"], env=isolated_env(domain), stdout=subprocess.PIPE,
                              stderr=subprocess.STDOUT, text=True)
    target = start_target(tmp_path, "127.0.0.1:47002", "127.0.0.1:47001", None)
    try:
        time.sleep(3.0)
        assert bridge.poll() is None and target.poll() is None
        seen = {"bridge": bound_addresses(bridge.pid), "udp_rig_sim": bound_addresses(target.pid)}
    finally:
        target.terminate()
        target.communicate(timeout=10)
        bridge.terminate()
        bridge.communicate(timeout=20)
    print(seen)
    assert "127.0.0.1:47002" in seen["bridge"] and seen["udp_rig_sim"] == {"127.0.0.1:47001"}
    # every port anything can be reached on by design (DDS discovery and data, the bridge's UDP) is on
    # loopback; Fast DDS keeps ephemeral-port send sockets (>= 32768) on other addresses (SECURITY.md)
    d = domain
    rtps = {7000, *(7400 + 250 * d + o for o in (0, 1)), *(7400 + 250 * d + 10 + 2 * i + o
                                                         for i in range(20) for o in (0, 1))}
    exposed = {p: sorted(a for a in addrs if not a.startswith("127.") and (int(a.rsplit(":", 1)[1]) in rtps
                                                                         or int(a.rsplit(":", 1)[1]) < 32768))
               for p, addrs in seen.items()}
    assert exposed == {"bridge": [], "udp_rig_sim": []}, exposed
    assert any(int(a.rsplit(":", 1)[1]) in rtps for a in seen["bridge"])  # the DDS ports are there, on loopback
