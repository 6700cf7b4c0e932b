"""A credential given in `--endpoint` (http://user:TOKEN@host/v1) reaches the server and no file: a real HTTP server on
this machine checks the Basic credential it was sent; the run folder, answered or not, never holds the token."""
from __future__ import annotations

import base64
import json
import threading
from dataclasses import asdict
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from pathlib import Path

import pandas as pd
import pytest

from roblm.eval.config import EvalConfig
from roblm.eval.execute import run_local
from roblm.planners.llm.options import LLMOptions, redact_url
from tests.conftest import LAYOUTS, SAMPLE
from benchmarks.servers import free_port

CANARY = "s3cr3t-CANARY-7f9d"


@pytest.fixture()
def server():
    """An OpenAI-compatible server that answers every prompt with the same plan and notes who asked."""
    seen: list[str] = []

    class Handler(BaseHTTPRequestHandler):
        def log_message(self, *a):
            pass

        def do_POST(self):
            seen.append(self.headers.get("Authorization", ""))
            self.rfile.read(int(self.headers.get("Content-Length", 0)))
            body = json.dumps({"choices": [{"message": {"content": "1. GotoLocation(countertop)"},
                                            "text": "1. GotoLocation(countertop)", "finish_reason": "stop"}]})
            self.send_response(200)
            self.send_header("Content-Type", "application/json")
            self.end_headers()
            self.wfile.write(body.encode())

    port = free_port()
    httpd = ThreadingHTTPServer(("127.0.0.1", port), Handler)
    threading.Thread(target=httpd.serve_forever, daemon=True).start()
    yield port, seen
    httpd.shutdown()


def test_redact_url():
    assert redact_url(f"http://alice:{CANARY}@127.0.0.1:8000/v1") == "http://alice:***@127.0.0.1:8000/v1"
    assert redact_url("https://api.example.com/v1") == "https://api.example.com/v1"
    o = LLMOptions(endpoint=f"http://alice:{CANARY}@h:1/v1", llm_model="m", prompt_template="fewshot")
    assert CANARY not in repr(asdict(o)) and o.endpoint == "http://alice:***@h:1/v1"
    assert o.endpoint_url == f"http://alice:{CANARY}@h:1/v1"


@pytest.mark.parametrize("reachable", [True, False])
def test_no_credential_from_the_endpoint_in_any_file(server, reachable, prepared_sample, tmp_path):
    port, seen = server
    endpoint = f"http://alice:{CANARY}@127.0.0.1:{port if reachable else free_port()}/v1"
    cfg = EvalConfig(data=str(prepared_sample), alfred=str(SAMPLE), layouts=str(LAYOUTS), planner="llm",
                     splits=("valid_seen",), max_samples=3, llm={"endpoint": endpoint, "llm_model": "m",
                                                               "prompt_template": "fewshot", "llm_cache": "off",
                                                               "max_retries": 0})
    run = Path(run_local(cfg, tmp_path, "secret").out)
    if reachable:   # the credential was sent, as HTTP Basic authentication
        assert seen and set(seen) == {"Basic " + base64.b64encode(f"alice:{CANARY}".encode()).decode()}
    files = [f for f in run.rglob("*") if f.is_file()]
    # every file's bytes, and every Parquet file's values as text (its pages may be compressed)
    text = "".join(f.read_bytes().decode("latin-1") for f in files) + "".join(
        pd.read_parquet(f).to_json() for f in files if f.suffix == ".parquet")
    assert files and CANARY not in text and "alice:***@" in text
