"""`docksim verify`: the contact physics checked against analytic results and
conservation laws (SPEC §13, issue 3).

Seven cases, each run through the real systems (the numerical diagram through
`numerical_run.simulate`, or the detector and contact LeafSystems in a small
diagram of their own), each compared with an *independent* reference: a closed-form
result, the exact solution of the law's own equation, a brute-force computation, or
the same run at tighter settings.

1. ``hertz``         head-on impact on the base disc, no damping/friction: δ_max,
                     F_max, contact duration, restitution, K_c (SPEC §13).
2. ``restitution``   hunt_crossley, lankarani_nikravesh, flores over e and v0:
                     measured e against the exact solution of each law, and against
                     the nominal e where the law is meant to hold.
3. ``conservation``  the thesis scenario without damping and friction: energy,
                     linear and angular momentum.
4. ``passivity``     the thesis scenario with damping and friction: the total energy
                     never rises.
5. ``convergence``   defaults against halved accuracy/max step and another scheme.
6. ``geometry``      the ConeCollisionDetector LeafSystem against brute-force closest
                     points on a densely sampled surface, 10 000 tip positions.
7. ``friction``      a driven slide along the docking-cylinder wall: μ(s) and work.

Every result is a row ``{case, quantity, unit, expected, simulated, relative_error,
absolute_error, tolerance, tolerance_kind, passed, reference, note}``.  A row with
``passed: null`` is reported, not gated (outside the stated validity of a law).
`run_verification()` writes ``verification.json`` (the rows plus an overall
``passed``), ``verification.html`` (self-contained: tables and one plot per case as
base64 PNG) and ``plots/<case>.png``, each atomically.
"""

from __future__ import annotations

import base64
import dataclasses
import html
import io
import math
import platform
import time
import traceback
from datetime import datetime, timezone
from importlib import metadata
from pathlib import Path
from typing import Callable, Optional

import numpy as np
from pydrake.math import RigidTransform, RollPitchYaw, RotationMatrix
from pydrake.systems.analysis import ApplySimulatorConfig, Simulator, SimulatorConfig
from pydrake.systems.framework import DiagramBuilder, LeafSystem, TriggerType
from pydrake.systems.primitives import LogVectorOutput

from docksim_drake import geometry
from docksim_drake.contact_law import ContactLaws
from docksim_drake.docking_contact import DockingContact
from docksim_drake.events import contact_intervals, interpolated_crossing
from docksim_drake.numerical_diagram import docking_contact_parameters
from docksim_drake.numerical_run import BODIES, NumericalRun, body_columns, momentum, total_kinetic_energy
from docksim_drake.relative_kinematics import CONTACT_GEOMETRY as G_
from docksim_drake.runner import simulate
from docksim_drake import signals
from docksim_drake.outputs import write_atomic, write_json, write_text
from docksim_drake.scenario import (
    DEFAULT_SCENARIO_FILE,
    R_DC_ALIGNED,
    X_CP,
    X_TD,
    NumericalScenario,
    drogue_profile,
    initial_state,
    load_scenario,
)
from docksim_drake.systems.cone_collision_detector import ConeCollisionDetector
from docksim_drake.systems.hunt_crossley_contact import CONTACT_FORCE as F_
from docksim_drake.vectors import FRAME_KINEMATICS, pose_vector

# ---------------------------------------------------------------------------
# Tolerances and gating (the numbers the report is judged by).

HERTZ_TOLERANCE = 5e-3  # δ_max, F_max, contact duration: 0.5 % (issue 3).
HERTZ_RESTITUTION_TOLERANCE = 1e-3  # e = 1 within 0.1 % (issue 3).
STIFFNESS_TOLERANCE = 1e-9  # f_n / δ^1.5 against the SPEC §4 Hertz stiffness.
LAW_TOLERANCE = 1e-3  # Measured e against the exact solution of the law: 0.1 %.
NOMINAL_E_TOLERANCE = 3e-2  # Measured e against the law's nominal e: 3 % (issue 3).
# Smallest nominal e at which each law is gated against its nominal e.  Hunt-Crossley
# (1975) and Lankarani-Nikravesh (1990) are derived for weakly dissipative impacts,
# e close to 1; Flores et al. (2011) propose their law for the whole range, but its
# closed form is an approximation too: the exact solution of the law (below) is 14.6 %
# below the nominal e at e = 0.3 and 5.9 % at 0.5, 2.4 % at 0.7.  The thresholds are the
# nominal e from which each law's own exact solution is within the 3 % tolerance, so
# that the gate tests the simulation against what the law can deliver.
RESTITUTION_GATED_FROM = {"hunt_crossley": 0.9, "lankarani_nikravesh": 0.9, "flores": 0.7}
RESTITUTION_LAWS = ("hunt_crossley", "lankarani_nikravesh", "flores")
RESTITUTION_VALUES = (0.3, 0.5, 0.7, 0.9)
ENERGY_DRIFT_TOLERANCE = 1e-6  # Relative (issue 3).
LINEAR_MOMENTUM_TOLERANCE = 1e-9  # [N s] (numerical-model issue).
ANGULAR_MOMENTUM_TOLERANCE = 1e-7  # [N m s].
# Conservation and passivity run at this accuracy: at the default 1e-6 the energy of
# the conservative run drifts by ~2e-5 (a few impacts of ~100 steps each), at 1e-8 by
# ~2e-7.  It is a setting of the case, not of the product.
ENERGY_CASE_ACCURACY = 1e-8
CONVERGENCE_TOLERANCE = 5e-3  # 0.5 % (SPEC §5, issue 3).
# The second scheme of the convergence case.  Not runge_kutta5 or bogacki_shampine3:
# in pydrake 1.51 a step they retry after an error-control rejection starts from
# cached kinematics of the rejected trial state (see the README's verification note),
# and their few, long contact steps undersample force peaks.  radau3 is implicit,
# third order and error-controlled: a different method family from runge_kutta3.
SECOND_SCHEME = "radau3"
GEOMETRY_POINTS = 10_000
GEOMETRY_SEED = 20140301  # Fixed: the report is reproducible.
FRICTION_TOLERANCE = 1e-9  # μ, load and direction: exact up to round-off.
FRICTION_WORK_TOLERANCE = 1e-6  # Work from the integrated power, RK3 at accuracy 1e-9 (measured ~1e-8).

# ---------------------------------------------------------------------------
# Rows.


def make_row(
    case: str,
    quantity: str,
    expected: float,
    simulated: float,
    tolerance: Optional[float],
    *,
    kind: str = "relative",
    unit: str = "",
    reference: str = "",
    note: str = "",
    gated: bool = True,
) -> dict:
    """One table row.  `kind` says whether `tolerance` bounds the relative error
    |simulated − expected| / |expected| or the absolute error (in `unit`).  A row that
    is not `gated` is reported with `passed: None`.  A non-finite `simulated` fails."""
    if kind not in ("relative", "absolute"):
        raise ValueError(f"kind must be 'relative' or 'absolute', got {kind!r}")
    expected = float(expected)
    simulated = float(simulated)
    if not math.isfinite(expected):
        raise ValueError(f"{case}: {quantity}: the expected value must be finite, got {expected}")
    finite = math.isfinite(simulated)
    absolute_error = abs(simulated - expected) if finite else None
    relative_error = absolute_error / abs(expected) if finite and expected != 0.0 else None
    if kind == "relative" and expected == 0.0:
        raise ValueError(f"{case}: {quantity}: a relative tolerance needs a non-zero expected value")
    passed = None
    if gated:
        if tolerance is None:
            raise ValueError(f"{case}: {quantity}: a gated row needs a tolerance")
        error = relative_error if kind == "relative" else absolute_error
        passed = bool(finite and error <= tolerance)
    elif not finite:
        note = (note + "; " if note else "") + f"non-finite value {simulated}"
    return {
        "case": case,
        "quantity": quantity,
        "unit": unit,
        "expected": expected,
        "simulated": simulated if finite else None,
        "relative_error": relative_error,
        "absolute_error": absolute_error,
        "tolerance": float(tolerance) if gated else None,
        "tolerance_kind": kind,
        "passed": passed,
        "reference": reference,
        "note": note,
    }


def overall_passed(rows: list[dict]) -> bool:
    """True when there is at least one gated row and every gated row passed."""
    gated = [r for r in rows if r["passed"] is not None]
    return bool(gated) and all(r["passed"] for r in gated)


@dataclasses.dataclass
class CaseResult:
    key: str
    title: str
    proves: str  # One paragraph: what the case shows.
    method: list[str]  # How it is measured: settings, measurement choices, gating.
    rows: list[dict]
    figure_png: Optional[bytes]  # The case's plot.
    wall_time_s: float = 0.0


# ---------------------------------------------------------------------------
# Independent references (from the SPEC's formulas, not from docksim_drake).


def reference_stiffness(scenario: NumericalScenario) -> float:
    """K_c = (4/3) E* sqrt(R_p), 1/E* = (1−ν_p²)/E_p + (1−ν_d²)/E_d (SPEC §4) [N/m^1.5]."""
    if scenario.contact.stiffness is not None:
        return float(scenario.contact.stiffness)
    p, d = scenario.probe.material, scenario.drogue.material
    inv = (1.0 - p.poisson_ratio**2) / p.youngs_modulus + (1.0 - d.poisson_ratio**2) / d.youngs_modulus
    return 4.0 / 3.0 / inv * math.sqrt(scenario.probe.tip_radius)


# Contact duration of an undamped Hertz impact: T = c δ_max / v0 with
# c = 2 ∫₀¹ (1 − x^{5/2})^{−1/2} dx = (4/5) B(2/5, 1/2) = 2.94325… (SPEC §13's 2.943).
HERTZ_DURATION_FACTOR = 0.8 * math.gamma(0.4) * math.gamma(0.5) / math.gamma(0.9)


def hertz_reference(K: float, m: float, v0: float) -> tuple[float, float, float]:
    """(δ_max [m], F_max [N], duration [s]) of an undamped Hertz impact (SPEC §13)."""
    delta_max = (5.0 * m * v0**2 / (4.0 * K)) ** 0.4
    return delta_max, K * delta_max**1.5, HERTZ_DURATION_FACTOR * delta_max / v0


def damping_coefficient(law: str, e: float) -> float:
    """λ = c v_i of the restitution-based laws of SPEC §4 (D = K δ^n · λ δ̇ / v_i)."""
    if law == "hunt_crossley":
        return 1.5 * (1.0 - e)
    if law == "lankarani_nikravesh":
        return 0.75 * (1.0 - e * e)
    if law == "flores":
        return 1.6 * (1.0 - e) / e
    raise ValueError(f"not a restitution law: {law!r}")


def exact_restitution(lam: float) -> float:
    """The restitution that a force K δ^n (1 + λ δ̇/v_i) really produces.

    With u = δ̇/v_i, m v_i² u du/dδ = −K δ^n (1 + λu) separates; integrating from
    entry (δ = 0, u = 1) to exit (δ = 0, u = −e) gives the phase-plane result
    (Marhefka & Orin 1999)  λ(1 + e) = ln((1 + λ)/(1 − λe)),  independent of n, K, m
    and v_i.  Solved for e by bisection.  Valid while 1 − λe > 0 (no tensile force to
    clip), which holds for every root."""
    if lam <= 0.0:
        return 1.0
    f = lambda e: math.log((1.0 + lam) / (1.0 - lam * e)) - lam * (1.0 + e)  # noqa: E731
    lo, hi = 0.0, min(1.0, (1.0 - 1e-15) / lam)  # f(0) < 0 < f(hi).
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if f(mid) < 0.0 else (lo, mid)
    return 0.5 * (lo + hi)


def reference_friction_coefficient(s, law: str, mu_s: float, mu_d: float, v_s: float, v_d: float):
    """μ(s) of SPEC §4, vectorised over slip speeds s ≥ 0."""
    s = np.asarray(s, dtype=float)
    if law == "adams_step":
        h = lambda x: 3.0 * x**2 - 2.0 * x**3  # noqa: E731
        return np.where(
            s <= v_s,
            mu_s * (-1.0 + 2.0 * h((s + v_s) / (2.0 * v_s))),
            np.where(s <= v_d, mu_s + (mu_d - mu_s) * h(np.clip((s - v_s) / (v_d - v_s), 0.0, 1.0)), mu_d),
        )
    if law == "thesis_sine":
        return np.where(s < v_d, mu_s * np.sin(0.75 * np.pi * s / v_d), mu_d)
    if law == "none":
        return np.zeros_like(s)
    raise ValueError(f"unknown friction law {law!r}")


def hertz_pulse(n: int = 3001) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The universal undamped Hertz pulse: x = δ/δ_max against τ = t v0/δ_max, from
    x'' = −(5/4) x^{3/2}, x(0) = 0, x'(0) = 1 (fixed-step RK4, for the plots only).
    Returns (τ, x, F/F_max = x^{3/2})."""
    tau_end = HERTZ_DURATION_FACTOR
    h = tau_end / (n - 1)
    f = lambda x: -1.25 * max(x, 0.0) ** 1.5  # noqa: E731
    tau, xs = np.linspace(0.0, tau_end, n), np.zeros(n)
    x, u = 0.0, 1.0
    for i in range(1, n):
        k1x, k1u = u, f(x)
        k2x, k2u = u + 0.5 * h * k1u, f(x + 0.5 * h * k1x)
        k3x, k3u = u + 0.5 * h * k2u, f(x + 0.5 * h * k2x)
        k4x, k4u = u + h * k3u, f(x + h * k3x)
        x += h / 6.0 * (k1x + 2 * k2x + 2 * k3x + k4x)
        u += h / 6.0 * (k1u + 2 * k2u + 2 * k3u + k4u)
        xs[i] = x
    xs = np.clip(xs, 0.0, None)
    return tau, xs, xs**1.5


# ---------------------------------------------------------------------------
# Measurements on the per-step logs.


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


def _crossing(t: np.ndarray, y: np.ndarray, k: int) -> float:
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


def _run(scenario: NumericalScenario, name: str) -> NumericalRun:
    run = simulate(scenario, name)
    if run.status == "interrupted":
        raise KeyboardInterrupt
    if run.status == "diverged":
        raise RuntimeError(f"{name}: the integration diverged: {run.message}")
    return run


def _scenario(name: str, **overrides) -> NumericalScenario:
    return load_scenario(DEFAULT_SCENARIO_FILE, name, list(overrides.items()))


# ---------------------------------------------------------------------------
# Plotting.

COLORS = ("#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e", "#8c564b", "#17becf")


def _figure(width: float = 11.0, height: float = 4.2, ncols: int = 2):
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(width, height), layout="constrained")
    FigureCanvasAgg(fig)
    axes = fig.subplots(1, ncols, squeeze=False)[0]
    for ax in axes:
        ax.grid(True, alpha=0.3)
    return fig, axes


def _png(fig) -> bytes:
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=110)
    return buf.getvalue()


# ---------------------------------------------------------------------------
# Case 1: Hertz impact.


def case_hertz(quick: bool) -> CaseResult:
    key = "hertz"
    speeds = (0.05, 0.2) if quick else (0.05, 0.1, 0.2)
    rows, curves = [], []
    base = _scenario("HeadOn")
    gap = drogue_profile(base).depth + base.initial.axial_gap - base.probe.tip_radius  # Tip to base [m].
    m_c, m_t = base.chaser.mass, base.target.mass
    m = m_c * m_t / (m_c + m_t)
    K = reference_stiffness(base)
    offsets = []
    for v0 in speeds:
        sc = _scenario(
            "HeadOn",
            stop_on_docking=False,
            **{
                "contact.damping": "none",
                "contact.friction": "none",
                "initial.closing_speed": v0,
                "duration": gap / v0 + 0.1,
            },
        )
        run = _run(sc, f"HeadOn v0={v0}")
        t, g, info = run.t_step, run.geometry_step, run.force_step
        pen = g[:, G_["penetration"]]
        intervals = contact_intervals(pen)
        if len(intervals) != 1:
            raise RuntimeError(f"v0 = {v0}: expected one impact, got {len(intervals)}")
        k0, k1 = intervals[0]
        if k0 == 0 or k1 == len(t) - 1:
            raise RuntimeError(f"v0 = {v0}: the run does not cover the whole impact")
        kp = k0 + int(np.argmax(pen[k0 : k1 + 1]))
        n_W = g[kp, G_["n_W"]]
        # Effective mass m_c m_t/(m_c + m_t) needs the line of action through both CoMs.
        p_WC = g[kp, G_["p_WC"]]
        series = step_series(run)
        for body in BODIES:
            r = series[f"{body}_position_W"][kp] - p_WC
            offsets.append(float(np.linalg.norm(np.cross(r, n_W))))
        w_max = max(float(np.abs(series[f"{b}_angular_velocity_W"]).max()) for b in BODIES)
        if max(offsets) > 1e-9 or w_max > 1e-9:
            raise RuntimeError(f"v0 = {v0}: the contact force does not pass through both CoMs (offset {max(offsets):.3g} m)")
        delta_ref, force_ref, duration_ref = hertz_reference(K, m, v0)
        delta_max, _ = parabolic_peak(t[k0 - 1 : k1 + 2], pen[k0 - 1 : k1 + 2])
        fn = info[:, F_["normal_force"]]
        force_max, _ = parabolic_peak(t[k0 - 1 : k1 + 2], fn[k0 - 1 : k1 + 2])
        t_on, t_off = _crossing(t, pen, k0 - 1), _crossing(t, pen, k1)
        v_in = normal_relative_velocity(run, k0 - 1, n_W)
        v_out = normal_relative_velocity(run, k1 + 1, n_W)
        e = -v_out / v_in
        label = f"v0 = {v0:g} m/s"
        ref = "SPEC §13 Hertz formula, m = m_c m_t/(m_c + m_t)"
        rows += [
            make_row(key, f"max penetration δ_max, {label}", delta_ref, delta_max, HERTZ_TOLERANCE, unit="m", reference=ref,
                     note="parabola through the three step samples around the maximum"),
            make_row(key, f"peak normal force F_max, {label}", force_ref, force_max, HERTZ_TOLERANCE, unit="N", reference=ref,
                     note="parabola through the three step samples around the maximum"),
            make_row(key, f"contact duration, {label}", duration_ref, t_off - t_on, HERTZ_TOLERANCE, unit="s",
                     reference=f"{HERTZ_DURATION_FACTOR:.5f} δ_max/v0 (exact Beta-function constant)",
                     note="zero crossings of δ interpolated between steps"),
            make_row(key, f"restitution −v_out/v_in, {label}", 1.0, e, HERTZ_RESTITUTION_TOLERANCE,
                     reference="1 (no damping)", note="normal relative velocity at the last step before and first after contact"),
        ]
        if v0 == speeds[0]:
            rows.append(
                make_row(key, "stiffness f_n/δ^1.5 at the deepest step", K, fn[kp] / pen[kp] ** 1.5, STIFFNESS_TOLERANCE,
                         unit="N/m^1.5", reference="SPEC §4: (4/3) E* sqrt(R_p) from the two materials")
            )
        curves.append((v0, t[k0 - 1 : k1 + 2] - t_on, pen[k0 - 1 : k1 + 2], fn[k0 - 1 : k1 + 2], delta_ref, force_ref))

    fig, (ax1, ax2) = _figure()
    tau, x, f = hertz_pulse()
    for i, (v0, tt, dd, ff, dref, fref) in enumerate(curves):
        c = COLORS[i]
        d_line = np.linspace(0.0, dref, 200)
        ax1.plot(np.clip(dd, 0, None) * 1e3, ff, "o", ms=3.5, color=c, label=f"simulated, v0 = {v0:g} m/s")
        ax1.plot(d_line * 1e3, K * d_line**1.5, color="k", lw=0.9)
        ax2.plot(tt * v0 / dref, ff / fref, "o", ms=3, color=c, label=f"v0 = {v0:g} m/s")
    ax1.plot([], [], color="k", lw=0.9, label="analytic K_c δ^1.5")
    ax1.set(xlabel="penetration δ [mm]", ylabel="normal force f_n [N]", title="Force–penetration (loading and unloading)")
    ax1.legend(fontsize=8)
    ax2.plot(tau, f, "k-", lw=1.2, label="Hertz solution")
    ax2.set(xlabel="t v0 / δ_max", ylabel="f_n / F_max", title="Normalised pulse: every speed on the Hertz solution")
    ax2.legend(fontsize=8)
    return CaseResult(
        key,
        "Hertz impact",
        "The numerical diagram reproduces the closed-form Hertz impact of a sphere on a plane (SPEC §13) for the "
        "effective mass of the two free spacecraft: the stiffness it applies is the SPEC §4 Hertz stiffness, and "
        "maximum penetration, peak force, contact duration and the restitution of 1 follow.",
        [
            f"Scenario HeadOn (both CoMs and the tip on the drogue axis; checked: the line of action passes within "
            f"{max(offsets):.1e} m of both CoMs and neither body rotates), stop_on_docking false, damping and friction "
            f"none, approach speeds {', '.join(f'{v:g}' for v in speeds)} m/s, default integrator (runge_kutta3, "
            "accuracy 1e-6, max step 0.02 s).",
            f"m = m_c m_t/(m_c + m_t) = {m:.4f} kg, K_c = {K:.6g} N/m^1.5 from the materials (SPEC §4).",
            "δ_max and F_max: vertex of the parabola through the largest per-step sample and its two neighbours "
            "(the raw step maximum is within ~2e-5 of it at these settings). Contact duration: the two zero "
            "crossings of δ, interpolated linearly between steps (δ is linear in time at both ends of the pulse). "
            "Restitution: normal relative velocity at the last free-flight step before and the first after contact.",
            f"Tolerances: 0.5 % on δ_max, F_max and duration, 0.1 % on e (issue 3); {STIFFNESS_TOLERANCE:g} on K_c.",
        ],
        rows,
        _png(fig),
    )


# ---------------------------------------------------------------------------
# Case 2: restitution laws.


def case_restitution(quick: bool) -> CaseResult:
    key = "restitution"
    speeds = (0.1,) if quick else (0.05, 0.1, 0.2)
    base = _scenario("HeadOn")
    gap = drogue_profile(base).depth + base.initial.axial_gap - base.probe.tip_radius
    rows, points = [], []
    for law in RESTITUTION_LAWS:
        for e in RESTITUTION_VALUES:
            e_law = exact_restitution(damping_coefficient(law, e))
            for v0 in speeds:
                sc = _scenario(
                    "HeadOn",
                    stop_on_docking=False,
                    **{
                        "contact.damping": law,
                        "contact.restitution": e,
                        "contact.friction": "none",
                        "initial.closing_speed": v0,
                        "duration": gap / v0 + 0.1,
                    },
                )
                run = _run(sc, f"HeadOn {law} e={e} v0={v0}")
                pen = run.geometry_step[:, G_["penetration"]]
                intervals = contact_intervals(pen)
                if len(intervals) != 1 or intervals[0][1] == len(pen) - 1:
                    raise RuntimeError(f"{law} e={e} v0={v0}: expected one complete impact, got {len(intervals)}")
                k0, k1 = intervals[0]
                n_W = run.geometry_step[k0, G_["n_W"]]
                measured = -normal_relative_velocity(run, k1 + 1, n_W) / normal_relative_velocity(run, k0 - 1, n_W)
                label = f"{law}, e = {e:g}, v0 = {v0:g} m/s"
                rows.append(
                    make_row(key, f"e against the law's exact solution: {label}", e_law, measured, LAW_TOLERANCE,
                             reference="phase-plane solution λ(1+e) = ln((1+λ)/(1−λe))")
                )
                gated = e >= RESTITUTION_GATED_FROM[law] - 1e-12
                rows.append(
                    make_row(key, f"e against the nominal e: {label}", e, measured, NOMINAL_E_TOLERANCE if gated else None,
                             reference="the law's parameter e", gated=gated,
                             note="" if gated else f"reported, not gated: {law} is gated for e ≥ {RESTITUTION_GATED_FROM[law]:g}")
                )
                points.append((law, e, v0, measured, gated))

    fig, (ax1, ax2) = _figure()
    e_line = np.linspace(0.2, 1.0, 161)
    ax1.fill_between(e_line, e_line * (1 - NOMINAL_E_TOLERANCE), e_line * (1 + NOMINAL_E_TOLERANCE), color="0.85",
                     label="nominal e ± 3 %")
    ax1.plot(e_line, e_line, "k-", lw=0.8)
    for i, law in enumerate(RESTITUTION_LAWS):
        c = COLORS[i]
        ax1.plot(e_line, [exact_restitution(damping_coefficient(law, x)) for x in e_line], "-", color=c, lw=1.0,
                 alpha=0.7, label=f"{law}: exact solution of the law")
        for (lw, e, v0, measured, gated) in points:
            if lw == law:
                ax1.plot(e, measured, "o", ms=6, color=c, mfc=c if gated else "white")
                ax2.plot(e, measured / exact_restitution(damping_coefficient(law, e)) - 1.0, "o", ms=5, color=c,
                         mfc=c if gated else "white")
        ax2.plot([], [], "o", color=c, label=law)
    ax1.plot([], [], "ko", ms=6, label="simulated (filled: gated)")
    ax1.set(xlabel="nominal e (law parameter)", ylabel="measured e = −v_out/v_in", title="Restitution versus target")
    ax1.legend(fontsize=7, loc="upper left")
    ax2.axhspan(-LAW_TOLERANCE, LAW_TOLERANCE, color="0.9", label="±0.1 %")
    ax2.set(xlabel="nominal e", ylabel="measured / exact − 1", title="Simulation against the exact solution of each law")
    ax2.legend(fontsize=7)
    gates = ", ".join(f"{law} for e ≥ {v:g}" for law, v in RESTITUTION_GATED_FROM.items())
    return CaseResult(
        key,
        "Restitution laws",
        "Each restitution-based damping law produces, through the diagram, exactly the coefficient of restitution its "
        "equation implies (at every e and approach speed: the latched impact speed makes e independent of v0), and "
        "the nominal e within 3 % where the law is meant to hold.",
        [
            f"HeadOn as in the Hertz case, friction none, e ∈ {{{', '.join(f'{x:g}' for x in RESTITUTION_VALUES)}}}, "
            f"v0 ∈ {{{', '.join(f'{v:g}' for v in speeds)}}} m/s; measured e = −v_out/v_in from the normal relative "
            "velocity at the free-flight steps around the impact.",
            "Exact reference: for any force K δ^n (1 + λ δ̇/v_i) the phase-plane integral gives λ(1+e) = "
            "ln((1+λ)/(1−λe)) (Marhefka & Orin 1999), with λ = 3(1−e)/2 (Hunt-Crossley), 3(1−e²)/4 "
            "(Lankarani-Nikravesh), 8(1−e)/(5e) (Flores). Gated at 0.1 % for every point.",
            f"Nominal e, gated at 3 %: {gates}. Hunt-Crossley and Lankarani-Nikravesh are derived for weakly "
            "dissipative impacts (e → 1); at e = 0.7 their exact solutions are already 9.7 % and 13.7 % above the "
            "nominal e. Flores et al. (2011) propose their law for the whole range, yet its exact solution is 14.6 % "
            "low at e = 0.3, 5.9 % at 0.5 and 2.4 % at 0.7: a property of the closed form, not of the simulation "
            "(which matches the exact solution to ~1e-4 there too). The other points are reported, not gated "
            "(hollow markers).",
        ],
        rows,
        _png(fig),
    )


# ---------------------------------------------------------------------------
# Case 3: conservation.


def case_conservation(quick: bool) -> CaseResult:
    key = "conservation"
    sc = _scenario(
        "ThesisWorstCase",
        **{"contact.damping": "none", "contact.friction": "none", "simulator_config.accuracy": ENERGY_CASE_ACCURACY},
    )
    run = _run(sc, "ThesisWorstCase, conservative")
    K = reference_stiffness(sc)
    ke, pot = step_energy(run, K)
    E = ke + pot
    P, H = momentum(step_series(run), run.mass, run.inertia)
    dE = (E - E[0]) / E[0]
    dP = np.linalg.norm(P - P[0], axis=1)
    dH = np.linalg.norm(H - H[0], axis=1)
    k_worst = int(np.argmax(np.abs(dE)))
    intervals = contact_intervals(run.geometry_step[:, G_["penetration"]])
    if not intervals:
        raise RuntimeError("the conservative thesis run has no contact")
    rows = [
        make_row(key, "total energy KE + (2/5) K_c δ^{5/2} at the worst step", E[0], E[k_worst], ENERGY_DRIFT_TOLERANCE,
                 unit="J", reference="initial energy", note=f"{len(intervals)} impacts, {len(run.t_step)} steps"),
        make_row(key, "linear momentum drift max |P − P₀|", 0.0, dP.max(), LINEAR_MOMENTUM_TOLERANCE, kind="absolute",
                 unit="N s", reference="conserved (±F at one point)", note=f"|P₀| = {np.linalg.norm(P[0]):.6g} N s"),
        make_row(key, "angular momentum drift max |H − H₀| (about the W origin)", 0.0, dH.max(), ANGULAR_MOMENTUM_TOLERANCE,
                 kind="absolute", unit="N m s", reference="conserved", note=f"|H₀| = {np.linalg.norm(H[0]):.6g} N m s"),
    ]
    fig, (ax1, ax2) = _figure()
    t = run.t_step
    for ax in (ax1, ax2):
        for a, b in intervals:
            ax.axvline(0.5 * (t[a] + t[b]), color=COLORS[4], lw=0.8, alpha=0.7)
    ax1.plot(t, dE, color=COLORS[0], lw=1.2)
    ax1.axhspan(-ENERGY_DRIFT_TOLERANCE, ENERGY_DRIFT_TOLERANCE, color="0.9", zorder=0, label="limit ±1e-6")
    ax1.axhline(0.0, color="k", lw=0.5)
    ax1.plot([], [], color=COLORS[4], lw=0.8, label="impacts")
    ax1.legend(fontsize=8, loc="lower left")
    ax1.set(xlabel="t [s]", ylabel="(E − E₀)/E₀", title="Relative drift of KE + Hertz potential")
    ax1.ticklabel_format(axis="y", style="sci", scilimits=(0, 0))
    floor = 1e-18
    ax2.semilogy(t, np.maximum(dP, floor), color=COLORS[0], label="|P − P₀| [N s]")
    ax2.semilogy(t, np.maximum(dH, floor), color=COLORS[1], label="|H − H₀| [N m s]")
    ax2.axhline(LINEAR_MOMENTUM_TOLERANCE, color=COLORS[0], ls="--", lw=0.8, label="limit 1e-9 N s")
    ax2.axhline(ANGULAR_MOMENTUM_TOLERANCE, color=COLORS[1], ls="--", lw=0.8, label="limit 1e-7 N m s")
    ax2.set(xlabel="t [s]", ylabel="drift", title="Momentum drift (plotted with a floor of 1e-18)")
    ax2.legend(fontsize=8)
    return CaseResult(
        key,
        "Conservation",
        "With damping and friction off, the model is conservative (SPEC §4): kinetic energy plus the Hertz potential, "
        "and the linear and angular momentum of the pair, are conserved through the thesis scenario's impacts on the "
        "cone, the cylinder lip and the cylinder.",
        [
            f"Scenario ThesisWorstCase (docks at {run.t_step[-1]:.3f} s), damping and friction none, runge_kutta3 at "
            f"accuracy {ENERGY_CASE_ACCURACY:g} (a case setting: at the default 1e-6 the energy drifts ~2e-5 over the "
            "run, at 1e-7 ~2e-6).",
            "Energy and momentum from the plant state at every integrator step (exact states, no interpolation); "
            "the potential from the detector's penetration at the same steps.",
            "Limits: relative energy drift 1e-6 (issue 3), linear 1e-9 N s and angular 1e-7 N m s (numerical-model issue).",
        ],
        rows,
        _png(fig),
    )


# ---------------------------------------------------------------------------
# Case 4: passivity.


def case_passivity(quick: bool) -> CaseResult:
    key = "passivity"
    laws = (("thesis", None), ("flores", 0.5)) if quick else (
        ("thesis", None), ("hunt_crossley", 0.5), ("lankarani_nikravesh", 0.5), ("flores", 0.5)
    )
    rows, traces = [], []
    for law, e in laws:
        overrides = {"contact.damping": law, "contact.friction": "adams_step", "simulator_config.accuracy": ENERGY_CASE_ACCURACY}
        if e is not None:
            overrides["contact.restitution"] = e
        sc = _scenario("ThesisWorstCase", **overrides)
        label = law if e is None else f"{law} (e = {e:g})"
        run = _run(sc, f"ThesisWorstCase, {label}")
        ke, pot = step_energy(run, reference_stiffness(sc))
        E = ke + pot
        rise = float(np.max(E - np.minimum.accumulate(E)))  # Largest rise over any interval.
        tol = ENERGY_DRIFT_TOLERANCE * E[0]
        intervals = contact_intervals(run.geometry_step[:, G_["penetration"]])
        per_impact = [E[min(b + 1, len(E) - 1)] - E[max(a - 1, 0)] for a, b in intervals]
        rows.append(
            make_row(key, f"largest rise of the total energy, {label} + adams_step friction", 0.0, rise, tol, kind="absolute",
                     unit="J", reference="passive contact: dE/dt ≤ 0",
                     note=f"{len(intervals)} impacts, each dissipates: "
                     + ", ".join(f"{-d:.4g}" for d in per_impact) + f" J of E₀ = {E[0]:.4g} J")
        )
        traces.append((label, run.t_step, E, intervals))
    fig, (ax1, ax2) = _figure()
    floor = 1e-18
    for i, (label, t, E, intervals) in enumerate(traces):
        ax1.plot(t, E, color=COLORS[i], lw=1.2, label=label)
        ax2.semilogy(t, np.maximum(E - np.minimum.accumulate(E), floor), color=COLORS[i], lw=1.0, label=label)
    ax1.set(xlabel="t [s]", ylabel="KE + Hertz potential [J]", title="Total energy: a step down at every impact")
    ax1.legend(fontsize=8)
    ax2.axhline(ENERGY_DRIFT_TOLERANCE * traces[0][2][0], color="k", ls="--", lw=0.8, label="tolerance 1e-6 E₀")
    ax2.set(xlabel="t [s]", ylabel="E − running minimum of E [J]", ylim=(floor / 3, 1e-4),
            title="Any rise of the energy (floor 1e-18 = never rose)")
    ax2.legend(fontsize=8, loc="upper left")
    return CaseResult(
        key,
        "Passivity",
        "With damping and friction on, the contact only removes energy: the total energy (kinetic plus Hertz "
        "potential) never rises, across any impact or anywhere else in the run, beyond the integrator's own energy error.",
        [
            f"Scenario ThesisWorstCase with adams_step friction and the damping laws "
            f"{', '.join(trace[0] for trace in traces)}; runge_kutta3 at accuracy {ENERGY_CASE_ACCURACY:g}, as in the "
            "conservation case.",
            "Measured: the largest rise over any interval, max_j (E_j − min_{i≤j} E_i), over the integrator steps.",
            "Tolerance 1e-6 E₀: with the same integrator settings the conservative run (conservation case) keeps the "
            "energy within 1e-6 E₀, so a larger rise could only come from the contact law.",
        ],
        rows,
        _png(fig),
    )


# ---------------------------------------------------------------------------
# Case 5: convergence.


def _convergence_measures(run: NumericalRun) -> dict:
    t, info = run.t_step, run.force_step
    F = run.loads_step["F_C"]
    g = run.geometry_step
    docked = np.flatnonzero(g[:, G_["docked"]] > 0.5)
    if not len(docked):
        raise RuntimeError(f"{run.scenario_name}: did not dock")
    k = docked[0]
    x_D = g[:, G_["p_DP_D"]][:, 0]
    threshold = run.scenario.probe.tip_radius + run.scenario.contact.docking_tolerance
    t_dock = float(t[k - 1] + (threshold - x_D[k - 1]) / (x_D[k] - x_D[k - 1]) * (t[k] - t[k - 1]))
    return {
        "docking time": (t_dock, "s"),
        "peak chaser axial force": (parabolic_peak(t, np.abs(F[:, 0]))[0], "N"),
        "peak chaser shear force": (parabolic_peak(t, np.hypot(F[:, 1], F[:, 2]))[0], "N"),
        "peak normal force": (parabolic_peak(t, info[:, F_["normal_force"]])[0], "N"),
    }


def case_convergence(quick: bool) -> CaseResult:
    key = "convergence"
    names = ("ThesisWorstCase",) if quick else ("ThesisWorstCase", "OffNominal")
    rows, plots = [], []
    for name in names:
        default = _scenario(name)
        cfg = default.simulator_config
        halved = _scenario(
            name, **{"simulator_config.accuracy": cfg.accuracy / 2, "simulator_config.max_step_size": cfg.max_step_size / 2}
        )
        other = _scenario(name, **{"simulator_config.integration_scheme": SECOND_SCHEME})
        runs = {
            "defaults": _run(default, name),
            "halved": _run(halved, f"{name}, halved"),
            SECOND_SCHEME: _run(other, f"{name}, {SECOND_SCHEME}"),
        }
        measures = {k: _convergence_measures(r) for k, r in runs.items()}
        for quantity, (value, unit) in measures["defaults"].items():
            rows.append(
                make_row(key, f"{name}: {quantity}, defaults vs halved accuracy and max step", measures["halved"][quantity][0],
                         value, CONVERGENCE_TOLERANCE, unit=unit,
                         reference=f"accuracy {cfg.accuracy / 2:g}, max step {cfg.max_step_size / 2:g} s")
            )
            rows.append(
                make_row(key, f"{name}: {quantity}, {cfg.integration_scheme} vs {SECOND_SCHEME}", measures[SECOND_SCHEME][quantity][0],
                         value, CONVERGENCE_TOLERANCE, unit=unit, reference=f"{SECOND_SCHEME}, same accuracy and max step")
            )
        plots.append((name, runs))
    fig, (ax1, ax2) = _figure()
    name, runs = plots[0]
    d = runs["defaults"]
    k_peak = int(np.argmax(d.force_step[:, F_["normal_force"]]))
    t_peak = d.t_step[k_peak]
    for i, (label, run) in enumerate(runs.items()):
        window = np.abs(run.t_step - t_peak) < 0.012
        ax1.plot((run.t_step[window] - t_peak) * 1e3, run.force_step[window, F_["normal_force"]], "o-", ms=2.5, lw=0.8,
                 color=COLORS[i], label=f"{label} ({run.steps} steps)")
    ax1.set(xlabel="t − t_peak [ms]", ylabel="normal force [N]", title=f"{name}: the largest impact, three settings")
    ax1.legend(fontsize=8)
    labels = [r["quantity"].split(": ", 1)[1].replace(", defaults vs halved accuracy and max step", " (halved)")
              .replace(f", {default.simulator_config.integration_scheme} vs {SECOND_SCHEME}", f" ({SECOND_SCHEME})")
              for r in rows if r["quantity"].startswith(plots[0][0])]
    values = [r["relative_error"] * 100 for r in rows if r["quantity"].startswith(plots[0][0])]
    ax2.barh(range(len(values)), values, color=COLORS[0])
    ax2.axvline(CONVERGENCE_TOLERANCE * 100, color="r", ls="--", lw=1.0, label="limit 0.5 %")
    ax2.set_xscale("log")
    ax2.set_yticks(range(len(values)), labels, fontsize=7)
    ax2.set(xlabel="relative difference [%]", title=f"{name}: differences against the references")
    ax2.legend(fontsize=8)
    return CaseResult(
        key,
        "Convergence",
        "The default integrator settings are converged (SPEC §5): halving accuracy and maximum step moves docking "
        "time and peak forces by less than 0.5 %, and a different integration scheme agrees to 0.5 %.",
        [
            f"Scenarios {', '.join(names)} with their default laws (thesis damping, adams_step friction); defaults "
            f"runge_kutta3, accuracy {cfg.accuracy:g}, max step {cfg.max_step_size:g} s; against accuracy "
            f"{cfg.accuracy / 2:g} with max step {cfg.max_step_size / 2:g} s, and against {SECOND_SCHEME} at the defaults.",
            "Docking time: the crossing of x_D = R_p + docking tolerance, interpolated between steps. Peaks: vertex of "
            "the parabola through the largest step sample and its neighbours (per-step maxima alone depend on where "
            "the steps fall: a scheme that takes fewer, longer contact steps reports lower raw peaks).",
            f"Why {SECOND_SCHEME} and not runge_kutta5 / bogacki_shampine3: in pydrake 1.51 a step those two retry after "
            "an error-control rejection starts from the plant's cached kinematics of the rejected trial state "
            "(their last stage evaluates the derivative at the trial end state, and the integrator restores the "
            "state without an out-of-date notification), and their long contact steps undersample the peaks "
            "(runge_kutta5: raw shear peak 1.4 % low on the thesis case). radau3 is a different, implicit family.",
        ],
        rows,
        _png(fig),
    )


# ---------------------------------------------------------------------------
# Case 6: geometry.

# Zones of the profile features by SPEC §3 (segments base, cylinder, cone, face; the
# convex ring edges are the lips, the concave base corner and the axis point belong
# to the base, the face's outer rim to the face).
_REF_SEGMENT_ZONES = (geometry.ZONE_BASE, geometry.ZONE_CYLINDER, geometry.ZONE_CONE, geometry.ZONE_FACE)
_REF_VERTEX_ZONES = (geometry.ZONE_BASE, geometry.ZONE_BASE, geometry.ZONE_CYLINDER_LIP, geometry.ZONE_MOUTH_LIP, geometry.ZONE_FACE)


def _geometry_points(profile: geometry.DrogueProfile, n: int, rng: np.random.Generator) -> np.ndarray:
    """n meridian points (x, ρ): deliberately near every feature, plus the axis and a
    uniform background."""
    V = profile.vertices()
    L, Rc, Lc, Rm, Rf = profile.depth, profile.cylinder_radius, profile.cylinder_length, profile.mouth_radius, profile.face_radius
    parts = []

    def box(k, x0, x1, r0, r1):
        parts.append(np.column_stack((rng.uniform(x0, x1, k), rng.uniform(r0, r1, k))))

    def disc(k, centre, radius):
        r, a = radius * np.sqrt(rng.uniform(0, 1, k)), rng.uniform(0, 2 * np.pi, k)
        parts.append(np.column_stack((centre[0] + r * np.cos(a), np.abs(centre[1] + r * np.sin(a)))))

    k = n // 10
    box(k, -0.015, 0.035, 0.0, Rc)  # Base disc.
    box(k, 0.0, Lc, Rc - 0.03, Rc + 0.01)  # Docking-cylinder wall.
    # Cylinder lip: its zone is the narrow wedge between the cylinder and cone normals.
    a = rng.uniform(np.radians(-100.0), np.radians(-55.0), k)
    r = 0.02 * np.sqrt(rng.uniform(0, 1, k))
    parts.append(np.column_stack((V[2][0] + r * np.cos(a), V[2][1] + r * np.sin(a))))
    u = rng.uniform(0, 1, 2 * k)  # Cone wall, both sides.
    tx, tr = (V[3] - V[2]) / np.linalg.norm(V[3] - V[2])
    nx, nr = tr, -tx  # Normal of the cone wall toward the axis (the free side).
    off = rng.uniform(-0.015, 0.04, 2 * k)
    parts.append(np.column_stack((V[2][0] + u * (V[3][0] - V[2][0]) + off * nx, V[2][1] + u * (V[3][1] - V[2][1]) + off * nr)))
    disc(k, V[3], 0.03)  # Mouth lip.
    box(k, L - 0.015, L + 0.04, Rm, Rf + 0.01)  # Face.
    box(n // 50, -0.01, L + 0.05, 0.0, 0.0)  # On the axis, ρ = 0 exactly.
    rest = n - sum(len(p) for p in parts)
    box(rest, -0.03, L + 0.08, 0.0, 0.2)  # Uniform background.
    return np.concatenate(parts)[:n]


def _free_reference(profile: geometry.DrogueProfile, xr: np.ndarray) -> np.ndarray:
    """SPEC §3 free region (cavity or in front of the face) by a polygon test
    (matplotlib.path), independent of geometry.is_free."""
    from matplotlib.path import Path as MplPath

    L, Rc, Lc, Rm = profile.depth, profile.cylinder_radius, profile.cylinder_length, profile.mouth_radius
    cavity = MplPath([(0, -Rc), (0, Rc), (Lc, Rc), (L, Rm), (L, -Rm), (Lc, -Rc), (0, -Rc)], closed=True)
    return (xr[:, 0] >= L) | cavity.contains_points(xr)


def _brute_force(profile: geometry.DrogueProfile, samples: np.ndarray, xr: np.ndarray, spacing: float):
    """Nearest surface sample of every point, and whether its closest point is
    unambiguous at the sampling resolution (no second, separate near-closest region).
    Returns (distance, nearest-sample index, unambiguous)."""
    V = profile.vertices()
    # Which segment each sample lies on (samples are emitted segment by segment).
    on = []
    for i in range(4):
        a, b = V[i], V[i + 1]
        e = b - a
        tt = np.clip(((samples - a) @ e) / (e @ e), 0.0, 1.0)
        on.append(np.linalg.norm(samples - (a + tt[:, None] * e), axis=1) < 1e-12)
    ranges, start = [], 0
    for i in range(4):
        off = np.flatnonzero(~on[i][start:])
        stop = start + (off[0] if len(off) else len(samples) - start)
        ranges.append((start, stop))
        start = stop
    if start != len(samples):
        raise RuntimeError("sample_surface did not emit the samples segment by segment")
    n = len(xr)
    dist, best = np.empty(n), np.empty(n, dtype=np.int64)
    unambiguous = np.empty(n, dtype=bool)
    sx, sr = samples[:, 0], samples[:, 1]
    chunk = max(1, int(2e6 // len(samples)))
    for c0 in range(0, n, chunk):
        p = xr[c0 : c0 + chunk]
        d2 = (p[:, :1] - sx) ** 2 + (p[:, 1:] - sr) ** 2
        seg_best = np.stack([a + np.argmin(d2[:, a:b], axis=1) for a, b in ranges], axis=1)  # (B, 4)
        seg_d = np.sqrt(np.take_along_axis(d2, seg_best, axis=1))
        j = np.argmin(seg_d, axis=1)
        rows = np.arange(len(p))
        dist[c0 : c0 + len(p)] = seg_d[rows, j]
        kb = seg_best[rows, j]
        best[c0 : c0 + len(p)] = kb
        near = seg_d <= seg_d[rows, j][:, None] + spacing
        apart = np.linalg.norm(samples[seg_best] - samples[kb][:, None, :], axis=2) > 2.0 * spacing
        unambiguous[c0 : c0 + len(p)] = ~np.any(near & apart, axis=1)
    labels = np.empty(len(samples), dtype=np.int64)
    for i, (a, b) in enumerate(ranges):
        labels[a:b] = _REF_SEGMENT_ZONES[i]
    for i, v in enumerate(V):
        labels[np.all(np.abs(samples - v) < 1e-15, axis=1)] = _REF_VERTEX_ZONES[i]
    return dist, best, unambiguous, labels


def case_geometry(quick: bool) -> CaseResult:
    key = "geometry"
    spacing = 5e-5 if quick else 1e-5
    sc = _scenario("ThesisWorstCase")
    profile = drogue_profile(sc)
    R_p, tol_dock = sc.probe.tip_radius, sc.contact.docking_tolerance
    rng = np.random.default_rng(GEOMETRY_SEED)
    xr = _geometry_points(profile, GEOMETRY_POINTS, rng)
    phi = rng.uniform(0.0, 2.0 * np.pi, len(xr))
    p_DP = np.column_stack((xr[:, 0], xr[:, 1] * np.cos(phi), xr[:, 1] * np.sin(phi)))

    # The LeafSystem, at random poses of both bodies: FixValue(body_poses) → Eval.
    X_CP_, X_TD_ = X_CP(sc), X_TD(sc)
    detector = ConeCollisionDetector(docking_contact_parameters(sc).detector_vector())
    context = detector.CreateDefaultContext()
    probe_port, drogue_port = detector.get_probe_kinematics_input_port(), detector.get_drogue_kinematics_input_port()
    out = detector.get_contact_geometry_output_port()
    G = np.empty((len(xr), G_.size))
    frame_error = 0.0
    p_CP = X_CP_.translation()
    at_rest = np.zeros(6)
    for i, p in enumerate(p_DP):
        X_WT = RigidTransform(RollPitchYaw(rng.uniform(-np.pi, np.pi, 3)), rng.uniform(-5.0, 5.0, 3))
        R_WC = RotationMatrix(RollPitchYaw(rng.uniform(-np.pi, np.pi, 3)))
        X_WD = X_WT @ X_TD_
        X_WC = RigidTransform(R_WC, X_WD @ p - R_WC @ p_CP)
        probe_port.FixValue(context, np.concatenate((pose_vector(X_WC), at_rest)))
        drogue_port.FixValue(context, np.concatenate((pose_vector(X_WT), at_rest)))
        G[i] = out.Eval(context)
        frame_error = max(
            frame_error,
            float(np.abs(G[i, G_["p_DP_D"]] - p).max()),
            float(np.abs(G[i, G_["p_WC"]] - X_WD @ G[i, G_["p_DC_D"]]).max()),
            float(np.abs(G[i, G_["n_W"]] - X_WD.rotation() @ G[i, G_["n_D"]]).max()),
        )
    d_det = G[:, G_["distance"]]
    zone = G[:, G_["zone"]].astype(int)
    # The meridian half-plane in which to lift the brute-force point to 3D: the tip's
    # own; on the axis (ρ = 0) every azimuth is equivalent, and the round-off of the
    # random poses picks one, so there the detector's contact point sets it.
    rho = xr[:, 1]
    c_yz = G[:, G_["p_DC_D"]][:, 1:]
    c_rho = np.linalg.norm(c_yz, axis=1)
    e_r = np.where(
        rho[:, None] > 1e-9,
        p_DP[:, 1:] / np.where(rho > 1e-9, rho, 1.0)[:, None],
        np.where(c_rho[:, None] > 1e-12, c_yz / np.where(c_rho > 1e-12, c_rho, 1.0)[:, None], [1.0, 0.0]),
    )

    samples = geometry.sample_surface(profile, spacing)
    d_bf, best, unambiguous, labels = _brute_force(profile, samples, xr, spacing)
    free = _free_reference(profile, xr)
    s_bf = np.where(free, d_bf, -d_bf)
    c_bf = np.column_stack((samples[best, 0], samples[best, 1:2] * e_r))  # Nearest sample, lifted to 3D.
    point_err = np.linalg.norm(G[:, G_["p_DC_D"]] - c_bf, axis=1)
    n_det = G[:, G_["n_D"]]
    direction = p_DP - c_bf
    far = unambiguous & (np.abs(d_bf) >= 20.0 * spacing)
    cosang = np.einsum("ij,ij->i", n_det[far], direction[far] * np.where(free[far], 1.0, -1.0)[:, None]) / np.linalg.norm(direction[far], axis=1)
    angle = np.arccos(np.clip(cosang, -1.0, 1.0))
    angle_bound = np.arctan(spacing / (2.0 * np.abs(d_bf[far]))) + 1e-9
    V = profile.vertices()
    c_merid = np.column_stack((G[:, G_["p_DC_D"]][:, 0], np.linalg.norm(G[:, G_["p_DC_D"]][:, 1:], axis=1)))
    near_vertex = np.min(np.linalg.norm(c_merid[:, None, :] - V[None, :, :], axis=2), axis=1) <= spacing / 2 + 1e-12
    zone_checked = unambiguous & ~near_vertex
    zone_mismatch = int(np.sum(zone[zone_checked] != labels[best[zone_checked]]))
    captured_ref = (xr[:, 0] >= 0) & (xr[:, 0] <= profile.cylinder_length) & (rho <= profile.cylinder_radius)
    docked_ref = captured_ref & (xr[:, 0] <= R_p + tol_dock)
    flag_mismatch = int(np.sum((G[:, G_["captured"]] > 0.5) != captured_ref) + np.sum((G[:, G_["docked"]] > 0.5) != docked_ref))
    counts = {geometry.ZONE_NAMES[z]: int(np.sum(zone == z)) for z in range(1, len(geometry.ZONE_NAMES))}
    counts_none = int(np.sum(zone == geometry.ZONE_NONE))
    min_per_zone = 200
    h2 = spacing / 2.0
    N = len(xr)
    ref_bf = f"nearest of {len(samples)} samples of sample_surface(spacing {spacing:g} m)"
    rows = [
        make_row(key, f"signed distance: max |d_detector − d_brute| over {N} points", 0.0, float(np.abs(d_det - s_bf).max()),
                 h2 + 1e-12, kind="absolute", unit="m", reference=ref_bf + "; sign by a polygon test",
                 note="bound: the nearest sample is within spacing/2 of the true closest point"),
        make_row(key, "detector never farther than the brute force: max(0, |d_detector| − d_brute)", 0.0,
                 max(0.0, float(np.max(np.abs(d_det) - d_bf))), 1e-12, kind="absolute", unit="m", reference=ref_bf,
                 note="every sample is a surface point, so the true distance is ≤ d_brute"),
        make_row(key, "inside/outside: points whose distance sign disagrees with the polygon test", 0.0,
                 int(np.sum(np.sign(d_det) != np.where(free, 1.0, -1.0))), 0, kind="absolute",
                 reference="SPEC §3 free region (cavity polygon or x ≥ mouth plane), matplotlib.path"),
        make_row(key, f"contact point: max |p_DC − nearest sample| ({int(unambiguous.sum())} points with an unambiguous "
                 "closest point)", 0.0, float(point_err[unambiguous].max()), h2 + 1e-12, kind="absolute", unit="m",
                 reference=ref_bf, note=f"{N - int(unambiguous.sum())} points near the medial axis left out"),
        make_row(key, f"normal: points ({int(far.sum())} with |d| ≥ 20·spacing) beyond atan(spacing/2|d|) of the brute-force "
                 "direction", 0.0, int(np.sum(angle > angle_bound)), 0, kind="absolute", reference=ref_bf,
                 note=f"largest angle {angle.max():.2e} rad"),
        make_row(key, "normal: max ||n| − 1|", 0.0, float(np.abs(np.linalg.norm(n_det, axis=1) - 1.0).max()), 1e-12,
                 kind="absolute", reference="unit normal"),
        make_row(key, f"zone: mismatches against the nearest sample's feature ({int(zone_checked.sum())} points beyond "
                 "spacing/2 of a profile vertex)", 0.0, zone_mismatch, 0, kind="absolute",
                 reference="feature of the nearest sample (SPEC §3 zones)"),
        make_row(key, f"zones covered with ≥ {min_per_zone} points each", 6.0,
                 sum(1 for v in counts.values() if v >= min_per_zone), 0, kind="absolute",
                 reference="cone, cylinder_lip, cylinder, base, mouth_lip, face",
                 note=", ".join(f"{k} {v}" for k, v in counts.items()) + f"; none {counts_none}"),
        make_row(key, "captured/docked flags: mismatches with the SPEC §3 definitions", 0.0, flag_mismatch, 0, kind="absolute",
                 reference="captured: 0 ≤ x ≤ L_cyl and ρ ≤ R_cyl; docked: captured and x ≤ R_p + tolerance"),
        make_row(key, "frames: max error of p_DP_D, p_WC = X_WD p_DC and n_W = R_WD n_D", 0.0, frame_error, 1e-12,
                 kind="absolute", unit="m", reference="RigidTransform composition of the random poses"),
    ]

    fig, (ax1, ax2) = _figure(width=11.5, height=4.6)
    cmap = {z: COLORS[(z - 1) % len(COLORS)] for z in range(1, len(geometry.ZONE_NAMES))}
    for z, c in cmap.items():
        sel = zone == z
        ax1.plot(xr[sel, 0] * 1e3, xr[sel, 1] * 1e3, ".", ms=1.5, color=c, label=f"{geometry.ZONE_NAMES[z]} ({counts[geometry.ZONE_NAMES[z]]})")
    ax1.plot(V[:, 0] * 1e3, V[:, 1] * 1e3, "k-", lw=1.5)
    ax1.set(xlabel="x_D [mm]", ylabel="ρ [mm]", title=f"{N} tip positions by detected zone (ρ ≤ 230 mm shown)", ylim=(-5, 230))
    ax1.legend(fontsize=7, markerscale=6, loc="upper left")
    gap = d_bf - np.abs(d_det)
    ax2.hist(gap * 1e6, bins=60, color=COLORS[0])
    ax2.axvline(h2 * 1e6, color="r", ls="--", label=f"bound spacing/2 = {h2 * 1e6:g} µm")
    ax2.set_yscale("log")
    ax2.set(xlabel="d_brute − |d_detector| [µm]", ylabel="points", title="Distance: brute force minus detector (must lie in [0, spacing/2])")
    ax2.legend(fontsize=8)
    return CaseResult(
        key,
        "Geometry",
        "The ConeCollisionDetector LeafSystem finds the true closest drogue point: its signed distance, contact point, "
        "normal, zone and captured/docked flags agree with a brute-force search over a densely sampled profile, for "
        "tip positions covering every zone, at random poses of both bodies.",
        [
            f"{N} tip positions (seed {GEOMETRY_SEED}): a tenth near each of base, cylinder wall, cylinder lip, mouth "
            "lip and face, a fifth near the cone wall, 2 % on the axis (ρ = 0), the rest uniform; both sides of the "
            "surface; random azimuth.",
            "Every point goes through the LeafSystem (CreateDefaultContext, FixValue of body_poses with random poses of "
            "target and chaser placing the tip at the point, Eval of contact_geometry).",
            f"Brute force: the nearest of the sample_surface points (spacing {spacing:g} m), the sign from a polygon "
            "test of the SPEC §3 free region. The nearest sample is within spacing/2 of the true closest point, so "
            "0 ≤ d_brute − |d| ≤ spacing/2 and |p_DC − sample| ≤ spacing/2. Contact point and zone are compared where "
            "the closest point is unambiguous at that resolution (no second separate region within one spacing), the "
            "zone away from the vertex bands, the normal where |d| ≥ 20·spacing (bound atan(spacing/2|d|)).",
        ],
        rows,
        _png(fig),
    )


# ---------------------------------------------------------------------------
# Case 7: friction.


class _DrivenSlide(LeafSystem):
    """Verification scaffold: drives the chaser so that the probe tip P slides round
    the docking-cylinder wall at a fixed penetration, with slip speed
    s(t) = s_max min(t/t_ramp, 1), no rotation; the target is fixed.  Outputs the
    FRAME_KINEMATICS of the chaser (`probe_kinematics`) and of the target
    (`drogue_kinematics`), the contact unit's inputs."""

    def __init__(self, X_WT: RigidTransform, X_TD_: RigidTransform, R_WC: RotationMatrix, p_CP, x_D, rho, s_max, t_ramp):
        super().__init__()
        self._X_WT, self._X_WD, self._R_WC = X_WT, X_WT @ X_TD_, R_WC
        self._p_CP = np.asarray(p_CP, float)
        self._x, self._rho, self._s_max, self._t_ramp = x_D, rho, s_max, t_ramp
        self.DeclareVectorOutputPort(
            "probe_kinematics", FRAME_KINEMATICS.size, self._calc_probe, prerequisites_of_calc={self.time_ticket()}
        )
        self.DeclareVectorOutputPort(
            "drogue_kinematics", FRAME_KINEMATICS.size, self._calc_drogue, prerequisites_of_calc={self.nothing_ticket()}
        )

    def slip_speed(self, t):
        return self._s_max * np.minimum(np.asarray(t) / self._t_ramp, 1.0)

    def _phi(self, t: float) -> float:
        a = self._s_max / self._t_ramp
        arc = 0.5 * a * t * t if t < self._t_ramp else 0.5 * self._s_max * self._t_ramp + self._s_max * (t - self._t_ramp)
        return arc / self._rho

    def _calc_probe(self, context, output):
        t = context.get_time()
        phi, s = self._phi(t), float(self.slip_speed(t))
        p_WP = self._X_WD @ np.array([self._x, self._rho * math.cos(phi), self._rho * math.sin(phi)])
        X_WC = RigidTransform(self._R_WC, p_WP - self._R_WC @ self._p_CP)
        v_W = self._X_WD.rotation() @ np.array([0.0, -s * math.sin(phi), s * math.cos(phi)])
        output.SetFromVector(np.concatenate((pose_vector(X_WC), np.zeros(3), v_W)))

    def _calc_drogue(self, context, output):
        output.SetFromVector(np.concatenate((pose_vector(self._X_WT), np.zeros(6))))


class _FrictionWork(LeafSystem):
    """Verification scaffold: integrates the power the contact force removes,
    W' = −F · (v_chaser@C − v_target@C), as continuous state, from the driven
    kinematics (not the detector's own relative velocity); output `work` [J]."""

    def __init__(self):
        super().__init__()
        self._force = self.DeclareVectorInputPort("contact_force", F_.size)
        self._probe = self.DeclareVectorInputPort("probe_kinematics", FRAME_KINEMATICS.size)
        self._drogue = self.DeclareVectorInputPort("drogue_kinematics", FRAME_KINEMATICS.size)
        self.DeclareContinuousState(1)
        self.DeclareVectorOutputPort("work", 1, self._calc_work, prerequisites_of_calc={self.xc_ticket()})

    def _calc_work(self, context, output):
        output.SetAtIndex(0, context.get_continuous_state_vector().GetAtIndex(0))

    def DoCalcTimeDerivatives(self, context, derivatives):
        force = self._force.Eval(context)
        F, p_WC = force[F_["F_W"]], force[F_["p_WC"]]
        v_rel = np.zeros(3)
        for port, sign in ((self._probe, 1.0), (self._drogue, -1.0)):
            k = port.Eval(context)
            p, w, v = k[FRAME_KINEMATICS["position"]], k[FRAME_KINEMATICS["w"]], k[FRAME_KINEMATICS["v"]]
            v_rel += sign * (v + np.cross(w, p_WC - p))
        derivatives.get_mutable_vector().SetAtIndex(0, -float(F @ v_rel))


def _reference_work(mu, f_n: float, s_max: float, t_ramp: float, t_end: np.ndarray, breaks: tuple) -> np.ndarray:
    """f_n ∫₀^T μ(s) s dt for the driven slip s(t) = s_max min(t/t_ramp, 1), by
    composite Gauss-Legendre quadrature split at the law's breakpoints."""
    nodes, weights = np.polynomial.legendre.leggauss(12)
    a = s_max / t_ramp
    knots = sorted({0.0, t_ramp, *[b / a for b in breaks if 0.0 < b / a < t_ramp]})
    out = np.empty(len(t_end))
    for i, T in enumerate(t_end):
        edges = [k for k in knots if k < T] + [T]
        total = 0.0
        for lo, hi in zip(edges[:-1], edges[1:]):
            sub = np.linspace(lo, hi, 33)
            mid, half = 0.5 * (sub[1:] + sub[:-1]), 0.5 * np.diff(sub)
            tq = (mid[:, None] + half[:, None] * nodes[None, :]).ravel()
            s = s_max * np.minimum(tq / t_ramp, 1.0)
            total += float(np.sum(np.repeat(half, len(nodes)) * np.tile(weights, len(mid)) * mu(s) * s))
        out[i] = f_n * total
    return out


def case_friction(quick: bool) -> CaseResult:
    key = "friction"
    sc = _scenario("ThesisWorstCase")
    c = sc.contact
    profile = drogue_profile(sc)
    K = reference_stiffness(sc)
    f_load = 200.0  # Normal load [N].
    delta0 = (f_load / K) ** (2.0 / 3.0)
    rho = profile.cylinder_radius - (sc.probe.tip_radius - delta0)  # Tip centre off the axis [m].
    x_D = 0.5 * (sc.probe.tip_radius + profile.cylinder_length) + 0.25 * (profile.cylinder_length - sc.probe.tip_radius)
    s_max, t_ramp, t_end = 2.5 * c.transition_velocity, 1.0, 1.5
    X_WT = initial_state(sc).X_WT
    R_WC = (X_WT @ X_TD(sc)).rotation() @ R_DC_ALIGNED
    rows, traces = [], []
    for law in ("adams_step", "thesis_sine"):
        builder = DiagramBuilder()
        slide = builder.AddNamedSystem(
            "driven_slide", _DrivenSlide(X_WT, X_TD(sc), R_WC, X_CP(sc).translation(), x_D, rho, s_max, t_ramp)
        )
        unit = builder.AddSystem(DockingContact(ContactLaws(c.damping, law), docking_contact_parameters(sc)))
        work = builder.AddNamedSystem("friction_work", _FrictionWork())
        for port in ("probe_kinematics", "drogue_kinematics"):
            builder.Connect(slide.GetOutputPort(port), unit.GetInputPort(port))
            builder.Connect(slide.GetOutputPort(port), work.GetInputPort(port))
        builder.Connect(unit.GetOutputPort("contact_force"), work.GetInputPort("contact_force"))
        every_step = {TriggerType.kPerStep, TriggerType.kForced}
        info_log = LogVectorOutput(unit.GetOutputPort("contact_force"), builder, publish_triggers=every_step)
        geo_log = LogVectorOutput(unit.GetOutputPort("contact_geometry"), builder, publish_triggers=every_step)
        work_log = LogVectorOutput(work.get_output_port(0), builder, publish_triggers=every_step)
        diagram = builder.Build()
        simulator = Simulator(diagram)
        ApplySimulatorConfig(
            SimulatorConfig(integration_scheme="runge_kutta3", accuracy=1e-9, max_step_size=2e-3, use_error_control=True),
            simulator,
        )
        simulator.Initialize()
        simulator.AdvanceTo(t_end)
        ctx = simulator.get_context()
        info_l, geo_l, work_l = info_log.FindLog(ctx), geo_log.FindLog(ctx), work_log.FindLog(ctx)
        t = info_l.sample_times()
        info, g, W = info_l.data().T, geo_l.data().T, work_l.data()[0]
        if np.any(g[:, G_["zone"]] != geometry.ZONE_CYLINDER):
            raise RuntimeError(f"{law}: the slide left the docking-cylinder wall")
        s_drive = slide.slip_speed(t)
        s_sim, f_n, f_t = info[:, F_["slip_speed"]], info[:, F_["normal_force"]], info[:, F_["friction_force"]]
        mu = lambda s: reference_friction_coefficient(s, law, c.mu_static, c.mu_dynamic, c.stiction_velocity, c.transition_velocity)  # noqa: E731
        moving = s_sim > 0.0
        F = info[:, F_["F_W"]]
        n_W = g[:, G_["n_W"]]
        F_t = F - np.einsum("ij,ij->i", F, n_W)[:, None] * n_W
        v_dir = np.stack([(X_WT @ X_TD(sc)).rotation() @ np.array([0.0, -math.sin(p), math.cos(p)])
                          for p in (slide._phi(tt) for tt in t)])
        cos_opp = np.einsum("ij,ij->i", F_t[moving], v_dir[moving]) / np.linalg.norm(F_t[moving], axis=1)
        W_ref = _reference_work(mu, K * delta0**1.5, s_max, t_ramp, np.array([t_end]), (c.stiction_velocity, c.transition_velocity))[0]
        ref_mu = f"SPEC §4 {law} μ(s), μ_s {c.mu_static:g}, μ_d {c.mu_dynamic:g}, v_s {c.stiction_velocity:g}, v_d {c.transition_velocity:g} m/s"
        rows += [
            make_row(key, f"{law}: max |f_t/f_n − μ(s)| over {int(moving.sum())} steps", 0.0,
                     float(np.max(np.abs(f_t[moving] / f_n[moving] - mu(s_sim[moving])))), FRICTION_TOLERANCE,
                     kind="absolute", reference=ref_mu),
            make_row(key, f"{law}: slip speed seen by the contact, max |s − s_driven|", 0.0, float(np.max(np.abs(s_sim - s_drive))),
                     1e-12, kind="absolute", unit="m/s", reference="driven slip speed s(t)"),
            make_row(key, f"{law}: normal load, max |f_n − K_c δ0^1.5|/(K_c δ0^1.5)", K * delta0**1.5,
                     float(f_n[np.argmax(np.abs(f_n - K * delta0**1.5))]), FRICTION_TOLERANCE,
                     unit="N", reference=f"constant load, δ0 = {delta0 * 1e6:.3f} µm"),
            make_row(key, f"{law}: friction opposes the slip, max (1 + cos angle(F_t, v_t))", 0.0,
                     float(np.max(1.0 + cos_opp)), FRICTION_TOLERANCE, kind="absolute", reference="anti-parallel"),
            make_row(key, f"{law}: work over the slide, ∫ −F·v_r dt (integrated in the diagram)", W_ref, float(W[-1]),
                     FRICTION_WORK_TOLERANCE, unit="J", reference="f_n ∫ μ(s) s dt, Gauss-Legendre quadrature",
                     note=f"slip distance {0.5 * s_max * t_ramp + s_max * (t_end - t_ramp):.4g} m"),
        ]
        traces.append((law, t, s_sim, f_t / np.where(f_n > 0, f_n, 1.0), W, mu))
    fig, (ax1, ax2) = _figure()
    s_line = np.linspace(0.0, s_max, 600)
    for i, (law, t, s_sim, mu_sim, W, mu) in enumerate(traces):
        ax1.plot(s_line * 1e3, mu(s_line), "-", color=COLORS[i], lw=1.0, alpha=0.7)
        ax1.plot(s_sim * 1e3, mu_sim, "o", ms=2.5, color=COLORS[i], label=f"{law}: f_t/f_n at the steps")
        W_ref_t = _reference_work(mu, K * delta0**1.5, s_max, t_ramp, t[::10], (c.stiction_velocity, c.transition_velocity))
        ax2.plot(t, W * 1e3, "-", color=COLORS[i], lw=1.5, label=f"{law}: simulated")
        ax2.plot(t[::10], W_ref_t * 1e3, "k.", ms=3)
    ax1.plot([], [], "k-", lw=1.0, alpha=0.7, label="μ(s), SPEC §4")
    ax1.set(xlabel="slip speed s [mm/s]", ylabel="μ = f_t / f_n", title=f"Friction law along the wall, f_n = {f_load:g} N")
    ax1.legend(fontsize=8)
    ax2.plot([], [], "k.", label="∫ μ f_n ds (quadrature)")
    ax2.set(xlabel="t [s]", ylabel="work done by friction [mJ]", title="Friction work")
    ax2.legend(fontsize=8)
    return CaseResult(
        key,
        "Friction",
        "Sliding along the docking-cylinder wall at constant normal load, the contact system's friction force follows "
        "the chosen μ(s) law, opposes the slip, and removes exactly the work ∫ μ f_n ds.",
        [
            f"A diagram of the real ConeCollisionDetector and HuntCrossleyContact, fed by a driven probe (a scaffold "
            f"LeafSystem): the tip centre circles the axis at x_D = {x_D * 1e3:.2f} mm, {rho * 1e3:.4f} mm off the axis, "
            f"i.e. δ0 = {delta0 * 1e6:.3f} µm into the wall (f_n = {f_load:g} N), with the slip speed ramped from 0 to "
            f"{s_max * 1e3:g} mm/s in {t_ramp:g} s and held to {t_end:g} s; no rotation, target fixed in its thesis pose.",
            "A second scaffold integrates the power −F·v_r as continuous state (runge_kutta3, accuracy 1e-9, max step "
            "2 ms); the reference f_n ∫ μ(s(t)) s(t) dt uses an independent implementation of the SPEC §4 μ(s) and "
            "composite Gauss-Legendre quadrature split at v_s and v_d.",
            "The damping law (thesis) is on but does nothing: δ̇ = 0 on this path.",
        ],
        rows,
        _png(fig),
    )


# ---------------------------------------------------------------------------
# Running, writing, reporting.

CASES: tuple[tuple[str, str, Callable[[bool], CaseResult]], ...] = (
    ("hertz", "Hertz impact", case_hertz),
    ("restitution", "Restitution laws", case_restitution),
    ("conservation", "Conservation", case_conservation),
    ("passivity", "Passivity", case_passivity),
    ("convergence", "Convergence", case_convergence),
    ("geometry", "Geometry", case_geometry),
    ("friction", "Friction", case_friction),
)


def _versions() -> dict:
    def version(name):
        try:
            return metadata.version(name)
        except metadata.PackageNotFoundError:
            return "unknown"

    return {
        "docksim-drake": version("docksim-drake"),
        "drake": version("drake"),
        "numpy": np.__version__,
        "matplotlib": version("matplotlib"),
        "python": platform.python_version(),
        "platform": platform.platform(),
    }


def run_cases(quick: bool, log: Callable[[str], None] = lambda s: None, only: Optional[set] = None) -> list[CaseResult]:
    """Runs every case (or those in `only`); a case that raises becomes one failed row."""
    results = []
    for key, title, fn in CASES:
        if only is not None and key not in only:
            continue
        log(f"docksim verify: {title} …")
        start = time.perf_counter()
        try:
            result = fn(quick)
        except KeyboardInterrupt:
            raise
        except Exception as e:  # A broken case must fail the report, not hide it.
            if signals.interrupted():  # Unless a signal broke it: then stop (docksim_drake.signals).
                raise KeyboardInterrupt from e
            result = CaseResult(
                key, title, "The case did not run to completion.", ["".join(traceback.format_exception_only(type(e), e)).strip()],
                [make_row(key, "case ran to completion", 1.0, 0.0, 0.0, kind="absolute", note=f"{type(e).__name__}: {e}")],
                None,
            )
        if signals.received() is not None:  # A signal that a case did not stop at (docksim_drake.signals).
            raise KeyboardInterrupt
        result.wall_time_s = time.perf_counter() - start
        gated = [r for r in result.rows if r["passed"] is not None]
        log(f"  {sum(r['passed'] for r in gated)}/{len(gated)} gated rows passed, "
            f"{len(result.rows) - len(gated)} reported, {result.wall_time_s:.1f} s")
        results.append(result)
    return results


def build_report(results: list[CaseResult], quick: bool, wall_time_s: float) -> dict:
    """The contents of verification.json."""
    rows = [r for c in results for r in c.rows]
    return {
        "passed": overall_passed(rows),
        "quick": quick,
        "created_utc": datetime.now(timezone.utc).strftime("%Y-%m-%dT%H:%M:%SZ"),
        "wall_time_s": wall_time_s,
        "versions": _versions(),
        "cases": [
            {
                "case": c.key,
                "title": c.title,
                "passed": overall_passed(c.rows),
                "rows": len(c.rows),
                "gated": sum(r["passed"] is not None for r in c.rows),
                "failed": sum(r["passed"] is False for r in c.rows),
                "wall_time_s": c.wall_time_s,
                "plot": f"plots/{c.key}.png" if c.figure_png else None,
            }
            for c in results
        ],
        "rows": rows,
    }


def run_verification(out_dir: Path, quick: bool = False, log: Callable[[str], None] = lambda s: None,
                     only: Optional[set] = None) -> dict:
    """Runs the cases and writes verification.json, verification.html and plots/ into
    `out_dir` (each file atomically, all after the last case).  Returns the report."""
    start = time.perf_counter()
    results = run_cases(quick, log, only)
    report = build_report(results, quick, time.perf_counter() - start)
    out_dir = Path(out_dir)
    html_text = render_html(report, results)
    with signals.deferred():  # docksim_drake.signals: the outputs are written whole.
        (out_dir / "plots").mkdir(parents=True, exist_ok=True)
        for c in results:
            if c.figure_png:
                write_atomic(out_dir / "plots" / f"{c.key}.png", c.figure_png)
        write_json(out_dir / "verification.json", report)
        write_text(out_dir / "verification.html", html_text)
    return report


def _fmt(v, digits: int = 6) -> str:
    if v is None:
        return "—"
    if isinstance(v, bool):
        return str(v)
    v = float(v)
    if v == 0.0:
        return "0"
    if v.is_integer() and abs(v) < 1e6:
        return str(int(v))
    return f"{v:.{digits}g}"


def _digits(row: dict) -> int:
    """Significant digits that show where expected and simulated differ."""
    rel = row["relative_error"]
    if not rel:
        return 6
    return int(min(12, max(6, math.ceil(-math.log10(rel)) + 2)))


def _fmt_err(v) -> str:
    return "—" if v is None else ("0" if v == 0 else f"{v:.2e}")


def _fmt_tol(row: dict) -> str:
    tol = row["tolerance"]
    if tol is None:
        return "not gated"
    if row["tolerance_kind"] == "relative":
        return f"≤ {tol * 100:g} %" if tol >= 1e-4 else f"≤ {tol:.0e} rel."
    return f"≤ {_fmt(tol, 3)} {row['unit']}".rstrip()


def _verdict(row: dict) -> str:
    return {True: "pass", False: "FAIL", None: "reported"}[row["passed"]]


def summary_table(report: dict) -> str:
    """A plain-text summary for the terminal."""
    lines = []
    for c in report["cases"]:
        mark = "PASS" if c["passed"] else "FAIL"
        lines.append(f"  {mark}  {c['title']:<18} {c['gated'] - c['failed']}/{c['gated']} gated rows passed"
                     + (f", {c['rows'] - c['gated']} reported" if c["rows"] > c["gated"] else "") + f"  ({c['wall_time_s']:.1f} s)")
    for r in report["rows"]:
        if r["passed"] is False:
            err = r["relative_error"] if r["tolerance_kind"] == "relative" else r["absolute_error"]
            lines.append(f"    FAILED {r['case']}: {r['quantity']}: expected {_fmt(r['expected'])}, "
                         f"simulated {_fmt(r['simulated'])} (error {_fmt_err(err)}, {_fmt_tol(r)})")
    return "\n".join(lines)


_CSS = """
body { font-family: -apple-system, 'Segoe UI', Roboto, Helvetica, Arial, sans-serif; margin: 0; color: #1d2330; background: #f6f7f9; }
main { max-width: 1220px; margin: 0 auto; padding: 24px 32px 64px; }
h1 { margin: 0 0 4px; font-size: 26px; }
h2 { margin: 36px 0 6px; font-size: 20px; border-bottom: 2px solid #d9dde5; padding-bottom: 4px; }
.sub { color: #5b6475; margin-bottom: 18px; }
.badge { display: inline-block; padding: 3px 12px; border-radius: 12px; font-weight: 700; color: white; font-size: 14px; vertical-align: middle; }
.badge.pass { background: #2e8b57; } .badge.fail { background: #c0392b; }
table { border-collapse: collapse; width: 100%; background: white; font-size: 13px; margin: 8px 0; }
th, td { border: 1px solid #e1e4ea; padding: 4px 7px; text-align: left; vertical-align: top; }
th { background: #eef1f6; font-weight: 600; }
td.num { text-align: right; font-variant-numeric: tabular-nums; white-space: nowrap; }
tr.fail td { background: #fbe3e0; } tr.reported td { color: #6b7280; background: #fafafa; }
td.v-pass { color: #2e8b57; font-weight: 700; } td.v-fail { color: #c0392b; font-weight: 700; } td.v-reported { color: #6b7280; }
.small { font-size: 12px; color: #5b6475; }
.proves { font-size: 15px; margin: 6px 0 8px; }
ul.method { margin: 4px 0 10px 18px; padding: 0; font-size: 13.5px; line-height: 1.45; }
img.plot { width: 100%; max-width: 1200px; background: white; border: 1px solid #e1e4ea; margin: 6px 0; }
.meta td { border: none; padding: 1px 12px 1px 0; background: none; font-size: 13px; }
.meta { width: auto; background: none; }
"""


def render_html(report: dict, results: list[CaseResult]) -> str:
    """Self-contained verification.html: summary, then per case what it proves, how
    it is measured, its plot (base64 PNG) and its rows."""
    e = html.escape
    ok = report["passed"]
    n_rows = len(report["rows"])
    n_gated = sum(r["passed"] is not None for r in report["rows"])
    n_failed = sum(r["passed"] is False for r in report["rows"])
    v = report["versions"]
    parts = [
        "<!DOCTYPE html><html lang='en'><head><meta charset='utf-8'>",
        "<title>docksim verify — contact-physics verification</title>",
        f"<style>{_CSS}</style></head><body><main>",
        f"<h1>Contact-physics verification <span class='badge {'pass' if ok else 'fail'}'>{'PASSED' if ok else 'FAILED'}</span></h1>",
        f"<div class='sub'>docksim-drake {e(v['docksim-drake'])} · Drake {e(v['drake'])} · "
        f"{'quick suite (--quick)' if report['quick'] else 'full suite'} · {e(report['created_utc'])} · "
        f"{report['wall_time_s']:.1f} s wall time</div>",
        f"<p>{n_gated - n_failed} of {n_gated} gated comparisons pass"
        + (f"; {n_rows - n_gated} further values are reported without a gate (outside a law's stated validity)." if n_rows > n_gated else ".")
        + " Every row compares a number measured on a simulation through the product's own systems with an "
        "independent reference: a closed-form result, the exact solution of a law's equation, a brute-force "
        "computation or the same run at tighter settings (SPEC §13).</p>",
        "<table><tr><th>case</th><th>what it shows</th><th class='num'>gated rows</th><th class='num'>failed</th>"
        "<th class='num'>reported</th><th class='num'>wall [s]</th><th>result</th></tr>",
    ]
    for c, meta in zip(results, report["cases"]):
        parts.append(
            f"<tr class='{'' if meta['passed'] else 'fail'}'><td><a href='#{e(c.key)}'>{e(c.title)}</a></td><td>{e(c.proves)}</td>"
            f"<td class='num'>{meta['gated']}</td><td class='num'>{meta['failed']}</td><td class='num'>{meta['rows'] - meta['gated']}</td>"
            f"<td class='num'>{meta['wall_time_s']:.1f}</td><td class='v-{'pass' if meta['passed'] else 'fail'}'>{'pass' if meta['passed'] else 'FAIL'}</td></tr>"
        )
    parts.append("</table>")
    for c in results:
        parts.append(f"<h2 id='{e(c.key)}'>{e(c.title)}</h2>")
        parts.append(f"<p class='proves'>{e(c.proves)}</p>")
        parts.append("<ul class='method'>" + "".join(f"<li>{e(m)}</li>" for m in c.method) + "</ul>")
        if c.figure_png:
            b64 = base64.b64encode(c.figure_png).decode("ascii")
            parts.append(f"<img class='plot' alt='{e(c.title)} plot' src='data:image/png;base64,{b64}'>")
        parts.append(
            "<table><tr><th>quantity</th><th class='num'>expected</th><th class='num'>simulated</th><th>unit</th>"
            "<th class='num'>rel. error</th><th class='num'>abs. error</th><th>tolerance</th><th>result</th><th>reference / note</th></tr>"
        )
        for r in c.rows:
            verdict = _verdict(r)
            cls = {"pass": "", "FAIL": "fail", "reported": "reported"}[verdict]
            ref = e(r["reference"]) + (f"<br><span class='small'>{e(r['note'])}</span>" if r["note"] else "")
            parts.append(
                f"<tr class='{cls}'><td>{e(r['quantity'])}</td><td class='num'>{_fmt(r['expected'], _digits(r))}</td>"
                f"<td class='num'>{_fmt(r['simulated'], _digits(r))}</td><td>{e(r['unit'])}</td>"
                f"<td class='num'>{_fmt_err(r['relative_error'])}</td><td class='num'>{_fmt_err(r['absolute_error'])}</td>"
                f"<td>{e(_fmt_tol(r))}</td><td class='v-{verdict.lower()}'>{verdict}</td><td class='small'>{ref}</td></tr>"
            )
        parts.append("</table>")
    parts.append(
        f"<p class='small'>Python {e(v['python'])}, numpy {e(v['numpy'])}, matplotlib {e(v['matplotlib'])}, "
        f"{e(v['platform'])}. The same rows are in verification.json.</p></main></body></html>"
    )
    return "\n".join(parts)
