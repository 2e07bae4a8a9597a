"""Dask connections secured with TLS: a campaign on a LocalCluster that requires encryption and
checks certificates (generated here, signed by a throw-away authority) gives the local run's
rows; a client without a certificate is refused with one clear error; the ``--tls-*`` flags
are all or nothing, and only for a ``tls://`` scheduler."""

from __future__ import annotations

import datetime
import ipaddress
import json

import pytest

pytest.importorskip("distributed")
x509 = pytest.importorskip("cryptography.x509")

from cryptography.hazmat.primitives import hashes, serialization  # noqa: E402
from cryptography.hazmat.primitives.asymmetric import ec  # noqa: E402
from cryptography.x509.oid import NameOID  # noqa: E402
from distributed import LocalCluster  # noqa: E402
from distributed.security import Security  # noqa: E402

from aamverify.cli import main  # noqa: E402


def _cert(name: str, key, issuer_name, issuer_key, ca: bool):
    now = datetime.datetime.now(datetime.UTC)
    b = (x509.CertificateBuilder()
         .subject_name(x509.Name([x509.NameAttribute(NameOID.COMMON_NAME, name)]))
         .issuer_name(issuer_name or x509.Name([x509.NameAttribute(NameOID.COMMON_NAME, name)]))
         .public_key(key.public_key()).serial_number(x509.random_serial_number())
         .not_valid_before(now - datetime.timedelta(minutes=5))
         .not_valid_after(now + datetime.timedelta(days=1))
         .add_extension(x509.BasicConstraints(ca=ca, path_length=None), critical=True))
    if not ca:
        b = b.add_extension(x509.SubjectAlternativeName(
            [x509.DNSName("localhost"), x509.IPAddress(ipaddress.ip_address("127.0.0.1"))]),
            critical=False)
    return b.sign(issuer_key, hashes.SHA256())


@pytest.fixture(scope="module")
def pki(tmp_path_factory):
    """A certificate authority and one certificate and key it signed (PEM files)."""
    d = tmp_path_factory.mktemp("pki")
    ca_key = ec.generate_private_key(ec.SECP256R1())
    ca = _cert("aamverify test CA", ca_key, None, ca_key, ca=True)
    key = ec.generate_private_key(ec.SECP256R1())
    cert = _cert("localhost", key, ca.subject, ca_key, ca=False)
    files = {"ca": d / "ca.pem", "cert": d / "cert.pem", "key": d / "key.pem"}
    files["ca"].write_bytes(ca.public_bytes(serialization.Encoding.PEM))
    files["cert"].write_bytes(cert.public_bytes(serialization.Encoding.PEM))
    files["key"].write_bytes(key.private_bytes(
        serialization.Encoding.PEM, serialization.PrivateFormat.PKCS8,
        serialization.NoEncryption()))
    return {k: str(v) for k, v in files.items()}


@pytest.fixture(scope="module")
def tls_cluster(pki):
    sec = Security(tls_ca_file=pki["ca"], tls_scheduler_cert=pki["cert"],
                   tls_scheduler_key=pki["key"], tls_worker_cert=pki["cert"],
                   tls_worker_key=pki["key"], tls_client_cert=pki["cert"],
                   tls_client_key=pki["key"], require_encryption=True)
    with LocalCluster(n_workers=1, threads_per_worker=1, processes=False, protocol="tls",
                      host="127.0.0.1", security=sec, dashboard_address=None) as cluster:
        assert cluster.scheduler_address.startswith("tls://")
        yield cluster


def _run(capsys, *args: str) -> tuple[int, str, str]:
    code = main(["campaign", "run", "--set", "collab_u", "--limit", "6", *args])
    out = capsys.readouterr()
    return code, out.out, out.err


def _rows(folder) -> list[dict]:
    import pyarrow.parquet as pq

    return pq.read_table(folder / "scenarios.parquet").to_pylist()


@pytest.mark.slow
def test_a_campaign_over_tls_gives_the_local_rows(tmp_path, capsys, pki, tls_cluster):
    flags = ["--tls-ca-file", pki["ca"], "--tls-cert", pki["cert"], "--tls-key", pki["key"]]
    code, out, err = _run(capsys, "--executor", "dask", "--scheduler",
                          tls_cluster.scheduler_address, *flags, "--batch", "2", "--json",
                          "--out", str(tmp_path / "tls"))
    assert code == 0, err
    summary = json.loads(out)
    assert summary["executor"] == "dask" and summary["scheduler"].startswith("tls://")
    assert _run(capsys, "--out", str(tmp_path / "local"))[0] == 0
    assert _rows(tmp_path / "tls") == _rows(tmp_path / "local")


@pytest.mark.slow
def test_a_client_without_a_certificate_is_refused(tmp_path, capsys, tls_cluster, monkeypatch):
    monkeypatch.setattr("aamverify.execution.dask.CONNECT_TIMEOUT_S", 3.0)
    code, _, err = _run(capsys, "--executor", "dask", "--scheduler",
                        tls_cluster.scheduler_address, "--out", str(tmp_path / "o"))
    assert code == 2 and "cannot reach a Dask scheduler" in err and "--tls-ca-file" in err
    assert len(err.strip().splitlines()) == 1 and not (tmp_path / "o").exists()


@pytest.mark.parametrize("args, words", [
    (["--scheduler", "tls://127.0.0.1:9", "--tls-cert", "c.pem"], "all three together"),
    (["--scheduler", "tcp://127.0.0.1:9", "--tls-ca-file", "a", "--tls-cert", "b",
      "--tls-key", "c"], "only with --executor dask --scheduler tls://"),
    (["--scheduler", "tls://127.0.0.1:9", "--tls-ca-file", "nope.pem", "--tls-cert", "b",
      "--tls-key", "c"], "--tls-ca-file nope.pem: no such file"),
])
def test_tls_flags_are_checked_before_anything_runs(tmp_path, capsys, args, words):
    code, _, err = _run(capsys, "--executor", "dask", *args, "--out", str(tmp_path / "o"))
    assert code == 2 and words in err and len(err.strip().splitlines()) == 1
    assert not (tmp_path / "o").exists()
