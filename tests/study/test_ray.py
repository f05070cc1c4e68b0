"""The Ray engine on a local Ray runtime (num_cpus=2): the same records as the local pool."""

import os
from pathlib import Path

import pytest

from hrcdsl.cli import main
from hrcdsl.study import StudyConfig, read_csv, run_study

ray = pytest.importorskip("ray")

ROOT = Path(__file__).resolve().parents[2]
TAPPING = ROOT / "examples" / "tapping.hrc"
SMALL = dict(people=2, seed=5, modes=("passive", "proactive"), duration=2.0, trace_person=None)

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def ray_runtime():
    """One local Ray runtime for the module (its start-up is the slow part)."""
    os.environ.setdefault("RAY_DISABLE_USAGE_STATS", "1")
    os.environ.setdefault("RAY_worker_niceness", "0")  # as the study's own local runtime
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False,
             runtime_env={"env_vars": {"OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1",
                                       "OPENBLAS_NUM_THREADS": "1",
                                       "PYTHONPATH": str(ROOT)}})
    yield
    ray.shutdown()


def test_ray_gives_the_local_pools_records_and_the_cli_writes_the_same_csv(
        ray_runtime, tmp_path, capsys):
    local = run_study(TAPPING, StudyConfig(**SMALL, workers=2))
    on_ray = run_study(TAPPING, StudyConfig(**SMALL, executor="ray"))
    assert not local.crashed and len(local.records) == 4
    assert on_ray.records == local.records  # every field but wall/CPU time, bit for bit
    assert ray.is_initialized()  # a runtime it did not start is left running

    out = tmp_path / "res"
    rc = main(["study", str(TAPPING), "--people", "2", "--seed", "5",
               "--modes", "passive,proactive", "--duration", "2", "--executor", "ray",
               "--quiet", "--out", str(out)])
    assert rc == 0
    assert read_csv(out / "runs.csv") == local.records
    assert "CPUs of a local Ray runtime" in capsys.readouterr().out


def test_address_needs_the_ray_executor(tmp_path, capsys):
    assert main(["study", str(TAPPING), "--address", "auto", "--quiet",
                 "--out", str(tmp_path / "o")]) == 2
    assert "--executor ray" in capsys.readouterr().err
