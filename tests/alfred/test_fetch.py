import io
import tarfile
import zipfile

import numpy as np
import pytest

from roblm.cli import main
from roblm.alfred.fetch import FetchError, fetch, safe_extract_tar
from tests.conftest import LAYOUTS, PLATE_TRIAL, SAMPLE


def _archives(tmp_path, evil: str | None = None):
    src = tmp_path / "src"
    src.mkdir()
    tar = src / "json_2.1.0.tar.xz"
    with tarfile.open(tar, "w:xz") as tf:
        tf.add(SAMPLE / "json_2.1.0" / PLATE_TRIAL, arcname=f"json_2.1.0/{PLATE_TRIAL}")
        if evil:
            info = tarfile.TarInfo(evil)
            info.size = 2
            tf.addfile(info, io.BytesIO(b"hi"))
    lay = src / "alfred-master.zip"
    with zipfile.ZipFile(lay, "w") as zf:
        for suffix in ("-layout.npy", "-openable.json", "-objects.json"):
            zf.write(LAYOUTS / f"FloorPlan7{suffix}", f"alfred-master/gen/layouts/FloorPlan7{suffix}")
        zf.write(LAYOUTS.parent / "pddl" / "PutTaskExtended_domain.pddl",
                 "alfred-master/gen/planner/domains/PutTaskExtended_domain.pddl")
        zf.writestr("alfred-master/gen/constants.py", CONSTANTS)
    return tar, lay


def test_fetch_from_local_archive(tmp_path):
    tar, lay = _archives(tmp_path)
    r = fetch(tmp_path / "data", tar.as_uri(), lay.as_uri())
    assert (r.json_root / PLATE_TRIAL / "traj_data.json").is_file()
    assert np.load(r.layouts / "FloorPlan7-layout.npy").shape == (268, 2)
    assert len(r.sha256["json_2.1.0.tar.xz"]) == 64
    assert (tmp_path / "data" / "pddl" / "PutTaskExtended_domain.pddl").is_file()   # the FD baseline's domain
    assert "Pickupable" in (tmp_path / "data" / "ai2thor_object_types.csv").read_text()  # from ALFRED's constants
    assert (tmp_path / "data" / "downloads" / "json_2.1.0.tar.xz.sha256").read_text().startswith(r.sha256["json_2.1.0.tar.xz"])
    with pytest.raises(FetchError, match="does not match"):
        fetch(tmp_path / "data2", tar.as_uri(), lay.as_uri(), expected_sha256="0" * 64)
    # The fetched folder works as --alfred for prepare.
    assert main(["prepare", "--alfred", str(tmp_path / "data"), "--out", str(tmp_path / "prep"), "--splits",
                 "valid_seen", "--object-types", str(LAYOUTS.parent / "ai2thor_object_types.csv"),
                 "--no-progress"]) == 0


@pytest.mark.parametrize("evil", ["../escape.txt", "/etc/evil.txt", "json_2.1.0/../../x"])
def test_unsafe_members_rejected(tmp_path, evil):
    tar, lay = _archives(tmp_path, evil)
    with pytest.raises(FetchError, match="unsafe path") as e:
        safe_extract_tar(tar, tmp_path / "out")
    assert str(e.value).startswith(f"{tar}: ") and repr(evil) in str(e.value)   # the archive and the member named
    assert not (tmp_path / "escape.txt").exists()


def test_bad_url(tmp_path):
    with pytest.raises(FetchError, match="download failed") as e:
        fetch(tmp_path, (tmp_path / "missing.tar.xz").as_uri())
    # nothing arrived: no part file is kept, and none is said to hold anything
    assert "resume" not in str(e.value) and not list(tmp_path.rglob("*.part"))


@pytest.mark.parametrize("url", ["http://127.0.0.1:9/alfred/..", "http://127.0.0.1:9/alfred/", "file:///tmp/a/%2F..",
                                 "http://127.0.0.1:9/.?x=1"])
def test_a_url_that_names_no_file_is_one_line_before_any_write(tmp_path, url):
    tar, lay = _archives(tmp_path)
    for args in ((url, lay.as_uri()), (tar.as_uri(), url)):   # the layouts' URL is checked before the json is fetched
        with pytest.raises(FetchError, match="names no file"):
            fetch(tmp_path / "data", *args)
        assert not (tmp_path / "data").exists()
    r = main(["data", "fetch", "--dest", str(tmp_path / "data"), "--json-url", url, "--no-progress"])
    assert r == 2 and not (tmp_path / "data").exists()


def test_cut_download_resumes_from_what_arrived(tmp_path):
    """A server that honours Range: the second call asks for the rest only and the file is whole."""
    import http.server
    import threading
    from roblm.alfred.fetch import download
    payload = bytes(range(256)) * 4000
    asked = []

    class Handler(http.server.BaseHTTPRequestHandler):
        def do_GET(self):
            rng = self.headers.get("Range")
            asked.append(rng)
            start = int(rng.split("=")[1].rstrip("-")) if rng else 0
            self.send_response(206 if rng else 200)
            self.send_header("Content-Length", str(len(payload) - start))
            self.end_headers()
            self.wfile.write(payload[start:])

        def log_message(self, *a):
            pass

    server = http.server.ThreadingHTTPServer(("127.0.0.1", 0), Handler)
    threading.Thread(target=server.serve_forever, daemon=True).start()
    try:
        dest = tmp_path / "a.bin"
        (tmp_path / "a.bin.part").write_bytes(payload[:1000])    # what an interrupted download left
        download(f"http://127.0.0.1:{server.server_port}/a.bin", dest, progress=False)
    finally:
        server.shutdown()
    assert asked == ["bytes=1000-"] and dest.read_bytes() == payload and not (tmp_path / "a.bin.part").exists()


CONSTANTS = '''
OBJECTS = ['Apple', 'Cabinet', 'CounterTop', 'DeskLamp', 'DiningTable', 'Fridge', 'Mug']
RECEPTACLES = {'Cabinet', 'CounterTop', 'Fridge', 'Mug', 'DiningTable'}
OPENABLE_CLASS_LIST = ['Fridge', 'Cabinet']
VAL_RECEPTACLE_OBJECTS = {'Fridge': {'Apple', 'Mug'}, 'TableTop': {'Apple', 'Mug'}, 'Mug': {'Spoon'},
                          'CounterTop': {'Apple', 'Mug', 'Spoon'}}
VAL_RECEPTACLE_OBJECTS['DiningTable'] = VAL_RECEPTACLE_OBJECTS['TableTop']
del VAL_RECEPTACLE_OBJECTS['TableTop']
NON_RECEPTACLES_SET = (set(OBJECTS) - set(VAL_RECEPTACLE_OBJECTS.keys()))
VAL_ACTION_OBJECTS = {'Toggleable': {'DeskLamp'}, 'Sliceable': {'Apple'}}
import os; os.system("echo never run")
'''


def test_object_types_from_alfreds_constants_read_without_running_them(tmp_path):
    from roblm.alfred.fetch import object_types_from_alfred, write_object_types
    from roblm.alfred.objects import ObjectTypes
    types = ObjectTypes.load(write_object_types(object_types_from_alfred(CONSTANTS), tmp_path / "types.csv"))
    assert types.get("Apple").has("Pickupable") and types.get("Apple").has("Sliceable")
    assert types.compatible("Apple", "DiningTable") and types.compatible("Mug", "Fridge")
    assert not types.compatible("Apple", "Cabinet") and types.get("TableTop") is None
    assert types.get("Fridge").has("Openable") and types.get("Fridge").has("Receptacle")
    assert not types.get("Fridge").has("Pickupable") and types.get("DeskLamp").has("Toggleable")
    assert types.get("Mug").has("Pickupable") and types.get("Mug").has("Receptacle")


@pytest.mark.parametrize("evil", ["alfred-master/gen/layouts//ESCAPE/escaped.txt", "alfred-master/gen/layouts/../x.txt",
                                  "../alfred-master/gen/layouts/x.txt"])
def test_a_zip_member_outside_the_layouts_is_refused_before_any_write(tmp_path, evil):
    """The part after the prefix is checked too (`layouts//abs/dir` is absolute once the prefix is cut), and every
    member before the first write: a refused archive leaves nothing, not even the members before the bad one."""
    from roblm.alfred.fetch import safe_extract_zip
    evil = evil.replace("ESCAPE", str(tmp_path / "abs").lstrip("/"))
    lay = tmp_path / "lay.zip"
    with zipfile.ZipFile(lay, "w") as zf:
        zf.write(LAYOUTS / "FloorPlan7-layout.npy", "alfred-master/gen/layouts/FloorPlan7-layout.npy")
        zf.writestr(evil, "hi")
    out = tmp_path / "out" / "layouts"
    with pytest.raises(FetchError, match="unsafe path") as e:
        safe_extract_zip(lay, out, prefix="gen/layouts/")
    assert str(lay) in str(e.value)
    assert not out.exists() and not (tmp_path / "abs").exists() and not (tmp_path / "x.txt").exists()
    assert [p for p in tmp_path.rglob("*") if p.is_file()] == [lay]   # no staging folder left either


@pytest.mark.parametrize("damage", [lambda b: b[: len(b) // 2], lambda b: b"not an archive at all" * 10])
def test_a_truncated_or_foreign_archive_is_one_error_naming_it(tmp_path, damage):
    tar, _ = _archives(tmp_path)
    bad = tmp_path / "bad.tar.xz"
    bad.write_bytes(damage(tar.read_bytes()))
    with pytest.raises(FetchError, match="not a readable tar archive") as e:
        safe_extract_tar(bad, tmp_path / "out")
    assert str(bad) in str(e.value) and not (tmp_path / "out").exists()
