"""StepLogs: one row per control step, also after a run resumed from an
interrupt that came between two loggers' publishes at one instant."""

import numpy as np
import pytest
from pydrake.systems.analysis import InitializeParams, Simulator
from pydrake.systems.framework import BasicVector, DiagramBuilder, LeafSystem
from pydrake.systems.primitives import ConstantVectorSource

from hjb_drake.sim.logs import StepLogs, add_loggers

PERIOD = 0.01


class _ClockInterruptedOnce(LeafSystem):
    """Outputs the time; its first evaluation at `at` raises
    KeyboardInterrupt (what a SIGINT does inside a Python output)."""

    def __init__(self, at: float):
        super().__init__()
        self._at = at
        self._raised = False
        self.DeclareVectorOutputPort("t", BasicVector(1), self._calc)

    def _calc(self, context, output):
        t = context.get_time()
        if not self._raised and t >= self._at - 1e-9:
            self._raised = True
            raise KeyboardInterrupt
        output.SetAtIndex(0, t)


@pytest.mark.parametrize("clock_first", [True, False])
def test_a_resumed_run_has_one_row_per_step_in_every_log(clock_first):
    builder = DiagramBuilder()
    clock = builder.AddSystem(_ClockInterruptedOnce(at=0.5))
    constant = builder.AddSystem(ConstantVectorSource([3.0]))
    ports = {"t": clock.get_output_port(), "c": constant.get_output_port()}
    if not clock_first:
        ports = dict(reversed(ports.items()))
    loggers = add_loggers(builder, ports, PERIOD)
    simulator = Simulator(builder.Build())
    context = simulator.get_context()
    with pytest.raises(KeyboardInterrupt):
        simulator.AdvanceTo(1.0)
    # The resume as sim.run does it after Ctrl-C.
    simulator.Initialize(InitializeParams(suppress_initialization_events=True))
    simulator.AdvanceTo(1.0 + 0.5 * PERIOD)
    after = {s: lg.FindLog(context).sample_times().size for s, lg in loggers.items()}
    # The constant's logger published at 0.5 before the clock's raised: it
    # holds 0.5 twice after the resume, the clock's once.
    assert after["c"] == after["t"] + (0 if clock_first else 1)

    logs = StepLogs(loggers, context)
    assert logs.num_steps == 100
    assert np.allclose(logs.times, PERIOD * np.arange(100))
    assert np.allclose(logs.at("t")[:, 0], logs.times)
    assert np.all(logs.at("c") == 3.0)


def test_named_columns_of_a_logged_vector_are_signals():
    builder = DiagramBuilder()
    source = builder.AddSystem(ConstantVectorSource([1.0, 2.0, 3.0]))
    loggers = add_loggers(builder, {"v": source.get_output_port()}, PERIOD)
    simulator = Simulator(builder.Build())
    simulator.AdvanceTo(0.1 + 0.5 * PERIOD)
    context = simulator.get_context()
    logs = StepLogs(loggers, context, {"v": ("a", "b", "c"), "absent": ("x",)})
    assert logs.at("v").shape == (10, 3)
    for column, name in enumerate("abc"):
        assert logs.at(name).shape == (10, 1)
        assert np.all(logs.at(name)[:, 0] == column + 1.0)
    # A signal not logged is skipped (an optional logger); a wrong count of
    # names is an error, not a silent misreading.
    assert "x" not in logs
    with pytest.raises(ValueError, match="has 3 columns, not the 2 named"):
        StepLogs(loggers, context, {"v": ("a", "b")})
