"""Who is alive, asked by a session that has only just opened (as `binpick status` and replay do)."""
from __future__ import annotations

from binpick import keys
from binpick.transport import ZenohSettings, alive_keys, close_session, declare_alive, open_session


def test_a_fresh_session_sees_a_token_declared_elsewhere(zenoh_router, peer_session):
    token = declare_alive(peer_session, "sim", "fixture")
    try:
        for _ in range(10):  # each new session races its own routes: the first query often reaches nobody
            asker = open_session(ZenohSettings(connect=(zenoh_router,)))
            try:
                assert alive_keys(asker, keys.liveliness_pattern("fixture"), timeout_s=5.0) == [keys.liveliness_key("sim", "fixture")]
            finally:
                close_session(asker)
    finally:
        token.undeclare()


def test_its_own_token_does_not_end_the_wait_when_left_out(zenoh_router, peer_session):
    token = declare_alive(peer_session, "sim", "fixture")
    asker = open_session(ZenohSettings(connect=(zenoh_router,)))
    own = declare_alive(asker, "replay", "fixture")
    try:
        found = alive_keys(asker, keys.liveliness_pattern("fixture"), timeout_s=5.0,
                           wanted=lambda key: keys.service_of_liveliness_key(key) != "replay")
        assert found == [keys.liveliness_key("sim", "fixture")]
    finally:
        own.undeclare()
        close_session(asker)
        token.undeclare()


def test_nobody_alive_is_an_empty_list_after_the_window(zenoh_router):
    asker = open_session(ZenohSettings(connect=(zenoh_router,)))
    try:
        assert alive_keys(asker, keys.liveliness_pattern("nobody-here"), timeout_s=0.3) == []
    finally:
        close_session(asker)
