//! The projection step on adapted forests ([`ForestFlow`]) against independent
//! references: the momentum advection against its slow twin and against the
//! analytic `(u·∇)u` of the Taylor–Green field; the corrected velocity divergence-free
//! to the pressure tolerance (Cartesian and axisymmetric, ρ ratio 10, μ ratio 1e5);
//! a hydrostatic state (ρ ratio 10) that stays at rest with the analytic discrete
//! hydrostatic pressure; the Taylor–Green decay against the analytic solution of the
//! backward-Euler viscous step, second order in space, and on an adapted forest, and
//! against the recurrence of the variable-step BDF2 step the same way;
//! two-layer Couette start-up (μ ratio 1e5) converging to the analytic
//! piecewise-linear profile; byte-identical steps for 1, 2 and 4 threads.

mod flow_forest_common;

use flow_forest_common::{bits, cases, coefficients, grid, in_pools, random_forest, random_vec};
use onsager_runtime::flow::advection::Limiter;
use onsager_runtime::flow::forest_mac::CompositeGrid;
use onsager_runtime::flow::forest_projection::{
    ForestFlow, ForestFlowError, ForestFlowOptions, ForestStepInput, ForestStepReport, PreviousStep,
};
use onsager_runtime::flow::mac::FlowBoundary;
use onsager_runtime::flow::momentum::{rate_reference, MomentumAdvection};
use onsager_runtime::flow::validation::refine_where;
use onsager_runtime::mesh::{BlockLayout, Boundary, Domain, Forest, Geometry};
use std::f64::consts::PI;

fn norm(v: &[f64]) -> f64 {
    v.iter().map(|x| x * x).sum::<f64>().sqrt()
}

fn max_abs(v: &[f64]) -> f64 {
    v.iter().fold(0.0f64, |m, x| m.max(x.abs()))
}

fn print_report(name: &str, step: usize, r: &ForestStepReport) {
    println!(
        "{name} step {step}: viscous {} it ({:.1e}), pressure {} it ({:.1e}), ‖VDu*‖ {:.2e} → \
         ‖VDu‖ {:.2e}, CFL {:.3}",
        r.viscous.iterations,
        r.viscous.relative_residual,
        r.pressure.iterations,
        r.pressure.relative_residual,
        r.divergence_before,
        r.divergence_after,
        r.cfl
    );
}

#[test]
fn momentum_rate_equals_its_slow_twin() {
    for case in cases() {
        let forest = random_forest(case.domain, [2, 3], 4, 3, 4, 500);
        let g = grid(&case, &forest);
        for limiter in [
            Limiter::Upwind,
            Limiter::MonotonizedCentral,
            Limiter::VanLeer,
        ] {
            let u = random_vec(g.velocity_len(), 501);
            let fast = MomentumAdvection::new(&g, limiter).rate(&u);
            let slow = rate_reference(&g, limiter, &u);
            let scale = max_abs(&slow);
            assert!(scale > 0.0);
            for (k, (a, b)) in fast.iter().zip(&slow).enumerate() {
                assert!(
                    (a - b).abs() <= 1e-13 * scale,
                    "{} {limiter:?} face {k}: {a} vs {b}",
                    case.name
                );
            }
        }
    }
}

fn periodic_square() -> Domain<2> {
    Domain {
        lo: [0.0, 0.0],
        hi: [1.0, 1.0],
        boundaries: [[Boundary::Periodic; 2]; 2],
        geometry: Geometry::Cartesian,
    }
}

const PERIODIC: [[FlowBoundary; 2]; 2] = [[FlowBoundary::Periodic; 2]; 2];

/// The Taylor–Green field `u = (−cos ax sin ay, sin ax cos ay)`, `a = 2π`, sampled at
/// the face centres.
fn taylor_green(g: &CompositeGrid) -> Vec<f64> {
    let a = 2.0 * PI;
    g.faces()
        .iter()
        .map(|f| {
            let [x, y] = f.centre;
            if f.axis == 0 {
                -(a * x).cos() * (a * y).sin()
            } else {
                (a * x).sin() * (a * y).cos()
            }
        })
        .collect()
}

/// `√(Σ_f W_f e_f² / Σ_f W_f)`.
fn l2(g: &CompositeGrid, e: &[f64]) -> f64 {
    let w = g.face_volumes();
    let s: f64 = w.iter().zip(e).map(|(w, e)| w * e * e).sum();
    (s / w.iter().sum::<f64>()).sqrt()
}

/// `Σ_f W_f |e_f| / Σ_f W_f`.
fn l1(g: &CompositeGrid, e: &[f64]) -> f64 {
    let w = g.face_volumes();
    let s: f64 = w.iter().zip(e).map(|(w, e)| w * e.abs()).sum();
    s / w.iter().sum::<f64>()
}

fn uniform_periodic(cells: usize) -> CompositeGrid {
    let forest = Forest::uniform(periodic_square(), [2, 2], BlockLayout::new(cells / 2), 0)
        .expect("valid domain");
    CompositeGrid::from_forest(&forest, PERIODIC).expect("boundaries match")
}

fn adapted_periodic(cells: usize) -> CompositeGrid {
    let forest = Forest::uniform(periodic_square(), [4, 4], BlockLayout::new(cells / 4), 0)
        .expect("valid domain");
    let forest = refine_where(forest, 1, |c| c[0] > 0.25 && c[0] < 0.75 && c[1] < 0.5);
    CompositeGrid::from_forest(&forest, PERIODIC).expect("boundaries match")
}

#[test]
fn momentum_advection_of_taylor_green_is_second_order() {
    // (u·∇)u = −(a/2)(sin 2ax, sin 2ay) for the Taylor–Green field.
    let a = 2.0 * PI;
    let exact = |g: &CompositeGrid| -> Vec<f64> {
        g.faces()
            .iter()
            .map(|f| -0.5 * a * (2.0 * a * f.centre[f.axis]).sin())
            .collect()
    };
    let error = |g: &CompositeGrid, limiter: Limiter| {
        let rate = MomentumAdvection::new(g, limiter).rate(&taylor_green(g));
        let e: Vec<f64> = rate.iter().zip(exact(g)).map(|(r, x)| r - x).collect();
        [l1(g, &e), l2(g, &e), max_abs(&e)]
    };
    let orders = |grids: &[CompositeGrid], limiter: Limiter| -> Vec<[f64; 3]> {
        let errors: Vec<[f64; 3]> = grids.iter().map(|g| error(g, limiter)).collect();
        errors
            .windows(2)
            .map(|w| {
                let o = [0, 1, 2].map(|i| (w[0][i] / w[1][i]).log2());
                println!(
                    "advection {limiter:?}: L1 {:.3e} → {:.3e} (order {:.2}), L2 {:.3e} → {:.3e} \
                 (order {:.2}), max {:.3e} → {:.3e} (order {:.2})",
                    w[0][0], w[1][0], o[0], w[0][1], w[1][1], o[1], w[0][2], w[1][2], o[2]
                );
                o
            })
            .collect()
    };
    let uniform: Vec<CompositeGrid> = [16, 32, 64].map(uniform_periodic).into();
    // Monotonized central: second order in every norm (its φ = 1 plateau keeps the
    // smooth extrema of this field unclipped to O(h²)).
    for o in orders(&uniform, Limiter::MonotonizedCentral) {
        assert!(o.iter().all(|&o| o > 1.9), "{o:?}");
    }
    // First-order upwind, for comparison: order 1.
    for o in orders(&uniform, Limiter::Upwind) {
        assert!(o.iter().all(|&o| o > 0.8 && o < 1.2), "{o:?}");
    }
    // Adapted: second order in L1, first order in the maximum (the finite-difference
    // evaluation at the coarse–fine faces).
    let adapted: Vec<CompositeGrid> = [32, 64].map(adapted_periodic).into();
    for o in orders(&adapted, Limiter::MonotonizedCentral) {
        assert!(o[0] > 1.9 && o[2] > 0.9, "{o:?}");
    }
}

#[test]
fn step_leaves_the_velocity_divergence_free_to_the_solver_tolerance() {
    let options = ForestFlowOptions::default();
    for case in cases() {
        let forest = random_forest(case.domain, [2, 3], 4, 3, 4, 600);
        let g = grid(&case, &forest);
        let (rho, mu) = coefficients(&g);
        let force = random_vec(g.velocity_len(), 601);
        let mut u = random_vec(g.velocity_len(), 602);
        let mut p = random_vec(g.cell_count(), 603);
        let mut flow = ForestFlow::new(&g, options);
        let v = g.cell_volumes();
        for step in 0..2 {
            let input = ForestStepInput {
                rho: &rho,
                mu: &mu,
                body_force: &force,
                dt: 1e-3,
                time: step as f64 * 1e-3,
                previous: None,
            };
            let r = flow.step(&mut u, &mut p, input).expect("step");
            print_report(case.name, step, &r);
            let div: Vec<f64> = g
                .divergence(&u)
                .iter()
                .zip(&v)
                .map(|(d, v)| d * v)
                .collect();
            let after = norm(&div);
            assert_eq!(after, r.divergence_after);
            assert!(r.divergence_before > 0.0);
            assert!(
                after <= 1.01 * options.pressure_tolerance * r.divergence_before,
                "{} step {step}: {after:e} vs {:e}",
                case.name,
                r.divergence_before
            );
        }
    }
}

#[test]
fn hydrostatic_state_stays_at_rest() {
    let g_acc = 10.0;
    let tol = ForestFlowOptions::default().pressure_tolerance;
    for case in [cases()[0], cases()[3]] {
        // Coarse–fine interfaces normal to gravity: refined bands around the layer.
        let forest = Forest::uniform(case.domain, [2, 3], BlockLayout::new(8), 0).expect("valid");
        let forest = refine_where(forest, 2, |c| (c[1] - 0.7).abs() < 0.3);
        let g = grid(&case, &forest);
        let (rho, mu): (Vec<f64>, Vec<f64>) = (0..g.cell_count())
            .map(|k| {
                if g.cell_centre(k)[1] < 0.7 {
                    (1.0, 1.0)
                } else {
                    (0.1, 0.01)
                }
            })
            .unzip();
        let rho_f = g.face_mean(&rho);
        let force: Vec<f64> = g
            .faces()
            .iter()
            .zip(&rho_f)
            .map(|(f, r)| if f.axis == 1 { -r * g_acc } else { 0.0 })
            .collect();
        let mut flow = ForestFlow::new(&g, ForestFlowOptions::default());
        let (mut p, stats) = flow.balance_pressure(&rho, &force, 0.0).expect("balance");
        // The discrete hydrostatic pressure: G p = ρ_f g on every face.
        let gp = g.gradient(&p);
        let mismatch: Vec<f64> = gp.iter().zip(&force).map(|(a, b)| a - b).collect();
        println!(
            "{}: balance in {} iterations, max |G p − f| = {:.2e} (max |f| {:.2e})",
            case.name,
            stats.iterations,
            max_abs(&mismatch),
            max_abs(&force)
        );
        assert!(max_abs(&mismatch) <= 1e3 * tol * max_abs(&force));
        let mut u = vec![0.0; g.velocity_len()];
        let dt = 0.01;
        let steps = 40;
        for step in 0..steps {
            let input = ForestStepInput {
                rho: &rho,
                mu: &mu,
                body_force: &force,
                dt,
                time: step as f64 * dt,
                previous: None,
            };
            let r = flow.step(&mut u, &mut p, input).expect("step");
            if step % 10 == 0 {
                print_report(case.name, step, &r);
            }
        }
        // Rest to the solver tolerance: the velocity a tolerance-sized fraction of
        // gravity would give in the run's time.
        let umax = max_abs(&u);
        println!("{}: max |u| after {steps} steps = {umax:.2e}", case.name);
        assert!(umax <= tol * g_acc * dt * steps as f64, "{umax:e}");
    }
}

/// Kinetic-energy ratio `KE(T)/KE(0)` of the Taylor–Green vortex (ρ = 1, viscosity
/// `nu`) after the steps `dts`, and the largest iteration counts: every step by
/// backward Euler, or with `second_order` every step after the first by the
/// variable-step BDF2 (the step before passed as [`PreviousStep`]).
fn taylor_green_decay(
    g: &CompositeGrid,
    amplitude: f64,
    nu: f64,
    dts: &[f64],
    second_order: bool,
) -> (f64, usize, usize) {
    let w = g.face_volumes();
    let ke = |u: &[f64]| 0.5 * u.iter().zip(&w).map(|(u, w)| w * u * u).sum::<f64>();
    let mut u: Vec<f64> = taylor_green(g).iter().map(|v| amplitude * v).collect();
    let ke0 = ke(&u);
    let mut p = vec![0.0; g.cell_count()];
    let rho = vec![1.0; g.cell_count()];
    let mu = vec![nu; g.cell_count()];
    let force = vec![0.0; g.velocity_len()];
    let mut flow = ForestFlow::new(g, ForestFlowOptions::default());
    let (mut vit, mut pit) = (0, 0);
    let mut previous: Option<(Vec<f64>, f64)> = None;
    let mut time = 0.0;
    for &dt in dts {
        let start = second_order.then(|| u.clone());
        let input = ForestStepInput {
            rho: &rho,
            mu: &mu,
            body_force: &force,
            dt,
            time,
            previous: previous
                .as_ref()
                .map(|(velocity, dt)| PreviousStep { velocity, dt: *dt }),
        };
        let r = flow.step(&mut u, &mut p, input).expect("step");
        vit = vit.max(r.viscous.iterations);
        pit = pit.max(r.pressure.iterations);
        previous = start.map(|u| (u, dt));
        time += dt;
    }
    (ke(&u) / ke0, vit, pit)
}

#[test]
fn taylor_green_decays_at_the_analytic_rate_to_second_order() {
    let nu = 0.02;
    let k2 = 8.0 * PI * PI;
    let t = 0.25 / (nu * k2);
    let steps = 40;
    let dt = t / steps as f64;
    // The velocity amplitude under backward Euler in time and exact space,
    // (1 + ν k² Δt)^(−n), squared for the energy; exp(−2νk²t) is its Δt → 0 limit.
    // (Advection and pressure add no time error here: (u·∇)u is a gradient.)
    let exact = (1.0 + nu * k2 * dt).powi(-2 * steps as i32);
    println!(
        "Taylor–Green: exact ratio {exact:.6} (continuous in time {:.6})",
        (-2.0 * nu * k2 * t).exp()
    );
    let relative_error = |g: &CompositeGrid, amplitude: f64, name: String| {
        let (ratio, vit, pit) = taylor_green_decay(g, amplitude, nu, &vec![dt; steps], false);
        let e = (ratio - exact) / exact;
        println!(
            "amplitude {amplitude} {name}: KE ratio {ratio:.6}, relative error {e:.3e}, \
             max iterations viscous {vit}, pressure {pit}"
        );
        e
    };
    // Amplitude 0.1 (Reynolds number U/(ν|k|) = 0.56): the viscous discretisation
    // error, second order.
    let errors: Vec<f64> = [16, 32, 64]
        .iter()
        .map(|&n| relative_error(&uniform_periodic(n), 0.1, format!("uniform {n}")))
        .collect();
    for w in errors.windows(2) {
        let order = (w[0] / w[1]).abs().log2();
        println!("order {order:.2}");
        assert!((order - 2.0).abs() < 0.2, "order {order}");
    }
    // Refining half the domain's blocks once: close to the uniform fine answer.
    let e = relative_error(&adapted_periodic(32), 0.1, "adapted 32/64".into());
    assert!(
        e.abs() < errors[1].abs(),
        "{e:e} vs uniform 32 {:e}",
        errors[1]
    );
    assert!(
        e.abs() < 1.5 * errors[2].abs(),
        "{e:e} vs uniform 64 {:e}",
        errors[2]
    );
    // Amplitude 1 (Reynolds number 5.6): the limiter's dissipation (negative) and the
    // viscous error (positive) compete, no clean order; both stay below 1e-3 from 32
    // cells on.
    for n in [32, 64] {
        let e = relative_error(&uniform_periodic(n), 1.0, format!("uniform {n}"));
        assert!(e.abs() < 1e-3, "{e:e}");
    }
}

#[test]
fn taylor_green_decays_as_the_variable_step_bdf2_recurrence_to_second_order_in_space() {
    let nu = 0.02;
    let k2 = 8.0 * PI * PI;
    let t = 0.25 / (nu * k2);
    // 40 steps whose lengths alternate by a ratio of 1.5 (ω = 1.5, then 1/1.5).
    let steps = 40;
    let base = t / steps as f64;
    let dts: Vec<f64> = (0..steps)
        .map(|k| if k % 2 == 0 { 1.2 * base } else { 0.8 * base })
        .collect();
    // The amplitude a of the mode under the scheme in time and exact space, with
    // λ = νk²: a¹ = a⁰/(1 + λΔt₀), then
    // [(1+2ω)/(1+ω) + λΔt] aⁿ⁺¹ = (1+ω) aⁿ − ω²/(1+ω) aⁿ⁻¹, ω = Δtₙ/Δtₙ₋₁.
    let lambda = nu * k2;
    let mut a = [1.0, 1.0 / (1.0 + lambda * dts[0])];
    for w in dts.windows(2) {
        let omega = w[1] / w[0];
        let next = ((1.0 + omega) * a[1] - omega * omega / (1.0 + omega) * a[0])
            / ((1.0 + 2.0 * omega) / (1.0 + omega) + lambda * w[1]);
        a = [a[1], next];
    }
    let exact = a[1] * a[1];
    let backward_euler = dts
        .iter()
        .map(|dt| (1.0 + lambda * dt).powi(-2))
        .product::<f64>();
    let continuous = (-2.0 * lambda * dts.iter().sum::<f64>()).exp();
    println!(
        "BDF2 ratio {exact:.6}, backward Euler {backward_euler:.6}, continuous in time \
         {continuous:.6}"
    );
    // The scheme's time error is 20 times smaller than backward Euler's here.
    assert!((exact - continuous).abs() * 20.0 < (backward_euler - continuous).abs());
    let relative_error = |g: &CompositeGrid, name: &str| {
        let (ratio, _, _) = taylor_green_decay(g, 0.1, nu, &dts, true);
        let e = (ratio - exact) / exact;
        println!("{name}: KE ratio {ratio:.6}, relative error {e:.3e}");
        e
    };
    // The spatial error alone, second order: a step that were not this BDF2 would
    // leave its time error, which does not shrink with h.
    let errors: Vec<f64> = [16, 32, 64]
        .iter()
        .map(|&n| relative_error(&uniform_periodic(n), &format!("uniform {n}")))
        .collect();
    for w in errors.windows(2) {
        let order = (w[0] / w[1]).abs().log2();
        println!("order {order:.2}");
        assert!((order - 2.0).abs() < 0.2, "order {order}");
    }
    let e = relative_error(&adapted_periodic(32), "adapted 32/64");
    assert!(
        e.abs() < errors[1].abs(),
        "{e:e} vs uniform 32 {:e}",
        errors[1]
    );
}

#[test]
fn two_layer_couette_start_up_reaches_the_analytic_profile() {
    // A solid layer (μ = 1e5) under a liquid (μ = 1), the top wall moving at U.
    let domain = Domain {
        lo: [0.0, 0.0],
        hi: [1.0, 1.0],
        boundaries: [[Boundary::Periodic; 2], [Boundary::Wall; 2]],
        geometry: Geometry::Cartesian,
    };
    let flow_bc = [
        [FlowBoundary::Periodic; 2],
        [FlowBoundary::NoSlip, FlowBoundary::NoSlip],
    ];
    let forest = Forest::uniform(domain, [2, 4], BlockLayout::new(4), 0).expect("valid");
    let forest = refine_where(forest, 2, |c| (c[1] - 0.5).abs() < 0.2 || c[0] < 0.25);
    let mut g = CompositeGrid::from_forest(&forest, flow_bc).expect("boundaries match");
    let big_u = 1.0;
    g.wall_velocity[1][1] = big_u;
    let (mu_s, mu_l, h) = (1e5, 1.0, 0.5);
    let (rho, mu): (Vec<f64>, Vec<f64>) = (0..g.cell_count())
        .map(|k| {
            if g.cell_centre(k)[1] < h {
                (1.0, mu_s)
            } else {
                (0.1, mu_l)
            }
        })
        .unzip();
    // Constant shear stress τ: U = τ (h/μ_s + (1 − h)/μ_l).
    let tau = big_u / (h / mu_s + (1.0 - h) / mu_l);
    let exact = |y: f64| {
        if y < h {
            tau * y / mu_s
        } else {
            tau * (h / mu_s + (y - h) / mu_l)
        }
    };
    let force = vec![0.0; g.velocity_len()];
    let mut u = vec![0.0; g.velocity_len()];
    let mut p = vec![0.0; g.cell_count()];
    let mut flow = ForestFlow::new(&g, ForestFlowOptions::default());
    let dt = 0.02;
    let error = |u: &[f64]| {
        g.faces()
            .iter()
            .zip(u)
            .map(|(f, v)| {
                let want = if f.axis == 0 { exact(f.centre[1]) } else { 0.0 };
                (v - want).abs()
            })
            .fold(0.0f64, f64::max)
    };
    let mut previous = f64::INFINITY;
    for step in 0..150 {
        let input = ForestStepInput {
            rho: &rho,
            mu: &mu,
            body_force: &force,
            dt,
            time: step as f64 * dt,
            previous: None,
        };
        let r = flow.step(&mut u, &mut p, input).expect("step");
        let e = error(&u);
        if step % 25 == 0 {
            print_report("couette", step, &r);
            println!("couette step {step}: max error {e:.3e}");
        }
        assert!(
            e <= previous * (1.0 + 1e-9) + 1e-12,
            "step {step}: {e:e} after {previous:e}"
        );
        previous = e;
    }
    println!("couette final max error / U = {:.3e}", previous / big_u);
    assert!(previous <= 1e-3 * big_u);
}

#[test]
fn steps_are_byte_identical_for_one_two_and_four_threads() {
    let case = cases()[3];
    let forest = random_forest(case.domain, [2, 3], 4, 3, 4, 700);
    let g = grid(&case, &forest);
    let (rho, mu) = coefficients(&g);
    let force = random_vec(g.velocity_len(), 701);
    let run = || {
        let mut u = random_vec(g.velocity_len(), 702);
        let mut p = vec![0.0; g.cell_count()];
        let mut flow = ForestFlow::new(&g, ForestFlowOptions::default());
        for step in 0..3 {
            let input = ForestStepInput {
                rho: &rho,
                mu: &mu,
                body_force: &force,
                dt: 1e-3,
                time: step as f64 * 1e-3,
                previous: None,
            };
            flow.step(&mut u, &mut p, input).expect("step");
        }
        (bits(&u), bits(&p))
    };
    let results = in_pools(&[1, 2, 4], run);
    assert_eq!(results[0], results[1]);
    assert_eq!(results[0], results[2]);
}

#[test]
fn a_non_finite_force_is_a_named_error_and_leaves_the_state() {
    let case = cases()[0];
    let forest = random_forest(case.domain, [2, 3], 4, 2, 2, 800);
    let g = grid(&case, &forest);
    let (rho, mu) = coefficients(&g);
    let mut force = vec![0.0; g.velocity_len()];
    force[3] = f64::NAN;
    let mut u = random_vec(g.velocity_len(), 801);
    let mut p = vec![0.0; g.cell_count()];
    let (u0, p0) = (u.clone(), p.clone());
    let mut flow = ForestFlow::new(&g, ForestFlowOptions::default());
    let input = ForestStepInput {
        rho: &rho,
        mu: &mu,
        body_force: &force,
        dt: 1e-3,
        time: 0.5,
        previous: None,
    };
    let err = flow.step(&mut u, &mut p, input).expect_err("NaN force");
    println!("{err}");
    let centre = g.faces()[3].centre;
    match &err {
        ForestFlowError::NonFinite {
            field, face, time, ..
        } => {
            assert_eq!((*field, *face, *time), ("explicit momentum", 3, 0.5));
        }
        other => panic!("unexpected error {other}"),
    }
    assert!(err.to_string().contains("t = 0.5"));
    assert!(err.to_string().contains(&format!("{centre:?}")));
    assert_eq!(u, u0);
    assert_eq!(p, p0);
}

#[test]
fn relative_drift_is_the_largest_relative_move() {
    use onsager_runtime::flow::forest_projection::relative_drift;
    assert_eq!(relative_drift(&[1.0, 2.0, -4.0], &[1.0, 2.0, -4.0]), 0.0);
    assert_eq!(relative_drift(&[1.1, 2.0, -3.0], &[1.0, 2.0, -4.0]), 0.25);
    assert_eq!(relative_drift(&[1.0, 1e-30], &[1.0, 0.0]), f64::INFINITY);
}

/// Steps with a viscosity that moves by `rate` per step (a drop whose viscosity
/// drifts), the given options; the velocity after each step and the reports.
fn drifting_steps(
    options: ForestFlowOptions,
    rate: f64,
    steps: usize,
) -> (Vec<Vec<f64>>, Vec<ForestStepReport>, [u64; 2]) {
    let case = cases()[3];
    let forest = random_forest(case.domain, [2, 3], 4, 3, 4, 700);
    let g = grid(&case, &forest);
    let (rho, mu) = coefficients(&g);
    let force = random_vec(g.velocity_len(), 701);
    let mut u = random_vec(g.velocity_len(), 702);
    let mut p = vec![0.0; g.cell_count()];
    let mut flow = ForestFlow::new(&g, options);
    let (mut us, mut reports) = (Vec::new(), Vec::new());
    for step in 0..steps {
        let f = 1.0 + rate * step as f64;
        let mu_now: Vec<f64> = mu
            .iter()
            .map(|m| if *m < 1e4 { m * f } else { *m })
            .collect();
        let rho_now: Vec<f64> = rho
            .iter()
            .map(|r| r * (1.0 + 0.5 * rate * step as f64))
            .collect();
        let input = ForestStepInput {
            rho: &rho_now,
            mu: &mu_now,
            body_force: &force,
            dt: 1e-3,
            time: step as f64 * 1e-3,
            previous: None,
        };
        reports.push(flow.step(&mut u, &mut p, input).expect("step"));
        us.push(u.clone());
    }
    (us, reports, flow.coarse_refreshes())
}

#[test]
fn stale_coarse_levels_and_a_warm_pressure_start_keep_the_solver_tolerance() {
    let tol = 1e-10;
    let twin = ForestFlowOptions {
        viscous_tolerance: tol,
        pressure_tolerance: tol,
        ..ForestFlowOptions::default()
    };
    let fast = ForestFlowOptions {
        coarse_refresh_drift: 0.05,
        warm_start_pressure: true,
        ..twin
    };
    // 1 % per step: the coarse levels are recomputed about every fifth step.
    let steps = 12;
    let (u_twin, r_twin, n_twin) = drifting_steps(twin, 0.01, steps);
    let (u_fast, r_fast, n_fast) = drifting_steps(fast, 0.01, steps);
    println!("coarse refreshes (viscous, pressure): twin {n_twin:?}, reused {n_fast:?}");
    assert_eq!(
        n_twin, [steps as u64; 2],
        "the twin recomputes on every change"
    );
    assert!(n_fast[0] < steps as u64 / 2 && n_fast[1] < steps as u64 / 2);
    assert!(
        n_fast[0] > 1 && n_fast[1] > 1,
        "a drift beyond 5 % refreshes"
    );
    for (step, ((a, b), (rt, rf))) in u_twin
        .iter()
        .zip(&u_fast)
        .zip(r_twin.iter().zip(&r_fast))
        .enumerate()
    {
        let diff: Vec<f64> = a.iter().zip(b).map(|(a, b)| a - b).collect();
        let rel = norm(&diff) / norm(a);
        println!(
            "step {step}: viscous {} / {} it, pressure {} / {} it, ‖Δu‖/‖u‖ {rel:.1e}",
            rt.viscous.iterations,
            rf.viscous.iterations,
            rt.pressure.iterations,
            rf.pressure.iterations
        );
        assert!(rf.viscous.converged && rf.pressure.converged);
        assert!(rf.divergence_after <= 1.01 * tol * rf.divergence_before);
        // Both converged to tol: they differ by at most what the tolerances allow
        // (the condition number of the step amplifies it; 1e3 × tol is generous
        // against the 1e-14 a wrong operator or a wrong warm start could never reach).
        assert!(rel <= 1e3 * tol, "step {step}: {rel:e}");
        assert!(
            rf.viscous.iterations <= rt.viscous.iterations + 2,
            "step {step}"
        );
        // Stale coarse levels may cost an iteration of either solve.
        assert!(
            rf.pressure.iterations <= rt.pressure.iterations + 1,
            "step {step}"
        );
    }
}

#[test]
fn a_large_coefficient_change_recomputes_the_coarse_levels() {
    let options = ForestFlowOptions {
        coarse_refresh_drift: 0.05,
        ..ForestFlowOptions::default()
    };
    // 30 % per step: every step moves beyond the 5 %.
    let (_, _, n) = drifting_steps(options, 0.3, 4);
    assert_eq!(n, [4, 4]);
}
