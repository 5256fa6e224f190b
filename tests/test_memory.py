"""An episode's diagram is freed once the run is over: nothing of ours keeps
it alive (a held CacheEntry, a bound method as an abstract port's or a
cache entry's calc, a GeometryId returned by the plant each did on drake
1.58, 2.1 MB an episode; on drake 1.51 with Python 3.10, a bound method as
a vector output port's calc too). Where pydrake keeps even a bare Python
system alive (drake 1.51 on Python 3.11), there is nothing to test.

The counts come from a process of their own (tests/memory_probe.py), so
that what earlier tests of the suite left alive does not count."""

import json
import subprocess
import sys
from pathlib import Path

import pytest

PROBE = Path(__file__).with_name("memory_probe.py")
CASES = [
    "regulation",
    "regulation_obstacle",
    "regulation_obstacle_hjb_avoid",
    "tracking_circle",
    "table_pick",
    "conveyor_pick",
]


def _probe(cases: list[str]) -> tuple[bool, dict]:
    """Whether this Drake frees episode diagrams, and the probe's counts."""
    done = subprocess.run(
        [sys.executable, str(PROBE), *cases],
        check=False,
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert done.returncode == 0, done.stderr[-4000:]
    result = json.loads(done.stdout.splitlines()[-1])
    return result["frees_diagrams"], result["cases"]


@pytest.fixture(scope="module")
def counts() -> dict:
    frees, counts = _probe(CASES)
    if not frees:
        pytest.skip(
            "this pydrake keeps every Python-defined system alive "
            "(hjb_drake.systems.callbacks.pydrake_frees_python_systems)"
        )
    return counts


@pytest.mark.parametrize("case", CASES)
def test_an_episode_frees_its_diagram(counts, case):
    count = counts[case]
    # Two more runs after the warm-up leave no more diagrams alive (on
    # failure, the message says what refers to the ones left).
    assert count["after"] == count["before"], json.dumps(count, indent=1)


def test_the_probe_counts_a_diagram_kept_alive():
    # The count can fail: two runs that each keep their diagram count two.
    count = _probe(["kept_alive"])[1]["kept_alive"]
    assert count["after"] - count["before"] == 2
    assert count["referrers"], "no referrer reported"
