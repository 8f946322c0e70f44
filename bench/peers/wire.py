"""A lean HTTP/1.1 client for bench/peers.py: the few calls of httpx's AsyncClient its protocols
use (get, post, put; json= or data= bodies; following redirects; cookies), written straight onto
asyncio streams.

Why: the benchmark's client runs on the same two cores as the servers it measures, so every
millisecond of client CPU per request is taken from them. httpx costs several milliseconds of CPU
per request here (7.4 ms per perceptlab trial, 6 per psiTurk trial), which caps every platform's
trials/s by the client, not the server. This one builds the request's bytes and parses the
reply's status line, headers and body (Content-Length or chunked), about a tenth of that; the
requests on the wire are the same (method, path, query, headers, body).

Connections are kept alive and shared, at most `size` at once; one idle for `keepalive_s` is
closed rather than reused (before any server's keep-alive timeout can close it under a request).
A request sent on a reused connection that the server had closed meanwhile (no byte of reply) is
sent once more on a new one, as browsers do.
"""

from __future__ import annotations

import asyncio
import json as json_
import time
from dataclasses import dataclass, field
from typing import Any
from urllib.parse import urlencode, urljoin, urlsplit


class WireError(OSError):
    """The connection failed or the reply was not HTTP/1.1."""


@dataclass
class Url:
    """What the protocols read of a reply's URL."""

    scheme: str
    host: str
    port: int
    path: str

    def __str__(self) -> str:
        return f"{self.scheme}://{self.host}:{self.port}{self.path}"


@dataclass
class Reply:
    status_code: int
    headers: dict[str, str]
    content: bytes
    url: Url
    cookies: list[str] = field(default_factory=list)

    @property
    def text(self) -> str:
        return self.content.decode("utf-8", "replace")

    def json(self) -> Any:
        return json_.loads(self.content)


class Pool:
    """Keep-alive connections to one host and port, at most `size` in use at once."""

    def __init__(self, host: str, port: int, size: int, keepalive_s: float = 1.0) -> None:
        self.host, self.port, self.keepalive_s = host, port, keepalive_s
        self.free = asyncio.Semaphore(size)
        self.idle: list[tuple[float, asyncio.StreamReader, asyncio.StreamWriter]] = []

    async def request(self, head: bytes, body: bytes) -> tuple[int, dict[str, str], bytes, list]:
        async with self.free:
            for attempt in (0, 1):
                reused, reader, writer = await self._connection()
                try:
                    writer.write(head + body)
                    reply = await _read_reply(reader)
                except (OSError, asyncio.IncompleteReadError, WireError) as error:
                    writer.close()
                    if reused and attempt == 0 and not getattr(error, "partial", b""):
                        continue  # closed by the server while idle: send it once more
                    raise WireError(f"{type(error).__name__}: {error}") from error
                status, headers, content, cookies, keep = reply
                if keep:
                    self.idle.append((time.monotonic(), reader, writer))
                else:
                    writer.close()
                return status, headers, content, cookies
        raise AssertionError("unreachable")

    async def _connection(self) -> tuple[bool, asyncio.StreamReader, asyncio.StreamWriter]:
        now = time.monotonic()
        while self.idle:
            since, reader, writer = self.idle.pop()
            if now - since < self.keepalive_s and not reader.at_eof():
                return True, reader, writer
            writer.close()
        reader, writer = await asyncio.open_connection(self.host, self.port)
        return False, reader, writer

    async def aclose(self) -> None:
        for _, _, writer in self.idle:
            writer.close()
        self.idle.clear()


async def _read_reply(reader: asyncio.StreamReader) -> tuple[int, dict, bytes, list, bool]:
    head = await reader.readuntil(b"\r\n\r\n")
    lines = head.decode("latin-1").split("\r\n")
    version, status, *_ = lines[0].split(" ", 2)
    if not version.startswith("HTTP/1."):
        raise WireError(f"not an HTTP/1.x reply: {lines[0]!r}")
    headers: dict[str, str] = {}
    cookies: list[str] = []
    for line in lines[1:]:
        if not line:
            continue
        name, _, value = line.partition(":")
        name, value = name.strip().lower(), value.strip()
        if name == "set-cookie":
            cookies.append(value)
        headers[name] = value
    code = int(status)
    if "content-length" in headers:
        content = await reader.readexactly(int(headers["content-length"]))
    elif headers.get("transfer-encoding", "").lower() == "chunked":
        chunks = []
        while True:
            size = int((await reader.readuntil(b"\r\n")).split(b";")[0], 16)
            chunks.append(await reader.readexactly(size + 2))
            if size == 0:
                break
        content = b"".join(chunk[:-2] for chunk in chunks)
    elif code in (204, 304) or 100 <= code < 200:
        content = b""
    else:  # read to the end: the connection cannot be reused
        content = await reader.read()
        return code, headers, content, cookies, False
    keep = headers.get("connection", "").lower() != "close" and version == "HTTP/1.1"
    return code, headers, content, cookies, keep


class Client:
    """One participant's browser: its cookies and headers, over a shared `Pool`."""

    def __init__(self, pool: Pool, base_url: str, headers: dict[str, str] | None = None) -> None:
        self.pool = pool
        parts = urlsplit(base_url)
        self.scheme, self.host = parts.scheme, parts.hostname or "127.0.0.1"
        self.port = parts.port or 80
        self.headers = {"host": f"{self.host}:{self.port}", "accept": "*/*", **(headers or {})}
        self.cookies: dict[str, str] = {}

    async def get(self, path: str, params: dict | None = None, **kw: Any) -> Reply:
        return await self.request("GET", path, params=params, **kw)

    async def post(self, path: str, **kw: Any) -> Reply:
        return await self.request("POST", path, **kw)

    async def put(self, path: str, **kw: Any) -> Reply:
        return await self.request("PUT", path, **kw)

    async def request(
        self,
        method: str,
        path: str,
        params: dict | None = None,
        json: Any = None,
        data: dict | None = None,
        follow_redirects: bool = False,
    ) -> Reply:
        headers = dict(self.headers)
        body = b""
        if json is not None:
            body = json_.dumps(json, separators=(",", ":")).encode()
            headers["content-type"] = "application/json"
        elif data is not None:
            body = urlencode(data).encode()
            headers["content-type"] = "application/x-www-form-urlencoded"
        if params:
            path = f"{path}?{urlencode(params)}"
        for _ in range(10):
            if method != "GET" or body:
                headers["content-length"] = str(len(body))
            if self.cookies:
                headers["cookie"] = "; ".join(f"{k}={v}" for k, v in self.cookies.items())
            head = f"{method} {path} HTTP/1.1\r\n" + "".join(
                f"{name}: {value}\r\n" for name, value in headers.items()
            )
            status, reply_headers, content, cookies = await self.pool.request(
                (head + "\r\n").encode("latin-1"), body
            )
            for cookie in cookies:
                name, _, value = cookie.split(";", 1)[0].partition("=")
                self.cookies[name.strip()] = value.strip()
            location = reply_headers.get("location")
            if not (follow_redirects and status in (301, 302, 303, 307, 308) and location):
                url = Url(self.scheme, self.host, self.port, path.split("?", 1)[0])
                return Reply(status, reply_headers, content, url, cookies)
            target = urlsplit(urljoin(f"{self.scheme}://{self.host}:{self.port}{path}", location))
            path = target.path + (f"?{target.query}" if target.query else "")
            if status in (301, 302, 303):  # as browsers do: the form's POST becomes a GET
                method, body = "GET", b""
                headers.pop("content-type", None)
                headers.pop("content-length", None)
        raise WireError(f"more than 10 redirects from {path}")
