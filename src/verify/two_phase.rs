//! Two-phase flow validation with the BinaryFluid model coupled to the flow
//! (`onsager_runtime::flow::coupled`): the static drop, a diffuse-interface drop of
//! radius `R` at rest, 2D (a cylinder) and axisymmetric (a sphere on the axis), whose
//! pressure jump must obey Laplace's law `Δp = σ/R` (2D) and `2σ/R` (axisymmetric)
//! and whose spurious velocity must stay below capillary number `μ max|u|/σ ≤ 1e-4`
//! after 100 capillary times `t_c = μR/σ`.
//!
//! - `σ` is the excess free energy of the model's planar 1D equilibrium profile, from
//!   its first integral `κ c'²/2 = f(c)` (wells `c = 0, 1` at `f = 0`):
//!   `σ = ∫₀¹ √(2κ f(c)) dc`, `f` the model's bulk energy and `κ` its gradient-energy
//!   stiffness `∂(∂f/∂∇c)/∂∇c`, both from the model's 1D kernels, by 64-point
//!   Gauss–Legendre quadrature; the analytic `√(2κW)/6` is printed as a check.
//! - The pressure jump is the volume mean of the mechanical pressure
//!   ([`CoupledSimulation::mechanical_pressure`]) inside `r < R/2` minus that outside
//!   `r > 3R/2`, both away from the interface; `R` in the law is the radius of the
//!   level set `c = ½` at that time ([`half_level_radius`]): a diffuse-interface drop
//!   in a closed box shrinks as it relaxes (the bulk values shift by `δc ≈ ℓ/(6R)`
//!   from the Gibbs–Thomson potential `μ ≈ σ/R`, and the mass outside comes from the
//!   drop).
//! - The mesh: 8 × 8 root blocks of 4 × 4 cells on the unit square, refined around the
//!   interface (a jump of `c` above 1 % across a face, two cells of buffer); at the
//!   finest level `h = ℓ/2`, with `ℓ = R/8` (small) or `R/16` (full). Measured in
//!   `tests/flow_coupled.rs` at `t = 0`: `h = ℓ` gives a jump 4 % low, `h = ℓ/2` within
//!   0.7 %.
//! - The fluid: `ρ = 1`, `σ = 1`, `R = 1/4`, Ohnesorge number `μ/√(ρσR) = 0.02` in
//!   both phases (Laplace number 2500); the step is bound by the capillary limit
//!   `√(ρh³/(2πσ))`.
//! - The mobility: at equilibrium the result does not depend on `M` (the flux
//!   `−M∇μ` vanishes with `∇μ`); `M` only sets how fast the initial planar `tanh`
//!   profile, which is not the equilibrium of a curved interface, relaxes — in
//!   `τ = ℓ³/(6Mσ)` across the interface. `M` is the largest for which the explicit
//!   Cahn–Hilliard limit `Δt ~ h⁴/(Mκ)` does not bind below the capillary one (the
//!   case measures the model's limit at `M = 1` and scales, `Δt ∝ 1/M`); `τ` is
//!   reported in capillary times.

use onsager_models::BinaryFluid;
use onsager_runtime::flow::coupled::{CoupledSettings, CoupledSimulation, Splitting};
use onsager_runtime::flow::mac::FlowBoundary;
use onsager_runtime::flow::timestep::{Limit, StableStep};
use onsager_runtime::mesh::{BlockLayout, Boundary, Domain, Forest, Geometry};
use onsager_runtime::model::Point;
use onsager_runtime::solver::{RegridPolicy, Simulation};
use onsager_runtime::{ForcingForm, Model, ModelDescription};

use super::{CaseReport, Check, Options, Size};
use onsager_runtime::flow::timestep::CapillaryLimit;

/// Surface tension σ of the drop.
const SIGMA: f64 = 1.0;
/// Drop radius.
const RADIUS: f64 = 0.25;
/// Density of both phases.
const DENSITY: f64 = 1.0;
/// Ohnesorge number `μ/√(ρσR)` of both phases.
const OHNESORGE: f64 = 0.02;
/// Capillary times simulated.
const CAPILLARY_TIMES: f64 = 100.0;
/// Largest relative error of the pressure jump.
const JUMP_TOLERANCE: f64 = 0.02;
/// Largest spurious capillary number `μ max|u|/σ`.
const SPURIOUS_TOLERANCE: f64 = 1e-4;

/// Gauss–Legendre nodes and weights on `[0, 1]` with `n` points (Newton on the
/// Legendre recurrence).
fn gauss_legendre(n: usize) -> Vec<(f64, f64)> {
    (0..n)
        .map(|i| {
            let mut x = (std::f64::consts::PI * (i as f64 + 0.75) / (n as f64 + 0.5)).cos();
            let mut dp = 0.0;
            for _ in 0..100 {
                let (mut p0, mut p1) = (1.0, x);
                for k in 2..=n {
                    let p2 = ((2 * k - 1) as f64 * x * p1 - (k - 1) as f64 * p0) / k as f64;
                    p0 = p1;
                    p1 = p2;
                }
                dp = n as f64 * (x * p1 - p0) / (x * x - 1.0);
                let step = p1 / dp;
                x -= step;
                if step.abs() < 1e-15 {
                    break;
                }
            }
            let w = 2.0 / ((1.0 - x * x) * dp * dp);
            (0.5 * (1.0 + x), 0.5 * w)
        })
        .collect()
}

/// `σ = ∫₀¹ √(2κ f(c)) dc` of the model's planar equilibrium (see the module
/// documentation), from its 1D kernels.
fn planar_surface_tension(model: &BinaryFluid) -> f64 {
    let energy = |c: f64, g: f64| {
        let (value, grad) = ([c], [[g]]);
        let p = Point {
            value: &value,
            grad: &grad,
            potential: &[0.0],
            grad_potential: &[[0.0]],
            coord: [0.0],
        };
        let mut flux = [[0.0]];
        Model::<1>::gradient_flux(model, &p, &mut flux);
        (Model::<1>::bulk_energy(model, &p), flux[0][0])
    };
    gauss_legendre(64)
        .into_iter()
        .map(|(c, w)| {
            let (f, _) = energy(c, 0.0);
            // κ = ∂(∂f/∂c')/∂c' (the flux is linear in c' for this model).
            let kappa = energy(c, 1.0).1 - energy(c, 0.0).1;
            w * (2.0 * kappa * f.max(0.0)).sqrt()
        })
        .sum()
}

struct DropSetup {
    geometry: Geometry,
    /// Interface length ℓ.
    ell: f64,
    /// Refinement levels above the 32 × 32 root level.
    levels: u8,
    /// The capillary criterion of the step.
    capillary: CapillaryLimit,
    /// The coupled step's splitting.
    splitting: Splitting,
}

impl DropSetup {
    fn label(&self) -> &'static str {
        match self.geometry {
            Geometry::Cartesian => "2d",
            Geometry::Axisymmetric => "axisymmetric",
        }
    }

    fn centre(&self) -> [f64; 2] {
        match self.geometry {
            Geometry::Cartesian => [0.5, 0.5],
            Geometry::Axisymmetric => [0.0, 0.5],
        }
    }

    /// `σ/R` in 2D, `2σ/R` on the axis, for surface tension `sigma` and radius `r`.
    fn laplace(&self, sigma: f64, r: f64) -> f64 {
        match self.geometry {
            Geometry::Cartesian => sigma / r,
            Geometry::Axisymmetric => 2.0 * sigma / r,
        }
    }

    fn domain(&self) -> (Domain<2>, [[FlowBoundary; 2]; 2]) {
        let (mesh_r, flow_r) = match self.geometry {
            Geometry::Cartesian => ([Boundary::Wall; 2], [FlowBoundary::NoSlip; 2]),
            Geometry::Axisymmetric => (
                [Boundary::SymmetryAxis, Boundary::Wall],
                [FlowBoundary::SymmetryAxis, FlowBoundary::NoSlip],
            ),
        };
        (
            Domain {
                lo: [0.0, 0.0],
                hi: [1.0, 1.0],
                boundaries: [mesh_r, [Boundary::Wall; 2]],
                geometry: self.geometry,
            },
            [flow_r, [FlowBoundary::NoSlip; 2]],
        )
    }

    /// The viscosity of both fluids, `Oh sqrt(ρσR)`.
    fn viscosity() -> f64 {
        OHNESORGE * (DENSITY * SIGMA * RADIUS).sqrt()
    }

    fn model(&self, mobility: f64) -> Result<BinaryFluid, String> {
        let viscosity = Self::viscosity();
        let mut m = BinaryFluid::default();
        for (name, v) in [
            ("sigma", SIGMA),
            ("ell", self.ell),
            ("M", mobility),
            ("rho_0", DENSITY),
            ("rho_1", DENSITY),
            ("eta_0", viscosity),
            ("eta_1", viscosity),
        ] {
            m.set_param(name, v).map_err(|e| e.to_string())?;
        }
        Ok(m)
    }

    fn simulation(&self, mobility: f64) -> Result<CoupledSimulation<BinaryFluid>, String> {
        self.simulation_on(mobility, None)
    }

    /// The drop on the adapted forest, or on the uniform forest of level `uniform`.
    fn simulation_on(
        &self,
        mobility: f64,
        uniform: Option<u8>,
    ) -> Result<CoupledSimulation<BinaryFluid>, String> {
        let (domain, flow) = self.domain();
        let base = Forest::uniform(domain, [8, 8], BlockLayout::new(4), uniform.unwrap_or(0))
            .map_err(|e| e.to_string())?;
        let policy = uniform.is_none().then_some(RegridPolicy {
            max_level: self.levels,
            band: [0.0, 1.0],
            gradient_threshold: Some(0.01),
            buffer: 2,
        });
        let (centre, ell) = (self.centre(), self.ell);
        let phase = Simulation::with_initial(self.model(mobility)?, base, policy, |x, out| {
            let r = ((x[0] - centre[0]).powi(2) + (x[1] - centre[1]).powi(2)).sqrt();
            out[0] = 0.5 * (1.0 + ((RADIUS - r) / (2.0 * ell)).tanh());
        })
        .map_err(|e| e.to_string())?;
        let mut options = CoupledSettings::new(flow);
        options.forcing = ForcingForm::MuGradPhi;
        options.surface_tension = Some(SIGMA);
        options.rho = [DENSITY, DENSITY];
        options.capillary = self.capillary;
        options.splitting = self.splitting;
        options.mu_min = Some(Self::viscosity());
        let mut sim = CoupledSimulation::new(phase, options).map_err(|e| e.to_string())?;
        // The model's stable step, a finite-difference linearisation at every cell,
        // changes slowly with the nearly static field: every 10 steps.
        sim.phase_mut().options.dt_every = 10;
        Ok(sim)
    }
}

/// Volume means of `p` inside `r < R/2` minus outside `r > 3R/2`.
fn pressure_jump(sim: &CoupledSimulation<BinaryFluid>, p: &[f64], centre: [f64; 2]) -> f64 {
    let (mut inside, mut v_in, mut outside, mut v_out) = (0.0, 0.0, 0.0, 0.0);
    for (k, pk) in p.iter().enumerate() {
        let x = sim.grid().cell_centre(k);
        let v = sim.grid().cell_volume(k);
        let r = ((x[0] - centre[0]).powi(2) + (x[1] - centre[1]).powi(2)).sqrt();
        if r < 0.5 * RADIUS {
            inside += v * pk;
            v_in += v;
        } else if r > 1.5 * RADIUS {
            outside += v * pk;
            v_out += v;
        }
    }
    inside / v_in - outside / v_out
}

/// The radius of the level set `c = ½`: along each ray `±e_a` from the centre that
/// enters the domain, the cells whose centres lie within one finest cell of the ray,
/// ordered by their distance from the centre, and the linear interpolation of that
/// distance where `c` crosses ½; the mean over the rays. (The equimolar radius of a
/// `tanh` profile lies `π²ℓ²/(6R)` outside it in 2D — 2.6 % of `R` at `ℓ = R/8` — so
/// it is not the radius of the law to the accuracy the criterion asks.)
fn half_level_radius(
    sim: &CoupledSimulation<BinaryFluid>,
    centre: [f64; 2],
) -> Result<f64, String> {
    let g = sim.grid();
    let c = sim.cell_field(0);
    let h = g.cell_size(g.max_depth());
    let mut radii = Vec::new();
    for a in 0..2 {
        let t = 1 - a;
        for sign in [-1.0, 1.0] {
            let mut points: Vec<(f64, f64)> = (0..g.cell_count())
                .filter_map(|k| {
                    let x = g.cell_centre(k);
                    let along = sign * (x[a] - centre[a]);
                    ((x[t] - centre[t]).abs() < h[t] && along > 0.0).then(|| {
                        let r = ((x[0] - centre[0]).powi(2) + (x[1] - centre[1]).powi(2)).sqrt();
                        (r, c[k])
                    })
                })
                .collect();
            if points.is_empty() {
                continue;
            }
            points.sort_by(|p, q| p.0.total_cmp(&q.0));
            let crossing = points
                .windows(2)
                .find(|w| (w[0].1 - 0.5) * (w[1].1 - 0.5) <= 0.0 && w[0].1 != w[1].1)
                .ok_or_else(|| format!("no c = ½ crossing along axis {a}"))?;
            let [(r0, c0), (r1, c1)] = [crossing[0], crossing[1]];
            radii.push(r0 + (0.5 - c0) * (r1 - r0) / (c1 - c0));
        }
    }
    Ok(radii.iter().sum::<f64>() / radii.len() as f64)
}

/// The figures of one drop.
struct DropFigures {
    jump_error: f64,
    spurious: f64,
}

fn run_drop(setup: &DropSetup, report: &mut CaseReport) -> Result<DropFigures, String> {
    let label = setup.label();
    let mobility = balanced_mobility(setup)?;

    let mut sim = setup.simulation(mobility)?;
    let model = &sim.phase().model;
    let sigma = planar_surface_tension(model);
    let (w, kappa) = (3.0 * SIGMA / setup.ell, 6.0 * SIGMA * setup.ell);
    let viscosity = model.param("eta_0").ok_or("no viscosity")?;
    let t_c = viscosity * RADIUS / SIGMA;
    let relaxation = setup.ell.powi(3) / (6.0 * mobility * SIGMA);
    let g = sim.grid();
    report.details.push(format!(
        "static drop {label}: R = {RADIUS}, ℓ = {:.5} (R/{:.0}), finest h = {:.5}, {} cells \
         ({:?} per level); σ from the 1D profile {sigma:.6} (analytic √(2κW)/6 = {:.6}); \
         M = {mobility:.3e} (interface relaxation ℓ³/(6Mσ) = {:.2} t_c)",
        setup.ell,
        RADIUS / setup.ell,
        g.cell_size(g.max_depth())[0],
        g.cell_count(),
        sim.phase().cells_per_level(),
        (2.0 * kappa * w).sqrt() / 6.0,
        relaxation / t_c
    ));
    let centre = setup.centre();
    let p0 = sim.mechanical_pressure();
    let jump0 = pressure_jump(&sim, &p0, centre);
    let radius0 = half_level_radius(&sim, centre)?;

    let t_end = CAPILLARY_TIMES * t_c;
    let mut peak = 0.0f64;
    let mut bindings = std::collections::BTreeMap::new();
    let mut max_iterations = (0, 0);
    let mut seconds = [0.0f64; 7];
    sim.run_until(t_end, 1_000_000, |s, r| {
        let umax = s.velocity().iter().fold(0.0f64, |m, u| m.max(u.abs()));
        peak = peak.max(umax);
        *bindings.entry(r.binding.name()).or_insert(0u64) += 1;
        max_iterations.0 = max_iterations.0.max(r.flow.viscous.iterations);
        max_iterations.1 = max_iterations.1.max(r.flow.pressure.iterations);
        let t = &r.seconds;
        for (acc, v) in seconds.iter_mut().zip([
            t.timestep,
            t.advection,
            t.model,
            t.forcing,
            t.viscous,
            t.pressure,
            t.regrid,
        ]) {
            *acc += v;
        }
        Ok(())
    })
    .map_err(|e| e.to_string())?;
    if sim.time() < t_end * (1.0 - 1e-12) {
        return Err(format!(
            "static drop {label} stopped at t = {} before {t_end}",
            sim.time()
        ));
    }
    let p = sim.mechanical_pressure();
    let jump = pressure_jump(&sim, &p, centre);
    let radius = half_level_radius(&sim, centre)?;
    let law = setup.laplace(sigma, radius);
    let law0 = setup.laplace(sigma, radius0);
    let umax = sim.velocity().iter().fold(0.0f64, |m, u| m.max(u.abs()));
    let spurious = viscosity * umax / SIGMA;
    let jump_error = (jump / law - 1.0).abs();
    report.details.push(format!(
        "static drop {label}: {} steps to t = {:.4} ({CAPILLARY_TIMES} t_c), binding {:?}, \
         at most {} viscous / {} pressure iterations; radius of c = ½ {radius0:.5} at t = 0, \
         {radius:.5} at the end; pressure jump {jump0:.5} at t = 0 against {law0:.5} \
         (error {:+.3e}), {jump:.5} at the end against {law:.5} (error {:+.3e}); spurious μ max|u|/σ {:.3e} at \
         the end, peak {:.3e}; seconds: step {:.2}, advection {:.2}, model {:.2}, forcing \
         {:.2}, viscous {:.2}, pressure {:.2}",
        sim.step_count(),
        sim.time(),
        bindings,
        max_iterations.0,
        max_iterations.1,
        jump0 / law0 - 1.0,
        jump / law - 1.0,
        spurious,
        viscosity * peak / SIGMA,
        seconds[0],
        seconds[1],
        seconds[2],
        seconds[3],
        seconds[4],
        seconds[5]
    ));
    Ok(DropFigures {
        jump_error,
        spurious,
    })
}

/// The mobility whose Cahn–Hilliard limit equals the capillary one (`Δt ∝ 1/M`).
fn balanced_mobility(setup: &DropSetup) -> Result<f64, String> {
    let mut probe = setup.simulation(1.0)?;
    let limits: StableStep = probe.stable_step().map_err(|e| e.to_string())?;
    let capillary = limits.limit(Limit::Capillary).ok_or("no capillary limit")?;
    let phase_at_unit_mobility = limits
        .limit(Limit::PhaseField)
        .ok_or("no phase-field limit")?;
    Ok(phase_at_unit_mobility / capillary)
}

/// The static drop on the adapted forest and on the uniform forests of its finest and
/// of its coarsest level, 2D and axisymmetric, each run to the same time (20 steps of
/// the adapted forest's first step): the pressure jump on the adapted forest must be
/// closer to the uniform finest answer than the uniform coarsest one is (figure: the
/// ratio of the two distances, ≤ 1). Adds its checks to `report`.
pub fn adapted_vs_uniform_drop(options: Options, report: &mut CaseReport) -> Result<(), String> {
    let (divisions, levels) = match options.size {
        Size::Small => (8.0, 1),
        Size::Full => (16.0, 2),
    };
    for geometry in [Geometry::Cartesian, Geometry::Axisymmetric] {
        let setup = DropSetup {
            geometry,
            ell: RADIUS / divisions,
            levels,
            capillary: options.capillary,
            splitting: options.splitting,
        };
        let label = setup.label();
        let mobility = balanced_mobility(&setup)?;
        let t_end = 20.0
            * setup
                .simulation(mobility)?
                .stable_step()
                .map_err(|e| e.to_string())?
                .dt;
        let mut jumps = Vec::new();
        for uniform in [None, Some(levels), Some(0)] {
            let mut sim = setup.simulation_on(mobility, uniform)?;
            sim.run_until(t_end, 1_000_000, |_, _| Ok(()))
                .map_err(|e| e.to_string())?;
            let p = sim.mechanical_pressure();
            jumps.push((
                pressure_jump(&sim, &p, setup.centre()),
                sim.grid().cell_count(),
            ));
        }
        let [(a, na), (f, nf), (c, nc)] = [jumps[0], jumps[1], jumps[2]];
        let ratio = (a - f).abs() / (c - f).abs();
        report.details.push(format!(
            "static drop {label} at t = {t_end:.3e}: pressure jump adapted {a:.6} ({na} cells), \
             uniform finest {f:.6} ({nf} cells), uniform coarsest {c:.6} ({nc} cells)"
        ));
        report.checks.push(Check {
            name: format!("adapted_vs_uniform_drop_{label}"),
            figure: ratio,
            criterion: format!(
                "static drop {label}, ℓ = R/{divisions}: |Δp_adapted − Δp_uniform finest| ÷ \
                 |Δp_uniform coarsest − Δp_uniform finest| ≤ 1"
            ),
            pass: ratio <= 1.0,
        });
    }
    Ok(())
}

/// The `static_drop` case (see the module documentation).
pub fn static_drop(options: Options) -> Result<CaseReport, String> {
    let mut report = CaseReport::default();
    let (divisions, levels) = match options.size {
        Size::Small => (8.0, 1),
        Size::Full => (16.0, 2),
    };
    for geometry in [Geometry::Cartesian, Geometry::Axisymmetric] {
        let setup = DropSetup {
            geometry,
            ell: RADIUS / divisions,
            levels,
            capillary: options.capillary,
            splitting: options.splitting,
        };
        let label = setup.label();
        let law = match geometry {
            Geometry::Cartesian => "σ/R",
            Geometry::Axisymmetric => "2σ/R",
        };
        let f = run_drop(&setup, &mut report)?;
        report.checks.push(Check {
            name: format!("static_drop_{label}_jump"),
            figure: f.jump_error,
            criterion: format!(
                "|Δp / ({law}) − 1| ≤ {JUMP_TOLERANCE} after {CAPILLARY_TIMES} t_c, σ from the \
                 model's 1D profile, R the radius of c = ½, ℓ = R₀/{divisions}"
            ),
            pass: f.jump_error <= JUMP_TOLERANCE,
        });
        report.checks.push(Check {
            name: format!("static_drop_{label}_spurious"),
            figure: f.spurious,
            criterion: format!(
                "spurious velocity μ max|u| / σ ≤ {SPURIOUS_TOLERANCE:e} after \
                 {CAPILLARY_TIMES} t_c"
            ),
            pass: f.spurious <= SPURIOUS_TOLERANCE,
        });
    }
    Ok(report)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gauss_legendre_integrates_polynomials_of_degree_2n_minus_1_exactly() {
        let q = gauss_legendre(8);
        for k in 0..16 {
            let got: f64 = q.iter().map(|(x, w)| w * x.powi(k)).sum();
            assert!((got - 1.0 / (k as f64 + 1.0)).abs() < 1e-14, "x^{k}: {got}");
        }
    }

    #[test]
    fn planar_surface_tension_is_sigma() {
        for (sigma, ell) in [(1.0, 0.02), (0.3, 0.5)] {
            let mut m = BinaryFluid::default();
            m.set_param("sigma", sigma).unwrap();
            m.set_param("ell", ell).unwrap();
            let got = planar_surface_tension(&m);
            assert!(
                (got - sigma).abs() <= 1e-12 * sigma,
                "{got} against {sigma}"
            );
        }
    }
}
