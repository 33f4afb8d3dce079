"""What the cases of `docksim verify` share: running a named scenario through the
product's own runner, and the measurements on the per-step logs of a run (peaks and
crossings between steps, energy, normal relative velocity)."""

from __future__ import annotations

import numpy as np

from docksim_drake.physics.events import interpolated_crossing
from docksim_drake.run.numerical_run import NumericalRun, body_columns, total_kinetic_energy
from docksim_drake.physics.relative_kinematics import CONTACT_GEOMETRY as G_
from docksim_drake.run.runner import simulate
from docksim_drake.model.scenario import DEFAULT_SCENARIO_FILE, NumericalScenario, drogue_profile, load_scenario


def named_scenario(name: str, **overrides) -> NumericalScenario:
    """Scenario `name` of diagrams/numerical.yaml with `overrides` (dotted field
    paths, e.g. ``**{"contact.damping": "none"}``)."""
    return load_scenario(DEFAULT_SCENARIO_FILE, name, list(overrides.items()))


def head_on_impact(v0: float, **contact) -> NumericalScenario:
    """`HeadOn` at approach speed `v0` [m/s], friction off, running on past docking
    until 0.1 s after the tip would reach the base, with the `contact` overrides
    (``**{"contact.damping": ...}``)."""
    base = named_scenario("HeadOn")
    gap = drogue_profile(base).depth + base.initial.axial_gap - base.probe.tip_radius  # Tip to base [m].
    return named_scenario(
        "HeadOn",
        stop_on_docking=False,
        **{**contact, "contact.friction": "none", "initial.closing_speed": v0, "duration": gap / v0 + 0.1},
    )


def run_scenario(scenario: NumericalScenario, name: str) -> NumericalRun:
    """The run of `scenario`; a diverged run raises (the case fails), Ctrl-C stops."""
    run = simulate(scenario, name)
    if run.status == "interrupted":
        raise KeyboardInterrupt
    if run.status == "diverged":
        raise RuntimeError(f"{name}: the integration diverged: {run.message}")
    return run


def parabolic_peak(t: np.ndarray, y: np.ndarray) -> tuple[float, float]:
    """(max, time) of y(t) from integrator-step samples: the vertex of the parabola
    through the largest sample and its two neighbours, so that the peak does not
    depend on where the steps happen to fall (the sample itself at an end of the
    record or where the three samples are not concave)."""
    k = int(np.argmax(y))
    if k == 0 or k == len(y) - 1:
        return float(y[k]), float(t[k])
    h0, h2 = t[k - 1] - t[k], t[k + 1] - t[k]
    y0, y1, y2 = y[k - 1], y[k], y[k + 1]
    d0, d2 = (y0 - y1) / h0, (y2 - y1) / h2  # = a h + b at h0 and h2.
    a = (d2 - d0) / (h2 - h0)
    if not a < 0.0:
        return float(y1), float(t[k])
    b = d0 - a * h0
    tau = min(max(-b / (2.0 * a), h0), h2)
    return float(y1 + a * tau * tau + b * tau), float(t[k] + tau)


def zero_crossing(t: np.ndarray, y: np.ndarray, k: int) -> float:
    """Zero crossing of y between steps k and k+1, linearly interpolated."""
    return interpolated_crossing(t, y, k, 0.0)


def step_series(run: NumericalRun) -> dict:
    """Per-body positions, quaternions and velocities at the integrator steps."""
    return body_columns(run.x_step, run.body_layout)


def step_energy(run: NumericalRun, K: float) -> tuple[np.ndarray, np.ndarray]:
    """(kinetic energy, Hertz potential K δ^{n+1}/(n+1)) at every integrator step [J]."""
    ke = total_kinetic_energy(step_series(run), run.mass, run.inertia)
    n = run.exponent
    pen = np.clip(run.geometry_step[:, G_["penetration"]], 0.0, None)
    return ke, K * pen ** (n + 1.0) / (n + 1.0)


def normal_relative_velocity(run: NumericalRun, k: int, n_W: np.ndarray) -> float:
    """(v_chaser − v_target) · n at step k, from the CoM velocities (valid when neither
    body rotates, which the head-on case checks)."""
    x = run.x_step[k]
    vc, vt = run.body_layout["chaser"][1], run.body_layout["target"][1]
    return float(np.dot(x[vc + 3 : vc + 6] - x[vt + 3 : vt + 6], n_W))
