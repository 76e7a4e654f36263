"""The cell's access-control rules, generated from the key space (:mod:`binpick.keys`).

Zenoh 1.x routers enforce an ``access_control`` section: default deny, subjects matched by the
common name of their TLS certificate (:mod:`binpick.security.certs`), rules per key expression,
message kind and direction (ingress: what a session sends to the router; egress: what the router
sends it). Every session is a client of its router and listens on nothing, so the router sees,
and filters, every message.

What each identity may do:
- put: only the topics it owns (:data:`OWNERS`, one owner per topic of ``keys.TOPICS``), plus
  its own liveliness token (``alive/<name>``) and its stats queryable (``stats/<name>``); the
  owner of a latest-value topic also answers ``get`` on it;
- read (subscribe, query, watch liveliness): every key of any cell, filtered on the way out:
  ``sim/truth/**`` reaches only :data:`TRUTH_READERS` (services never read ground truth);
- the router identity (the other host's router) may do everything: it forwards what its own
  sessions were allowed to send, under its own copy of these rules.

In a cell started for replay (``mode="replay"``) the replay identity owns every topic instead.
"""
from __future__ import annotations

from binpick import keys
from binpick.security.identities import IDENTITIES, SERVICES

# Who puts each topic. A topic added to keys.py without an owner here fails tests/security.
OWNERS: dict[str, str] = {
    keys.KINECT_DEPTH.suffix: "sim",
    keys.KINECT_CAMERA_INFO.suffix: "sim",
    keys.JR3_WRENCH.suffix: "sim",
    keys.ADIS_IMU.suffix: "sim",
    keys.JOINT_STATE.suffix: "sim",
    keys.ROBOT_STATE.suffix: "sim",
    keys.GRIPPER_STATE.suffix: "sim",
    keys.TRANSFORMS.suffix: "controller",  # the frame tree (services/estimation/cell_view.py)
    keys.SCENE.suffix: "controller",
    keys.TRUTH_PARTS.suffix: "sim",
    keys.TRUTH_GRASP.suffix: "sim",
    keys.ROBOT_COMMAND.suffix: "controller",
    keys.GRIPPER_COMMAND.suffix: "controller",
    keys.VISION_REQUEST.suffix: "controller",
    keys.INERTIAL_ESTIMATE.suffix: "controller",
    keys.GRASP_POSE.suffix: "controller",
    keys.PLACE_POSE.suffix: "controller",
    keys.CYCLE_EVENTS.suffix: "controller",
    keys.VISION_RESULT.suffix: "vision",
    keys.GRIPPER_POSE.suffix: "vision",
    keys.VISION_CORRELATION.suffix: "vision",
    keys.VISION_FOOTPRINTS.suffix: "vision",
    keys.VISION_POINTS.suffix: "vision",
}

TRUTH_READERS: frozenset[str] = frozenset({"recorder", "evaluator", "router"})

# Zenoh 1.10's message kinds (zenoh-config AclMessage)
PUT, DELETE, DECLARE_SUBSCRIBER, QUERY, DECLARE_QUERYABLE, REPLY = (
    "put", "delete", "declare_subscriber", "query", "declare_queryable", "reply")
LIVELINESS_TOKEN, DECLARE_LIVELINESS_SUBSCRIBER, LIVELINESS_QUERY = (
    "liveliness_token", "declare_liveliness_subscriber", "liveliness_query")
ALL_MESSAGES = (PUT, DELETE, DECLARE_SUBSCRIBER, QUERY, DECLARE_QUERYABLE, REPLY,
                LIVELINESS_TOKEN, DECLARE_LIVELINESS_SUBSCRIBER, LIVELINESS_QUERY)

ANY_CELL = "*"
MODES = ("cell", "replay")


def topic_key(suffix: str) -> str:
    """``suffix`` in any cell: the rules hold for every cell name a router serves."""
    return f"{keys.ROOT}/{ANY_CELL}/{suffix}"


ALL_KEYS = f"{keys.ROOT}/{ANY_CELL}/**"
TRUTH_KEYS = topic_key("sim/truth/**")
ALIVE_KEYS = topic_key("alive/**")


def owners(mode: str = "cell") -> dict[str, str]:
    """Topic suffix -> the identity that puts it, for every topic of ``keys.TOPICS``."""
    if mode not in MODES:
        raise ValueError(f"access-control mode must be one of {MODES}, not {mode!r}")
    missing = [t.suffix for t in keys.TOPICS if t.suffix not in OWNERS]
    if missing:
        raise ValueError(f"topics without an owner in binpick/security/acl.py: {', '.join(missing)}")
    if mode == "replay":
        return {t.suffix: "replay" for t in keys.TOPICS}
    return {t.suffix: OWNERS[t.suffix] for t in keys.TOPICS}


def _rule(rule_id: str, messages: tuple[str, ...], flows: tuple[str, ...], key_exprs: list[str], permission: str = "allow") -> dict:
    return {"id": rule_id, "messages": list(messages), "flows": list(flows), "permission": permission, "key_exprs": key_exprs}


def access_control(mode: str = "cell") -> dict:
    """The ``access_control`` section of a router's Zenoh config (JSON-serialisable)."""
    table = owners(mode)
    rules: list[dict] = []
    policies: list[dict] = []
    subjects = [{"id": name, "cert_common_names": [name]} for name in IDENTITIES]

    # everything anyone may read, and how it reaches them (filtered on egress below)
    rules.append(_rule("read", (DECLARE_SUBSCRIBER, QUERY, DECLARE_LIVELINESS_SUBSCRIBER, LIVELINESS_QUERY), ("ingress",), [ALL_KEYS]))
    rules.append(_rule("receive", ALL_MESSAGES, ("egress",), [ALL_KEYS]))
    # ground truth: no subscription or query on it, and none of it delivered (deny wins over allow)
    rules.append(_rule("no_truth_in", (DECLARE_SUBSCRIBER, QUERY), ("ingress",), [TRUTH_KEYS], "deny"))
    rules.append(_rule("no_truth_out", (PUT, DELETE, REPLY), ("egress",), [TRUTH_KEYS], "deny"))
    rules.append(_rule("router_link", ALL_MESSAGES, ("ingress", "egress"), [ALL_KEYS]))

    for name in IDENTITIES:
        own = sorted(topic_key(s) for s, owner in table.items() if owner == name)
        latest = sorted(topic_key(t.suffix) for t in keys.TOPICS if t.latest and table[t.suffix] == name)
        rule_ids = ["read", "receive"]
        if name == "router":
            rule_ids = ["router_link"]
        if own:
            rules.append(_rule(f"put_{name}", (PUT,), ("ingress",), own))
            rule_ids.append(f"put_{name}")
        answers = latest[:]
        if name in SERVICES:
            answers.append(f"{keys.ROOT}/{ANY_CELL}/stats/{name}")
            rules.append(_rule(f"alive_{name}", (LIVELINESS_TOKEN,), ("ingress",), [f"{keys.ROOT}/{ANY_CELL}/alive/{name}"]))
            rule_ids.append(f"alive_{name}")
        if answers:
            rules.append(_rule(f"answer_{name}", (DECLARE_QUERYABLE, REPLY), ("ingress",), sorted(answers)))
            rule_ids.append(f"answer_{name}")
        if name not in TRUTH_READERS:
            rule_ids += ["no_truth_in", "no_truth_out"]
        policies.append({"id": f"policy_{name}", "rules": rule_ids, "subjects": [name]})

    return {"enabled": True, "default_permission": "deny", "rules": rules, "subjects": subjects, "policies": policies}
