"""The two-host layout on two network stacks: two network namespaces joined by a veth pair, the
vision host's router and the real-time host's router linked over mutual TLS, each enforcing the
cell's access control for the sessions of its host. Skipped, naming the missing privilege, where
network namespaces cannot be made."""
from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from pathlib import Path

import pytest

from bench._netns import VISION_IP, NamespaceError, TwoHosts, unique_tag
from binpick.security.certs import init_keystore
from tests.conftest import REPO, binpick_cmd

HERE = Path(__file__).resolve().parent


@pytest.fixture
def two_hosts():
    """Namespaces ``vision`` and ``realtime`` with a veth pair between them."""
    hosts = TwoHosts(unique_tag("bt"))
    try:
        hosts.make()
    except NamespaceError as exc:
        pytest.skip(str(exc))
    try:
        yield {"vision": hosts.vision, "realtime": hosts.realtime}
    finally:
        hosts.remove()


def _in(ns: str, argv: list[str], **kwargs) -> subprocess.Popen:
    env = dict(os.environ, PYTHONPATH=str(REPO), PYTHONUNBUFFERED="1")
    return subprocess.Popen(["ip", "netns", "exec", ns, *argv], env=env, text=True, **kwargs)


def test_two_hosts_route_over_tls_and_each_router_enforces_the_cell_rules(two_hosts, tmp_path):
    keystore = init_keystore(tmp_path / "keystore", router_hosts=("127.0.0.1", "localhost", VISION_IP)).root
    ks = str(keystore)
    client = [sys.executable, str(HERE / "netns_client.py")]
    procs = []
    try:
        logs = {name: open(tmp_path / f"router_{name}.log", "w") for name in two_hosts}
        procs.append(_in(two_hosts["vision"], binpick_cmd("router", "--keystore", ks, "--name", "router-vision", "--listen", "tls/127.0.0.1:7447",
                                                          "--listen", f"tls/{VISION_IP}:7447"), stdout=logs["vision"], stderr=subprocess.STDOUT))
        procs.append(_in(two_hosts["realtime"], binpick_cmd("router", "--keystore", ks, "--name", "router-realtime", "--listen", "tls/127.0.0.1:7447",
                                                            "--connect", f"tls/{VISION_IP}:7447"), stdout=logs["realtime"], stderr=subprocess.STDOUT))
        # the evaluator on the real-time host sees what crosses: everything it is allowed to see of the cell
        watcher = _in(two_hosts["realtime"], [*client, "sub", ks, "evaluator", "binpick/cell0/**", "8"], stdout=subprocess.PIPE)
        procs.append(watcher)
        assert json.loads(watcher.stdout.readline()) == {"ready": True}
        time.sleep(2.0)  # the routers link (they retry every second) and learn the subscription
        pubs = [
            _in(two_hosts["realtime"], [*client, "pub", ks, "controller", "binpick/cell0/robot/command", "50"]),
            _in(two_hosts["vision"], [*client, "pub", ks, "vision", "binpick/cell0/vision/result", "50"]),
            # from the vision host: the viewer and vision itself try to move the arm
            _in(two_hosts["vision"], [*client, "pub", ks, "viewer", "binpick/cell0/robot/command", "50"]),
            _in(two_hosts["vision"], [*client, "pub", ks, "vision", "binpick/cell0/robot/command", "50"]),
        ]
        for p in pubs:
            assert p.wait(timeout=60) == 0
        plain = _in(two_hosts["realtime"], [*client, "plain", f"tcp/{VISION_IP}:7447"])
        assert plain.wait(timeout=30) == 0, "a session without TLS reached the vision host's router"
        status = subprocess.run(["ip", "netns", "exec", two_hosts["realtime"],
                                 *binpick_cmd("status", "--keystore", ks, "--connect", "tls/127.0.0.1:7447")],
                                capture_output=True, text=True, timeout=60, env=dict(os.environ, PYTHONPATH=str(REPO)))
        out, _ = watcher.communicate(timeout=30)
        received = {(k, p): n for k, p, n in json.loads(out.strip().splitlines()[-1])["received"]}
    finally:
        for p in procs:
            if p.poll() is None:
                p.terminate()
        for p in procs:
            try:
                p.wait(timeout=10)
            except subprocess.TimeoutExpired:
                p.kill()
    assert set(received) == {("binpick/cell0/robot/command", "controller"), ("binpick/cell0/vision/result", "vision")}, received
    assert received[("binpick/cell0/vision/result", "vision")] == 50, "every put crossed the link between the hosts"
    # the vision host's router refused both attempts, and says so on its stats key, read from the other host
    assert status.returncode == 0, status.stderr
    assert "router-vision\n" in status.stdout and "router-realtime\n" in status.stdout, status.stdout
    assert "refused/viewer/put/ingress/binpick/cell0/robot/command: 50" in status.stdout, status.stdout
    assert "refused/vision/put/ingress/binpick/cell0/robot/command: 50" in status.stdout, status.stdout
