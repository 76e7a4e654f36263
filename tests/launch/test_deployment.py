"""Deployment files: the shipped ones load, command lines are built as documented, mistakes are named."""
from __future__ import annotations

import json
import sys
from pathlib import Path

import pytest

from binpick.cli.main import COMMANDS
from binpick.launch import DeploymentError, load_deployment, parse_deployment

from conftest import REPO, run_binpick

# deployment files: every JSON under deploy/ but the Foxglove layout (deploy/foxglove/)
SHIPPED = sorted(p for p in (REPO / "deploy").glob("**/*.json") if "foxglove" not in p.relative_to(REPO / "deploy").parts)


def test_the_shipped_deployments_are_found():
    names = {p.relative_to(REPO / "deploy").as_posix() for p in SHIPPED}
    assert names == {"cell.json", "two_host/vision_host.json", "two_host/realtime_host.json"}


# the drives listen for the controller's direct link (binpick.security.session.with_direct_link)
DIRECT = {"sim": (("tls/127.0.0.1:7448",), ()), "controller": ((), ("tls/127.0.0.1:7448",))}


@pytest.mark.parametrize("path", SHIPPED, ids=lambda p: p.name)
def test_shipped_deployment_loads_and_its_binpick_commands_exist(path):
    deployment = load_deployment(path)
    assert deployment.cell == "cell0"
    for spec in deployment.services:
        if spec.argv[0] == "binpick":
            assert spec.argv[1] in COMMANDS, f"{path.name}: {spec.name} runs 'binpick {spec.argv[1]}', which is not a command"
            if spec.argv[1] == "router":  # a host's router takes its own options, not a client's
                assert spec.zenoh is None
                continue
            assert spec.liveliness is not None and spec.zenoh is not None
            if deployment.security is None:
                assert spec.zenoh.config is not None and spec.zenoh.config.is_file()
            elif spec.name in DIRECT:  # the real-time pair: a peer with the one direct link, and the router
                assert spec.zenoh.config is None and spec.zenoh.mode == "peer" and spec.zenoh.identity == spec.name
                assert (spec.zenoh.listen, spec.zenoh.connect[1:]) == DIRECT[spec.name]
                continue
            else:  # a TLS client with its own identity, no config file (which could make it listen)
                assert spec.zenoh.config is None and spec.zenoh.listen == () and spec.zenoh.mode == "client"
                assert spec.zenoh.identity == spec.name
            assert spec.zenoh.connect == (deployment.router.endpoint,)


def test_cell_json_is_the_single_host_cell(tmp_path):
    deployment = load_deployment(REPO / "deploy" / "cell.json")
    assert deployment.router.embedded and deployment.router.endpoint == "tls/127.0.0.1:7447"
    assert deployment.security.keystore == REPO / "deploy" / "keystore"
    assert [s.name for s in deployment.services] == ["recorder", "sim", "vision", "controller"]
    assert deployment.router_service().argv[:2] == ("binpick", "router")
    command = deployment.service("recorder").command("cell0", tmp_path, deployment.deploy_dir)
    assert command[:3] == [sys.executable, "-m", "binpick.cli.main"]
    assert command[3:12] == ["record", "-k", "binpick/cell0/**", "-o", f"{tmp_path}/cell.mcap", "--name", "recorder", "--nice", "-10"]
    assert command[12:] == ["--cell", "cell0", "--zenoh-mode", "client", "--connect", "tls/127.0.0.1:7447",
                            "--keystore", str(REPO / "deploy" / "keystore"), "--identity", "recorder"]


def test_two_host_files_start_their_secure_router_first_and_join_it(tmp_path):
    for name in ("vision_host.json", "realtime_host.json"):
        deployment = load_deployment(REPO / "deploy" / "two_host" / name)
        assert not deployment.router.embedded and deployment.router.endpoint.startswith("tls/")
        assert deployment.security is not None and not deployment.security.create  # one CA, copied to both hosts
        first = deployment.services[0]
        assert first.argv[:2] == ("binpick", "router") and first.liveliness is None and first.zenoh is None
        command = first.command("cell0", tmp_path, deployment.deploy_dir)
        assert Path(command[command.index("--keystore") + 1]).resolve() == deployment.security.keystore
        assert all(e.startswith("tls/") for i, e in enumerate(command) if command[i - 1] in ("--listen", "--connect"))


def test_dry_run_prints_every_command_line(tmp_path):
    result = run_binpick("launch", str(REPO / "deploy" / "cell.json"), "--dry-run", "--run-dir", str(tmp_path),
                         "--router-endpoint", "tls/127.0.0.1:7999", timeout=30)
    lines = result.stdout.splitlines()
    assert lines[0] == "cell cell0; router embedded, listening on tls/127.0.0.1:7999"
    assert sum(1 for line in lines if "--connect tls/127.0.0.1:7999" in line) == 4
    assert sum(1 for line in lines if "router --keystore" in line and "--listen tls/127.0.0.1:7999" in line) == 1
    assert f"{tmp_path}/cell.mcap" in result.stdout
    assert not any(tmp_path.iterdir())  # nothing started, nothing written


def _minimal(**service) -> dict:
    return {"cell": "c1", "services": [{"name": "p", "argv": ["binpick", "status"], **service}]}


def test_defaults_for_a_binpick_command_and_for_a_plain_command(tmp_path):
    d = parse_deployment({"cell": "c1", "router": {"endpoint": "tcp/127.0.0.1:7001"},
                          "services": [{"name": "a", "argv": ["binpick", "status"]}, {"name": "b", "argv": ["sleep", "1"]}]})
    a, b = d.services
    assert (a.liveliness, a.restart, a.critical, a.zenoh.mode, a.zenoh.connect) == ("a", "on-crash", True, "peer", ("tcp/127.0.0.1:7001",))
    assert (b.liveliness, b.zenoh) == (None, None)
    run, deploy = tmp_path / "run", tmp_path / "deploy"
    assert b.command("c1", run, deploy) == ["sleep", "1"]
    c = parse_deployment({"services": [{"name": "c", "argv": ["my-service"], "zenoh_args": True}]}).services[0]
    assert c.liveliness == "c" and c.command("c1", run, deploy)[:3] == ["my-service", "--cell", "c1"]


def test_service_zenoh_overrides_fields_and_placeholders_are_filled(tmp_path):
    d = parse_deployment(_minimal(zenoh={"mode": "client"}, env={"OUT": "{run_dir}/x-{cell}"},
                                  argv=["binpick", "get", "{deploy_dir}/k"]))
    (spec,) = d.services
    assert spec.zenoh.mode == "client" and spec.zenoh.connect == ("tcp/127.0.0.1:7447",)
    run, deploy = tmp_path / "run", tmp_path / "deploy"
    assert spec.environment("c1", run, deploy) == {"OUT": f"{run}/x-c1"}
    assert spec.command("c1", run, deploy)[3:5] == ["get", f"{deploy}/k"]


def test_with_router_endpoint_moves_the_connects_that_pointed_at_the_router():
    d = parse_deployment({"services": [{"name": "a", "argv": ["binpick", "status"]},
                                       {"name": "b", "argv": ["binpick", "status"], "zenoh": {"connect": ["tcp/10.0.0.1:7447"]}}]})
    moved = d.with_router_endpoint("tcp/127.0.0.1:7555")
    assert moved.router.endpoint == "tcp/127.0.0.1:7555"
    assert moved.service("a").zenoh.connect == ("tcp/127.0.0.1:7555",)
    assert moved.service("b").zenoh.connect == ("tcp/10.0.0.1:7447",)


@pytest.mark.parametrize(
    "data, message",
    [
        ([], "top level must be an object"),
        ({"services": []}, "non-empty list"),
        ({"services": [{"name": "A", "argv": ["x"]}]}, "'name' must be"),
        ({"services": [{"name": "a", "argv": []}]}, "'argv' must be"),
        ({"services": [{"name": "a", "argv": ["x"]}, {"name": "a", "argv": ["y"]}]}, "already listed"),
        ({"services": [{"name": "a", "argv": ["x"], "restart": "sometimes"}]}, "'restart' must be"),
        ({"services": [{"name": "a", "argv": ["x"], "startup_timeout_s": 0}]}, "positive number"),
        ({"services": [{"name": "a", "argv": ["x"], "argz": 1}]}, "unknown field(s) argz"),
        ({"services": [{"name": "a", "argv": ["binpick", "x"], "zenoh": {"config": "nope.json5"}}]}, "does not exist"),
        ({"router": {"endpoint": "localhost"}, "services": [{"name": "a", "argv": ["x"]}]}, "not a Zenoh endpoint"),
        ({"restart_policy": {"initial_delay_s": 5, "max_delay_s": 1}, "services": [{"name": "a", "argv": ["x"]}]}, "restart_policy"),
        ({"shutdown": {"order": "random"}, "services": [{"name": "a", "argv": ["x"]}]}, "'order' must be one of reverse, parallel"),
    ],
)
def test_mistakes_are_named(data, message):
    with pytest.raises(DeploymentError, match=message.replace("(", r"\(").replace(")", r"\)")):
        parse_deployment(data)


def test_cli_reports_an_unusable_file_with_exit_status_2(tmp_path):
    path = tmp_path / "bad.json"
    path.write_text(json.dumps({"services": [{"name": "a"}]}))
    result = run_binpick("launch", str(path), check=False, timeout=30)
    assert result.returncode == 2
    assert "'argv' must be a non-empty list" in result.stderr


def test_cell_sh_runs_binpick_launch_on_cell_json(tmp_path):
    import os
    import subprocess

    env = dict(os.environ, PATH=f"{Path(sys.executable).parent}{os.pathsep}{os.environ.get('PATH', '')}")
    result = subprocess.run([str(REPO / "deploy" / "cell.sh"), "--dry-run", "--run-dir", str(tmp_path)],
                            capture_output=True, text=True, timeout=30, env=env)
    assert result.returncode == 0, result.stderr
    assert result.stdout.splitlines()[0] == "cell cell0; router embedded, listening on tls/127.0.0.1:7447"
    assert [line.split(":")[0] for line in result.stdout.splitlines()[1::2]] == ["router", "recorder", "sim", "vision", "controller"]


def test_a_secure_deployment_makes_every_binpick_service_a_tls_client_with_its_identity(tmp_path):
    d = parse_deployment({"router": {"endpoint": "tls/127.0.0.1:7001"}, "security": {"keystore": str(tmp_path / "ks")},
                          "zenoh": {"mode": "peer", "listen": ["tcp/127.0.0.1:0"]},
                          "services": [{"name": "sim", "argv": ["binpick", "sim"]},
                                       {"name": "watch", "argv": ["binpick", "status"], "identity": "viewer"},
                                       {"name": "plain", "argv": ["sleep", "1"]}]})
    sim, watch, plain = d.services
    assert sim.command("c", tmp_path / "run", tmp_path / "deploy")[-8:] == [
        "--zenoh-mode", "client", "--connect", "tls/127.0.0.1:7001", "--keystore", str(tmp_path / "ks"), "--identity", "sim"]
    assert (watch.zenoh.identity, watch.zenoh.listen, plain.zenoh) == ("viewer", (), None)
    assert d.router_service().argv[-6:] == ("--listen", "tls/127.0.0.1:7001", "--cell", "cell0", "--acl-mode", "cell")
    with pytest.raises(DeploymentError, match="must be tls/"):
        parse_deployment({"router": {"endpoint": "tcp/127.0.0.1:7001"}, "security": {"keystore": "ks"}, "services": [{"name": "sim", "argv": ["binpick", "sim"]}]})
    with pytest.raises(DeploymentError, match="no identity 'probe'"):
        parse_deployment({"router": {"endpoint": "tls/127.0.0.1:7001"}, "security": {"keystore": "ks"},
                          "services": [{"name": "probe", "argv": ["binpick", "status"]}]})


def test_a_direct_link_is_tls_only_and_makes_the_service_a_peer_that_enforces_the_rules(tmp_path):
    from binpick.errors import ConfigError
    from binpick.security.session import with_direct_link

    base = {"cell": "cell0", "router": {"endpoint": "tls/127.0.0.1:7447"}, "security": {"keystore": str(tmp_path / "ks")},
            "services": [{"name": "sim", "argv": ["binpick", "sim"]}, {"name": "controller", "argv": ["binpick", "controller"]},
                         {"name": "vision", "argv": ["binpick", "vision"]}]}
    d = parse_deployment(with_direct_link(base, "tls/127.0.0.1:7448"))
    assert d.service("sim").zenoh.mode == "peer" and d.service("sim").zenoh.listen == ("tls/127.0.0.1:7448",)
    assert d.service("controller").zenoh.connect == ("tls/127.0.0.1:7447", "tls/127.0.0.1:7448")
    assert d.service("vision").zenoh.mode == "client" and d.service("vision").zenoh.listen == ()
    plain = {**base, "services": [{"name": "sim", "argv": ["binpick", "sim"], "direct": {"listen": ["tcp/127.0.0.1:7448"]}}]}
    with pytest.raises(DeploymentError, match="tls/ only"):
        parse_deployment(plain)
    with pytest.raises(ConfigError, match="not a tls/ endpoint"):
        with_direct_link(base, "tcp/127.0.0.1:7448")


def test_a_peer_of_the_direct_link_listens_only_there_and_carries_the_cells_rules(tmp_path):
    from binpick.security.acl import access_control
    from binpick.security.certs import init_keystore
    from binpick.security.session import peer_settings

    store = init_keystore(tmp_path / "ks")
    drives = peer_settings(store.root, "sim", ("tls/127.0.0.1:7447",), ("tls/127.0.0.1:7448",))
    controller = peer_settings(store.root, "controller", ("tls/127.0.0.1:7447", "tls/127.0.0.1:7448"))
    assert drives.mode == controller.mode == "peer"
    assert drives.extra["listen/endpoints"] == ["tls/127.0.0.1:7448"] and controller.extra["listen/endpoints"] == []
    assert drives.extra["access_control"] == controller.extra["access_control"] == access_control("cell")
    assert drives.extra["transport/link/tls"]["enable_mtls"] is True


def test_the_embedded_router_runs_at_the_niceness_the_file_gives():
    cell = REPO / "deploy" / "cell.json"
    assert load_deployment(cell).router_service().argv[-2:] == ("--nice", "-10")
    spec = json.loads(cell.read_text())
    spec["router"]["nice"] = "high"
    with pytest.raises(DeploymentError, match="'nice' must be a whole number"):
        parse_deployment(spec, cell)
