"""The campaign engine: every set, Parquet output pandas (and polars) open, crash-safe chunks
and --resume after kill -9, refused resumes, write failures, --ids, the Dask executor."""

import errno
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pyarrow.parquet as pq
import pytest

from aamverify.cli import main
from aamverify.flight.kinds import scenario_row, setup_of
from aamverify.model import load_model

ROOT = Path(__file__).resolve().parents[1]


def _run(capsys, *argv):
    code = main(["campaign", "run", "--workers", "1", *argv])
    return code, capsys.readouterr()


def _tree(folder: Path) -> dict:
    return {str(p.relative_to(folder)): p.read_bytes() for p in sorted(folder.rglob("*"))
            if p.is_file()}


@pytest.fixture(scope="module")
def collab_run(tmp_path_factory):
    """A small uninterrupted collab_u run, both formats."""
    out = tmp_path_factory.mktemp("c") / "camp"
    assert main(["campaign", "run", "--set", "collab_u", "--limit", "40", "--workers", "1",
                 "--format", "both", "--out", str(out)]) == 0
    return out


def test_parquet_is_typed_and_opens_in_pandas_and_polars(collab_run):
    import pandas as pd

    setup = setup_of(load_model(None), "collab_u")
    df = pd.read_parquet(collab_run / "scenarios.parquet")
    assert list(df.columns) == list(setup.columns) and len(df) == 40
    assert str(df["scenario"].dtype) == "int64" and str(df["timeout"].dtype) == "bool"
    assert str(df["hmd_m"].dtype) == "float64" and set(df["status"]) == {"ok"}
    row = scenario_row(setup, 7)  # the table holds exactly the rows the library computes
    got = df[df["scenario"] == 7].iloc[0].tolist()
    assert [type(v)(g) if not isinstance(v, str) else g for v, g in zip(row, got,
                                                                        strict=True)] == list(row)
    meta = pq.read_schema(collab_run / "scenarios.parquet").metadata
    assert meta[b"aamverify.model_sha256"].decode() == json.loads(
        (collab_run / "campaign.json").read_text())["model_sha256"]
    assert meta[b"aamverify.code_version"].startswith(b"0.1.0+src.")
    polars = pytest.importorskip("polars")
    pl = polars.read_parquet(collab_run / "scenarios.parquet")
    assert pl.shape == df.shape and pl["hmd_m"].to_list() == df["hmd_m"].tolist()


def test_csv_option_matches_the_parquet(collab_run):
    import pandas as pd

    csv = pd.read_csv(collab_run / "scenarios.csv")
    par = pd.read_parquet(collab_run / "scenarios.parquet")
    assert list(csv.columns) == list(par.columns)
    assert (csv["hmd_m"] - par["hmd_m"]).abs().max() <= 0.0005
    assert csv["timeout"].tolist() == par["timeout"].astype(int).tolist()
    summary = json.loads((collab_run / "summary.json").read_text())
    assert summary["scenarios"] == 40 and summary["cells"]["status"] == {"ok": 40}
    assert summary["hmd_min_m"] == pytest.approx(par["hmd_m"].min())
    assert summary["coverage"] == "first 40 of 122415 in id order"
    assert summary["cpu_time_s"] > 0 and summary["wall_time_s"] > 0


def _campaign(out: Path, *extra: str) -> subprocess.Popen:
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    return subprocess.Popen(
        [sys.executable, "-m", "aamverify", "campaign", "run", "--set", "collab_u", "--sample",
         str(N_KILL), "--seed", "3", "--workers", "2", "--checkpoint-s", "0.2", "--out", str(out),
         *extra], cwd=ROOT, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
        start_new_session=True)


N_KILL = 2000  # a few seconds of work, so that even a fast machine is killed mid-run


@pytest.mark.slow  # three real campaigns per case (~20 s idle): CI runs it, the edit loop not
@pytest.mark.parametrize("chunks_before_kill", [1, 2, 5])
def test_resume_after_kill_9_gives_the_uninterrupted_rows(tmp_path, chunks_before_kill):
    """kill -9 the whole process group of a real campaign once it has committed some chunks;
    --resume then finishes with exactly (bit for bit) the file of an uninterrupted run."""
    killed = tmp_path / "killed"
    proc = _campaign(killed)
    deadline = time.monotonic() + 300
    while time.monotonic() < deadline and proc.poll() is None:
        if len(list((killed / "chunks").glob("part-*.parquet"))) >= chunks_before_kill:
            break
        time.sleep(0.05)
    assert proc.poll() is None, "the campaign ended before it could be killed"
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait(timeout=30)
    assert not (killed / "scenarios.parquet").exists()
    kept = len(list((killed / "chunks").glob("part-*.parquet")))
    assert kept >= chunks_before_kill
    resumed = _campaign(killed, "--resume", "--json")
    out, err = resumed.communicate(timeout=600)
    assert resumed.returncode == 0, err
    summary = json.loads(out)
    assert 0 < summary["rows_resumed"] <= N_KILL  # all: killed before the final write
    assert summary["rows_this_run"] == N_KILL - summary["rows_resumed"]
    whole = tmp_path / "whole"  # uninterrupted, in this process
    assert main(["campaign", "run", "--set", "collab_u", "--sample", str(N_KILL), "--seed", "3",
                 "--workers", "1", "--out", str(whole)]) == 0
    assert (killed / "scenarios.parquet").read_bytes() == (whole / "scenarios.parquet"
                                                          ).read_bytes()
    table = pq.read_table(killed / "scenarios.parquet")
    ids = table.column("scenario").to_pylist()
    assert len(ids) == len(set(ids)) == N_KILL and ids == sorted(ids)


def test_resume_of_another_campaign_is_refused_and_nothing_changes(tmp_path, capsys,
                                                                  monkeypatch):
    out = tmp_path / "camp"
    code, _ = _run(capsys, "--set", "collab_u", "--limit", "5", "--out", str(out))
    assert code == 0
    before = _tree(out)
    other_model = tmp_path / "paper-copy.toml"
    other_model.write_text((ROOT / "models" / "paper.toml").read_text() + "\n# edited\n")
    for argv, fragment in [
        (["--set", "strategic_u", "--limit", "5"], "(set 'collab_u', this run 'strategic_u')"),
        (["--set", "collab_u", "--limit", "6"], "coverage"),
        (["--set", "collab_u", "--limit", "5", "--model", str(other_model)], "paper-copy.toml"),
        (["--set", "collab_u", "--limit", "5", "--protocol", "models/collaborative.toml"],
         "protocol"),
    ]:
        code, cap = _run(capsys, *argv, "--resume", "--out", str(out))
        assert code == 2 and fragment in cap.err, cap.err
        assert len(cap.err.strip().splitlines()) == 1 and "Traceback" not in cap.err
    monkeypatch.setattr("aamverify.campaign.engine.code_version", lambda: "9.9.9+src.other")
    code, cap = _run(capsys, "--set", "collab_u", "--limit", "5", "--resume", "--out", str(out))
    assert code == 2 and "code_version" in cap.err
    code, cap = _run(capsys, "--set", "collab_u", "--limit", "5", "--out", str(out))
    assert code == 2 and "holds a campaign already" in cap.err  # no --resume: refused too
    assert _tree(out) == before


def test_resume_refuses_rows_that_no_longer_fly_bit_for_bit(tmp_path, capsys, monkeypatch):
    """Another machine's arithmetic (one ulp of HMD in one committed scenario) is found by the
    resume's spot check before anything runs, and nothing changes."""
    import math

    import aamverify.campaign.engine as campaign

    out = tmp_path / "camp"
    assert _run(capsys, "--set", "collab_u", "--limit", "9", "--out", str(out))[0] == 0
    before = _tree(out)
    manifest = json.loads((out / "campaign.json").read_text())
    assert manifest["libraries"]["numpy"] and "python" in manifest["libraries"]
    real = campaign.scenario_row
    hmd = setup_of(load_model(None), "collab_u").columns.index("hmd_m")

    def drifted(setup, sid):
        row = list(real(setup, sid))
        if sid == 4:  # the middle committed id of 0..8
            row[hmd] = math.nextafter(row[hmd], math.inf)
        return tuple(row)

    monkeypatch.setattr(campaign, "scenario_row", drifted)
    code, cap = _run(capsys, "--set", "collab_u", "--limit", "9", "--resume", "--out", str(out))
    assert code == 2 and "scenario 4 flies differently" in cap.err and "hmd_m" in cap.err
    assert len(cap.err.strip().splitlines()) == 1 and "Traceback" not in cap.err
    assert _tree(out) == before
    monkeypatch.setattr(campaign, "scenario_row", real)
    code, cap = _run(capsys, "--set", "collab_u", "--limit", "9", "--resume", "--out", str(out))
    assert code == 0


def test_resume_of_a_finished_campaign_rewrites_the_same_table(tmp_path, capsys):
    out = tmp_path / "camp"
    assert _run(capsys, "--set", "strategic_u", "--limit", "4", "--out", str(out))[0] == 0
    first = (out / "scenarios.parquet").read_bytes()
    code, cap = _run(capsys, "--set", "strategic_u", "--limit", "4", "--resume", "--json",
                     "--out", str(out))
    assert code == 0 and json.loads(cap.out)["rows_this_run"] == 0
    assert (out / "scenarios.parquet").read_bytes() == first


def test_full_disk_gives_one_line_and_keeps_committed_rows(tmp_path, capsys, monkeypatch):
    import aamverify.campaign.store as store

    real = store.Store.commit
    calls = []

    def failing(self, rows, cpu_s):
        calls.append(len(rows))
        if len(calls) > 1:
            raise store.InputError(f"--out {self.dir}: writing results failed (No space left "
                                   "on device); the rows committed before are kept, --resume "
                                   "continues")
        real(self, rows, cpu_s)

    monkeypatch.setattr(store.Store, "commit", failing)
    out = tmp_path / "camp"
    code, cap = _run(capsys, "--set", "collab_u", "--limit", "80", "--batch", "8",
                     "--checkpoint-s", "0.0001", "--out", str(out))
    assert code == 2 and "No space left on device" in cap.err
    assert len(cap.err.strip().splitlines()) == 1
    assert len(list((out / "chunks").glob("part-*.parquet"))) == 1
    assert not list(out.rglob("*.partial"))


@pytest.mark.parametrize("code, text", [(errno.ENOSPC, "No space left on device"),
                                        (errno.EROFS, "Read-only file system")])
def test_commit_turns_an_os_error_into_one_input_error(tmp_path, monkeypatch, code, text):
    """A full disk, or a folder that became read-only (root ignores chmod, so simulated)."""
    import aamverify.campaign.store as store

    setup = setup_of(load_model(None), "collab_u")
    s = store.Store(tmp_path / "c", {"set": "collab_u"}, setup.columns, resume=False)

    def full(*args, **kwargs):
        raise OSError(code, text)

    monkeypatch.setattr("pyarrow.parquet.write_table", full)
    with pytest.raises(store.InputError, match=text):
        s.commit([scenario_row(setup, 0)], 0.1)
    assert not list((tmp_path / "c" / "chunks").iterdir())


def test_read_only_folder_one_line(tmp_path, capsys, monkeypatch):
    ro = tmp_path / "ro"
    ro.mkdir()
    ro.chmod(0o500)
    if os.geteuid() == 0:  # root writes into read-only folders: refuse the write as the OS would
        real = Path.write_text

        def refuse(self, *args, **kwargs):
            if self.parent == ro:
                raise PermissionError(13, "Permission denied", str(self))
            return real(self, *args, **kwargs)

        monkeypatch.setattr(Path, "write_text", refuse)
    code, cap = _run(capsys, "--set", "collab_u", "--limit", "2", "--out", str(ro))
    assert code == 2 and "cannot write there" in cap.err
    assert len(cap.err.strip().splitlines()) == 1


def test_ids_file_and_its_errors(tmp_path, capsys):
    ids = tmp_path / "ids.txt"
    ids.write_text("17\n3\n122414\n")
    out = tmp_path / "camp"
    code, _ = _run(capsys, "--set", "strategic_u", "--ids", str(ids), "--out", str(out))
    assert code == 0
    assert pq.read_table(out / "scenarios.parquet").column("scenario").to_pylist() == [
        3, 17, 122414]
    for text, fragment in [("1\nx\n", "'x' is not an integer"), ("122415\n", "out of range"),
                           ("4\n4\n", "listed twice"), ("", "no ids")]:
        ids.write_text(text)
        code, cap = _run(capsys, "--set", "strategic_u", "--ids", str(ids), "--out",
                         str(tmp_path / "bad"))
        assert code == 2 and fragment in cap.err and len(cap.err.strip().splitlines()) == 1
        assert not (tmp_path / "bad").exists()


@pytest.mark.parametrize("argv, fragment", [
    (["--set", "daa_rec1.00nmi", "--dthr-nmi", "0.5"], "--dthr-nmi"),
    (["--set", "strategic_u", "--dthr-nmi", "1.0"], "flies no DAA"),
    (["--set", "collab_u", "--executor", "dask"], "needs --scheduler"),
    (["--set", "collab_u", "--scheduler", "tcp://x:1"], "only with --executor dask"),
    (["--set", "collab_u", "--protocol", "/no/such.toml"], "/no/such.toml"),
])
def test_campaign_set_errors_one_line(tmp_path, capsys, argv, fragment):
    out = tmp_path / "out"
    code, cap = _run(capsys, *argv, "--limit", "2", "--out", str(out))
    assert code == 2 and fragment in cap.err and len(cap.err.strip().splitlines()) == 1
    assert not out.exists()


def test_dask_executor_gives_the_local_rows(tmp_path, capsys):
    distributed = pytest.importorskip("distributed")
    local = tmp_path / "local"
    assert _run(capsys, "--set", "collab_rec", "--sample", "60", "--seed", "1", "--out",
                str(local))[0] == 0
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=False,
                                  dashboard_address=None) as cluster:
        remote = tmp_path / "dask"
        code, cap = _run(capsys, "--set", "collab_rec", "--sample", "60", "--seed", "1",
                         "--executor", "dask", "--scheduler", cluster.scheduler_address,
                         "--batch", "16", "--json", "--out", str(remote))
    assert code == 0, cap.err
    assert json.loads(cap.out)["executor"] == "dask"
    assert (remote / "scenarios.parquet").read_bytes() == (local / "scenarios.parquet"
                                                          ).read_bytes()


def test_unreachable_scheduler_one_line(tmp_path, capsys, monkeypatch):
    pytest.importorskip("distributed")
    monkeypatch.setattr("aamverify.execution.dask.CONNECT_TIMEOUT_S", 2.0)
    code, cap = _run(capsys, "--set", "collab_u", "--limit", "2", "--executor", "dask",
                     "--scheduler", "tcp://127.0.0.1:9", "--out", str(tmp_path / "o"))
    assert code == 2 and "cannot reach a Dask scheduler" in cap.err
    assert len(cap.err.strip().splitlines()) == 1


def test_dask_workers_of_another_code_version_are_refused():
    from aamverify.errors import InputError
    from aamverify.execution.dask import check_worker_versions

    check_worker_versions({"tcp://a:1": "v1", "tcp://b:1": "v1"}, "v1")
    with pytest.raises(InputError, match="tcp://b:1 runs aamverify v2, this run v1"):
        check_worker_versions({"tcp://a:1": "v1", "tcp://b:1": "v2"}, "v1")
    with pytest.raises(InputError, match="no workers"):
        check_worker_versions({}, "v1")
