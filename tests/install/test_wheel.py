"""The package as a user installs it: a wheel built with ``pip wheel .``,
installed into a fresh virtual environment, run from a directory that is
not the repository. Everything it needs (models, packaged scenarios, the
benchmark programs) must come from the installed package.

Slow (it installs Drake into a new venv): deselected from the plain
``pytest``; CI runs it with ``pytest -m install tests/install``.
"""

import os
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

pytestmark = pytest.mark.install

REPO = Path(__file__).resolve().parents[2]


def _run(command, cwd, env, timeout=900):
    result = subprocess.run(
        command,
        check=False,
        cwd=cwd,
        env=env,
        capture_output=True,
        text=True,
        timeout=timeout,
    )
    assert result.returncode == 0, (
        f"{' '.join(map(str, command))} exited {result.returncode}:\n"
        f"{result.stdout[-3000:]}\n{result.stderr[-3000:]}"
    )
    return result


@pytest.fixture(scope="module")
def wheel(tmp_path_factory) -> Path:
    # Built from a copy of the checkout: setuptools keeps a build/ folder in
    # the source tree, whose stale files would end up in the wheel.
    source = tmp_path_factory.mktemp("source") / "hjb-drake"
    shutil.copytree(
        REPO,
        source,
        ignore=shutil.ignore_patterns(
            ".git",
            "build",
            "dist",
            "*.egg-info",
            "outputs",
            "__pycache__",
            ".pytest_cache",
            ".hypothesis",
        ),
    )
    dist = tmp_path_factory.mktemp("dist")
    _run(
        [sys.executable, "-m", "pip", "wheel", "--no-deps", "-q", "-w", dist, source],
        cwd=dist,
        env=os.environ.copy(),
    )
    (path,) = dist.glob("hjb_drake-*.whl")
    return path


@pytest.fixture(scope="module")
def installed(wheel, tmp_path_factory):
    """(bin directory, environment, working directory) of a fresh venv with
    only the wheel (and its dependencies) installed."""
    root = tmp_path_factory.mktemp("wheel_venv")
    venv = root / "venv"
    _run([sys.executable, "-m", "venv", venv], cwd=root, env=os.environ.copy())
    bin_dir = venv / "bin"
    env = {
        key: value
        for key, value in os.environ.items()
        if key not in ("PYTHONPATH", "VIRTUAL_ENV", "PYTHONHOME")
    }
    env["PATH"] = f"{bin_dir}{os.pathsep}{env.get('PATH', '')}"
    env["VIRTUAL_ENV"] = str(venv)
    env["MPLBACKEND"] = "Agg"
    _run([bin_dir / "python", "-m", "pip", "install", "-q", wheel], cwd=root, env=env)
    work = root / "elsewhere"
    work.mkdir()
    return bin_dir, env, work


def test_the_wheel_holds_the_package_data(wheel):
    names = set(zipfile.ZipFile(wheel).namelist())
    for required in [
        "hjb_drake/model/models/package.xml",
        "hjb_drake/model/models/ur10.urdf",
        "hjb_drake/model/models/table_scene.dmd.yaml",
        "hjb_drake/model/models/warehouse/conveyor.sdf",
        "hjb_drake/scenarios/scenarios.yaml",
        "hjb_drake/scenarios/warehouse.yaml",
        "hjb_drake/benchmark/paper_table1.yaml",
        "hjb_drake/benchmark/drivers/table1.py",
    ]:
        assert required in names, f"{wheel.name} lacks {required}"
    assert not any(
        name.startswith(("tests/", "benchmarks/", "docs/")) for name in names
    )


def test_the_installed_package_is_not_the_checkout(installed):
    bin_dir, env, work = installed
    out = _run(
        [bin_dir / "python", "-c", "import hjb_drake; print(hjb_drake.__file__)"],
        cwd=work,
        env=env,
    ).stdout.strip()
    assert Path(out).is_relative_to(bin_dir.parent), out
    assert not Path(out).is_relative_to(REPO), out


def test_list_shows_the_packaged_scenarios(installed):
    bin_dir, env, work = installed
    out = _run([bin_dir / "hjb-drake", "list"], cwd=work, env=env).stdout
    names = {line.split()[0] for line in out.splitlines() if line.strip()}
    assert {"regulation", "tracking_circle", "table_pick", "conveyor_pick"} <= names


def test_run_a_packaged_scenario_by_name(installed):
    bin_dir, env, work = installed
    out = _run(
        [bin_dir / "hjb-drake", "run", "regulation", "--output-dir", "out_run"],
        cwd=work,
        env=env,
    ).stdout
    assert "converged: yes" in out
    for suffix in (".html", ".png", ".scenario.yaml"):
        assert (work / "out_run" / f"regulation{suffix}").stat().st_size > 0


def test_pick_a_packaged_warehouse_scenario(installed):
    bin_dir, env, work = installed
    out = _run(
        [bin_dir / "hjb-drake", "pick", "table_pick", "--output-dir", "out_pick"],
        cwd=work,
        env=env,
    ).stdout
    assert "4 placed, 0 skipped" in out, out
    assert (work / "out_pick" / "table_pick.png").stat().st_size > 0


def test_the_smoke_benchmark_runs_from_the_package(installed):
    bin_dir, env, work = installed
    _run(
        [bin_dir / "hjb-drake", "benchmark", "table1", "--smoke", "--max-tasks", "1"],
        cwd=work,
        env=env,
    )
    table = (work / "outputs" / "table1_smoke" / "table1.md").read_text()
    assert "Written with Python" in table and "| hjb |" in table
