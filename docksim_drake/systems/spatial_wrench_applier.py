"""SpatialWrenchApplier: wrench vectors on bodies, as a MultibodyPlant's externally
applied spatial forces."""

from pydrake.common.value import Value
from pydrake.multibody.math import SpatialForce
from pydrake.multibody.plant import ExternallyAppliedSpatialForce
from pydrake.multibody.tree import BodyIndex
from pydrake.systems.framework import LeafSystem

from docksim_drake.physics.vectors import WRENCH_SIZE


class SpatialWrenchApplier(LeafSystem):
    """Applies each input wrench to its body at the body's origin, for bodies whose
    wrench is not simply their generalized force (the flexible probe's tip segment,
    docs/physics.md §10).

    .. pydrake_system::

        name: SpatialWrenchApplier
        input_ports:
        - wrench_0
        - ...
        output_ports:
        - spatial_forces

    Input i is the wrench [τ, f] on body `body_indices[i]` about its origin, in W
    (WrenchVector, as the contact unit's probe_wrench and drogue_wrench);
    ``spatial_forces`` is a list of ExternallyAppliedSpatialForce for the plant's
    `get_applied_spatial_force_input_port()`.
    """

    def __init__(self, body_indices, names=None):
        super().__init__()
        self._bodies = [BodyIndex(int(b)) for b in body_indices]
        names = names or [f"wrench_{i}" for i in range(len(self._bodies))]
        self._wrench_inputs = [self.DeclareVectorInputPort(name, WRENCH_SIZE) for name in names]
        self._forces_output = self.DeclareAbstractOutputPort(
            "spatial_forces",
            lambda: Value([ExternallyAppliedSpatialForce()]),
            self._calc_forces,
            prerequisites_of_calc={port.ticket() for port in self._wrench_inputs},
        )

    def get_forces_output_port(self):
        return self._forces_output

    def _calc_forces(self, context, output):
        forces = []
        for body, port in zip(self._bodies, self._wrench_inputs):
            w = port.Eval(context)
            force = ExternallyAppliedSpatialForce()
            force.body_index = body
            force.F_Bq_W = SpatialForce(tau=w[0:3], f=w[3:6])  # p_BoBq_B stays zero: at the body origin.
            forces.append(force)
        output.set_value(forces)
