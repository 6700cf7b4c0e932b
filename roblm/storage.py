"""Where runs read and write: local paths, or object stores (`s3://`, `gs://`, any URI pyarrow's filesystems take).

Inputs (prepared data, checkpoints) on a store are copied once per machine into a cache folder and read there;
outputs (a run folder) are written straight to the store, each file complete or absent, as local files are."""
from __future__ import annotations

import os
import re
import shutil
import uuid

from roblm.digest import text_digest
from roblm.errors import MissingInput
from pathlib import Path

_SCHEME = re.compile(r"^[a-zA-Z][a-zA-Z0-9+.-]+://")


_NAME = re.compile(r"[A-Za-z0-9][A-Za-z0-9._+=@:-]*")


def check_name(name: str, what: str) -> str:
    """A name that becomes one folder inside another (a run's id inside --out): one path part, no `..`, no
    separator, nothing absolute, so that what is written under it stays inside its parent."""
    if not isinstance(name, str) or not _NAME.fullmatch(name) or ".." in name or len(name) > 200:
        raise ValueError(f"{what} {name!r}: a name of letters, digits and . _ + = @ : - (one folder: no '/', no "
                         f"'..', not absolute)")
    return name


def is_uri(path: str | os.PathLike | None) -> bool:
    """A URI with a scheme other than file:// (s3://bucket/key, gs://bucket/key, ...)."""
    return path is not None and bool(_SCHEME.match(str(path))) and not str(path).startswith("file://")


def filesystem(uri: str):
    """pyarrow's filesystem for `uri` and the path inside it (credentials and endpoint from the usual places:
    AWS_* variables, ~/.aws, AWS_ENDPOINT_URL; GOOGLE_APPLICATION_CREDENTIALS)."""
    import pyarrow.fs as pafs
    return pafs.FileSystem.from_uri(str(uri))


def join(base: str | os.PathLike, *parts: str) -> str | Path:
    """`base/part/...` as a Path for local folders, as a URI for stores."""
    if is_uri(base):
        return "/".join([str(base).rstrip("/"), *parts])
    return Path(base).joinpath(*parts)


def _store_type(uri: str) -> str:
    """What a store holds at `uri`: NotFound, File or Directory (pyarrow's FileType names)."""
    fs, p = filesystem(uri)
    return fs.get_file_info(p).type.name


def exists(path: str | os.PathLike) -> bool:
    return Path(path).exists() if not is_uri(path) else _store_type(str(path)) != "NotFound"


def is_file(path: str | os.PathLike) -> bool:
    return Path(path).is_file() if not is_uri(path) else _store_type(str(path)) == "File"


def read_bytes(path: str | os.PathLike) -> bytes:
    if not is_uri(path):
        return Path(path).read_bytes()
    fs, p = filesystem(str(path))
    with fs.open_input_stream(p) as f:
        return f.read()


def write_bytes(path: str | os.PathLike, data: bytes) -> None:
    """Complete or absent, never half written: a temporary file then rename locally; one upload on a store
    (an object appears only once its upload completes)."""
    if is_uri(path):
        fs, p = filesystem(str(path))
        with fs.open_output_stream(p) as f:
            f.write(data)
        return
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.{uuid.uuid4().hex[:8]}.tmp")
    tmp.write_bytes(data)
    tmp.replace(path)


def list_names(folder: str | os.PathLike, suffix: str = "") -> list[str]:
    """Names of the files directly in `folder` ending in `suffix` (none if it does not exist)."""
    if not is_uri(folder):
        f = Path(folder)
        return sorted(p.name for p in f.iterdir() if p.is_file() and p.name.endswith(suffix)) if f.is_dir() else []
    import pyarrow.fs as pafs
    fs, p = filesystem(str(folder))
    infos = fs.get_file_info(pafs.FileSelector(p, allow_not_found=True))
    return sorted(i.base_name for i in infos if i.type == pafs.FileType.File and i.base_name.endswith(suffix))


def make_dirs(folder: str | os.PathLike) -> None:
    if is_uri(folder):   # stores have no folders: a key's prefix is enough
        return
    Path(folder).mkdir(parents=True, exist_ok=True)


def cache_root() -> Path:
    return Path(os.environ.get("ROBLM_CACHE") or Path.home() / ".cache" / "roblm")


def local(path: str | os.PathLike | None) -> str | None:
    """A local folder holding `path`'s files: `path` itself when local; a store's folder copied once into
    `<cache>/remote/<digest of the URI>` (ROBLM_CACHE, default ~/.cache/roblm), complete before it is used."""
    if path is None or not is_uri(path):
        return None if path is None else str(path)
    uri = str(path).rstrip("/")
    dest = cache_root() / "remote" / text_digest(uri, length=16)
    done = dest / ".roblm-complete"
    if done.is_file():
        return str(dest)
    import pyarrow.fs as pafs
    if not exists(uri):
        raise MissingInput(f"{uri}: not found")
    fs, p = filesystem(uri)
    tmp = dest.with_name(f"{dest.name}.{uuid.uuid4().hex[:8]}.part")
    tmp.mkdir(parents=True)
    try:
        pafs.copy_files(p, str(tmp), source_filesystem=fs, destination_filesystem=pafs.LocalFileSystem())
        (tmp / ".roblm-complete").write_text(uri + "\n")
        if dest.exists():   # another process on this machine finished first
            shutil.rmtree(tmp)
        else:
            tmp.rename(dest)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    return str(dest)


def read_parquet(path, **kw):
    """pandas.read_parquet, a missing or corrupt file said as a user's error naming it (roblm.errors)."""
    import pandas as pd
    from roblm.errors import CorruptFile
    try:
        return pd.read_parquet(path, **kw)
    except FileNotFoundError:
        raise
    except Exception as e:   # pyarrow's ArrowInvalid, OSError on a truncated file, ...
        import pyarrow as pa
        if isinstance(e, (pa.ArrowException, OSError)):
            raise CorruptFile(path, "Parquet file", e) from e
        raise


def parquet_file(path):
    """pyarrow's ParquetFile of a local file or a store's object, a corrupt one said as a user's error naming it."""
    import pyarrow as pa
    import pyarrow.parquet as pq
    from roblm.errors import CorruptFile
    try:
        return pq.ParquetFile(pa.BufferReader(read_bytes(path)) if is_uri(path) else path)
    except FileNotFoundError:
        raise
    except (pa.ArrowException, OSError) as e:   # ArrowInvalid, a truncated file, ...
        raise CorruptFile(path, "Parquet file", e) from e
