"""Real servers for the llm planner's tests: `transformers serve` on a checkpoint, and a fault-injecting proxy in
front of it (429s, 500s, slow or broken answers, by a script), both on 127.0.0.1."""
from __future__ import annotations

import json
import os
import signal
import socket
import subprocess
import sys
import threading
import time
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from pathlib import Path

import requests


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class Served:
    """`transformers serve <checkpoint>` on 127.0.0.1: started, stopped (SIGKILL: a server that dies) and started
    again on the same port."""

    def __init__(self, checkpoint: Path, log: Path):
        self.checkpoint, self.log, self.port = str(checkpoint), log, free_port()
        self.proc: subprocess.Popen | None = None
        exe = Path(sys.executable).parent / "transformers"
        self.cmd = [str(exe), "serve", self.checkpoint, "--host", "127.0.0.1", "--port", str(self.port),
                    "--device", "cpu", "--log-level", "warning"]

    @property
    def endpoint(self) -> str:
        return f"http://127.0.0.1:{self.port}/v1"

    def start(self, timeout: float = 240) -> None:
        env = {**os.environ, "HF_HUB_OFFLINE": "1", "TRANSFORMERS_OFFLINE": "1", "OMP_NUM_THREADS": "1"}
        self.proc = subprocess.Popen(self.cmd, stdout=open(self.log, "ab"), stderr=subprocess.STDOUT, env=env,
                                     start_new_session=True)
        deadline = time.time() + timeout
        while time.time() < deadline:
            if self.proc.poll() is not None:
                raise RuntimeError(f"transformers serve exited {self.proc.returncode}: {self.log.read_text()[-3000:]}")
            try:
                if requests.get(f"http://127.0.0.1:{self.port}/health", timeout=2).ok:
                    return
            except requests.RequestException:
                pass
            time.sleep(0.5)
        self.stop()
        raise RuntimeError(f"transformers serve not healthy within {timeout} s: {self.log.read_text()[-3000:]}")

    def stop(self) -> None:
        if self.proc is not None and self.proc.poll() is None:
            os.killpg(self.proc.pid, signal.SIGKILL)
            self.proc.wait(30)
        self.proc = None


class FaultProxy:
    """Forwards POSTs to `upstream` except where `script` (request index -> fault) says otherwise: ("status", code)
    answers that code (429 with Retry-After: 0), ("slow", s) waits s seconds then forwards, ("garbage",) answers 200
    with a body that is not JSON. Every request's body is kept in `bodies`."""

    def __init__(self, upstream: str, script: dict[int, tuple]):
        self.upstream, self.script = upstream.rstrip("/"), script
        self.bodies: list[dict] = []
        self.auth: list[str | None] = []      # each request's Authorization header
        self.lock = threading.Lock()
        proxy = self

        class Handler(BaseHTTPRequestHandler):
            def log_message(self, *a):
                pass

            def do_POST(self):
                body = self.rfile.read(int(self.headers.get("Content-Length", 0)))
                with proxy.lock:
                    i = len(proxy.bodies)
                    proxy.bodies.append(json.loads(body))
                    proxy.auth.append(self.headers.get("Authorization"))
                fault = proxy.script.get(i, ("pass",))
                if fault[0] == "status":
                    self._send(fault[1], b'{"error": "injected"}', {"Retry-After": "0"} if fault[1] == 429 else {})
                    return
                if fault[0] == "garbage":
                    self._send(200, b"<html>not json</html>")
                    return
                if fault[0] == "slow":
                    time.sleep(fault[1])
                try:
                    r = requests.post(proxy.upstream + self.path.removeprefix("/v1"), data=body, timeout=120,
                                      headers={"Content-Type": "application/json"})
                    self._send(r.status_code, r.content)
                except (requests.RequestException, BrokenPipeError):
                    try:
                        self._send(502, b'{"error": "upstream"}')
                    except OSError:
                        pass

            def _send(self, code: int, payload: bytes, headers: dict | None = None):
                try:
                    self.send_response(code)
                    self.send_header("Content-Type", "application/json")
                    self.send_header("Content-Length", str(len(payload)))
                    for k, v in (headers or {}).items():
                        self.send_header(k, v)
                    self.end_headers()
                    self.wfile.write(payload)
                except (BrokenPipeError, ConnectionResetError):   # the client gave up (its time-out)
                    pass

        self.httpd = ThreadingHTTPServer(("127.0.0.1", 0), Handler)
        self.httpd.daemon_threads = True
        self.thread = threading.Thread(target=self.httpd.serve_forever, daemon=True)

    @property
    def endpoint(self) -> str:
        return f"http://127.0.0.1:{self.httpd.server_address[1]}/v1"

    def __enter__(self):
        self.thread.start()
        return self

    def __exit__(self, *exc):
        self.httpd.shutdown()
        self.httpd.server_close()
