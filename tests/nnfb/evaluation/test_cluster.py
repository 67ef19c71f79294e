"""The protocol on a real Dask cluster (nnfb.evaluation.cluster): a scheduler and two worker processes on localhost.

The cluster starts once for the module; its workers import nnfb while the local reference runs. No timing is
asserted: on a loaded machine only the generous timeouts matter.
"""

from __future__ import annotations

import json
import socket

import pytest

from nnfb.cli import main
from nnfb.evaluation import run_protocol
from tests.conftest import make_table
from tests.nnfb.evaluation.conftest import FAST, METHODS_USED, without_timings

distributed = pytest.importorskip("distributed")

EXECUTION_KEYS = {"executor", "n_jobs", "workers", "chunk_strokes"}


def comparable(result: dict) -> dict:
    """A result's dict without timings and without how it was executed."""
    out = without_timings(result)
    out["config"] = {k: v for k, v in out["config"].items() if k not in EXECUTION_KEYS}
    return out


@pytest.fixture(scope="module")
def client():
    import dask

    from nnfb.evaluation.cluster import LOCAL_WORKER_CONFIG

    with dask.config.set(LOCAL_WORKER_CONFIG):
        cluster = distributed.LocalCluster(
            n_workers=2,
            threads_per_worker=1,
            processes=True,
            dashboard_address=None,
            scheduler_kwargs={"dashboard_address": ":0"},
            silence_logs=40,
        )
    try:
        with distributed.Client(cluster.scheduler_address, set_as_default=False, timeout=60) as client:
            client.wait_for_workers(2, timeout=180)
            # The workers import the library in the background while the test computes its local reference.
            warm = [
                client.submit(exec, "import nnfb.evaluation.protocol", workers=[worker], pure=False)
                for worker in client.scheduler_info(n_workers=-1)["workers"]
            ]
            yield client
            del warm
    finally:
        cluster.close(timeout=60)


@pytest.fixture(scope="module")
def csv_path(tmp_path_factory):
    path = tmp_path_factory.mktemp("cluster") / "tiny.csv"
    make_table(n=900, seed=3).frame.to_csv(path, index=False)
    return path


def _benchmark(csv_path, out_dir, *extra):
    json_path, md_path = out_dir / "results.json", out_dir / "tables.md"
    sizes = ["--test-novices", "2", "--max-test-strokes", "40", "--svm-train-size", "200"]
    run = ["--methods", "rr,ri,sv", "--seed", "4", *sizes]
    outputs = ["--out", str(json_path), "--markdown", str(md_path)]
    code = main(["benchmark", "--data", str(csv_path), *run, *outputs, "--no-progress", *extra])
    assert code == 0
    document = json.loads(json_path.read_text(encoding="utf-8"))
    return document["results"][0], md_path.read_text(encoding="utf-8")


def _effectiveness_tables(markdown: str) -> tuple[str, str]:
    """Table 1 and the quality table of ``benchmark --markdown`` (Table 2 holds timings)."""
    table1 = markdown[: markdown.index("**Table 2.**")]
    quality = markdown[markdown.index("Feedback quality") :].rsplit("\n`", 1)[0]
    return table1, quality


def test_cli_on_a_scheduler_with_two_worker_processes_gives_the_local_tables(client, csv_path, tmp_path):
    (tmp_path / "local").mkdir()
    (tmp_path / "cluster").mkdir()
    local, local_md = _benchmark(csv_path, tmp_path / "local")
    address = client.scheduler.address
    assert address.startswith("tcp://127.0.0.1:")
    remote, remote_md = _benchmark(csv_path, tmp_path / "cluster", "--scheduler", address, "--chunk-strokes", "7")
    assert remote["config"]["executor"] == "dask" and remote["config"]["workers"] == 2
    assert remote["config"]["chunk_strokes"] == 7
    assert _effectiveness_tables(remote_md) == _effectiveness_tables(local_md)
    assert comparable(remote) == comparable(local)
    assert "on a Dask cluster of 2 workers" in remote_md


def test_run_protocol_on_the_cluster_splits_the_strokes_and_equals_the_local_run(client, table, result):
    calls = []
    remote = run_protocol(
        table,
        test_novices=2,
        methods=METHODS_USED,
        random_state=5,
        client=client,
        chunk_strokes=9,
        progress=lambda done, total, message: calls.append((done, total, message)),
        **FAST,
    )
    assert comparable(remote.to_dict()) == comparable(result.to_dict())
    # Per fold: two training tasks; per method its parts and one scoring task. 60 strokes in parts of 9: rr and
    # sv 7 parts each; nnfb 1 (it is cut only at multiples of its 2048-stroke block).
    per_fold = 2 + (7 + 1) + (1 + 1) + (7 + 1)
    total = 2 * per_fold
    assert calls[0][:2] == (0, total) and [c[0] for c in calls] == list(range(total + 1))
    assert all(c[1] == total for c in calls)
    assert any("rr strokes 10–18" in c[2] for c in calls)
    assert sum("done" in c[2] for c in calls) == 2 * len(METHODS_USED)


def test_a_task_that_fails_on_a_worker_raises_its_own_error(client, table):
    from nnfb.errors import InputError

    # Model parameters are checked when the bundle trains: on a worker.
    options = {**FAST, "model_params": {"forest": {"n_estimators": 0}}}
    with pytest.raises(InputError, match="n_estimators"):
        run_protocol(table, test_novices=1, methods=("rr",), client=client, **options)


def _free_port() -> int:
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        return sock.getsockname()[1]


def test_an_unreachable_scheduler_exits_2_with_one_line(csv_path, capsys, monkeypatch):
    import nnfb.evaluation.cluster as cluster

    monkeypatch.setattr(cluster, "CONNECT_TIMEOUT", 2.0)
    address = f"tcp://127.0.0.1:{_free_port()}"
    code = main(["benchmark", "--data", str(csv_path), "--methods", "rr", "--no-progress", "--scheduler", address])
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1 and "Traceback" not in err
    assert f"Cannot reach a Dask scheduler at '{address}'" in err and "dask scheduler" in err


@pytest.mark.parametrize(
    ("extra", "expected"),
    [
        (["--cluster", "remote"], "'local' or 'local:N'"),
        (["--cluster", "local:0"], "'local' or 'local:N'"),
        (["--cluster", "local", "--jobs", "2"], "--jobs is for a run on this machine"),
        (["--cluster", "local", "--chunk-strokes", "0"], "--chunk-strokes must be at least 1, got '0'"),
        (["--scheduler", "127.0.0.1"], "give the one 'dask scheduler' prints, tcp://HOST:PORT"),
    ],
)
def test_bad_cluster_options_exit_2_with_one_line(csv_path, capsys, monkeypatch, extra, expected):
    import nnfb.evaluation

    # No cluster may start for a bad option: fail loudly if one would.
    monkeypatch.setattr(nnfb.evaluation, "dask_client", None)
    code = main(["benchmark", "--data", str(csv_path), "--no-progress", *extra])
    err = capsys.readouterr().err
    assert code == 2 and expected in err and err.count("\n") == 1


def test_a_worker_with_other_nnfb_code_is_refused():
    from nnfb.errors import InputError
    from nnfb.evaluation.cluster import _nnfb_identity, check_identities

    mine = _nnfb_identity()
    assert len(mine[1]) == 64
    check_identities({"tcp://a:1": mine, "tcp://b:2": mine}, mine)
    with pytest.raises(InputError, match=r"Dask worker 'tcp://b:2' runs other nnfb code .* same nnfb on every"):
        check_identities({"tcp://a:1": mine, "tcp://b:2": (mine[0], "0" * 64)}, mine)


def test_a_local_cluster_runs_its_workers_without_the_profiler():
    import nnfb.evaluation.cluster as cluster

    with cluster.dask_client(cluster="local:1") as client:
        enabled = client.run(_profiler_enabled)
        assert list(enabled.values()) == [False]


def _profiler_enabled(dask_worker) -> bool:
    return "profile" in dask_worker.periodic_callbacks


@pytest.mark.parametrize(
    "address", ["tcp://127.0.0.1:8786", "127.0.0.1:8786", "tls://sched.example.org:443", "tcp://[::1]:8786"]
)
def test_scheduler_addresses_as_dask_scheduler_prints_them_are_accepted(address):
    from nnfb.evaluation.cluster import parse_scheduler

    assert parse_scheduler(address) == address


def test_the_chunk_help_states_the_protocols_default():
    from nnfb.cli import build_parser
    from nnfb.evaluation import DEFAULT_CHUNK_STROKES

    benchmark = build_parser()._subparsers._group_actions[0].choices["benchmark"]
    chunk = next(a for a in benchmark._actions if "--chunk-strokes" in a.option_strings)
    assert chunk.default is None and f"the protocol's, {DEFAULT_CHUNK_STROKES})" in chunk.help
