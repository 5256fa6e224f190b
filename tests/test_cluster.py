"""The runner's Dask engine (`hjb_drake.benchmark.cluster`): a real local
cluster of two worker processes gives the process pool's episodes and
resumes its checkpoint; without the extra, or with a bad address, the
command says so in one line and exits 2."""

import json
import os
import subprocess
import sys

import pytest
from helpers import comparable

from hjb_drake.benchmark.cluster import (
    Cluster,
    ClusterError,
    _check_workers,
    open_cluster,
)
from hjb_drake.benchmark.episodes import Method, Protocol
from hjb_drake.benchmark.methods import METHOD_NAMES, make_method
from hjb_drake.benchmark.runner import load_checkpoint, make_jobs, run_jobs
from hjb_drake.benchmark.tasks import CASES, SamplingConfig, generate_task_set
from hjb_drake.cli import main as hjb_drake_main
from hjb_drake.control.configs import HjbConfig


def local_cluster():
    """A real local Dask cluster of two worker processes (closed on leaving).

    Started inside each test, after its process-pool run: the pool forks,
    and forking a process that runs Dask's threads risks a deadlock (Python
    3.12+ warns). Closing the cluster leaves no thread behind."""
    pytest.importorskip(
        "distributed",
        reason="Dask distributed missing: pip install -e '.[test]' brings it",
    )
    return open_cluster("local", workers=2)


@pytest.fixture(scope="module")
def benchmark_tasks(kinematics, spheres):
    # Table I's task set (the table1 driver's default seed).
    return generate_task_set(kinematics, spheres, SamplingConfig())


@pytest.mark.slow
def test_smoke_protocol_on_a_local_cluster_gives_the_process_pool_episodes(
    benchmark_tasks,
):
    # What `table1 --smoke` runs (every method and case, 2 trials, default
    # gains), one task per case.
    methods = [make_method(name) for name in METHOD_NAMES]
    protocol = Protocol(num_trials=2)
    jobs = make_jobs(methods, benchmark_tasks, protocol, CASES, max_tasks=1)
    assert len(jobs) == len(METHOD_NAMES) * len(CASES) * 2
    pool = run_jobs(methods, benchmark_tasks, protocol, jobs, workers=2, progress=False)
    with local_cluster() as cluster:
        assert cluster.worker_threads() == [1, 1]
        dask = run_jobs(
            methods, benchmark_tasks, protocol, jobs, progress=False, cluster=cluster
        )
    assert [comparable(s) for s in dask] == [comparable(s) for s in pool]


def test_restarted_cluster_workers_give_the_same_episodes(benchmark_tasks):
    # What the runner does where pydrake keeps every episode's diagram:
    # batches of `episodes_per_process` a worker, the workers replaced
    # between two.
    protocol = Protocol(num_trials=1, regulation_duration=0.5)
    methods = [Method("hjb", HjbConfig())]
    jobs = make_jobs(methods, benchmark_tasks, protocol, ["regulation"], max_tasks=5)
    serial = run_jobs(
        methods, benchmark_tasks, protocol, jobs, workers=1, progress=False
    )
    with local_cluster() as cluster:
        before = set(cluster._client.run(os.getpid).values())
        restarted = run_jobs(
            methods,
            benchmark_tasks,
            protocol,
            jobs,
            progress=False,
            cluster=cluster,
            episodes_per_process=2,
        )
        after = set(cluster._client.run(os.getpid).values())
        # 5 jobs on 2 workers, 2 episodes a worker: 2 batches, 1 restart.
        assert cluster.restarts == 1
        assert cluster.worker_threads() == [1, 1]
    assert not before & after
    assert [comparable(s) for s in restarted] == [comparable(s) for s in serial]


def test_a_cluster_run_resumes_from_its_checkpoint(benchmark_tasks, tmp_path):
    protocol = Protocol(num_trials=2, regulation_duration=1.0, tracking_duration=0.5)
    methods = [Method("hjb", HjbConfig())]
    jobs = make_jobs(methods, benchmark_tasks, protocol, ["regulation"], max_tasks=2)
    checkpoint = tmp_path / "episodes.partial.jsonl"
    with local_cluster() as cluster:
        run_jobs(
            methods,
            benchmark_tasks,
            protocol,
            jobs[:2],
            progress=False,
            checkpoint=checkpoint,
            cluster=cluster,
        )
        assert len(load_checkpoint(checkpoint)) == 2
        # Mark the stored episodes: a rerun would overwrite the mark.
        records = [json.loads(line) for line in checkpoint.read_text().splitlines()]
        for record in records:
            record["summary"]["antc"] = -1.0
        checkpoint.write_text("".join(json.dumps(r) + "\n" for r in records))
        resumed = run_jobs(
            methods,
            benchmark_tasks,
            protocol,
            jobs,
            progress=False,
            checkpoint=checkpoint,
            cluster=cluster,
        )
    assert [s.antc for s in resumed[:2]] == [-1.0, -1.0]
    assert all(s.antc > 0.0 for s in resumed[2:])
    assert [(s.task_id, s.trial) for s in resumed] == [
        (benchmark_tasks.regulation[j.task_index].task_id, j.trial) for j in jobs
    ]
    assert len(checkpoint.read_text().splitlines()) == 4
    serial = run_jobs(
        methods, benchmark_tasks, protocol, jobs[2:], workers=1, progress=False
    )
    assert [comparable(s) for s in resumed[2:]] == [comparable(s) for s in serial]


def test_without_dask_the_command_says_how_to_install_it(monkeypatch, capsys):
    # (None in sys.modules makes the import fail, as when not installed.)
    monkeypatch.setitem(sys.modules, "distributed", None)
    code = hjb_drake_main(["benchmark", "table1", "--smoke", "--cluster", "local"])
    assert code == 2
    out, err = capsys.readouterr()
    assert err.splitlines() == [
        (
            "error: --cluster needs Dask distributed, which is not installed: "
            'pip install "hjb-drake[cluster]" (from a checkout: '
            'pip install -e ".[cluster]")'
        )
    ]
    assert "calibration" not in out


@pytest.mark.parametrize("address", ["tcp://127.0.0.1:1", "nonsense://host:1"])
def test_a_bad_address_is_one_line_and_exit_code_2(address, monkeypatch, capsys):
    pytest.importorskip("distributed")
    # Nothing listens on port 1: fail after 1 s instead of the default 10.
    monkeypatch.setattr("hjb_drake.benchmark.cluster.CONNECT_TIMEOUT", 1.0)
    code = hjb_drake_main(["benchmark", "avoidance", "--cluster", address])
    assert code == 2
    _, err = capsys.readouterr()
    (line,) = err.splitlines()
    assert line.startswith(f"error: --cluster {address}: no Dask scheduler answered")


def test_workers_running_other_software_are_refused():
    class Client:
        def run(self, function):
            python, package, _, numpy = function()
            return {"tcp://10.0.0.2:4000": (python, package, "1.0.0", numpy)}

    with pytest.raises(
        ClusterError, match=r"tcp://10\.0\.0\.2:4000 runs .*drake 1\.0\.0"
    ):
        _check_workers(Client(), "tcp://10.0.0.1:8786")


def test_the_drivers_do_not_import_dask():
    # The engine is optional: the package and its drivers import without it.
    code = (
        "import sys\n"
        "import hjb_drake.benchmark.drivers.table1, hjb_drake.benchmark.drivers.avoidance\n"
        "import hjb_drake.benchmark.drivers.reproduce, hjb_drake.cli\n"
        "assert 'distributed' not in sys.modules and 'dask' not in sys.modules\n"
    )
    subprocess.run([sys.executable, "-c", code], check=True)


class _Scheduler:
    """A client whose one worker restarts as `restart` says."""

    def __init__(self, restart):
        self.restart = restart

    def scheduler_info(self):
        return {"workers": {"tcp://10.0.0.7:4000": {}}}

    def restart_workers(self, workers, timeout):
        return self.restart(workers)


def _no_nanny(workers):
    raise ValueError("Not all workers responded positively: no nanny")


def test_workers_that_cannot_be_restarted_stop_the_run_in_one_line():
    name = "the Dask scheduler at tcp://10.0.0.7:8786"
    cluster = Cluster(_Scheduler(_no_nanny), name)
    with pytest.raises(ClusterError, match=r"could not restart .*start them with a"):
        cluster.restart_workers()
    cluster = Cluster(_Scheduler(lambda ws: dict.fromkeys(ws, "timed out")), name)
    with pytest.raises(ClusterError, match=r"tcp://10.0.0.7:4000 did not restart"):
        cluster.restart_workers()
    restarted = Cluster(_Scheduler(lambda ws: dict.fromkeys(ws, "OK")), name)
    restarted.restart_workers()
    assert restarted.restarts == 1
