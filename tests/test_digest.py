"""One content digest (roblm.digest): streamed, cached by size and mtime, the same for the run's hash, the LLM
planner's model identity and the response cache's key."""
from __future__ import annotations

import builtins
import os

from roblm.digest import content_digest, file_digest


class _Recorded:
    """A file whose reads are recorded (how many bytes each asked for)."""

    def __init__(self, f, reads: list):
        self.f, self.reads = f, reads

    def read(self, n=-1):
        self.reads.append(n)
        return self.f.read(n)

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.f.close()

    def __getattr__(self, name):
        return getattr(self.f, name)


def _opens(monkeypatch) -> list:
    """Every binary file opened for reading from now on: (path, the sizes its reads asked for)."""
    seen, real = [], builtins.open

    def recording(file, mode="r", *a, **kw):
        f = real(file, mode, *a, **kw)
        if mode == "rb":
            seen.append((os.fspath(file), []))
            return _Recorded(f, seen[-1][1])
        return f
    monkeypatch.setattr(builtins, "open", recording)
    return seen


def test_a_model_folder_is_read_once_in_chunks_and_changes_with_its_content(tmp_path, monkeypatch):
    from roblm.planners.llm.models import model_identity
    model = tmp_path / "model"
    model.mkdir()
    weights = model / "model.safetensors"
    weights.write_bytes(os.urandom(3 << 20))   # three 1 MiB chunks
    (model / "tokenizer.json").write_text("{}")
    opens = _opens(monkeypatch)
    first = model_identity(str(model))
    assert model_identity(str(model)) == first   # the second call reads nothing: cached by size and mtime
    assert first == content_digest(model, ("*.safetensors", "tokenizer*.json"))   # the run's hash has the same
    weights_reads = [reads for path, reads in opens if path == str(weights)]
    assert len(weights_reads) == 1                                        # read once
    assert all(0 < n <= 1 << 20 for n in weights_reads[0])                # in chunks, never whole
    monkeypatch.undo()
    weights.write_bytes(os.urandom(3 << 20))   # retrained into the same folder
    assert model_identity(str(model)) != first


def test_a_hub_id_or_a_servers_model_name_is_its_name(tmp_path):
    from roblm.planners.llm.models import model_identity
    assert model_identity("Qwen/Qwen2.5-0.5B-Instruct") == "Qwen/Qwen2.5-0.5B-Instruct"
    f = tmp_path / "a.txt"
    f.write_text("x")
    g = tmp_path / "b.txt"
    g.write_text("x")
    assert file_digest(f) == file_digest(g)   # content, not the name
