"""PhysicsWatchdog: ends a simulation whose physics has gone wrong (README, "When
things go wrong")."""

import math

import numpy as np
from pydrake.systems.framework import BasicVector, EventStatus, LeafSystem, NumericParameterIndex

from docksim_drake.physics.relative_kinematics import CONTACT_GEOMETRY
from docksim_drake.physics.vectors import FRAME_KINEMATICS, VectorLayout
from docksim_drake.physics.probe_compliance import contact_potential
from docksim_drake.physics.watchdog import OK, WatchdogLimits, breach, breach_reason, kinetic_energy

WATCHDOG_PARAMETERS = VectorLayout(
    "PhysicsWatchdogParameters",
    [
        ("chaser_mass", 1),  # [kg], from the plant's Context.
        ("chaser_inertia", 3),  # Principal moments about the CoM, body axes [kg m²].
        ("target_mass", 1),  # [kg].
        ("target_inertia", 3),  # [kg m²].
        ("stiffness", 1),  # K_c of the contact law's Context [N/m^n].
        ("exponent", 1),  # n [-].
        ("tip_radius", 1),  # R_p of the detector's Context [m].
        ("energy_tolerance", 1),  # WatchdogLimits, from the scenario's `watchdog` [-].
        ("energy_floor", 1),  # [J].
        ("max_penetration_fraction", 1),  # [-].
        ("probe_lateral_compliance", 1),  # The quasi-static flexible probe's (physics/probe_compliance.py); 0: rigid [m/N].
        ("probe_axial_compliance", 1),  # [m/N].
    ],
)

WATCHDOG_STATUS = VectorLayout(
    "PhysicsWatchdogStatus",
    [
        ("breach", 1),  # watchdog.OK, ENERGY, PENETRATION or NON_FINITE.
        ("energy", 1),  # Kinetic energy of both bodies + Hertz potential [J].
        ("initial_energy", 1),  # Its value at initialization, E0 [J].
        ("penetration", 1),  # δ [m].
    ],
)

_P = {name: WATCHDOG_PARAMETERS[name] for name in WATCHDOG_PARAMETERS.names()}
assert (_P["stiffness"], _P["exponent"], _P["probe_lateral_compliance"], _P["probe_axial_compliance"]) == (8, 9, 14, 15)


def contact_potential_of(g, p) -> float:
    """The contact's elastic energy [J] from a CONTACT_GEOMETRY vector `g` and the
    WATCHDOG_PARAMETERS `p`: the Hertz potential, with a quasi-static flexible probe the
    contact's and the tube's in series (physics/probe_compliance.py)."""
    return contact_potential(
        float(g[_PENETRATION]), float(g[_DISTANCE]), g[_N_W], g[_N_W + 1], g[_N_W + 2],
        g[_P_AOC_W], g[_P_AOC_W + 1], g[_P_AOC_W + 2], p[8], p[9], p[14], p[15],
    )  # fmt: skip


_PENETRATION = CONTACT_GEOMETRY["penetration"]
_DISTANCE = CONTACT_GEOMETRY["distance"]
_N_W = CONTACT_GEOMETRY["n_W"].start
_P_AOC_W = CONTACT_GEOMETRY["p_AoC_W"].start


class PhysicsWatchdog(LeafSystem):
    """Checks at every integrator step that the model stays physical, and stops the
    Simulator when it does not.

    .. pydrake_system::

        name: PhysicsWatchdog
        input_ports:
        - chaser_kinematics
        - target_kinematics
        - contact_geometry
        output_ports:
        - status

    The kinematics inputs are the FRAME_KINEMATICS of the two bodies' frames at their
    centres of mass (the numerical diagram's frame_kinematics Selector); the geometry
    is the contact unit's contact_geometry.  Three limits (docksim_drake/physics/watchdog.py):
    the total energy of the passive model, kinetic energy plus the Hertz potential, may
    not rise above its initial value E0 by more than ``energy_tolerance`` · E0 +
    ``energy_floor``; the penetration may not exceed ``max_penetration_fraction`` of
    the tip radius; the state must stay finite.

    E0 is discrete state, set by an initialization event from the inputs at
    ``Simulator.Initialize()``.  A per-step publish returns
    ``EventStatus.ReachedTermination`` on a breach (``EventStatus.Failed`` crashes
    pydrake 1.51), so ``AdvanceTo`` returns with the breaching step logged; the
    ``status`` output (WATCHDOG_STATUS) says which limit broke, and `reason()` says it
    in words.  Masses, inertias, stiffness, tip radius and limits are one numeric
    parameter vector (WATCHDOG_PARAMETERS), which the runner writes from the plant's
    and the contact unit's Contexts before each run.
    """

    def __init__(self, parameters=None):
        super().__init__()
        default = np.ones(WATCHDOG_PARAMETERS.size) if parameters is None else np.asarray(parameters, dtype=float)
        self._parameters_index = self.DeclareNumericParameter(BasicVector(default))
        self._chaser_input = self.DeclareVectorInputPort("chaser_kinematics", FRAME_KINEMATICS.size)
        self._target_input = self.DeclareVectorInputPort("target_kinematics", FRAME_KINEMATICS.size)
        self._geometry_input = self.DeclareVectorInputPort("contact_geometry", CONTACT_GEOMETRY.size)
        self._initial_energy_index = self.DeclareDiscreteState([math.nan])
        self._status_output = self.DeclareVectorOutputPort(
            "status",
            BasicVector(WATCHDOG_STATUS.size),
            self._calc_status,
            prerequisites_of_calc={
                self._chaser_input.ticket(),
                self._target_input.ticket(),
                self._geometry_input.ticket(),
                self.discrete_state_ticket(self._initial_energy_index),
                self.numeric_parameter_ticket(NumericParameterIndex(self._parameters_index)),
            },
        )
        self.DeclareInitializationDiscreteUpdateEvent(self._initialize)
        self.DeclarePerStepPublishEvent(self._check)

    @staticmethod
    def parameter_vector(chaser_mass, chaser_inertia, target_mass, target_inertia, stiffness, exponent, tip_radius, limits: WatchdogLimits,
                         compliances=(0.0, 0.0)) -> np.ndarray:
        return np.array(
            [chaser_mass, *chaser_inertia, target_mass, *target_inertia, stiffness, exponent, tip_radius, *limits, *compliances], dtype=float
        )

    def SetParams(self, context, vector) -> None:
        """Writes a WATCHDOG_PARAMETERS vector into `context` (this system's context)."""
        context.get_mutable_numeric_parameter(self._parameters_index).SetFromVector(np.asarray(vector, dtype=float))

    def GetParams(self, context) -> np.ndarray:
        return context.get_numeric_parameter(self._parameters_index).CopyToVector()

    def get_chaser_kinematics_input_port(self):
        return self._chaser_input

    def get_target_kinematics_input_port(self):
        return self._target_input

    def get_contact_geometry_input_port(self):
        return self._geometry_input

    def get_status_output_port(self):
        return self._status_output

    def status(self, context) -> np.ndarray:
        """The WATCHDOG_STATUS vector in `context` (this system's context)."""
        return self._status_output.Eval(context).copy()

    def reason(self, context) -> str:
        """Why the watchdog stopped the run, or "" if no limit is broken."""
        s = self.status(context)
        code = int(s[WATCHDOG_STATUS["breach"]]) if math.isfinite(s[0]) else 0
        if code == OK:
            return ""
        p = self.GetParams(context)
        return breach_reason(
            code,
            context.get_time(),
            float(s[WATCHDOG_STATUS["energy"]]),
            float(s[WATCHDOG_STATUS["initial_energy"]]),
            float(s[WATCHDOG_STATUS["penetration"]]),
            float(p[_P["tip_radius"]]),
            WatchdogLimits(*p[_P["energy_tolerance"] : _P["max_penetration_fraction"] + 1].tolist()),
        )

    def _energy(self, context, p) -> tuple[float, float, bool]:
        """(total energy [J], penetration [m], whether the state is finite)."""
        c = self._chaser_input.Eval(context).tolist()
        t = self._target_input.Eval(context).tolist()
        g = self._geometry_input.Eval(context)
        delta = g[_PENETRATION].item()
        energy = kinetic_energy(c, p[0], p[1:4]) + kinetic_energy(t, p[4], p[5:8]) + contact_potential_of(g, p)
        return energy, delta, math.isfinite(sum(c) + sum(t))

    def _calc_status(self, context, output) -> None:
        p = context.get_numeric_parameter(self._parameters_index).get_value().tolist()
        energy, delta, finite = self._energy(context, p)
        e0 = context.get_discrete_state(self._initial_energy_index).GetAtIndex(0)
        code = breach(energy, e0, delta, p[10], finite, WatchdogLimits(p[11], p[12], p[13]))
        output.SetFromVector([code, energy, e0, delta])

    def _initialize(self, context, discrete_state) -> None:
        p = context.get_numeric_parameter(self._parameters_index).get_value().tolist()
        energy, _, _ = self._energy(context, p)
        discrete_state.get_mutable_vector(self._initial_energy_index).SetAtIndex(0, energy)

    def _check(self, context):
        # Hot path, once per integrator step (≈ 8 µs): plain floats, no output port (the
        # status output, which `reason` reads, is computed only when asked for), the
        # limits of watchdog.breach compared inline.
        p = context.get_numeric_parameter(self._parameters_index).get_value().tolist()
        c = self._chaser_input.Eval(context).tolist()
        t = self._target_input.Eval(context).tolist()
        g = self._geometry_input.Eval(context)
        delta = g[_PENETRATION]
        energy = kinetic_energy(c, p[0], p[1:4]) + kinetic_energy(t, p[4], p[5:8])
        if delta > 0.0:
            energy += contact_potential_of(g, p) if p[14] > 0.0 or p[15] > 0.0 else p[8] * delta ** (p[9] + 1.0) / (p[9] + 1.0)
        e0 = context.get_discrete_state_vector().GetAtIndex(0)
        if energy <= e0 * (1.0 + p[11]) + p[12] and delta <= p[13] * p[10] and math.isfinite(energy + sum(c) + sum(t)):
            return EventStatus.DidNothing()
        return EventStatus.ReachedTermination(self, "physics watchdog")
