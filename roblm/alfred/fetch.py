"""`roblm data fetch`: download the official ALFRED json archive and layouts, check them, unpack safely."""
from __future__ import annotations

import lzma
import os
import shutil
import tarfile
import tempfile
import urllib.request
import zipfile
import zlib
from dataclasses import dataclass
from pathlib import Path, PurePosixPath

from roblm.digest import sha256
from roblm.errors import UserError

# ALFRED's official download locations (alfred/data/download_data.sh and the alfred repo's layouts folder).
ALFRED_JSON_URL = "https://ai2-vision-alfred.s3-us-west-2.amazonaws.com/json_2.1.0.7z"
ALFRED_JSON_TAR_URL = "https://ai2-vision-alfred.s3-us-west-2.amazonaws.com/json_2.1.0.tar.xz"
LAYOUTS_URL = "https://github.com/askforalfred/alfred/archive/refs/heads/master.zip"


class FetchError(UserError):
    """A download or archive that failed its checks; names the URL or member."""


@dataclass
class FetchResult:
    json_root: Path
    layouts: Path
    files: int
    sha256: dict[str, str]


def download(url: str, dest: Path, progress: bool = True) -> Path:
    """Fetch `url` (http(s) or file://) to `dest` through `dest.part`: a download cut off resumes where it
    stopped (an HTTP Range request; a server that ignores it sends the whole file again); a finished `dest` is
    kept. A progress bar on stderr."""
    from roblm.progress import progress as bar_for
    if dest.is_file():
        return dest
    dest.parent.mkdir(parents=True, exist_ok=True)
    part = dest.with_suffix(dest.suffix + ".part")
    have = part.stat().st_size if part.is_file() else 0
    req = urllib.request.Request(url, headers={"Range": f"bytes={have}-"} if have else {})
    try:
        with urllib.request.urlopen(req, timeout=60) as r:
            resumed = have and getattr(r, "status", None) == 206
            size = r.headers.get("Content-Length")
            total = (int(size) + (have if resumed else 0)) if size else None
            with open(part, "ab" if resumed else "wb") as f, bar_for(
                    total=total, initial=have if resumed else 0, unit="B", unit_scale=True,
                    desc=dest.name, enabled=progress) as bar:
                for chunk in iter(lambda: r.read(1 << 20), b""):
                    f.write(chunk)
                    bar.update(len(chunk))
    except OSError as e:   # the part stays: the next call resumes from it
        kept = part.stat().st_size if part.is_file() else 0
        if not kept:
            part.unlink(missing_ok=True)
        raise FetchError(f"{url}: download failed: {e}" + (f" (run again to resume: {part} holds the {kept} bytes "
                                                             f"that arrived)" if kept else "")) from None
    if total is not None and part.stat().st_size != total:
        raise FetchError(f"{url}: got {part.stat().st_size} of {total} bytes (run again to resume)")
    part.replace(dest)
    return dest


def url_file_name(url: str) -> str:
    """The file a URL names (its path's last part, unquoted), checked as a file name in the download folder: a URL
    ending in `/`, `.` or `..`, or whose name holds a path separator, is a FetchError naming it."""
    from urllib.parse import unquote, urlsplit
    name = unquote(urlsplit(url).path.rsplit("/", 1)[-1])
    if name in ("", ".", "..") or "/" in name or "\\" in name or "\0" in name:
        raise FetchError(f"{url}: names no file (its path ends in {name or '/'!r}); give the archive's own URL")
    return name


def _safe_name(name: str, archive: Path | None = None) -> PurePosixPath:
    p = PurePosixPath(name)
    drive = bool(p.parts) and ":" in p.parts[0]
    if not name or p.is_absolute() or ".." in p.parts or name.startswith(("/", "\\")) or drive or "\\" in name:
        raise FetchError(f"{archive or 'archive'}: unsafe path in archive: {name!r}")
    return p


def _move_in(staged: Path, dest: Path) -> None:
    """What a whole archive unpacked into `staged` (beside `dest`), moved into `dest`, each top-level entry
    replacing the one of that name."""
    dest.mkdir(parents=True, exist_ok=True)
    for entry in staged.iterdir():
        target = dest / entry.name
        if target.is_dir() and not target.is_symlink():
            shutil.rmtree(target)
        elif target.exists() or target.is_symlink():
            target.unlink()
        os.replace(entry, target)


def _staging(dest: Path) -> Path:
    dest.parent.mkdir(parents=True, exist_ok=True)
    return Path(tempfile.mkdtemp(prefix=f".{dest.name}-unpacking-", dir=dest.parent))


def safe_extract_tar(archive: Path, dest: Path) -> int:
    """Unpack a tar archive, refusing absolute paths, `..`, links and device files: every member checked before
    anything is written, the whole archive unpacked beside `dest` and moved in only once it all came out."""
    try:
        with tarfile.open(archive, "r:*") as tf:
            members = tf.getmembers()
            for m in members:
                _safe_name(m.name, archive)
                if not (m.isfile() or m.isdir()):
                    raise FetchError(f"{archive}: refusing {m.name!r}: not a plain file or folder")
            staged = _staging(dest)
            try:
                # every member was checked above; the stdlib's own filter as well where it has one (Python >=
                # 3.11.4: Debian 12's 3.11.2 has none)
                extra = {"filter": "data"} if hasattr(tarfile, "data_filter") else {}
                tf.extractall(staged, members=members, **extra)
                _move_in(staged, dest)
            finally:
                shutil.rmtree(staged, ignore_errors=True)
    except (tarfile.TarError, EOFError, zlib.error, lzma.LZMAError, OSError) as e:
        raise FetchError(f"{archive}: not a readable tar archive ({type(e).__name__}: {e})") from None
    return sum(m.isfile() for m in members)


def safe_extract_zip(archive: Path, dest: Path, prefix: str = "") -> int:
    """Unpack the members of a zip under `prefix` (the part after it), refusing absolute paths and `..` in the whole
    name and in that part: every member checked before anything is written, then unpacked beside `dest` and moved in."""
    try:
        with zipfile.ZipFile(archive) as zf:
            plan = []
            for info in zf.infolist():
                _safe_name(info.filename, archive)
                if prefix and prefix not in info.filename:
                    continue
                rest = info.filename.split(prefix, 1)[1] if prefix else info.filename
                if info.is_dir() or not rest:
                    continue
                plan.append((info, _safe_name(rest, archive)))
            staged = _staging(dest)
            try:
                for info, rel in plan:
                    target = staged / rel
                    target.parent.mkdir(parents=True, exist_ok=True)
                    with zf.open(info) as src, open(target, "wb") as out:
                        shutil.copyfileobj(src, out)
                _move_in(staged, dest)
            finally:
                shutil.rmtree(staged, ignore_errors=True)
    except (zipfile.BadZipFile, zlib.error, EOFError, OSError) as e:
        raise FetchError(f"{archive}: not a readable zip archive ({type(e).__name__}: {e})") from None
    return len(plan)


OBJECT_TYPES_COLUMNS = ("ObjectType", "Scenes", "Actionable Properties", "Material Properties",
                        "Default Compatible Receptacles", "Contextual Interactions")


def _constants(text: str) -> dict:
    """The literal assignments of ALFRED's `gen/constants.py`, read without running it (ast: literals, and the
    `X['a'] = X['b']` / `del X['b']` edits the file makes to them)."""
    import ast
    env: dict = {}
    for node in ast.parse(text).body:
        try:
            if isinstance(node, ast.Assign) and len(node.targets) == 1:
                t = node.targets[0]
                if isinstance(t, ast.Name):
                    env[t.id] = ast.literal_eval(node.value)
                elif isinstance(t, ast.Subscript) and isinstance(t.value, ast.Name) and t.value.id in env:
                    v = node.value
                    src = (env[v.value.id][ast.literal_eval(v.slice)] if isinstance(v, ast.Subscript)
                           and isinstance(v.value, ast.Name) and v.value.id in env else ast.literal_eval(v))
                    env[t.value.id][ast.literal_eval(t.slice)] = src
            elif isinstance(node, ast.Delete):
                for t in node.targets:
                    if isinstance(t, ast.Subscript) and isinstance(t.value, ast.Name) and t.value.id in env:
                        env[t.value.id].pop(ast.literal_eval(t.slice), None)
        except (ValueError, TypeError, KeyError, SyntaxError):
            continue   # not a literal (computed from other names): not needed here
    return env


def object_types_from_alfred(constants_py: str) -> list[dict]:
    """An object-type table (the columns of AI2-THOR's `ai2thor_object_types.csv`) from ALFRED's own constants:
    receptacles and what each may hold (VAL_RECEPTACLE_OBJECTS), what can be picked up (whatever some receptacle
    may hold), openable classes, toggleable and sliceable types (VAL_ACTION_OBJECTS). For users without
    AI2-THOR's table: it names the types ALFRED's tasks use, with ALFRED's rules."""
    c = _constants(constants_py)
    holds: dict = c.get("VAL_RECEPTACLE_OBJECTS") or {}
    actions: dict = c.get("VAL_ACTION_OBJECTS") or {}
    if not holds or not c.get("OBJECTS"):
        raise FetchError("gen/constants.py: no OBJECTS / VAL_RECEPTACLE_OBJECTS (not ALFRED's constants?)")
    receptacles = set(holds) | set(c.get("RECEPTACLES", ()))
    held = set().union(*holds.values())
    openable = set(c.get("OPENABLE_CLASS_LIST", ()))
    rows = []
    for t in sorted(set(c["OBJECTS"]) | held | receptacles):
        props = [p for p, yes in (("Openable", t in openable), ("Pickupable", t in held),
                                  ("Receptacle", t in receptacles), ("Sliceable", t in actions.get("Sliceable", ())),
                                  ("Toggleable", t in actions.get("Toggleable", ()))) if yes]
        rows.append({"ObjectType": t, "Scenes": "", "Actionable Properties": ", ".join(props),
                     "Material Properties": "", "Contextual Interactions": "",
                     "Default Compatible Receptacles": ", ".join(sorted(r for r, objs in holds.items() if t in objs))})
    return rows


def write_object_types(rows: list[dict], path: Path) -> Path:
    import csv
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=OBJECT_TYPES_COLUMNS)
        w.writeheader()
        w.writerows(rows)
    return path


def fetch(dest: str | Path, json_url: str = ALFRED_JSON_TAR_URL, layouts_url: str = LAYOUTS_URL,
          expected_sha256: str | None = None, progress: bool = True) -> FetchResult:
    """Download, verify and unpack the trajectories into `dest/json_2.1.0` and the layouts into `dest/layouts`."""
    dest = Path(dest)
    names = url_file_name(json_url), url_file_name(layouts_url)   # both checked before anything is written
    archive = download(json_url, dest / "downloads" / names[0], progress)
    digest = sha256(archive)   # roblm.digest: streamed, cached per size and mtime
    if expected_sha256 and digest != expected_sha256:
        archive.unlink()   # a wrong file is not kept for the next try to trust
        raise FetchError(f"{json_url}: sha256 {digest} does not match expected {expected_sha256}")
    (archive.parent / f"{archive.name}.sha256").write_text(f"{digest}  {archive.name}\n")
    n = safe_extract_tar(archive, dest)
    json_root = dest / "json_2.1.0"
    if not json_root.is_dir() or not any(json_root.glob("*/*/*/traj_data.json")):
        raise FetchError(f"{json_url}: archive holds no json_2.1.0/<split>/<task>/<trial>/traj_data.json")
    lay = download(layouts_url, dest / "downloads" / names[1], progress)
    layouts = dest / "layouts"
    if zipfile.is_zipfile(lay):
        safe_extract_zip(lay, layouts, prefix="gen/layouts/")
        # ALFRED's PDDL domain (the Fast Downward baseline reads <alfred>/pddl/) is in the same repository
        safe_extract_zip(lay, dest / "pddl", prefix="gen/planner/domains/")
        types = dest / "ai2thor_object_types.csv"
        if not types.is_file():   # AI2-THOR's own table is not downloadable as a file: ALFRED's constants stand in
            with zipfile.ZipFile(lay) as zf:
                name = next((n for n in zf.namelist() if n.endswith("gen/constants.py")), None)
                if name is not None:
                    write_object_types(object_types_from_alfred(zf.read(name).decode("utf-8")), types)
    else:
        tmp = dest / "downloads" / "layouts_unpacked"
        safe_extract_tar(lay, tmp)
        found = next((p.parent for p in tmp.rglob("*-layout.npy")), None)
        if found is None:
            raise FetchError(f"{layouts_url}: no *-layout.npy files inside")
        shutil.copytree(found, layouts, dirs_exist_ok=True)
    if not any(layouts.glob("*-layout.npy")):
        raise FetchError(f"{layouts_url}: no FloorPlan*-layout.npy files unpacked into {layouts}")
    return FetchResult(json_root, layouts, n, {archive.name: digest})
