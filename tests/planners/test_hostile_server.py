"""The llm planner against a hostile OpenAI-compatible server on this machine: one that trickles its headers or its
body a byte at a time, sends 20 MB, redirects to another port, or never answers (and the run is interrupted). Each
case gives its rows, bounded in time, and the run stays resumable."""
from __future__ import annotations

import json
import os
import signal
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

import pandas as pd
import pytest

from roblm.eval.config import EvalConfig
from roblm.eval.execute import run_local
from tests.conftest import LAYOUTS, SAMPLE

ROOT = Path(__file__).resolve().parents[2]
PLAN = "1. GotoLocation(countertop)"


def _answer(text: str) -> bytes:   # (the fewshot template asks the chat API)
    return json.dumps({"choices": [{"message": {"content": text}, "finish_reason": "stop"}]}).encode()


class Hostile:
    """A raw-socket HTTP server on 127.0.0.1 doing `mode` to every request (as no well-behaved server would):
    ok, trickle-body, trickle-headers, big, hang, redirect:<code>:<url>. Requests seen are counted."""

    def __init__(self, mode: str = "ok"):
        self.mode, self.requests = mode, 0
        self.sock = socket.socket()
        self.sock.bind(("127.0.0.1", 0))
        self.sock.listen(64)
        self.port = self.sock.getsockname()[1]
        self.stop = threading.Event()
        threading.Thread(target=self._serve, daemon=True).start()

    @property
    def endpoint(self) -> str:
        return f"http://127.0.0.1:{self.port}/v1"

    def _serve(self):
        while not self.stop.is_set():
            try:
                conn, _ = self.sock.accept()
            except OSError:
                return
            threading.Thread(target=self._one, args=(conn,), daemon=True).start()

    def _read_request(self, f) -> bool:
        line = f.readline()
        if not line:
            return False
        length = 0
        while (h := f.readline()) not in (b"\r\n", b""):
            if h.lower().startswith(b"content-length:"):
                length = int(h.split(b":")[1])
        f.read(length)
        self.requests += 1
        return True

    def _one(self, conn):
        f = conn.makefile("rb")
        try:
            while self._read_request(f):
                self._respond(conn)
        except OSError:
            pass
        finally:
            conn.close()

    def _respond(self, conn):
        mode = self.mode
        if mode == "ok":
            body = _answer(PLAN)
            conn.sendall(b"HTTP/1.1 200 OK\r\nContent-Type: application/json\r\nContent-Length: %d\r\n\r\n" % len(body)
                         + body)
        elif mode == "trickle-body":   # the headers at once, then the body a byte a second
            body = _answer(PLAN)
            conn.sendall(b"HTTP/1.1 200 OK\r\nContent-Type: application/json\r\nContent-Length: %d\r\n\r\n" % len(body))
            for b in body:
                if self.stop.wait(1.0):
                    return
                conn.sendall(bytes([b]))
        elif mode == "trickle-headers":
            for b in b"HTTP/1.1 200 OK\r\nContent-Type: application/json\r\nX-Slow: " + b"a" * 10_000:
                if self.stop.wait(1.0):
                    return
                conn.sendall(bytes([b]))
        elif mode == "big":   # a 20 MB answer: a plan of 640,000 steps
            body = _answer(" ".join(f"{i}. GotoLocation(countertop)" for i in range(640_000)))
            assert 19e6 < len(body) < 22e6
            conn.sendall(b"HTTP/1.1 200 OK\r\nContent-Type: application/json\r\nContent-Length: %d\r\n\r\n" % len(body))
            conn.sendall(body)
        elif mode == "hang":
            self.stop.wait(600)
        elif mode.startswith("redirect:"):
            _, code, url = mode.split(":", 2)
            conn.sendall(b"HTTP/1.1 %s Moved\r\nLocation: %s\r\nContent-Length: 0\r\n\r\n" % (code.encode(), url.encode()))

    def close(self):
        self.stop.set()
        self.sock.close()


@pytest.fixture()
def hostile():
    made = []

    def make(mode="ok"):
        made.append(Hostile(mode))
        return made[-1]
    yield make
    for h in made:
        h.close()


def cfg(prepared, endpoint, n=3, **llm) -> EvalConfig:
    return EvalConfig(data=str(prepared), alfred=str(SAMPLE), layouts=str(LAYOUTS), planner="llm",
                      splits=("valid_seen",), max_samples=n, shard_size=8,
                      llm={"endpoint": endpoint, "llm_model": "m", "prompt_template": "fewshot", "shots": 0,
                           "llm_cache": "off", "max_retries": 0, "concurrency": 2} | llm)


def rows(run) -> pd.DataFrame:
    return pd.read_parquet(Path(run.out) / "samples")


@pytest.mark.parametrize("mode", ["trickle-body", "trickle-headers"])
def test_a_trickling_server_is_cut_off_at_the_deadline(hostile, mode, prepared_sample, tmp_path):
    h = hostile(mode)
    t0 = time.perf_counter()
    df = rows(run_local(cfg(prepared_sample, h.endpoint, request_timeout=3.0, max_retries=1), tmp_path, mode))
    wall = time.perf_counter() - t0
    assert len(df) == 3 and set(df.error_kind) == {"LLMRequestError"}
    assert all("no whole answer within --request-timeout 3 s" in e for e in df.error)
    assert h.requests == 6 and wall < 60   # each attempt ended at its 3 s, retried once: not 1 s per byte for ever


def test_a_20_mb_answer_is_one_error_row_at_once_and_a_long_plan_is_capped(hostile, prepared_sample, tmp_path):
    h = hostile("big")
    t0 = time.perf_counter()
    df = rows(run_local(cfg(prepared_sample, h.endpoint), tmp_path, "big"))
    assert time.perf_counter() - t0 < 60
    assert len(df) == 3 and set(df.error_kind) == {"LLMRequestError"}
    assert all("more than --max-answer-bytes 65536 bytes" in e for e in df.error)
    # read whole when allowed: the plan's length is capped before it is simulated
    t0 = time.perf_counter()
    df = rows(run_local(cfg(prepared_sample, h.endpoint, max_answer_bytes=30_000_000), tmp_path, "big-read"))
    assert time.perf_counter() - t0 < 180
    assert len(df) == 3 and set(df.error_kind) == {"PlanTooLong"}
    assert all("a plan of 640000 steps, more than --max-plan-steps 1000" in e for e in df.error)


def test_redirects_are_refused_by_default_and_followed_only_to_the_same_host(hostile, prepared_sample, tmp_path):
    other = hostile("ok")
    h = hostile(f"redirect:307:{other.endpoint}/chat/completions")
    df = rows(run_local(cfg(prepared_sample, h.endpoint), tmp_path, "r307"))
    assert len(df) == 3 and other.requests == 0   # the prompt never reached the other port
    assert all("HTTP 307" in e and f"redirected to {other.endpoint}/chat/completions" in e for e in df.error)
    df = rows(run_local(cfg(prepared_sample, h.endpoint, follow_redirects=True), tmp_path, "r307f"))
    assert other.requests == 0 and all("another host" in e for e in df.error)
    # to the same host, without the option: refused, saying how to follow it
    h.mode = f"redirect:302:http://127.0.0.1:{h.port}/v2/chat/completions"
    df = rows(run_local(cfg(prepared_sample, h.endpoint), tmp_path, "r302"))
    assert all("HTTP 302" in e and "--follow-redirects follows one to the same host" in e for e in df.error)


def test_a_redirect_to_the_same_host_is_followed_with_the_option(prepared_sample, tmp_path):
    h = Hostile("ok")
    seen = []
    orig = h._respond

    def respond(conn):   # the first request of each connection redirected to /v2 on the same host
        seen.append(1)
        if len(seen) % 2:
            conn.sendall(b"HTTP/1.1 302 Found\r\nLocation: /v2/chat/completions\r\nContent-Length: 0\r\n\r\n")
        else:
            orig(conn)
    h._respond = respond
    try:
        df = rows(run_local(cfg(prepared_sample, h.endpoint, follow_redirects=True, concurrency=1), tmp_path, "f"))
    finally:
        h.close()
    assert len(df) == 3 and df.error.isna().all() and h.requests == 6


def test_sigint_during_a_pending_request_ends_the_run_within_seconds_and_it_resumes(hostile, prepared_sample,
                                                                                   tmp_path):
    h = hostile("hang")
    args = [sys.executable, "-m", "roblm.cli", "evaluate", "--data", str(prepared_sample), "--alfred", str(SAMPLE),
            "--layouts", str(LAYOUTS), "--planner", "llm", "--llm-model", "m", "--prompt-template", "fewshot",
            "--shots", "0", "--llm-cache", "off", "--splits", "valid_seen", "--max-samples", "6", "--shard-size", "2",
            "--out", str(tmp_path / "int"), "--request-timeout", "300", "--max-retries", "4"]
    # SIGINT's default action restored in the child: a suite started in the background (`make test &`, nohup, a CI
    # step's shell without job control) ignores SIGINT, the child inherits that, and Python then keeps ignoring it
    p = subprocess.Popen(args + ["--endpoint", h.endpoint], cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                         text=True, env={**os.environ, "PYTHONFAULTHANDLER": "1"},   # (SIGABRT: every thread's stack)
                         preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    deadline = time.time() + 120
    while h.requests == 0 and time.time() < deadline and p.poll() is None:
        time.sleep(0.2)
    assert h.requests > 0, p.communicate()
    t0 = time.perf_counter()
    p.send_signal(signal.SIGINT)
    try:
        _, err = p.communicate(timeout=20)
    except subprocess.TimeoutExpired:   # where it waits, said: faulthandler prints each thread's stack on SIGABRT
        p.send_signal(signal.SIGABRT)
        try:
            err = p.communicate(timeout=20)[1]
        except subprocess.TimeoutExpired:
            p.kill()
            err = ""
        pytest.fail("still running 20 s after SIGINT; its threads:\n" + err[-8000:])
    assert p.returncode == 130 and "interrupted" in err and time.perf_counter() - t0 < 20
    ok = hostile("ok")
    r = subprocess.run(args + ["--endpoint", ok.endpoint, "--resume"], cwd=ROOT, capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    df = pd.read_parquet(tmp_path / "int" / "samples")
    assert len(df) == 6 and not df.duplicated(["trial_id", "annotation", "sample"]).any() and df.error.isna().all()
