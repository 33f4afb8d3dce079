"""SpacecraftPair: the HIL rig's simulated spacecraft, two free bodies stepped at the loop
period (physics/free_bodies.py; docs/physics.md §6.6, "The HIL's spacecraft")."""

import numpy as np
from pydrake.systems.framework import BasicVector, EventStatus, LeafSystem

from docksim_drake.physics.free_bodies import PAIR_LAYOUT, PAIR_PROPERTIES, free_bodies_step_into

__all__ = ["PAIR_LAYOUT", "PAIR_PROPERTIES", "SpacecraftPair", "pair_layout"]


def pair_layout(layout: dict, nq: int) -> tuple[int, ...]:
    """PAIR_LAYOUT from a plant's body layout (name → (first position, first velocity in
    its state), numerical_diagram.body_layout) and its number of positions nq."""
    (qc, vc), (qt, vt) = layout["chaser"], layout["target"]
    return (qc, vc, qt, vt, vc - nq, vt - nq)


class SpacecraftPair(LeafSystem):
    """The simulated chaser and target as the HIL rig steps them: free rigid bodies (their
    centres of mass at their origins, principal inertia, no gravity, no contact), one
    semi-explicit Euler step per loop period, the step of Drake's discrete
    MultibodyPlant with TAMSI for them (physics/free_bodies.py, tests/test_spacecraft_pair.py).

    .. pydrake_system::

        name: SpacecraftPair
        input_ports:
        - applied_generalized_force
        output_ports:
        - state

    ``state`` is the MultibodyPlant's state vector (the plant that `layout` and
    the PAIR_PROPERTIES `properties` come from, hil_diagram.pair_properties: per body its quaternion and position, then its angular
    velocity and velocity in W), a state output port; ``applied_generalized_force`` its
    generalized forces.  The state is discrete, updated at the loop period in the same
    discrete phase as every stage of the loop (docs/physics.md §6.6); the masses and
    moments are a numeric parameter (PAIR_PROPERTIES).  The fused rig loop steps the
    pair with the same function (systems/rig_loop.py)."""

    def __init__(self, nq: int, nv: int, layout, period: float, properties):
        super().__init__()
        self._layout = np.asarray(layout, dtype=np.int64)
        if self._layout.shape != (len(PAIR_LAYOUT),):
            raise ValueError(f"SpacecraftPair: {len(PAIR_LAYOUT)} layout indices expected, got {self._layout.shape}")
        self._period = float(period)
        self._nq, self._nv = int(nq), int(nv)
        self._properties_index = self.DeclareNumericParameter(BasicVector(np.asarray(properties, dtype=float)))
        self._state_index = self.DeclareDiscreteState(nq + nv)
        self._force_input = self.DeclareVectorInputPort("applied_generalized_force", nv)
        self._state_output = self.DeclareStateOutputPort("state", self._state_index)
        self.DeclarePeriodicDiscreteUpdateEvent(self._period, 0.0, self._update)

    # The MultibodyPlant's sizes, for the stages that read the state (as they read a plant's).

    def num_positions(self) -> int:
        return self._nq

    def num_velocities(self) -> int:
        return self._nv

    def num_multibody_states(self) -> int:
        return self._nq + self._nv

    def get_applied_generalized_force_input_port(self):
        return self._force_input

    def get_state_output_port(self):
        return self._state_output

    def SetParams(self, context, properties) -> None:
        context.get_mutable_numeric_parameter(self._properties_index).SetFromVector(np.asarray(properties, dtype=float))

    def GetParams(self, context) -> np.ndarray:
        return context.get_numeric_parameter(self._properties_index).get_value().copy()

    def SetState(self, context, x) -> None:
        """The pair's state (the plant's state vector) in `context` (this system's)."""
        context.SetDiscreteState(self._state_index, np.asarray(x, dtype=float))

    def _update(self, context, discrete_state):
        free_bodies_step_into(
            discrete_state.get_mutable_vector(self._state_index).get_mutable_value(),
            context.get_discrete_state(self._state_index).get_value(),
            self._force_input.Eval(context),
            self._layout,
            context.get_numeric_parameter(self._properties_index).get_value(),
            self._period,
        )
        return EventStatus.Succeeded()
