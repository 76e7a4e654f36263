"""Deployment files: which processes a cell runs, with which arguments, environment and Zenoh config.

A deployment is a JSON object (see ``deploy/README.md`` for the full format)::

    {
      "cell": "cell0",
      "router": {"embedded": true, "endpoint": "tcp/127.0.0.1:7447"},
      "zenoh": {"config": "zenoh/peer.json5", "mode": "peer"},
      "restart_policy": {"initial_delay_s": 0.5, "max_delay_s": 10, "max_restarts": 5, "window_s": 60},
      "shutdown": {"sigint_grace_s": 5, "sigterm_grace_s": 3, "order": "reverse"},
      "services": [
        {"name": "sim", "argv": ["binpick", "sim"], "env": {"MUJOCO_GL": "egl"}, "startup_timeout_s": 30}
      ]
    }

Relative paths (Zenoh configs, ``cwd``) are relative to the deployment file's folder. In ``argv``
and ``env`` values, ``{run_dir}``, ``{cell}`` and ``{deploy_dir}`` are replaced by the run folder,
the cell name and the deployment file's folder.
"""
from __future__ import annotations

import json
import sys
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

from binpick import keys
from binpick.launch.errors import DeploymentError
from binpick.launch.restart_policy import RestartPolicy
from binpick.transport.session import DEFAULT_ROUTER_ENDPOINT

RESTART_MODES = ("on-crash", "always", "never")
_TOP_KEYS = {"cell", "router", "zenoh", "restart_policy", "shutdown", "services", "description", "security"}
_SERVICE_KEYS = {"name", "argv", "env", "cwd", "zenoh", "zenoh_args", "restart", "startup_timeout_s", "liveliness", "critical", "description",
                 "identity", "direct"}
_SECURITY_KEYS = {"keystore", "create", "router_hosts", "acl_mode", "audit"}
_ZENOH_KEYS = {"config", "mode", "connect", "listen"}


@dataclass(frozen=True)
class ZenohArgs:
    """The Zenoh options a service gets on its command line (``--zenoh-config``, ``--mode``, ...)."""

    config: Path | None = None
    mode: str = "peer"
    connect: tuple[str, ...] = ()
    listen: tuple[str, ...] = ()
    keystore: Path | None = None        # secure cell: a TLS client with ``identity``'s certificate
    identity: str | None = None

    def argv(self, cell: str) -> list[str]:
        out = ["--cell", cell]
        if self.config is not None:
            out += ["--zenoh-config", str(self.config)]
        out += ["--zenoh-mode", self.mode]
        for endpoint in self.connect:
            out += ["--connect", endpoint]
        for endpoint in self.listen:
            out += ["--listen", endpoint]
        if self.keystore is not None:
            out += ["--keystore", str(self.keystore), "--identity", str(self.identity)]
        return out


@dataclass(frozen=True)
class SecuritySpec:
    """A secure cell (see binpick/security): every session a mutual-TLS client of the router with
    its own identity, the router enforcing the cell's access control.

    ``keystore``: the folder of ``binpick certs init`` (made there on first launch if ``create``);
    ``acl_mode``: ``cell`` or ``replay``; ``audit``: the router counts and logs what it refuses."""

    keystore: Path
    create: bool = True
    router_hosts: tuple[str, ...] = ("127.0.0.1", "localhost")
    acl_mode: str = "cell"
    audit: bool = True


@dataclass(frozen=True)
class RouterSpec:
    """The router the cell's sessions meet at.

    ``embedded``: the launcher opens a router-mode session on ``endpoint`` itself (no separate
    binary). Otherwise a router (zenohd) already runs there and the launcher only connects to it.
    """

    embedded: bool = True
    endpoint: str = DEFAULT_ROUTER_ENDPOINT
    config: Path | None = None
    nice: int | None = None  # the embedded router's niceness (it carries the depth frames to vision)


SHUTDOWN_ORDERS = ("reverse", "parallel")


@dataclass(frozen=True)
class ShutdownSpec:
    """Escalation on stop: SIGINT, then SIGTERM after ``sigint_grace_s``, then SIGKILL after ``sigterm_grace_s``.

    ``order``: ``reverse`` stops one service after the other, last started first (so a recorder
    listed first records until the others are down); ``parallel`` signals all at once.
    """

    sigint_grace_s: float = 5.0
    sigterm_grace_s: float = 3.0
    order: str = "reverse"


@dataclass(frozen=True)
class ServiceSpec:
    """One process of a deployment."""

    name: str
    argv: tuple[str, ...]
    env: dict[str, str] = field(default_factory=dict)
    cwd: Path | None = None
    zenoh: ZenohArgs | None = None      # None: no Zenoh options are added to argv
    restart: str = "on-crash"           # on-crash | always | never
    startup_timeout_s: float = 20.0
    liveliness: str | None = None       # token name to wait for; None: a plain process, running = up
    critical: bool = True               # giving up on it stops the whole deployment

    def command(self, cell: str, run_dir: Path, deploy_dir: Path) -> list[str]:
        """The full command line: ``binpick`` runs with this interpreter, then the Zenoh options."""
        argv = [_substitute(a, cell, run_dir, deploy_dir) for a in self.argv]
        if argv[0] == "binpick":
            argv = [sys.executable, "-m", "binpick.cli.main", *argv[1:]]
        if self.zenoh is not None:
            argv += self.zenoh.argv(cell)
        return argv

    def environment(self, cell: str, run_dir: Path, deploy_dir: Path) -> dict[str, str]:
        return {k: _substitute(v, cell, run_dir, deploy_dir) for k, v in self.env.items()}


@dataclass(frozen=True)
class Deployment:
    cell: str
    router: RouterSpec
    zenoh: ZenohArgs                    # what the launcher's own session uses when the router is not embedded
    services: tuple[ServiceSpec, ...]
    restart_policy: RestartPolicy = RestartPolicy()
    shutdown: ShutdownSpec = ShutdownSpec()
    source: Path | None = None
    security: SecuritySpec | None = None

    def router_service(self) -> ServiceSpec | None:
        """A secure cell's embedded router, as the first process to start (``binpick router``):
        its own process, so Zenoh's log of what it refuses can be read (binpick.security.audit)."""
        if self.security is None or not self.router.embedded:
            return None
        argv = ["binpick", "router", "--keystore", str(self.security.keystore), "--listen", self.router.endpoint,
                "--cell", self.cell, "--acl-mode", self.security.acl_mode]
        if not self.security.audit:
            argv.append("--no-audit")
        if self.router.nice is not None:
            argv += ["--nice", str(self.router.nice)]
        return ServiceSpec(name="router", argv=tuple(argv), zenoh=None, restart="on-crash", liveliness=None, critical=True)

    @property
    def deploy_dir(self) -> Path:
        return self.source.parent if self.source is not None else Path.cwd()

    def service(self, name: str) -> ServiceSpec:
        for spec in self.services:
            if spec.name == name:
                return spec
        raise KeyError(name)

    def with_router_endpoint(self, endpoint: str) -> "Deployment":
        """The same deployment around another router endpoint (sessions that connected to the old one follow)."""
        old = self.router.endpoint

        def moved(z: ZenohArgs | None) -> ZenohArgs | None:
            if z is None:
                return None
            return replace(z, connect=tuple(endpoint if e == old else e for e in z.connect))

        return replace(
            self,
            router=replace(self.router, endpoint=endpoint),
            zenoh=moved(self.zenoh),
            services=tuple(replace(s, zenoh=moved(s.zenoh)) for s in self.services),
        )


def load_deployment(path: str | Path) -> Deployment:
    """Read and check a deployment file; raise :class:`DeploymentError` naming what is wrong."""
    path = Path(path).resolve()
    try:
        data = json.loads(path.read_text())
    except OSError as exc:
        raise DeploymentError(f"cannot read deployment {path}: {exc.strerror}") from exc
    except json.JSONDecodeError as exc:
        raise DeploymentError(f"{path}:{exc.lineno}:{exc.colno}: not valid JSON: {exc.msg}") from exc
    return parse_deployment(data, source=path)


def parse_deployment(data: Any, source: Path | None = None) -> Deployment:
    where = str(source) if source is not None else "deployment"
    base = source.parent if source is not None else Path.cwd()
    if not isinstance(data, dict):
        raise DeploymentError(f"{where}: the top level must be an object")
    _known(data, _TOP_KEYS, where)
    cell = data.get("cell", keys.DEFAULT_CELL)
    try:
        keys.cell_prefix(cell)
    except (ValueError, TypeError) as exc:
        raise DeploymentError(f"{where}: {exc}") from exc

    router = _router(data.get("router", {}), base, f"{where}: router")
    security = _security(data["security"], base, f"{where}: security") if data.get("security") is not None else None
    if security is not None and not router.endpoint.startswith("tls/"):
        raise DeploymentError(f"{where}: router: a secure cell's router endpoint must be tls/, not {router.endpoint!r}")
    zenoh = _zenoh(data.get("zenoh", {}), None, base, router, f"{where}: zenoh")
    policy = _policy(data.get("restart_policy", {}), f"{where}: restart_policy")
    shutdown = _shutdown(data.get("shutdown", {}), f"{where}: shutdown")

    raw_services = data.get("services")
    if not isinstance(raw_services, list) or not raw_services:
        raise DeploymentError(f"{where}: 'services' must be a non-empty list")
    services = []
    names: set[str] = set()
    tokens: set[str] = set()
    for i, raw in enumerate(raw_services):
        spec = _service(raw, zenoh, base, router, f"{where}: services[{i}]")
        if security is not None:
            spec = _secured(spec, raw, security, f"{where}: services[{i}] ({spec.name})")
        if spec.name in names:
            raise DeploymentError(f"{where}: services[{i}]: a service named {spec.name!r} is already listed")
        if spec.liveliness is not None and spec.liveliness in tokens:
            raise DeploymentError(f"{where}: services[{i}]: liveliness token {spec.liveliness!r} is already used")
        names.add(spec.name)
        if spec.liveliness is not None:
            tokens.add(spec.liveliness)
        services.append(spec)
    return Deployment(cell, router, zenoh, tuple(services), policy, shutdown, source, security)


def _security(raw: Any, base: Path, where: str) -> SecuritySpec:
    if not isinstance(raw, dict) or not isinstance(raw.get("keystore"), str):
        raise DeploymentError(f"{where}: must be an object with a 'keystore' folder")
    _known(raw, _SECURITY_KEYS, where)
    keystore = Path(raw["keystore"])
    keystore = keystore if keystore.is_absolute() else (base / keystore).resolve()
    hosts = raw.get("router_hosts", list(SecuritySpec.router_hosts))
    if not isinstance(hosts, list) or not hosts or not all(isinstance(h, str) for h in hosts):
        raise DeploymentError(f"{where}: 'router_hosts' must be a non-empty list of addresses")
    mode = raw.get("acl_mode", "cell")
    if mode not in ("cell", "replay"):
        raise DeploymentError(f"{where}: 'acl_mode' must be cell or replay, not {mode!r}")
    flags = {name: raw.get(name, True) for name in ("create", "audit")}
    for name, value in flags.items():
        if not isinstance(value, bool):
            raise DeploymentError(f"{where}: {name!r} must be true or false")
    return SecuritySpec(keystore, flags["create"], tuple(hosts), mode, flags["audit"])


def _secured(spec: ServiceSpec, raw: dict, security: SecuritySpec, where: str) -> ServiceSpec:
    """A service of a secure cell: a TLS client of the router with its identity (default: its name), no
    listener; or, with ``direct`` (``{"listen": [...]}`` / ``{"connect": [...]}``), a peer that also
    links straight to another service over mutual TLS and enforces the cell's rules on that link."""
    if spec.zenoh is None:
        return spec
    from binpick.security.identities import IDENTITIES

    identity = raw.get("identity", spec.name)
    if identity not in IDENTITIES:
        raise DeploymentError(f"{where}: no identity {identity!r} in a cell keystore (known: {', '.join(IDENTITIES)}); "
                              "name one with 'identity'")
    direct = raw.get("direct", {})
    if not isinstance(direct, dict) or set(direct) - {"listen", "connect"}:
        raise DeploymentError(f"{where}: 'direct' must be an object with 'listen' and/or 'connect' endpoint lists")
    listen, peers = tuple(direct.get("listen", ())), tuple(direct.get("connect", ()))
    for endpoint in spec.zenoh.connect + listen + peers:
        if not endpoint.startswith("tls/"):
            raise DeploymentError(f"{where}: a secure cell links over tls/ only, not {endpoint!r}")
    # a direct link (the real-time pair): a peer that enforces the cell's rules itself; else a client
    zenoh = replace(spec.zenoh, mode="peer" if listen or peers else "client", config=None, listen=listen,
                    connect=spec.zenoh.connect + peers, keystore=security.keystore, identity=identity)
    return replace(spec, zenoh=zenoh)


def _service(raw: Any, zenoh: ZenohArgs, base: Path, router: RouterSpec, where: str) -> ServiceSpec:
    if not isinstance(raw, dict):
        raise DeploymentError(f"{where}: each service must be an object")
    _known(raw, _SERVICE_KEYS, where)
    name = raw.get("name")
    if not _is_chunk(name):
        raise DeploymentError(f"{where}: 'name' must be lowercase letters, digits, '_' or '-', not {name!r}")
    where = f"{where} ({name})"
    argv = raw.get("argv")
    if not isinstance(argv, list) or not argv or not all(isinstance(a, str) for a in argv):
        raise DeploymentError(f"{where}: 'argv' must be a non-empty list of strings")
    is_binpick = argv[0] == "binpick"
    env = raw.get("env", {})
    if not isinstance(env, dict) or not all(isinstance(k, str) and isinstance(v, str) for k, v in env.items()):
        raise DeploymentError(f"{where}: 'env' must map names to strings")
    cwd = raw.get("cwd")
    if cwd is not None and not isinstance(cwd, str):
        raise DeploymentError(f"{where}: 'cwd' must be a path string")
    zenoh_args = raw.get("zenoh_args", is_binpick)
    if not isinstance(zenoh_args, bool):
        raise DeploymentError(f"{where}: 'zenoh_args' must be true or false")
    service_zenoh = _zenoh(raw.get("zenoh", {}), zenoh, base, router, f"{where}: zenoh") if zenoh_args else None
    restart = raw.get("restart", "on-crash")
    if restart is True:
        restart = "on-crash"
    elif restart is False:
        restart = "never"
    if restart not in RESTART_MODES:
        raise DeploymentError(f"{where}: 'restart' must be one of {', '.join(RESTART_MODES)} (or true/false), not {restart!r}")
    timeout = _number(raw, "startup_timeout_s", 20.0, where, positive=True)
    liveliness = raw.get("liveliness", name if zenoh_args else None)
    if liveliness is not None and not _is_chunk(liveliness):
        raise DeploymentError(f"{where}: 'liveliness' must be a token name or null, not {liveliness!r}")
    critical = raw.get("critical", True)
    if not isinstance(critical, bool):
        raise DeploymentError(f"{where}: 'critical' must be true or false")
    return ServiceSpec(
        name=name,
        argv=tuple(argv),
        env=dict(env),
        cwd=(base / cwd) if cwd is not None else None,
        zenoh=service_zenoh,
        restart=restart,
        startup_timeout_s=timeout,
        liveliness=liveliness,
        critical=critical,
    )


def _router(raw: Any, base: Path, where: str) -> RouterSpec:
    if not isinstance(raw, dict):
        raise DeploymentError(f"{where}: must be an object")
    _known(raw, {"embedded", "endpoint", "config", "nice"}, where)
    embedded = raw.get("embedded", True)
    if not isinstance(embedded, bool):
        raise DeploymentError(f"{where}: 'embedded' must be true or false")
    endpoint = raw.get("endpoint", DEFAULT_ROUTER_ENDPOINT)
    _check_endpoint(endpoint, where)
    nice = raw.get("nice")
    if nice is not None and (isinstance(nice, bool) or not isinstance(nice, int) or not -20 <= nice <= 19):
        raise DeploymentError(f"{where}: 'nice' must be a whole number from -20 to 19")
    return RouterSpec(embedded, endpoint, _path(raw.get("config"), base, f"{where}: config"), nice)


def _zenoh(raw: Any, parent: ZenohArgs | None, base: Path, router: RouterSpec, where: str) -> ZenohArgs:
    if not isinstance(raw, dict):
        raise DeploymentError(f"{where}: must be an object")
    _known(raw, _ZENOH_KEYS, where)
    inherited = parent or ZenohArgs(connect=(router.endpoint,))
    mode = raw.get("mode", inherited.mode)
    if mode not in ("peer", "client", "router"):
        raise DeploymentError(f"{where}: 'mode' must be peer, client or router, not {mode!r}")
    lists = {}
    for name in ("connect", "listen"):
        value = raw.get(name, list(getattr(inherited, name)))
        if not isinstance(value, list):
            raise DeploymentError(f"{where}: {name!r} must be a list of endpoints")
        for endpoint in value:
            _check_endpoint(endpoint, where)
        lists[name] = tuple(value)
    config = _path(raw["config"], base, f"{where}: config") if "config" in raw else inherited.config
    return ZenohArgs(config=config, mode=mode, connect=lists["connect"], listen=lists["listen"])


def _policy(raw: Any, where: str) -> RestartPolicy:
    if not isinstance(raw, dict):
        raise DeploymentError(f"{where}: must be an object")
    _known(raw, {"initial_delay_s", "max_delay_s", "max_restarts", "window_s"}, where)
    default = RestartPolicy()
    try:
        return RestartPolicy(
            initial_delay_s=_number(raw, "initial_delay_s", default.initial_delay_s, where),
            max_delay_s=_number(raw, "max_delay_s", default.max_delay_s, where),
            max_restarts=int(_number(raw, "max_restarts", default.max_restarts, where)),
            window_s=_number(raw, "window_s", default.window_s, where, positive=True),
        )
    except ValueError as exc:
        raise DeploymentError(f"{where}: {exc}") from exc


def _shutdown(raw: Any, where: str) -> ShutdownSpec:
    if not isinstance(raw, dict):
        raise DeploymentError(f"{where}: must be an object")
    _known(raw, {"sigint_grace_s", "sigterm_grace_s", "order"}, where)
    default = ShutdownSpec()
    order = raw.get("order", default.order)
    if order not in SHUTDOWN_ORDERS:
        raise DeploymentError(f"{where}: 'order' must be one of {', '.join(SHUTDOWN_ORDERS)}, not {order!r}")
    return ShutdownSpec(
        sigint_grace_s=_number(raw, "sigint_grace_s", default.sigint_grace_s, where),
        sigterm_grace_s=_number(raw, "sigterm_grace_s", default.sigterm_grace_s, where),
        order=order,
    )


def _number(raw: dict, name: str, default: float, where: str, positive: bool = False) -> float:
    value = raw.get(name, default)
    if isinstance(value, bool) or not isinstance(value, (int, float)) or value < 0 or (positive and value == 0):
        raise DeploymentError(f"{where}: {name!r} must be a {'positive' if positive else 'non-negative'} number, not {value!r}")
    return float(value)


def _path(value: Any, base: Path, where: str) -> Path | None:
    if value is None:
        return None
    if not isinstance(value, str):
        raise DeploymentError(f"{where}: must be a path string")
    path = Path(value)
    path = path if path.is_absolute() else (base / path).resolve()
    if not path.is_file():
        raise DeploymentError(f"{where}: {path} does not exist")
    return path


def _check_endpoint(endpoint: Any, where: str) -> None:
    if not isinstance(endpoint, str) or "/" not in endpoint:
        raise DeploymentError(f"{where}: {endpoint!r} is not a Zenoh endpoint like tcp/127.0.0.1:7447")


def _known(raw: dict, allowed: set[str], where: str) -> None:
    unknown = set(raw) - allowed
    if unknown:
        raise DeploymentError(f"{where}: unknown field(s) {', '.join(sorted(unknown))} (known: {', '.join(sorted(allowed))})")


def _substitute(text: str, cell: str, run_dir: Path, deploy_dir: Path) -> str:
    return text.replace("{run_dir}", str(run_dir)).replace("{cell}", cell).replace("{deploy_dir}", str(deploy_dir))


def _is_chunk(name: Any) -> bool:
    """True if ``name`` can be a chunk of a key (what keys.py accepts for service names)."""
    if not isinstance(name, str):
        return False
    try:
        keys.liveliness_key(name)
    except ValueError:
        return False
    return True
