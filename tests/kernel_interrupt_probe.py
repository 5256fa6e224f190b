"""Ctrl-C inside a compiled kernel, in a process of its own
(tests/test_command_stage.py runs it).

numba's compiled code calls back into Python to box the arrays a kernel
returns (``numba.core.serialize._numba_unpickle``); a KeyboardInterrupt
raised there leaves the kernel as a SystemError caused by it. numba's C
helper keeps the function it first calls, so the hook goes in before any
kernel runs, and one hook serves every case.

    python tests/kernel_interrupt_probe.py

prints one JSON object: for hjb_reach's regulation on each plant, whether
the interrupt was raised and where the run says it stopped; and what an error
of the kernel's that no Ctrl-C caused does."""

import json

from numba.core import serialize

_unpickle = serialize._numba_unpickle
_hook = {"calls": 0, "raise_at": None, "error": None, "raised": False}


def _hooked(*args):
    _hook["calls"] += 1
    if _hook["raise_at"] is not None and _hook["calls"] >= _hook["raise_at"]:
        _hook["raise_at"], _hook["raised"] = None, True
        raise _hook["error"]
    return _unpickle(*args)


def _arm(raise_at: int, error: BaseException) -> None:
    # The next run's `raise_at`-th call raises `error`, once.
    _hook.update(calls=0, raise_at=raise_at, error=error, raised=False)


serialize._numba_unpickle = _hooked

from hjb_drake.apps.episode.run import run_scenario
from hjb_drake.apps.episode.scenario import (
    load_scenario,
    validate_scenario,
)
from hjb_drake.control.configs import HjbReachConfig
from hjb_drake.resources import EPISODE_SCENARIOS
from hjb_drake.sim.run import is_interrupt

DURATION = 4.0
# A fraction of a second into the run (hjb_reach boxes several arrays a tick).
RAISE_AFTER = 300


def _scenario(plant: str, duration: float):
    scenario = load_scenario(EPISODE_SCENARIOS, "regulation")
    scenario.plant.mode = plant
    scenario.duration = duration
    scenario.controller = HjbReachConfig()
    validate_scenario(scenario)
    return scenario


def _interrupted(plant: str) -> dict:
    scenario = _scenario(plant, DURATION)
    _arm(RAISE_AFTER, KeyboardInterrupt())
    result = run_scenario(scenario)
    return {
        "duration": DURATION,
        "raised": _hook["raised"],
        "interrupted_at": result.interrupted_at,
        "last_logged": float(result.times[-1]),
        "notes_say_ramped": any("ramped to rest" in note for note in result.notes),
    }


def _not_an_interrupt() -> dict:
    scenario = _scenario("kinematic", 1.0)
    _arm(50, ValueError("not an interrupt"))
    try:
        run_scenario(scenario)
    except SystemError as error:  # what a kernel's error reaches the caller as
        return {"raised": type(error).__name__, "is_interrupt": is_interrupt(error)}
    return {"raised": None, "hook_raised": _hook["raised"]}


def main() -> None:
    cases = {plant: _interrupted(plant) for plant in ("kinematic", "dynamic")}
    cases["not_an_interrupt"] = _not_an_interrupt()
    print(json.dumps(cases))


if __name__ == "__main__":
    main()
