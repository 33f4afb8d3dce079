"""AddLatency: a step appears exactly N loop samples later than through the port itself."""

import numpy as np
import pytest
from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder, LeafSystem
from pydrake.systems.primitives import DiscreteTimeDelay, LogVectorOutput, TrajectorySource
from pydrake.trajectories import PiecewisePolynomial

from docksim_drake.model.latency import AddLatency

T = 1e-4  # Loop period [s].
STEP_TIME = 5.5 * T  # Between two samples, so that no sample sits on the edge.


def step_source():
    """A 2-vector step from (0, 0) to (1, −2) at STEP_TIME."""
    return TrajectorySource(PiecewisePolynomial.ZeroOrderHold([0.0, STEP_TIME, 1.0], [[0.0, 1.0, 1.0], [0.0, -2.0, -2.0]]))


@pytest.mark.parametrize("samples", [0, 1, 2, 5])
def test_a_step_appears_exactly_n_samples_later(samples):
    builder = DiagramBuilder()
    source = builder.AddSystem(step_source())
    delayed = AddLatency(builder, source.get_output_port(), samples, T, "latency")
    if samples == 0:
        assert delayed is source.get_output_port()
    else:
        assert isinstance(builder.GetSubsystemByName("latency"), DiscreteTimeDelay)
    # The loggers sample every T as a discrete consumer updating at t_k reads.
    direct_log = LogVectorOutput(source.get_output_port(), builder, T)
    delayed_log = LogVectorOutput(delayed, builder, T)
    diagram = builder.Build()
    simulator = Simulator(diagram)
    simulator.AdvanceTo(20 * T)
    context = simulator.get_context()
    direct = direct_log.FindLog(context).data()
    late = delayed_log.FindLog(context).data()
    first_direct = int(np.flatnonzero(direct[0] > 0.0)[0])
    first_late = int(np.flatnonzero(late[0] > 0.0)[0])
    assert first_direct == 6
    assert first_late - first_direct == samples
    np.testing.assert_array_equal(late[:, samples:], direct[:, : direct.shape[1] - samples])
    np.testing.assert_array_equal(late[:, :samples], np.zeros((2, samples)))


class _TimeAsPose(LeafSystem):
    """An abstract output: the pose translated by (t, 0, 0)."""

    def __init__(self):
        super().__init__()
        self.DeclareAbstractOutputPort(
            "X", lambda: AbstractValue.Make(RigidTransform()), lambda context, out: out.set_value(RigidTransform([context.get_time(), 0.0, 0.0]))
        )


def test_an_abstract_signal_is_delayed_by_whole_samples():
    samples = 3
    builder = DiagramBuilder()
    source = builder.AddSystem(_TimeAsPose())
    delayed = AddLatency(builder, source.get_output_port(), samples, T, "pose_latency")
    diagram = builder.Build()
    simulator = Simulator(diagram)
    context = simulator.get_mutable_context()
    for k in range(12):
        simulator.AdvanceTo(k * T)  # Stops before the updates at t_k: what a consumer at t_k reads.
        x = delayed.Eval(diagram.GetSubsystemContext(delayed.get_system(), context)).translation()[0]
        expected = (k - samples) * T if k >= samples else 0.0  # Before that, the model value.
        assert x == pytest.approx(expected, abs=1e-15)


@pytest.mark.parametrize("samples", [-1, 1.5, True])
def test_latency_must_be_whole_samples(samples):
    builder = DiagramBuilder()
    source = builder.AddSystem(step_source())
    with pytest.raises(ValueError, match="latency"):
        AddLatency(builder, source.get_output_port(), samples, T, "latency")
