"""Real servers for the llm planner's tests and benchmarks: `transformers serve` on a checkpoint, llama-cpp-python's
server on a GGUF of it, and a fault-injecting proxy in front of one (429s, 500s, slow or broken answers, by a
script), all on 127.0.0.1."""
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

    health = "/health"
    name = "transformers serve"

    def start(self, timeout: float = 240) -> None:
        env = {**os.environ, "HF_HUB_OFFLINE": "1", "TRANSFORMERS_OFFLINE": "1", "OMP_NUM_THREADS": "1"}
        self.proc = subprocess.Popen(self.cmd, stdout=open(self.log, "ab"), stderr=subprocess.STDOUT, env=env,
                                     start_new_session=True)
        deadline = time.time() + timeout
        while time.time() < deadline:
            if self.proc.poll() is not None:
                raise RuntimeError(f"{self.name} exited {self.proc.returncode}: {self.log.read_text()[-3000:]}")
            try:
                if requests.get(f"http://127.0.0.1:{self.port}{self.health}", timeout=2).ok:
                    return
            except requests.RequestException:
                pass
            time.sleep(0.5)
        self.stop()
        raise RuntimeError(f"{self.name} not healthy within {timeout} s: {self.log.read_text()[-3000:]}")

    def stop(self) -> None:
        if self.proc is not None and self.proc.poll() is None:
            os.killpg(self.proc.pid, signal.SIGKILL)
            self.proc.wait(30)
        self.proc = None


class FaultProxy:
    """Forwards POSTs to `upstream` except where `script` (request index -> fault) says otherwise: ("status", code)
    answers that code (with `Retry-After: a` for ("status", code, a); a 429 without one: 0), ("slow", s) waits s seconds then forwards, ("garbage",) answers 200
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
                if fault[0] == "status":     # ("status", code[, Retry-After])
                    after = fault[2] if len(fault) > 2 else ("0" if fault[1] == 429 else None)
                    self._send(fault[1], b'{"error": "injected"}', {"Retry-After": str(after)} if after else {})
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


def write_gguf(checkpoint: Path, out: Path) -> Path:
    """A RobLM checkpoint (GPT-2, byte-level BPE) written as GGUF for llama.cpp, with the `gguf` package: tensors
    renamed by its GPT-2 map (Conv1D weights transposed to Linear's layout), the tokenizer's tokens and merges."""
    import gguf
    import numpy as np
    from safetensors.numpy import load_file
    cfg = json.loads((Path(checkpoint) / "config.json").read_text())
    tok = json.loads((Path(checkpoint) / "tokenizer.json").read_text())
    w = gguf.GGUFWriter(str(out), "gpt2")
    w.add_context_length(cfg["n_positions"])
    w.add_embedding_length(cfg["n_embd"])
    w.add_feed_forward_length(cfg.get("n_inner") or 4 * cfg["n_embd"])
    w.add_block_count(cfg["n_layer"])
    w.add_head_count(cfg["n_head"])
    w.add_layer_norm_eps(cfg["layer_norm_epsilon"])
    w.add_file_type(gguf.LlamaFileType.ALL_F32)
    vocab = tok["model"]["vocab"]
    added = {a["content"]: a["id"] for a in tok.get("added_tokens", [])}
    n = max(list(vocab.values()) + list(added.values())) + 1
    tokens, types = [""] * n, [gguf.TokenType.NORMAL] * n
    for t, i in vocab.items():
        tokens[i] = t
    for t, i in added.items():
        tokens[i], types[i] = t, gguf.TokenType.CONTROL
    merges = [m if isinstance(m, str) else " ".join(m) for m in tok["model"]["merges"]]
    w.add_tokenizer_model("gpt2")
    w.add_tokenizer_pre("default")
    w.add_token_list(tokens)
    w.add_token_types(types)
    w.add_token_merges(merges)
    for name, key in (("bos_token_id", w.add_bos_token_id), ("eos_token_id", w.add_eos_token_id),
                      ("pad_token_id", w.add_pad_token_id)):
        if cfg.get(name) is not None:
            key(cfg[name])
    w.add_add_bos_token(False)
    names = gguf.get_tensor_name_map(gguf.MODEL_ARCH.GPT2, cfg["n_layer"])
    tensors = load_file(str(Path(checkpoint) / "model.safetensors"))
    for name, t in sorted(tensors.items()):
        if name.endswith((".attn.bias", ".attn.masked_bias")):
            continue
        base, _, kind = name.rpartition(".")
        new = names.get_name(base if base.startswith(("transformer", "lm_head")) else f"transformer.{base}")
        if new is None:
            raise ValueError(f"{checkpoint}: tensor {name} has no GGUF name")
        if name.endswith((".attn.c_attn.weight", ".attn.c_proj.weight", ".mlp.c_fc.weight", ".mlp.c_proj.weight")):
            t = t.T
        w.add_tensor(f"{new}.{kind}", np.ascontiguousarray(t.astype(np.float32)))
    if not any(k.startswith("lm_head") for k in tensors):   # tied: the output is the token embedding
        wte = next(v for k, v in tensors.items() if k.endswith("wte.weight"))
        w.add_tensor("output.weight", np.ascontiguousarray(wte.astype(np.float32)))
    w.write_header_to_file()
    w.write_kv_data_to_file()
    w.write_tensors_to_file()
    w.close()
    return out


class LlamaServed(Served):
    """llama-cpp-python's OpenAI-compatible server on a GGUF file, on 127.0.0.1 (it enforces `response_format`'s
    JSON schema through its grammar)."""

    health = "/v1/models"
    name = "llama_cpp.server"

    def __init__(self, gguf_path: Path, log: Path, alias: str = "roblm"):
        super().__init__(gguf_path, log)
        self.cmd = [sys.executable, "-m", "llama_cpp.server", "--model", str(gguf_path), "--model_alias", alias,
                    "--host", "127.0.0.1", "--port", str(self.port), "--n_ctx", "2048", "--n_threads", "1",
                    "--verbose", "False"]

