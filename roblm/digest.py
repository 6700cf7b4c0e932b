"""One content digest for every input whose content decides a result (checkpoints, data, layouts, plans files, LLM
folders): sha256 of the bytes, streamed, cached per file by path, size and mtime; and the digest of a text (a
configuration's, a prompt's, a URI's), the one place roblm hashes anything."""
from __future__ import annotations

import hashlib
import os
from pathlib import Path

_DIGESTS: dict = {}


def text_digest(text: str, algorithm: str = "sha256", length: int | None = None) -> str:
    """The hex digest of a text's UTF-8 bytes (`length`: its first characters). Run hashes are sha1's first 12, as
    they have always been, so a configuration keeps its run folder."""
    return hashlib.new(algorithm, text.encode()).hexdigest()[:length]


def file_digest(path: str | os.PathLike) -> str:
    """sha256 of one file's bytes (not its name)."""
    return sha256(path)[:16]


def sha256(path: str | os.PathLike) -> str:
    """A file's sha256 (hex), streamed, cached per path, size and mtime."""
    f = Path(path)
    st = f.stat()
    key = (str(f.resolve()), st.st_size, st.st_mtime_ns)
    if key not in _DIGESTS:
        d = hashlib.sha256()
        with open(f, "rb") as fh:
            for chunk in iter(lambda: fh.read(1 << 20), b""):
                d.update(chunk)
        _DIGESTS[key] = d.hexdigest()
    return _DIGESTS[key]


def content_digest(folder: str | os.PathLike, patterns) -> str:
    """sha256 over the files of `folder` matching `patterns` (names and bytes), cached per file size and mtime."""
    files = sorted({f for p in patterns for f in Path(folder).glob(p) if f.is_file()})
    h = hashlib.sha256()
    for f in files:
        h.update(str(f.relative_to(folder)).encode() + b"\0" + sha256(f).encode())
    return h.hexdigest()[:16]


