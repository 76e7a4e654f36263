"""The two-host bench's pieces: the hosts' deployment files it writes, the delaying relay, and (a
long check) one pile on two network namespaces."""
from __future__ import annotations

import json
import socket
import subprocess
import sys
import threading
import time

import pytest

from bench import two_host
from tests.conftest import REPO


def test_host_files_carry_the_pile_and_the_relay_and_keep_everything_else(tmp_path):
    vision, realtime = two_host.host_files(tmp_path, seed=7, scenario="toys", parts=5, realtime_connect="tls/127.0.0.1:7450")
    shipped = json.loads((two_host.DEPLOY / "realtime_host.json").read_text())
    spec = json.loads(realtime.read_text())
    sim = next(s for s in spec["services"] if s["name"] == "sim")["argv"]
    assert sim[sim.index("--seed") + 1] == "7" and sim[sim.index("--scenario") + 1] == "toys" and sim[sim.index("--parts") + 1] == "5"
    router = next(s for s in spec["services"] if s["name"] == "router")["argv"]
    assert router[router.index("--connect") + 1] == "tls/127.0.0.1:7450"
    assert [s["name"] for s in spec["services"]] == [s["name"] for s in shipped["services"]]
    assert spec["security"] == shipped["security"]  # {deploy_dir}/../keystore: the run folder's own keystore
    assert json.loads(vision.read_text()) == json.loads((two_host.DEPLOY / "vision_host.json").read_text())


def test_with_zenohd_each_router_runs_the_binary_with_the_cells_tls_and_rules(tmp_path):
    from binpick.security.certs import init_keystore

    init_keystore(tmp_path / "keystore")
    binary = tmp_path / "zenohd"
    _, realtime = two_host.host_files(tmp_path, 0, "all_mixed", 12, None, zenohd=binary)
    router = next(s for s in json.loads(realtime.read_text())["services"] if s["name"] == "router")
    assert router["argv"][:2] == [str(binary), "-c"]
    config = json.loads(open(router["argv"][2]).read())
    assert config["mode"] == "router" and config["connect"]["endpoints"] == ["tls/192.168.10.1:7447"]
    assert config["transport"]["link"]["tls"]["enable_mtls"] is True
    assert config["access_control"]["enabled"] is True and config["access_control"]["default_permission"] == "deny"


def _echo_server() -> tuple[socket.socket, int]:
    server = socket.create_server(("127.0.0.1", 0))

    def serve():
        conn, _ = server.accept()
        with conn:
            while data := conn.recv(65536):
                conn.sendall(data)

    threading.Thread(target=serve, daemon=True).start()
    return server, server.getsockname()[1]


def test_the_relay_delays_each_direction_and_keeps_every_byte_in_order():
    server, port = _echo_server()
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        relay_port = probe.getsockname()[1]
    relay = subprocess.Popen([sys.executable, "-m", "bench._delay_relay", "--listen", f"127.0.0.1:{relay_port}",
                              "--to", f"127.0.0.1:{port}", "--delay-ms", "40"], cwd=REPO, stdout=subprocess.PIPE, text=True)
    try:
        assert relay.stdout.readline().strip() == "ready"
        payload = bytes(range(256)) * 4096  # 1 MiB, more than one read per direction
        with socket.create_connection(("127.0.0.1", relay_port)) as c:
            t0 = time.monotonic()
            c.sendall(b"x")
            assert c.recv(1) == b"x"
            round_trip_s = time.monotonic() - t0
            c.sendall(payload)
            got = bytearray()
            while len(got) < len(payload):
                got += c.recv(65536)
        assert bytes(got) == payload
        assert round_trip_s >= 0.080  # 40 ms each way, at least: a lower bound holds on any load
    finally:
        relay.terminate()
        relay.wait(timeout=10)
        server.close()


@pytest.mark.long
def test_one_small_pile_runs_on_two_network_namespaces(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    out = tmp_path / "two_host.json"
    code = two_host.main(["--cases", "two-host", "--seeds", "0", "--parts", "3", "--max-wall-s", "200",
                          "--run-root", str(tmp_path / "runs"), "--out", str(out)])
    if code == 2:
        pytest.skip("cannot make network namespaces here (needs root or CAP_SYS_ADMIN and CAP_NET_ADMIN)")
    result = json.loads(out.read_text())["cases"]["two-host"]
    assert result["runs_failed"] == 0, result
    assert result["attempts"] >= 1 and result["placed"] >= 1, result
    # the piles report what `binpick bench realtime`'s do (its pooling had raised KeyError on them)
    assert result["recordings_read_through"] == 1, result
    assert result["drive_faults_after_host_stall"] <= result["drive_faults"], result


def test_a_wait_for_a_line_ends_when_the_child_ends_without_it(tmp_path):
    # the cut waited its whole wall limit (300 s) for a second attempt from a judge that had
    # already ended its pile with none
    proc = subprocess.Popen([sys.executable, "-c", "print('  ... 0.0 s sim time'); import time; time.sleep(0.3)"],
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    lines = two_host._Lines(proc, tmp_path / "child.log")
    t0 = time.monotonic()
    assert not lines.wait_for(lambda line: line.startswith("  attempt "), timeout_s=30.0)
    assert time.monotonic() - t0 < 20.0
    assert lines.count(lambda line: "sim time" in line) == 1
