#!/usr/bin/env python3
"""runge_kutta5 / bogacki_shampine3 restart a rejected step from stale cached kinematics.

Standalone (pydrake only).  One free body (240 kg) hits a Hertz wall (f = K x^1.5 for
x > 0, K = 7.89e8 N/m^1.5, no damping) at 0.1 m/s and bounces back; the wall is a
Python LeafSystem reading the plant's body poses.  Energy must be conserved.
Prints, per scheme, with caching on and with context.DisableCaching(): the relative
energy error after the bounce, steps, rejected steps, derivative evaluations and
calls of the wall's Calc.  Drake 1.51.1: python3 rk5_stale_cache_repro.py
"""

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform
from pydrake.multibody.math import SpatialForce, SpatialVelocity
from pydrake.multibody.plant import AddMultibodyPlant, ExternallyAppliedSpatialForce, MultibodyPlantConfig
from pydrake.multibody.tree import SpatialInertia, UnitInertia
from pydrake.systems.analysis import ApplySimulatorConfig, Simulator, SimulatorConfig
from pydrake.systems.framework import CacheIndex, DiagramBuilder, LeafSystem

K, M, V0, ACCURACY = 7.89e8, 240.0, 0.1, 1e-7


class HertzWall(LeafSystem):
    def __init__(self, body_index, time_dependent=False):
        super().__init__()
        self.calls = 0  # Diagnostic counter only.
        self._body = body_index
        self._poses = self.DeclareAbstractInputPort("body_poses", AbstractValue.Make([RigidTransform()]))
        prerequisites = {self.all_sources_ticket() if time_dependent else self._poses.ticket()}
        self.DeclareAbstractOutputPort(
            "forces", lambda: AbstractValue.Make([ExternallyAppliedSpatialForce()]), self._calc,
            prerequisites_of_calc=prerequisites)

    def _calc(self, context, output):
        self.calls += 1
        x = self._poses.Eval(context)[int(self._body)].translation()[0]
        f = ExternallyAppliedSpatialForce()
        f.body_index = self._body
        f.F_Bq_W = SpatialForce(np.zeros(3), [-K * x**1.5 if x > 0 else 0.0, 0.0, 0.0])
        output.set_value([f])


def cache_entries(system):
    # pydrake has no num_cache_entries(); output-port entries are declared last.
    n = 1 + max(int(system.get_output_port(i).cache_entry().cache_index()) for i in range(system.num_output_ports()))
    return [system.get_cache_entry(CacheIndex(i)) for i in range(n)]


def run(scheme, caching="on", time_dependent=False, accuracy=ACCURACY):
    builder = DiagramBuilder()
    plant, _ = AddMultibodyPlant(MultibodyPlantConfig(time_step=0.0), builder)
    body = plant.AddRigidBody("body", SpatialInertia(M, np.zeros(3), UnitInertia(1.0, 1.0, 1.0)))
    plant.mutable_gravity_field().set_gravity_vector(np.zeros(3))
    plant.Finalize()
    wall = builder.AddSystem(HertzWall(body.index(), time_dependent))
    builder.Connect(plant.get_body_poses_output_port(), wall.get_input_port())
    builder.Connect(wall.get_output_port(), plant.get_applied_spatial_force_input_port())
    diagram = builder.Build()
    context = diagram.CreateDefaultContext()
    plant_context = plant.GetMyContextFromRoot(context)
    plant.SetFreeBodyPose(plant_context, body, RigidTransform([-1e-3, 0.0, 0.0]))
    plant.SetFreeBodySpatialVelocity(plant_context, body, SpatialVelocity(np.zeros(3), [V0, 0.0, 0.0]))
    if caching == "off":
        context.DisableCaching()
    elif caching == "workaround":  # Every entry between the state and the derivatives.
        for system in (plant, wall):
            for entry in cache_entries(system):
                entry.disable_caching(system.GetMyContextFromRoot(context))
    simulator = Simulator(diagram, context)
    ApplySimulatorConfig(SimulatorConfig(integration_scheme=scheme, accuracy=accuracy, max_step_size=0.01), simulator)
    simulator.AdvanceTo(0.04)  # Contact from 10 ms to 22.6 ms; apart at the end.
    v = plant.EvalBodySpatialVelocityInWorld(plant_context, body).translational()[0]
    integrator = simulator.get_integrator()
    return (0.5 * M * v * v / (0.5 * M * V0 * V0) - 1.0, integrator.get_num_steps_taken(),
            integrator.get_num_step_shrinkages_from_error_control(),
            integrator.get_num_derivative_evaluations(), wall.calls)


def mechanism():
    """The rejection path of IntegratorBase::StepOnceErrorControlledAtMost, by hand."""
    plant = AddMultibodyPlant(MultibodyPlantConfig(time_step=0.0), DiagramBuilder())[0]
    body = plant.AddRigidBody("body", SpatialInertia(1.0, np.zeros(3), UnitInertia(1.0, 1.0, 1.0)))
    plant.Finalize()
    context = plant.CreateDefaultContext()
    xc = context.get_mutable_continuous_state_vector()  # Live reference, taken at step start.
    x0 = xc.CopyToVector()
    x1 = x0.copy()
    x1[4] = 1.0  # The trial end state: body at x = 1 m.
    context.SetTimeAndContinuousState(0.1, x1)  # What the stages do (with notifications).
    plant.EvalBodyPoseInWorld(context, body)  # The last stage evaluates at the trial end.
    context.SetTime(0.0)  # Rejected: restore time ...
    xc.SetFromVector(x0)  # ... and state, through the live reference, silently.
    print(f"state x = {context.get_continuous_state_vector()[4]:g} m, but "
          f"EvalBodyPoseInWorld x = {plant.EvalBodyPoseInWorld(context, body).translation()[0]:g} m")


if __name__ == "__main__":
    print("Drake's cache after a rejected step (by hand): ", end="")
    mechanism()
    print("\nHertz wall bounce (energy error = relative change of kinetic energy after it):")
    print(f"{'scheme':<18} {'accuracy':>8}  {'caching':<24} {'energy error':>12} {'steps':>6} {'rejected':>9} {'derivs':>7} {'wall calls':>11}")
    cases = [(s, c, False, ACCURACY) for s in ("runge_kutta3", "runge_kutta5", "bogacki_shampine3") for c in ("on", "off")]
    cases += [("runge_kutta5", "on", True, ACCURACY)]
    cases += [(s, "workaround", False, ACCURACY) for s in ("runge_kutta5", "bogacki_shampine3")]
    cases += [("runge_kutta5", "workaround", False, a) for a in (1e-8, 1e-9)]
    for scheme, caching, time_dependent, accuracy in cases:
        dE, steps, rejected, derivs, calls = run(scheme, caching, time_dependent, accuracy)
        label = {"off": "off (DisableCaching)", "workaround": "on, per-entry workaround"}.get(caching, caching)
        label += ", wall depends on t" if time_dependent else ""
        print(f"{scheme:<18} {accuracy:>8.0e}  {label:<24} {dE:>12.3e} {steps:>6} {rejected:>9} {derivs:>7} {calls:>11}")
