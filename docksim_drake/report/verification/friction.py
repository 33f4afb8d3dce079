"""Verification case ``friction``: a driven slide along the docking-cylinder wall at
constant normal load, through the real contact unit: μ(s), the slip speed, the load,
the direction of the friction force and its work (docs/physics.md §4.4 and §7).

The driver (`systems/driven_slide.py`) and the work integrator
(`systems/contact_work.py`) are LeafSystems of their own, tested at Calc level."""

from __future__ import annotations

import math

import numpy as np
from pydrake.systems.analysis import ApplySimulatorConfig, Simulator, SimulatorConfig
from pydrake.systems.framework import DiagramBuilder, TriggerType
from pydrake.systems.primitives import LogVectorOutput

from docksim_drake.physics import geometry
from docksim_drake.physics.contact_law import ContactLaws
from docksim_drake.model.docking_contact import DockingContact
from docksim_drake.report.html_report import SERIES_COLORS, new_figure, png
from docksim_drake.model.numerical_diagram import numerical_parameters
from docksim_drake.physics.relative_kinematics import CONTACT_GEOMETRY as G_
from docksim_drake.model.scenario import R_DC_ALIGNED, X_CP, X_TD, drogue_profile, initial_state
from docksim_drake.systems.contact_work import ContactWork
from docksim_drake.systems.driven_slide import DrivenSlide, slide_angle, slide_speed
from docksim_drake.systems.hunt_crossley_contact import CONTACT_FORCE as F_
from docksim_drake.report.verification.hertz import reference_stiffness
from docksim_drake.report.verification.measure import named_scenario
from docksim_drake.report.verification.rows import CaseResult, make_row

KEY, TITLE = "friction", "Friction"

FRICTION_TOLERANCE = 1e-9  # μ, load and direction: exact up to round-off.
FRICTION_WORK_TOLERANCE = 1e-6  # Work from the integrated power, RK3 at accuracy 1e-9 (measured ~1e-8).


# ---------------------------------------------------------------------------
# Independent references (docs/physics.md §4.4, implemented again here).


def reference_friction_coefficient(s, law: str, mu_s: float, mu_d: float, v_s: float, v_d: float):
    """μ(s) of docs/physics.md §4.4, vectorised over slip speeds s ≥ 0."""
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
    key = KEY
    sc = named_scenario("ThesisWorstCase")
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
            "driven_slide", DrivenSlide(X_WT, X_TD(sc), R_WC, X_CP(sc).translation(), [x_D, rho, s_max, t_ramp])
        )
        unit = builder.AddSystem(DockingContact(ContactLaws(c.damping, law), numerical_parameters(sc).contact))
        work = builder.AddNamedSystem("friction_work", ContactWork())
        for port in ("probe_kinematics", "drogue_kinematics"):
            builder.Connect(slide.GetOutputPort(port), unit.GetInputPort(port))
            builder.Connect(slide.GetOutputPort(port), work.GetInputPort(port))
        builder.Connect(unit.GetOutputPort("contact_force"), work.GetInputPort("contact_force"))
        every_step = {TriggerType.kPerStep, TriggerType.kForced}
        info_log = LogVectorOutput(unit.GetOutputPort("contact_force"), builder, publish_triggers=every_step)
        geo_log = LogVectorOutput(unit.GetOutputPort("contact_geometry"), builder, publish_triggers=every_step)
        work_log = LogVectorOutput(work.get_work_output_port(), builder, publish_triggers=every_step)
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
        s_drive = slide_speed(t, s_max, t_ramp)
        s_sim, f_n, f_t = info[:, F_["slip_speed"]], info[:, F_["normal_force"]], info[:, F_["friction_force"]]
        mu = lambda s: reference_friction_coefficient(s, law, c.mu_static, c.mu_dynamic, c.stiction_velocity, c.transition_velocity)  # noqa: E731
        moving = s_sim > 0.0
        F = info[:, F_["F_W"]]
        n_W = g[:, G_["n_W"]]
        F_t = F - np.einsum("ij,ij->i", F, n_W)[:, None] * n_W
        v_dir = np.stack([(X_WT @ X_TD(sc)).rotation() @ np.array([0.0, -math.sin(p), math.cos(p)])
                          for p in (slide_angle(tt, rho, s_max, t_ramp) for tt in t)])
        cos_opp = np.einsum("ij,ij->i", F_t[moving], v_dir[moving]) / np.linalg.norm(F_t[moving], axis=1)
        W_ref = _reference_work(mu, K * delta0**1.5, s_max, t_ramp, np.array([t_end]), (c.stiction_velocity, c.transition_velocity))[0]
        ref_mu = f"docs/physics.md §4.4 {law} μ(s), μ_s {c.mu_static:g}, μ_d {c.mu_dynamic:g}, v_s {c.stiction_velocity:g}, v_d {c.transition_velocity:g} m/s"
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
    fig, (ax1, ax2) = new_figure(11.0, 4.2, cols=2)
    s_line = np.linspace(0.0, s_max, 600)
    for i, (law, t, s_sim, mu_sim, W, mu) in enumerate(traces):
        ax1.plot(s_line * 1e3, mu(s_line), "-", color=SERIES_COLORS[i], lw=1.0, alpha=0.7)
        ax1.plot(s_sim * 1e3, mu_sim, "o", ms=2.5, color=SERIES_COLORS[i], label=f"{law}: f_t/f_n at the steps")
        W_ref_t = _reference_work(mu, K * delta0**1.5, s_max, t_ramp, t[::10], (c.stiction_velocity, c.transition_velocity))
        ax2.plot(t, W * 1e3, "-", color=SERIES_COLORS[i], lw=1.5, label=f"{law}: simulated")
        ax2.plot(t[::10], W_ref_t * 1e3, "k.", ms=3)
    ax1.plot([], [], "k-", lw=1.0, alpha=0.7, label="μ(s), docs/physics.md §4.4")
    ax1.set(xlabel="slip speed s [mm/s]", ylabel="μ = f_t / f_n", title=f"Friction law along the wall, f_n = {f_load:g} N")
    ax1.legend(fontsize=8)
    ax2.plot([], [], "k.", label="∫ μ f_n ds (quadrature)")
    ax2.set(xlabel="t [s]", ylabel="work done by friction [mJ]", title="Friction work")
    ax2.legend(fontsize=8)
    return CaseResult(
        key,
        TITLE,
        "Sliding along the docking-cylinder wall at constant normal load, the contact system's friction force follows "
        "the chosen μ(s) law, opposes the slip, and removes exactly the work ∫ μ f_n ds.",
        [
            f"A diagram of the real ConeCollisionDetector and HuntCrossleyContact, fed by a driven probe (the "
            f"DrivenSlide LeafSystem): the tip centre circles the axis at x_D = {x_D * 1e3:.2f} mm, "
            f"{rho * 1e3:.4f} mm off the axis, i.e. δ0 = {delta0 * 1e6:.3f} µm into the wall (f_n = {f_load:g} N), "
            f"with the slip speed ramped from 0 to {s_max * 1e3:g} mm/s in {t_ramp:g} s and held to {t_end:g} s; "
            "no rotation, target fixed in its thesis pose.",
            "A ContactWork LeafSystem integrates the power −F·v_r as continuous state (runge_kutta3, accuracy 1e-9, "
            "max step 2 ms); the reference f_n ∫ μ(s(t)) s(t) dt uses an independent implementation of the μ(s) of "
            "docs/physics.md §4.4 and composite Gauss-Legendre quadrature split at v_s and v_d.",
            "The damping law (thesis) is on but does nothing: δ̇ = 0 on this path.",
        ],
        rows,
        png(fig),
    )

