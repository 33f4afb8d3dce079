"""Loop latencies in whole samples, for the HIL diagram's command and measurement paths."""

from pydrake.systems.framework import DiagramBuilder, OutputPort, PortDataType
from pydrake.systems.primitives import DiscreteTimeDelay


def AddLatency(builder: DiagramBuilder, port: OutputPort, samples: int, period: float, name: str) -> OutputPort:
    """The output port that carries ``port``'s signal ``samples`` loop samples late.

    "N samples late" is as a discrete consumer updating every ``period`` sees it: at its
    update at t_k it reads what it would have read from ``port`` itself at t_{k−N}. So
    ``samples`` = 0 returns ``port`` itself (no system added), and N ≥ 1 adds a Drake
    ``DiscreteTimeDelay`` named ``name`` with N − 1 delay steps: the delay's state
    holds N samples, and the sampling at t_k is itself the first one (a consumer
    updating at t_k sees what the delay held before its own update at t_k).

    Before N samples have passed, a vector signal reads zero and an abstract one the
    port's model value (the delay's initial state). Works for vector and abstract ports.
    """
    if isinstance(samples, bool) or int(samples) != samples or samples < 0:
        raise ValueError(f"{name}: latency must be a whole number of samples ≥ 0, got {samples}")
    if not period > 0.0:
        raise ValueError(f"{name}: period must be positive, got {period}")
    samples = int(samples)
    if samples == 0:
        return port
    if port.get_data_type() == PortDataType.kVectorValued:
        delay = DiscreteTimeDelay(period, samples - 1, port.size())
    else:
        delay = DiscreteTimeDelay(period, samples - 1, port.Allocate())
    delay = builder.AddNamedSystem(name, delay)
    builder.Connect(port, delay.get_input_port())
    return delay.get_output_port()
