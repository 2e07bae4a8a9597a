"""Campaign plumbing: rows, CSV readable by the csv module, a summary consistent with the rows,
atomic output; the CLI's bad input gets one line and exit code 2 and writes nothing."""

import csv
import json

import pytest

from aamverify.campaign.engine import run_campaign
from aamverify.campaign.summary import summarise, write_outputs
from aamverify.cli import main
from aamverify.flight.kinds import fly_scenario, setup_of
from aamverify.flight.kinematics import Guidance
from aamverify.model import load_model


@pytest.fixture(scope="module")
def direct_setup():
    # "no DAA" guidance: tests the plumbing only, never a DAA result
    return setup_of(load_model(None), "daa_u1.00nmi", guidance=Guidance.DIRECT)


def test_rows_csv_and_summary_agree(direct_setup, tmp_path):
    rows = run_campaign(direct_setup, list(range(6)), workers=1)
    assert [r[0] for r in rows] == list(range(6))
    summary = summarise(direct_setup, rows, 1.0, 1, "first 6")
    assert summary["guidance"] == "direct (no DAA)"
    csv_path, summary_path = write_outputs(tmp_path / "out", direct_setup.columns, rows, summary)
    with open(csv_path, newline="") as fh:
        table = list(csv.DictReader(fh))
    assert tuple(table[0].keys()) == direct_setup.columns and len(table) == 6
    hmd = [float(r["hmd_m"]) for r in table]
    back = json.loads(summary_path.read_text())
    assert back["scenarios"] == 6
    assert back["hmd_min_m"] == pytest.approx(min(hmd), abs=1e-3)
    assert back["hmd_mean_m"] == pytest.approx(sum(hmd) / 6, abs=1e-3)
    assert back["hmd_violation"]["count"] == sum(int(r["hmd_violation"]) for r in table)
    assert back["timeout"]["count"] == sum(int(r["timeout"]) for r in table)
    assert back["extra_distance_mean_m"] == pytest.approx(
        sum(float(r["extra_mean_m"]) for r in table) / 6, abs=1e-3)
    assert not list((tmp_path / "out").glob("*.partial"))


def test_two_workers_give_the_same_rows(direct_setup):
    ids = list(range(100, 170))
    assert run_campaign(direct_setup, ids, workers=2) == run_campaign(direct_setup, ids, 1)


def test_nothing_partial_when_writing_fails(direct_setup, tmp_path):
    rows = run_campaign(direct_setup, [0], workers=1)
    with pytest.raises(TypeError):
        write_outputs(tmp_path, direct_setup.columns, rows, {"bad": object()})
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("argv, fragment", [
    (["--set", "strategic_u", "--dthr-nmi", "1"], "flies no DAA"),  # now a valid set
    (["--set", "daa_rec1.00nmi", "--limit", "373681"], "allowed 1..373680"),
    (["--set", "nope"], "unknown scenario set"),
    (["--limit", "0"], "allowed 1..122415"),
    (["--limit", "122416"], "allowed 1..122415"),
    (["--limit", "x"], "not an integer"),
    (["--workers", "0"], "allowed 1..256"),
    (["--sample", "0"], "allowed 1..122415"),
    (["--sample", "3", "--limit", "3"], "not allowed with"),
    (["--dthr-nmi", "-1"], "out of range"),
])
def test_campaign_bad_input_one_line_exit_2(capsys, tmp_path, argv, fragment):
    out = tmp_path / "out"
    code = main(["campaign", "run", "--out", str(out), *argv])
    captured = capsys.readouterr()
    assert code == 2 and captured.out == ""
    assert len(captured.err.strip().splitlines()) == 1 and fragment in captured.err
    assert not out.exists()


def test_campaign_unwritable_out(capsys, tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("x")
    code = main(["campaign", "run", "--limit", "2", "--out", str(blocker)])
    err = capsys.readouterr().err
    assert code == 2 and "--out" in err and len(err.strip().splitlines()) == 1
    assert blocker.read_text() == "x"


def test_campaign_out_that_cannot_be_created(capsys):
    code = main(["campaign", "run", "--limit", "2", "--out", "/proc/no/such/dir"])
    err = capsys.readouterr().err
    assert code == 2 and "--out /proc/no/such/dir: cannot write there" in err
    assert len(err.strip().splitlines()) == 1


def test_simulate_bad_input(capsys, tmp_path):
    code = main(["simulate", "daa", "--scenario", "122415"])
    err = capsys.readouterr().err
    assert code == 2 and "0..122414" in err and len(err.strip().splitlines()) == 1
    code = main(["simulate", "daa", "--scenario", "1", "--set", "strategic_u"])
    err = capsys.readouterr().err
    assert code == 2 and "allowed DAA uniform sets or DAA recovery sets" in err
    assert "daa_rec1.00nmi" in err


def test_campaign_cli_limit_writes_csv_and_consistent_summary(capsys, tmp_path):
    out = tmp_path / "camp"
    code = main(["campaign", "run", "--set", "daa_u1.00nmi", "--limit", "3", "--workers", "1",
                 "--out", str(out), "--json", "--format", "csv"])
    summary = json.loads(capsys.readouterr().out)
    assert code == 0
    assert sorted(p.name for p in out.iterdir()) == ["campaign.json", "chunks", "scenarios.csv",
                                                      "summary.json"]
    with open(out / "scenarios.csv", newline="") as fh:
        table = list(csv.DictReader(fh))
    assert [int(r["scenario"]) for r in table] == [0, 1, 2]
    assert summary == json.loads((out / "summary.json").read_text())
    assert summary["guidance"] == "daa" and summary["coverage"] == "first 3 of 122415 in id order"
    assert summary["timeout"]["count"] == sum(int(r["timeout"]) for r in table)
    assert summary["excursion"]["count"] == sum(int(r["excursion"]) for r in table)
    assert summary["hmd_min_m"] == pytest.approx(min(float(r["hmd_m"]) for r in table), abs=1e-3)


@pytest.mark.parametrize("delay_s", [0.0, 1.5])
def test_terminated_campaign_leaves_nothing_and_no_workers(tmp_path, delay_s):
    """SIGTERM as soon as the workers exist, and while they run: exit 130 with one line, no
    output, no worker left."""
    import os
    import signal
    import subprocess
    import sys
    import time

    # compile the kernels here first: with a cold numba cache on a busy machine the child
    # would otherwise spend minutes compiling before it forks its workers
    fly_scenario(setup_of(load_model(None), "daa_u1.00nmi"), 0)
    out = tmp_path / "camp"
    proc = subprocess.Popen(
        [sys.executable, "-m", "aamverify", "campaign", "run", "--limit", "2000", "--workers",
         "2", "--out", str(out)], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
        start_new_session=True)
    deadline = time.monotonic() + 300
    while not _children(proc.pid) and time.monotonic() < deadline:  # wait for the workers
        time.sleep(0.2)
    assert _children(proc.pid), "the campaign never started its workers"
    time.sleep(delay_s)
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, err
    assert err.decode().strip().splitlines()[-1] == "aamverify: interrupted"
    assert b"Traceback" not in err
    assert not out.exists()  # not even the folder it created
    time.sleep(0.5)
    # no worker of that process group is left behind
    with pytest.raises(ProcessLookupError):
        os.killpg(proc.pid, 0)


@pytest.mark.parametrize("delay_s", [0.5, 1.2, 2.0])
def test_terminated_single_process_campaign_is_interrupted_not_a_bug(tmp_path, delay_s):
    """With ``--workers 1`` the SIGTERM handler can raise while a numba kernel is being entered
    or left, which Python reports as a SystemError caused by the KeyboardInterrupt: still exit
    130 with one line, never exit 70 ("internal error")."""
    import signal
    import subprocess
    import sys
    import time

    fly_scenario(setup_of(load_model(None), "daa_u1.00nmi"), 0)  # warm numba cache
    out = tmp_path / "camp"
    proc = subprocess.Popen(
        [sys.executable, "-m", "aamverify", "campaign", "run", "--limit", "2000", "--workers",
         "1", "--out", str(out)], stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    deadline = time.monotonic() + 300
    # the campaign folder exists once the handler is installed and the run has begun
    while not (out / "campaign.json").exists() and time.monotonic() < deadline:
        time.sleep(0.05)
    assert (out / "campaign.json").exists(), "the campaign never started"
    time.sleep(delay_s)
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, err
    assert err.decode().strip().splitlines()[-1] == "aamverify: interrupted"
    assert b"Traceback" not in err


def _children(pid: int) -> list[int]:
    """Ids of the live child processes of ``pid`` (Linux /proc)."""
    from pathlib import Path

    out = []
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        if int(fields[1]) == pid:
            out.append(int(stat.parent.name))
    return out


def test_a_termination_lost_in_a_finaliser_is_raised_at_the_next_progress_update():
    """Python ignores an exception raised while ``__del__`` runs; a SIGTERM landing there must
    still stop the run (the flake seen in the single-process SIGTERM test)."""
    from aamverify.cli.common import Termination

    terminate = Termination()
    updates = []

    class Bar:
        def __enter__(self):
            return self

        def __exit__(self, *exc):
            return None

        def update(self, n):
            updates.append(n)

    class Finalised:
        def __del__(self):
            terminate(15, None)  # raises KeyboardInterrupt, which Python ignores here

    with terminate.bar(Bar()) as bar:
        bar.update(3)
        Finalised()  # collected at once: the handler runs inside __del__
        assert terminate.requested
        with pytest.raises(KeyboardInterrupt):
            bar.update(4)
    assert updates == [3]
