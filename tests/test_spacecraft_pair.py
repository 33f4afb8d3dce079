"""The HIL rig's simulated spacecraft (systems/spacecraft_pair.py, physics/free_bodies.py)
against Drake's own discrete MultibodyPlant of the same two free bodies, the plant the HIL
diagrams stepped before (TAMSI, no contact, docs/physics.md §6.6): one step and three
thousand, spinning fast enough to drift the quaternions' norms, under random forces."""

import numpy as np
import pytest

from docksim_drake.model.hil_diagram import pair_properties, spacecraft_plant
from docksim_drake.model.hil_parameters import hil_parameters
from docksim_drake.model.hil_scenario import load_hil_scenario
from docksim_drake.model.numerical_diagram import body_layout
from docksim_drake.systems.spacecraft_pair import SpacecraftPair, pair_layout


@pytest.fixture(scope="module")
def pair_and_plant():
    scenario = load_hil_scenario(name="DefaultThesis")
    plant, layout = spacecraft_plant(scenario, hil_parameters(scenario))
    plant_context = plant.CreateDefaultContext()
    nq, nv = plant.num_positions(), plant.num_velocities()
    assert layout == body_layout(plant)
    pair = SpacecraftPair(nq, nv, pair_layout(layout, nq), plant.time_step(), pair_properties(plant, plant_context))
    return plant, plant_context, pair, pair.CreateDefaultContext()


def random_state(plant, rng, spin):
    x = np.zeros(plant.num_multibody_states())
    nq = plant.num_positions()
    for name in ("chaser", "target"):
        body = plant.GetBodyByName(name)
        q0, v0 = body.floating_positions_start(), nq + body.floating_velocities_start_in_v()
        q = rng.normal(size=4)
        x[q0 : q0 + 4] = q / np.linalg.norm(q)
        x[q0 + 4 : q0 + 7] = rng.normal(size=3)
        x[v0 : v0 + 3] = spin * rng.normal(size=3)
        x[v0 + 3 : v0 + 6] = 0.1 * rng.normal(size=3)
    return x


@pytest.mark.parametrize("steps, spin", [(1, 0.3), (3000, 3.0)])
def test_the_pair_steps_as_the_discrete_multibody_plant(pair_and_plant, steps, spin):
    plant, plant_context, pair, pair_context = pair_and_plant
    rng = np.random.default_rng(steps)
    x = random_state(plant, rng, spin)
    x_plant, x_pair = x.copy(), x.copy()
    for _ in range(steps):
        tau = 100.0 * rng.normal(size=plant.num_velocities())
        plant.SetPositionsAndVelocities(plant_context, x_plant)
        plant.get_applied_generalized_force_input_port().FixValue(plant_context, tau)
        x_plant = plant.EvalUniquePeriodicDiscreteUpdate(plant_context).value().copy()
        pair.SetState(pair_context, x_pair)
        pair.get_applied_generalized_force_input_port().FixValue(pair_context, tau)
        x_pair = pair.EvalUniquePeriodicDiscreteUpdate(pair_context).value().copy()
    assert not np.array_equal(x_plant, x)
    np.testing.assert_allclose(x_pair, x_plant, rtol=1e-12, atol=1e-14)
    if steps > 1:  # The quaternions drifted off unit norm, the same in both.
        norm = np.linalg.norm(x_pair[0:4])
        assert abs(norm - 1.0) > 1e-6 and norm == pytest.approx(np.linalg.norm(x_plant[0:4]), rel=1e-14)
