"""``mrs net-setup --tls`` and ``--net-profile`` (SECURITY.md): the set-up's files and profiles, the checks that
refuse a bad certificate, key or CA before anything starts (Fast DDS would fall back to plaintext TCP), and a
realtime graph with one process per node over TLS on this host, every TCP session of it TLS."""

from __future__ import annotations

import datetime
import json
import os
import pathlib
import re
import shutil
import stat
import subprocess
import sys
import time

import pytest

from mr_analysis.bags import read_bag
from mr_bringup import cli, net_certs
from mr_bringup.net_profile import Endpoint, NetPlan, load_profile, net_setup, port_free, process_env
from mr_bringup.runner import executable
from mrs_testing.graph_util import isolated_env, needs_install
from mrs_testing.netns import Sniffer
from mrs_testing.sockets import listening

BASE = 30000 + (os.getpid() % 1000) * 16
A, B = f"127.0.0.1:{BASE}", f"127.0.0.2:{BASE}"
PORTS = 8


@pytest.fixture(scope="module")
def setup(tmp_path_factory) -> dict:
    return net_setup(A, [B], tmp_path_factory.mktemp("net") / "out", ports=PORTS)


def run_cli(capsys, *argv) -> tuple[int, str, str]:
    code = cli.main(list(argv))
    out = capsys.readouterr()
    return code, out.out, out.err


def test_net_setup_json_files_and_modes(tmp_path, capsys):
    code, out, err = run_cli(capsys, "net-setup", "--tls", "--listen", A, "--peer", B, "--out", str(tmp_path / "s"),
                             "--json")
    assert code == 0, err
    result = json.loads(out)
    assert set(result["profiles"]) == {"127.0.0.1", "127.0.0.2"} and pathlib.Path(result["ca"]).is_file()
    assert result["openssl"].startswith("OpenSSL 1.1.1")  # the bundled OpenSSL that SECURITY.md describes
    for host, profile in result["profiles"].items():
        d = pathlib.Path(profile).parent
        assert d.name == host
        assert stat.S_IMODE((d / "key.pem").stat().st_mode) == 0o600
        assert load_profile(profile).certificate["subject"].startswith(f"CN={host}")
    before = {p: p.read_bytes() for p in (tmp_path / "s").rglob("*") if p.is_file()}
    code, out, err = run_cli(capsys, "net-setup", "--tls", "--listen", A, "--out", str(tmp_path / "s"))
    assert code == 2 and "never overwritten" in err and "new --out" in err
    assert before == {p: p.read_bytes() for p in (tmp_path / "s").rglob("*") if p.is_file()}
    for bad, says in ((["--listen", "host-a:7400"], "IPv4 address"), (["--listen", "10.0.0.1:80"], "1024..65535"),
                      (["--listen", A, "--peer", A], "each host once"), (["--listen", A, "--ports", "0"], "--ports")):
        code, out, err = run_cli(capsys, "net-setup", "--tls", *bad, "--out", str(tmp_path / "t"))
        assert code == 2 and says in err, err
    code, out, err = run_cli(capsys, "net-setup", "--listen", A, "--out", str(tmp_path / "u"))
    assert code == 2 and "--tls" in err


def test_profiles_tls_only_and_each_pair_connects_once(setup):
    """Every participant of either host (8 ports each) lists exactly one side of every pair as initial peer (two
    that list each other never talk, Fast DDS 2.14), over TCPv4 with TLS and shared memory only, no UDP."""
    listed, procs = {}, []
    for path in setup["profiles"].values():
        profile = load_profile(path)
        assert profile.ports == [BASE + k for k in range(PORTS)]
        for port in profile.ports:
            xml = profile.process_profile(port)
            assert "UDPv4" not in xml and "<useBuiltinTransports>false</useBuiltinTransports>" in xml
            assert re.findall(r"<type>(\w+)</type>", xml) == ["TCPv4", "SHM"]
            assert f"<private_key_file>{profile.tls['private_key_file']}</private_key_file>" in xml  # absolute
            me = Endpoint(profile.own.host, port)
            procs.append(me)
            listed[me] = {Endpoint(a, int(p)) for a, p in
                          re.findall(r"<address>([\d.]+)</address>\s*<physical_port>(\d+)<", xml)}
    for i, p in enumerate(procs):
        for q in procs[i + 1:]:
            assert (q in listed[p]) != (p in listed[q]), (p, q)


def test_no_shm_profile(tmp_path):
    result = net_setup(A, [], tmp_path / "s", ports=2, shm=False)
    xml = load_profile(result["profiles"]["127.0.0.1"]).process_profile(BASE)
    assert re.findall(r"<type>(\w+)</type>", xml) == ["TCPv4"]


def copy_host(setup, tmp_path) -> pathlib.Path:
    """A copy of host 127.0.0.1's directory (and of 127.0.0.2's beside it, as host_b), to spoil."""
    shutil.copytree(pathlib.Path(setup["profiles"]["127.0.0.2"]).parent, tmp_path / "host_b")
    shutil.copytree(pathlib.Path(setup["profiles"]["127.0.0.1"]).parent, tmp_path / "host")
    return tmp_path / "host" / "profile.xml"


def expired_cert(profile: pathlib.Path) -> None:
    """Replace the host's certificate and key by ones of the same CA that expired yesterday."""
    ca_key, ca_cert = net_certs.issue_ca("test CA", 400, datetime.datetime.now(datetime.UTC)
                                         - datetime.timedelta(days=30))
    key, cert = net_certs.issue_host(ca_key, ca_cert, "127.0.0.1", 29,
                                     datetime.datetime.now(datetime.UTC) - datetime.timedelta(days=30))
    d = profile.parent
    for name in ("ca.pem", "cert.pem", "key.pem"):
        (d / name).unlink()
    net_certs.write_new(d / "ca.pem", net_certs.cert_pem(ca_cert), 0o644)
    net_certs.write_new(d / "cert.pem", net_certs.cert_pem(cert), 0o644)
    net_certs.write_new(d / "key.pem", net_certs.key_pem(key), 0o600)


def other_ca(profile: pathlib.Path) -> None:
    other = net_setup("127.0.0.9:40000", [], profile.parent.parent / "other", ports=1)
    (profile.parent / "ca.pem").write_bytes(pathlib.Path(other["ca"]).read_bytes())


def other_key(profile: pathlib.Path) -> None:
    other = net_setup("127.0.0.9:40000", [], profile.parent.parent / "other", ports=1)
    (profile.parent / "key.pem").write_bytes((pathlib.Path(other["profiles"]["127.0.0.9"]).parent
                                              / "key.pem").read_bytes())


BAD = {
    "wrong CA": (other_ca, "cert.pem", "was not issued by the CA"),
    "expired certificate": (expired_cert, "cert.pem", "expired on"),
    "missing key": (lambda p: (p.parent / "key.pem").unlink(), "key.pem", "does not exist"),
    "key readable by others": (lambda p: (p.parent / "key.pem").chmod(0o644), "key.pem", "chmod 600"),
    "another host's key": (other_key, "key.pem", "does not belong to the certificate"),
    "no openssl.cnf": (lambda p: (p.parent / "openssl.cnf").unlink(), "openssl.cnf", "asks no certificate"),
    "another host's certificate and key": (lambda p: [(p.parent / f).write_bytes(
        (p.parent.parent / "host_b" / f).read_bytes()) for f in ("cert.pem", "key.pem")], "cert.pem",
        "is for ['127.0.0.2']"),
    "UDP transport added": (lambda p: p.write_text(p.read_text().replace("<type>SHM</type>", "<type>UDPv4</type>")),
                            "profile.xml", "no UDP"),
}


@pytest.mark.parametrize("case", sorted(BAD))
def test_bad_files_refused_naming_the_file(setup, tmp_path, case):
    spoil, name, says = BAD[case]
    profile = copy_host(setup, tmp_path)
    load_profile(profile)  # the copy is good
    spoil(profile)
    with pytest.raises(ValueError) as exc:
        load_profile(profile)
    message = str(exc.value)
    print(f"{case}: {message}")
    assert str(profile.parent / name) in message or str((profile.parent / name).resolve()) in message
    assert says in message


@needs_install
@pytest.mark.timeout(120)
def test_mrs_run_refuses_before_starting_anything(setup, tmp_path, domain):
    """A bad profile stops ``mrs run`` before any process (so before any socket: no plaintext fallback)."""
    profile = copy_host(setup, tmp_path)
    expired_cert(profile)
    proc = subprocess.run([sys.executable, "-m", "mr_bringup.cli", "run", "quarter_car_passive", "--duration", "3",
                           "--bag", str(tmp_path / "bag"), "--net-profile", str(profile)],
                          env=isolated_env(domain), capture_output=True, text=True, timeout=100)
    assert proc.returncode == 2 and "expired on" in proc.stderr and str(profile.parent / "cert.pem") in proc.stderr
    assert "started" not in proc.stderr and not (tmp_path / "bag").exists()
    with pytest.raises(ValueError, match="give this host's profile too"):
        NetPlan.from_args([f"controller={profile}"])


def test_net_plan_refuses_profiles_that_would_be_ignored_or_bind_nothing(setup):
    here, there = setup["profiles"]["127.0.0.1"], setup["profiles"]["127.0.0.2"]  # 127.0.0.2: no interface's
    with pytest.raises(ValueError, match="no interface of this machine has that address"):
        NetPlan.from_args([there])
    plan = NetPlan.from_args([here, f"controler={there}"])
    with pytest.raises(ValueError, match="did you mean 'controller'"):
        plan.check_layout(["controller"], {"controller"})
    plan = NetPlan.from_args([here, f"controller={there}"])
    with pytest.raises(ValueError, match="MRS_PREFIX_controller"):
        plan.check_layout(["controller"], set())
    plan.check_layout(["controller"], {"controller"})


def run_over_tls(setup, tmp_path, domain, *args) -> tuple[dict, str, dict]:
    """``mrs run quarter_car_onoff ARGS`` over this host's profile, sniffing the loopback: the result, stderr and
    the TCP sessions to or from the host's ports."""
    for attempt in range(2):  # a failed TLS handshake is not retried by Fast DDS 2.14 (the runner names it): once more
        with Sniffer("lo") as lo:
            proc = subprocess.run([sys.executable, "-m", "mr_bringup.cli", "run", "quarter_car_onoff", "--duration",
                                   "3", "--no-plots", "--json", "--bag", str(tmp_path / f"bag{attempt}"), *args,
                                   "--net-profile", setup["profiles"]["127.0.0.1"]],
                                  env=isolated_env(domain), capture_output=True, text=True, timeout=200)
        if proc.returncode == 0 or "a TLS handshake failed" not in proc.stderr:
            break
        print(f"attempt {attempt + 1}: {proc.stderr.strip().splitlines()[-1]}")
    assert proc.returncode == 0, proc.stderr[-3000:]
    shutil.move(tmp_path / f"bag{attempt}", tmp_path / "bag")
    ours = {k: s for k, s in lo.streams.items() if BASE <= k[1] < BASE + PORTS or BASE <= k[3] < BASE + PORTS}
    assert ours, "no TCP session between the processes"
    assert all(s.head[:1] == b"\x16" and not s.plaintext_rtps for s in ours.values()), "a session that is not TLS"
    return json.loads(proc.stdout), proc.stderr, ours


@needs_install
@pytest.mark.graph
@pytest.mark.timeout(240)
def test_lockstep_per_node_over_tls_equals_sim(setup, tmp_path, domain):
    """Every node in its own process, each on a port of its own, over TLS: the run equals the offline engine."""
    result, err, _ = run_over_tls(setup, tmp_path, domain, "--process", "per-node")
    logs = pathlib.Path(re.search(r"logs in (\S+?)[;,\s]", err).group(1))
    ports = [int(re.search(r"<listening_ports>\s*<port>(\d+)<", f.read_text()).group(1))
             for f in sorted(logs.glob("*.fastdds.xml"))]
    n = int(re.search(r"started: (\d+) processes", err).group(1))
    print(f"processes' ports: {ports}")
    assert len(ports) == n >= 5 and len(set(ports)) == n  # road, plant, damper, controller, recorder
    sim = json.loads(subprocess.run([sys.executable, "-m", "mr_bringup.cli", "sim", "quarter_car_onoff", "--duration",
                                     "3", "--no-bag", "--json"], env=isolated_env(domain), capture_output=True,
                                    text=True, timeout=200, check=True).stdout)
    for key, value in sim["metrics"].items():
        assert result["metrics"][key] == pytest.approx(value, rel=1e-9, abs=1e-12), key


@needs_install
@pytest.mark.graph
@pytest.mark.timeout(240)
def test_realtime_over_tls(setup, tmp_path, domain):
    """Realtime at 1 kHz, the controller in a process of its own (its link to the container over TLS): its
    commands reach the damper and the bag."""
    result, _, sessions = run_over_tls(setup, tmp_path, domain, "--mode", "realtime", "--own-process", "controller")
    for e in result["events"]:
        print(f"  {e['t_s']:7.3f} s  {e['node']}: {e['event']}")
    t_cmd, _ = read_bag(tmp_path / "bag")["damper/current_cmd"]
    print(f"{len(t_cmd)} commands recorded of {result['steps']} steps; {len(sessions)} TLS sessions")
    # held over the whole run (without TLS too, the recorder keeps about half the commands of an own-process
    # controller on this 2-core machine; a loaded machine loses steps, the link never)
    assert len(t_cmd) > 0.25 * result["steps"] and t_cmd[-1] - t_cmd[0] > 0.9 * 3.0
    assert result["metrics"]["rms_body_acc"] > 0


@needs_install
@pytest.mark.timeout(120)
def test_mrs_node_by_hand_takes_a_port_and_the_profile(setup, tmp_path, domain):
    profile = setup["profiles"]["127.0.0.1"]  # (127.0.0.2 is no interface's address: only a peer here)
    proc = subprocess.Popen([sys.executable, "-m", "mr_bringup.cli", "node", "--net-profile", profile,
                             "mr_controllers", "controller_node", "--ros-args", "-r", "__node:=by_hand"],
                            env=isolated_env(domain), stderr=subprocess.PIPE, stdout=subprocess.DEVNULL, text=True)
    try:
        line = proc.stderr.readline()
        assert "over TLS, port" in line, line
        port = int(re.search(r"port (\d+)", line).group(1))
        assert BASE <= port < BASE + PORTS
        wait_listening(proc, port)  # on the host's address only, not 0.0.0.0
        assert f"0.0.0.0:{port} " not in subprocess.run(["ss", "-ltn"], capture_output=True, text=True).stdout
        environ = dict(e.split("=", 1) for e in pathlib.Path(f"/proc/{proc.pid}/environ").read_text().split("\0")
                       if "=" in e)  # the node's (mrs node exec'ed it)
        assert environ["OPENSSL_CONF"].endswith("127.0.0.1/openssl.cnf")
        assert environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] == "SYSTEM_DEFAULT"
        host = pathlib.Path(profile).parent
        other = net_setup("127.0.0.9:40000", [], tmp_path / "other", ports=1)["profiles"]["127.0.0.9"]
        assert "certificate required" in tls_probe(port)  # no certificate
        assert "unknown ca" in tls_probe(port, pathlib.Path(other).parent)  # another CA's
        assert tls_probe(port, host) == "accepted"  # this set-up's
    finally:
        proc.terminate()
        proc.wait(30)


def wait_listening(proc: subprocess.Popen, port: int, timeout: float = 60.0) -> None:
    """Wait until something listens on 127.0.0.1:``port`` (the node ``proc`` once its participant is up)."""
    deadline = time.monotonic() + timeout
    while "127.0.0.1" not in listening(port):
        assert time.monotonic() < deadline and proc.poll() is None, "the node never listened on its port"
        time.sleep(0.2)


def tls_probe(port: int, certs: pathlib.Path | None = None) -> str:
    """Connect to a participant's TLS port as a client that verifies nothing, with the certificate and key in
    ``certs`` (or none), and say how the participant answered: "accepted" or the alert it sent."""
    import socket
    import ssl

    ctx = ssl.SSLContext(ssl.PROTOCOL_TLS_CLIENT)
    ctx.check_hostname, ctx.verify_mode = False, ssl.CERT_NONE
    if certs is not None:
        ctx.load_cert_chain(certs / "cert.pem", certs / "key.pem")
    with socket.create_connection(("127.0.0.1", port), timeout=5) as raw, ctx.wrap_socket(raw) as tls:
        tls.settimeout(2.0)  # TLS 1.3: the server's verdict on our certificate comes after the handshake
        try:
            tls.recv(1)
        except ssl.SSLError as exc:
            return str(exc).lower()
        except TimeoutError:
            pass
    return "accepted"


@needs_install
@pytest.mark.timeout(120)
def test_fast_dds_acceptor_needs_the_openssl_settings(setup, domain, tmp_path):
    """Why openssl.cnf: without it, Fast DDS 2.14's accepting side asks no certificate and lets a client without
    one in (should a Fast DDS release fix this, this test says so, and the workaround can go)."""
    profile = load_profile(setup["profiles"]["127.0.0.1"])
    port = next(p for p in profile.ports if port_free("127.0.0.1", p))
    env = process_env(profile, port, isolated_env(domain), tmp_path / "fastdds.xml")
    del env["OPENSSL_CONF"]
    exe = executable("mr_controllers", "controller_node")
    proc = subprocess.Popen([str(exe), "--ros-args", "-r", "__node:=no_cnf"], env=env, stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL)
    try:
        wait_listening(proc, port)
        assert tls_probe(port) == "accepted"
    finally:
        proc.terminate()
        proc.wait(30)


def test_a_failed_tls_handshake_is_named_in_the_run_error(tmp_path):
    from mr_bringup.runner import _tls_failures

    (tmp_path / "container.log").write_text("[INFO] all peers matched; running\n")
    assert _tls_failures(tmp_path) == ""
    (tmp_path / "controller.log").write_text("RTCP_TLS Error] Handshake failed: unexpected message (SSL routines)\n")
    assert "a TLS handshake failed in controller" in _tls_failures(tmp_path)
