"""A TCP relay that delays every byte by a fixed time in each direction: added latency between the
two hosts where the kernel has no ``netem`` (``tc qdisc ... netem delay`` needs sch_netem).

``python -m bench._delay_relay --listen 127.0.0.1:7450 --to 192.168.10.1:7447 --delay-ms 5``
Order is kept per direction; a direction's bytes are written when they are ``delay_ms`` old, so the
link's bandwidth is not reduced, only its latency raised. Prints "ready" once it listens.
"""
from __future__ import annotations

import argparse
import asyncio
import sys
import time


async def _pump(reader: asyncio.StreamReader, writer: asyncio.StreamWriter, delay_s: float) -> None:
    queue: asyncio.Queue = asyncio.Queue()

    async def send() -> None:
        while True:
            due, chunk = await queue.get()
            if chunk is None:
                break
            wait_s = due - time.monotonic()
            if wait_s > 0:
                await asyncio.sleep(wait_s)
            writer.write(chunk)
            await writer.drain()

    sender = asyncio.create_task(send())
    try:
        while chunk := await reader.read(1 << 16):
            queue.put_nowait((time.monotonic() + delay_s, chunk))
    except (ConnectionError, OSError):
        pass
    finally:
        queue.put_nowait((0.0, None))
        try:
            await sender
        except (ConnectionError, OSError):
            pass
        writer.close()


async def _serve(listen: tuple[str, int], to: tuple[str, int], delay_s: float) -> None:
    async def on_client(c_reader: asyncio.StreamReader, c_writer: asyncio.StreamWriter) -> None:
        try:
            u_reader, u_writer = await asyncio.open_connection(*to)
        except OSError:
            c_writer.close()  # the far side is down: the client retries, as it would on a direct link
            return
        await asyncio.gather(_pump(c_reader, u_writer, delay_s), _pump(u_reader, c_writer, delay_s))

    server = await asyncio.start_server(on_client, *listen)
    print("ready", flush=True)
    async with server:
        await server.serve_forever()


def _address(text: str) -> tuple[str, int]:
    host, _, port = text.rpartition(":")
    return host, int(port)


def main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(prog="python -m bench._delay_relay", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--listen", type=_address, required=True, help="HOST:PORT to accept on")
    parser.add_argument("--to", type=_address, required=True, help="HOST:PORT to relay to")
    parser.add_argument("--delay-ms", type=float, default=5.0, help="added latency each way (default: %(default)s)")
    args = parser.parse_args(argv)
    try:
        asyncio.run(_serve(args.listen, args.to, args.delay_ms * 1e-3))
    except KeyboardInterrupt:
        pass
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
