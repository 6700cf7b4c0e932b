"""Runs on an object store: prepared data read from s3:// (copied once into the cache) and a run folder written
to s3://, against a local S3 server (moto), with the rows of the same run on local paths."""
import json
import shutil
import socket

import pandas as pd
import pytest

from roblm import storage
from roblm.eval.config import EvalConfig, OptionError
from roblm.eval.execute import run_local
from tests.conftest import LAYOUTS, SAMPLE


@pytest.fixture
def s3(monkeypatch, tmp_path):
    moto_server = pytest.importorskip("moto.server")
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    server = moto_server.ThreadedMotoServer(ip_address="127.0.0.1", port=port, verbose=False)
    server.start()
    for k, v in {"AWS_ACCESS_KEY_ID": "test", "AWS_SECRET_ACCESS_KEY": "test", "AWS_DEFAULT_REGION": "us-east-1",
                 "AWS_REGION": "us-east-1", "AWS_ENDPOINT_URL": f"http://127.0.0.1:{port}",
                 "ROBLM_CACHE": str(tmp_path / "cache")}.items():
        monkeypatch.setenv(k, v)
    import boto3
    boto3.client("s3", endpoint_url=f"http://127.0.0.1:{port}").create_bucket(Bucket="roblm")
    yield "s3://roblm"
    server.stop()


def _upload(local_dir, uri):
    import pyarrow.fs as pafs
    fs, path = storage.filesystem(uri)
    pafs.copy_files(str(local_dir), path, source_filesystem=pafs.LocalFileSystem(), destination_filesystem=fs)


def test_run_reads_and_writes_an_object_store(s3, prepared_sample, tmp_path):
    _upload(prepared_sample, f"{s3}/prepared")
    kw = dict(alfred=str(SAMPLE), layouts=str(LAYOUTS), planner="expert", splits=("valid_seen",), shard_size=8)
    here = run_local(EvalConfig(data=str(prepared_sample), **kw), tmp_path, "here")
    cfg = EvalConfig(data=f"{s3}/prepared", **kw)
    assert cfg.data == f"{s3}/prepared" and cfg.hash() == here.config_hash   # the hash follows content, not place
    there = run_local(cfg, f"{s3}/results", "there")
    assert there.out == f"{s3}/results/there"
    names = storage.list_names(f"{s3}/results/there/samples", ".parquet")
    assert names == sorted(p.name for p in (tmp_path / "here" / "samples").glob("*.parquet"))
    summary = json.loads(storage.read_bytes(f"{s3}/results/there/summary.json"))
    assert summary["rows"] == here.summary["rows"] and summary["by_split"] == here.summary["by_split"]
    cols = ["split", "trial_id", "annotation", "generated", "success", "action_acc"]
    from roblm.eval.summary import read_samples
    remote = read_samples(f"{s3}/results/there").sort_values(cols[:3]).reset_index(drop=True)[cols]
    local = read_samples(tmp_path / "here").sort_values(cols[:3]).reset_index(drop=True)[cols]
    pd.testing.assert_frame_equal(remote, local)
    # a second attempt resumes: nothing left to run, one more line in runs.jsonl
    again = run_local(cfg, f"{s3}/results", "there", resume=True)
    assert again.shards == [] and storage.read_bytes(f"{s3}/results/there/runs.jsonl").count(b"\n") == 2
    # the data was copied into the cache once
    assert len(list((tmp_path / "cache" / "remote").iterdir())) == 1


def test_missing_object_is_an_option_error(s3):
    with pytest.raises(OptionError, match="--data: s3://roblm/nothing-here not found"):
        EvalConfig(data=f"{s3}/nothing-here", alfred=str(SAMPLE), layouts=str(LAYOUTS), planner="expert")


def test_local_paths_pass_through(tmp_path):
    assert storage.local(str(tmp_path)) == str(tmp_path) and not storage.is_uri(tmp_path)
    assert storage.is_uri("s3://b/k") and storage.is_uri("gs://b/k") and not storage.is_uri("file:///tmp/x")
    storage.write_bytes(tmp_path / "a" / "b.txt", b"x")
    assert storage.read_bytes(tmp_path / "a" / "b.txt") == b"x" and storage.list_names(tmp_path / "a") == ["b.txt"]
    shutil.rmtree(tmp_path / "a")
    assert storage.list_names(tmp_path / "a") == []
