"""The collaborative engines on the campaigns' Dask executor: the explicit engine's batches, the
bounded searches' timing rows and the Hypothesis draws give the local run's verdicts, on a
distributed.LocalCluster."""

from __future__ import annotations

import json
import pickle
from pathlib import Path

import numpy as np
import pytest

from aamverify.cli import main
from aamverify.collaborative.bounded_fallback import drawn_violations
from aamverify.collaborative.configs import build
from aamverify.collaborative.protocol import load_protocol
from aamverify.collaborative.prove import prove
from aamverify.collaborative.scale_out import LOCAL, Executor
from aamverify.errors import InputError
from aamverify.verdict import Verdict

distributed = pytest.importorskip("distributed")

ROOT = Path(__file__).resolve().parents[1]
SAFE = ROOT / "models" / "collaborative-safe.toml"
MUTANTS = ROOT / "models" / "mutants"


@pytest.fixture(scope="module")
def cluster():
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=False,
                                  dashboard_address=None) as c, distributed.Client(c) as client:
        yield client


def _verdicts(report) -> dict:
    return {r.engine: (dict(r.verdicts), dict(r.parts)) for r in report.results}


def test_the_work_pickles_for_remote_workers():
    p = load_protocol(SAFE, radius=3, aircraft=3)
    configs = build(p, "collab_u", "file", np.arange(10))
    again = pickle.loads(pickle.dumps((p, configs)))
    assert again[0] == p and np.array_equal(again[1].missions, configs.missions)


@pytest.mark.parametrize("path", [pytest.param(SAFE, marks=pytest.mark.slow),
                                  MUTANTS / "non-neighbour.toml",
                                  MUTANTS / "early-release.toml"], ids=lambda p: p.stem)
def test_explicit_batches_on_dask_play_what_the_local_run_plays(cluster, path):
    p = load_protocol(path, radius=2, aircraft=3)
    local = prove(p, "collab_u")
    remote = prove(p, "collab_u", executor=Executor("dask", cluster, batch=1_000))
    assert remote.executor.startswith("dask")
    assert np.array_equal(local.exploration.status, remote.exploration.status)
    assert np.array_equal(local.exploration.extra_cells, remote.exploration.extra_cells)
    assert _verdicts(local) == _verdicts(remote)
    assert local.counterexamples == remote.counterexamples
    if path != SAFE:  # the seeded fault is found on both
        assert Verdict.COUNTEREXAMPLE in local.results[0].verdicts.values()


@pytest.mark.slow  # 68 s on the loaded machine (induction and three CP-SAT rows, twice)
def test_cpsat_timing_rows_on_dask_decide_what_the_local_search_decides(cluster):
    """The mutant breaks the induction of the property it attacks, so the bounded search
    decides it: one task per timing row on Dask, one loop here; and it proves the rest."""
    p = load_protocol(MUTANTS / "early-release.toml", radius=2, aircraft=2)
    ids = np.array([0, 1, 500])  # 0 and 1 violate exclusivity; CP-SAT BMC takes seconds a play
    local = prove(p, "collab_u", ("cpsat",), time_limit_s=300, ids=ids)
    remote = prove(p, "collab_u", ("cpsat",), time_limit_s=300, ids=ids,
                   executor=Executor("dask", cluster))
    assert _verdicts(local) == _verdicts(remote)
    v = local.results[0].verdicts
    assert Verdict.COUNTEREXAMPLE in v.values() and Verdict.UNKNOWN not in v.values()
    assert remote.results[0].verdicts["termination"] == Verdict.PROVED  # not demoted
    assert "timing rows as Dask tasks" in remote.results[0].detail


@pytest.mark.slow  # 148 s on the loaded machine (Hypothesis shrinks each violating draw)
def test_hypothesis_draws_on_dask_are_the_local_draws(cluster):
    mutant = load_protocol(MUTANTS / "non-neighbour.toml", radius=3, aircraft=3)
    local = drawn_violations(mutant, "collab_u", examples=9, seed=2)
    assert local[1]  # the fault is found, so the comparison is not of two empty searches
    assert drawn_violations(mutant, "collab_u", 9, 2, Executor("dask", cluster)) == local


def test_prove_collaborative_on_a_scheduler_address_gives_the_local_verdicts(capsys, tmp_path):
    args = ["prove", "collaborative", "--model", str(MUTANTS / "leave-lattice.toml"),
            "--radius", "3", "--aircraft", "2", "--examples", "0", "--json",
            "--out-dir", str(tmp_path)]
    code = main(args)
    local = json.loads(capsys.readouterr().out)
    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=False,
                                  dashboard_address=None) as c:
        assert main([*args, "--executor", "dask", "--scheduler", c.scheduler_address,
                     "--batch", "5000"]) == code == 1
    remote = json.loads(capsys.readouterr().out)
    assert remote["executor"] == f"dask {c.scheduler_address}" and local["executor"] == "local"
    for key in ("verdict", "properties", "coverage"):
        assert remote[key] == local[key]


@pytest.mark.parametrize(("extra", "fragment"), [
    (["--executor", "dask"], "needs --scheduler"),
    (["--scheduler", "tcp://x:1"], "only with --executor dask"),
    (["--executor", "dask", "--scheduler", "tcp://x:1", "--batch", "0"], "allowed >= 1"),
])
def test_executor_errors_are_one_line(capsys, extra, fragment):
    assert main(["prove", "collaborative", *extra]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and fragment in err[0]


def test_an_executor_is_checked_when_made():
    assert not LOCAL.distributed
    with pytest.raises(InputError, match="needs --scheduler"):
        Executor("dask")
    with pytest.raises(InputError, match="allowed local, dask"):
        Executor("ray")
