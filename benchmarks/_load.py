"""A small closed-loop HTTP/1.1 load client for the service benchmark (asyncio streams, keep-alive).

Each client holds one connection and waits for its answer before it asks again, so with ``n``
clients the mean latency is ``n / throughput``. It parses only the status line and the
``Content-Length`` of each answer, which lets one Python process drive several thousand
requests a second (``benchmarks/service.py`` measures its ceiling on ``/healthz`` in every run).
"""

from __future__ import annotations

import asyncio
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field


@dataclass
class Result:
    """Latencies (s) of the answered requests, their statuses and the wall time of the run."""

    latencies: list[float] = field(default_factory=list)
    statuses: list[int] = field(default_factory=list)
    bodies: list[bytes] = field(default_factory=list)
    errors: int = 0
    seconds: float = 0.0

    def pct(self, q: float) -> float:
        if not self.latencies:
            return float("nan")
        xs = sorted(self.latencies)
        return xs[min(len(xs) - 1, int(q / 100 * len(xs)))]

    @property
    def rate(self) -> float:
        return len(self.latencies) / self.seconds if self.seconds else 0.0

    @property
    def failures(self) -> int:
        """Requests not answered, or answered with an error other than 409 (which is an answer:
        the goal cannot be reached now, e.g. behind a door an edit closed)."""
        return self.errors + sum(1 for s in self.statuses if s >= 400 and s != 409)

    @property
    def conflicts(self) -> int:
        return sum(1 for s in self.statuses if s == 409)


def request(method: str, path: str, body: bytes = b"", *, token: str | None = None,
            content_type: str = "application/json") -> bytes:
    """The bytes of one HTTP/1.1 request."""
    head = [f"{method} {path} HTTP/1.1", "Host: 127.0.0.1"]
    if token:
        head.append(f"Authorization: Bearer {token}")
    if body or method in ("POST", "PUT", "PATCH"):
        head += [f"Content-Type: {content_type}", f"Content-Length: {len(body)}"]
    return ("\r\n".join(head) + "\r\n\r\n").encode("ascii") + body


async def _exchange(reader: asyncio.StreamReader, writer: asyncio.StreamWriter, data: bytes) -> tuple[int, bytes]:
    writer.write(data)
    head = await reader.readuntil(b"\r\n\r\n")
    status = int(head[9:12])
    length = 0
    for line in head.split(b"\r\n")[1:]:
        if line[:15].lower() == b"content-length:":
            length = int(line[15:])
    return status, await reader.readexactly(length) if length else b""


async def run(port: int, requests: Callable[[int, int], bytes], *, clients: int, duration: float,
              max_requests: int, keep_bodies: bool = False) -> Result:
    """``clients`` connections to 127.0.0.1:``port`` each sending ``requests(client, k)`` in a
    closed loop, for ``duration`` seconds or ``max_requests`` answers in all, whichever first."""
    result = Result()
    stop = time.perf_counter() + duration
    done = 0

    async def client(c: int) -> None:
        nonlocal done
        try:
            reader, writer = await asyncio.open_connection("127.0.0.1", port)
        except OSError:
            result.errors += 1
            return
        k = 0
        try:
            while time.perf_counter() < stop and done < max_requests:
                data = requests(c, k)
                k += 1
                t = time.perf_counter()
                try:
                    status, body = await _exchange(reader, writer, data)
                except (OSError, asyncio.IncompleteReadError, ValueError):
                    result.errors += 1
                    return
                result.latencies.append(time.perf_counter() - t)
                result.statuses.append(status)
                if keep_bodies:
                    result.bodies.append(body)
                done += 1
        finally:
            writer.close()

    t0 = time.perf_counter()
    await asyncio.gather(*(client(c) for c in range(clients)))
    result.seconds = time.perf_counter() - t0
    return result


async def paced(port: int, bodies: Sequence[bytes], *, rate: float, duration: float) -> Result:
    """One connection sending ``bodies`` in turn at ``rate`` per second (an open loop: a detector
    at 10 frames/s, an operator's edit a second) for ``duration`` seconds."""
    result = Result()
    reader, writer = await asyncio.open_connection("127.0.0.1", port)
    t0 = time.perf_counter()
    k = 0
    try:
        while time.perf_counter() - t0 < duration and k < len(bodies):
            due = t0 + k / rate
            await asyncio.sleep(max(0.0, due - time.perf_counter()))
            t = time.perf_counter()
            try:
                status, body = await _exchange(reader, writer, bodies[k])
            except (OSError, asyncio.IncompleteReadError, ValueError):
                result.errors += 1
                break
            result.latencies.append(time.perf_counter() - t)
            result.statuses.append(status)
            result.bodies.append(body)
            k += 1
    finally:
        writer.close()
    result.seconds = time.perf_counter() - t0
    return result
