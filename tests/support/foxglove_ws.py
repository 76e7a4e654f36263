"""A minimal Foxglove WebSocket protocol client for tests (the ``websockets`` package): connects,
reads the server's channel advertisements, subscribes to some topics and decodes the protobuf
messages that arrive, with the schema the server advertised (not our own classes)."""
from __future__ import annotations

import asyncio
import base64
import json
import struct
import time

import websockets

from services.recorder.schema import message_class_from_schema

SUBPROTOCOLS = ["foxglove.sdk.v1", "foxglove.websocket.v1"]
_MESSAGE_DATA = 0x01  # binary opcode: subscription id (u32), log time (u64), payload


async def _collect(url: str, wanted: dict[str, int], timeout_s: float) -> tuple[dict, dict]:
    deadline = time.monotonic() + timeout_s
    while True:  # the server may not be up yet
        try:
            ws = await websockets.connect(url, subprotocols=SUBPROTOCOLS, max_size=None, open_timeout=5)
            break
        except (OSError, websockets.exceptions.InvalidHandshake):
            if time.monotonic() > deadline:
                raise
            await asyncio.sleep(0.5)
    channels: dict[str, dict] = {}
    got: dict[str, list] = {t: [] for t in wanted}
    server_info: dict = {}
    sub_topic: dict[int, str] = {}
    async with ws:
        while time.monotonic() < deadline and any(len(got[t]) < n for t, n in wanted.items()):
            try:
                frame = await asyncio.wait_for(ws.recv(), timeout=max(0.1, deadline - time.monotonic()))
            except asyncio.TimeoutError:
                break
            if isinstance(frame, str):
                msg = json.loads(frame)
                if msg.get("op") == "serverInfo":
                    server_info = msg
                elif msg.get("op") == "advertise":
                    new = []
                    for ch in msg["channels"]:
                        channels[ch["topic"]] = ch
                        if ch["topic"] in got and ch["topic"] not in sub_topic.values():
                            sid = len(sub_topic) + 1
                            sub_topic[sid] = ch["topic"]
                            new.append({"id": sid, "channelId": ch["id"]})
                    if new:
                        await ws.send(json.dumps({"op": "subscribe", "subscriptions": new}))
                continue
            if frame[0] != _MESSAGE_DATA:
                continue
            sid, log_time_ns = struct.unpack_from("<IQ", frame, 1)
            topic = sub_topic[sid]
            ch = channels[topic]
            cls = message_class_from_schema(ch["schemaName"], base64.b64decode(ch["schema"]))
            if len(got[topic]) < wanted[topic]:
                got[topic].append((log_time_ns, cls.FromString(frame[13:])))
    return server_info, got


def collect(url: str, wanted: dict[str, int], timeout_s: float = 60.0) -> tuple[dict, dict]:
    """(serverInfo, {topic: [(log_time_ns, decoded message), ...]}): up to ``wanted[topic]`` messages of
    each topic, whatever came within ``timeout_s``."""
    return asyncio.run(_collect(url, wanted, timeout_s))
