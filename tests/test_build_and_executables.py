"""`colcon build` of a clean tree succeeds; every executable starts and exits on SIGINT."""

import os
import pathlib
import shutil
import signal
import subprocess
import sys
import time

import pytest

from mrs_testing.graph_util import isolated_env

ROOT = pathlib.Path(__file__).resolve().parents[1]
EXECUTABLES = {
    "road_profile": ["road_node"],
    "suspension_plant": ["plant_node"],
    "mr_damper_model": ["mr_damper_node", "strut_node"],
    "mr_controllers": ["controller_node", "yield_controller_node"],
    "mr_estimation": ["sensor_node", "state_estimator"],
    "landing_impact": ["drop_test_node"],
    "mr_bringup": ["bag_recorder", "live_view"],
}


@pytest.fixture(scope="module")
def clean_build(tmp_path_factory):
    ws = tmp_path_factory.mktemp("ws")
    shutil.copytree(ROOT / "ros_ws" / "src", ws / "src", ignore=shutil.ignore_patterns("__pycache__"))
    colcon = pathlib.Path(sys.executable).parent / "colcon"
    proc = subprocess.run([str(colcon), "--log-base", str(ws / "log"), "build", "--event-handlers",
                           "console_direct-"], cwd=ws, capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    listing = subprocess.run([str(colcon), "list"], cwd=ws, capture_output=True, text=True).stdout
    return ws, listing


@pytest.mark.timeout(600)
def test_colcon_build_clean_tree(clean_build):
    ws, listing = clean_build
    print(listing)
    for pkg in [*EXECUTABLES, "mr_core", "mr_analysis"]:
        assert f"{pkg}\tsrc/{pkg}\t(ros.ament_python)" in listing
        marker = ws / "install" / pkg / "share" / "ament_index" / "resource_index" / "packages" / pkg
        assert marker.is_file(), marker
    assert (ws / "install" / "setup.bash").is_file()


@pytest.mark.timeout(600)
@pytest.mark.parametrize("pkg,exe", [(p, e) for p, es in EXECUTABLES.items() for e in es])
def test_executable_starts_and_exits_on_sigint(clean_build, domain, tmp_path, pkg, exe):
    ws, _ = clean_build
    path = ws / "install" / pkg / "lib" / pkg / exe
    assert os.access(path, os.X_OK), path
    args = [str(path), "--ros-args"]
    if exe == "bag_recorder":
        args += ["-p", f"bag:={tmp_path / 'bag'}", "-p", "topics:=['damper/force']"]
    if exe == "live_view":
        args += ["-p", "topics:=['plant/body_acceleration']", "-p", "port:=0"]
    env = isolated_env(domain)
    env["PYTHONPATH"] = os.pathsep.join(
        [str(p) for p in sorted((ws / "install").glob("*/lib/python3.11/site-packages"))] + [env.get("PYTHONPATH", "")])
    proc = subprocess.Popen(args, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    # up (the kernels compiled, the bag or the server open)
    started = _wait_for_line(proc, ("inputs connected", "recording ", "topics in-process"), timeout=120.0)
    time.sleep(1.0)
    assert proc.poll() is None, started + proc.communicate()[0]
    t0 = time.monotonic()
    proc.send_signal(signal.SIGINT)
    out, _ = proc.communicate(timeout=15)
    out = started + out
    print(f"{exe}: exited {proc.returncode} {time.monotonic() - t0:.2f} s after SIGINT")
    assert proc.returncode == 0, out
    assert "Traceback" not in out, out
    if exe == "bag_recorder":
        assert (tmp_path / "bag" / "metadata.yaml").is_file()  # closed cleanly


def _wait_for_line(proc: subprocess.Popen, marks: tuple[str, ...], timeout: float) -> str:
    """Read the process's output until a line holds one of ``marks``; return what was read."""
    import selectors

    sel = selectors.DefaultSelector()
    sel.register(proc.stdout, selectors.EVENT_READ)
    seen, deadline = "", time.monotonic() + timeout
    while time.monotonic() < deadline and proc.poll() is None:
        if sel.select(timeout=0.5):
            line = proc.stdout.readline()
            seen += line
            if any(m in line for m in marks):
                return seen
    raise AssertionError(f"no start-up line {marks} within {timeout} s:\n{seen}")
