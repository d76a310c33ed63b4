//! One incremental pressure-correction (projection) step for variable-density,
//! variable-viscosity incompressible flow on the MAC grid:
//! 1. explicit advection `∇·(u u)` on the face control volumes (centred, second
//!    order; stable under the advective CFL `max|u| Δt/h ≲ 1` with viscosity);
//! 2. implicit viscous step `(ρ/Δt)u* − ∇·[μ(∇u*+∇u*ᵀ)] = ρuⁿ/Δt − ρ∇·(uⁿuⁿ) − Gpⁿ + f`;
//! 3. pressure Poisson `∇·(ρ⁻¹∇φ) = ∇·u*/Δt`;
//! 4. correction `u = u* − Δt ρ_f⁻¹ Gφ`, `p = pⁿ + φ`.
//!
//! Because `D` and `G` are adjoint on the MAC grid, `‖V ⊙ D u‖ = Δt ‖b − Aφ‖ ≤
//! tol ‖V ⊙ D u*‖`: the corrected velocity is divergence-free to the pressure solver's
//! tolerance. The multigrid hierarchies are built once and only their Galerkin
//! operators are recomputed when `ρ`, `μ` or `Δt` change.

use super::mac::{FlowBoundary, MacGrid};
use super::multigrid::{pcg, Multigrid, MultigridOptions, SolveStats, Unknowns};
use super::poisson::PressureOperator;
use super::viscous::ViscousOperator;
use crate::mesh::geometry::Geometry;

/// Tolerances and limits of the two Krylov solves.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ProjectionOptions {
    /// Relative residual of the viscous solve.
    pub viscous_tolerance: f64,
    /// Relative residual of the pressure solve.
    pub pressure_tolerance: f64,
    /// Iteration cap of each solve.
    pub max_iterations: usize,
}

impl Default for ProjectionOptions {
    fn default() -> Self {
        Self {
            viscous_tolerance: 1e-10,
            pressure_tolerance: 1e-10,
            max_iterations: 500,
        }
    }
}

/// What one step did.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StepReport {
    /// The viscous solve.
    pub viscous: SolveStats,
    /// The pressure solve.
    pub pressure: SolveStats,
    /// `‖V ⊙ D u*‖₂` before the correction.
    pub divergence_before: f64,
    /// `‖V ⊙ D u‖₂` after it.
    pub divergence_after: f64,
    /// Advective CFL number `max|u| Δt / min h` of the old velocity.
    pub cfl: f64,
}

/// The coefficient fields and forcing of one step.
#[derive(Clone, Copy, Debug)]
pub struct StepInput<'a> {
    /// Cell densities.
    pub rho: &'a [f64],
    /// Cell viscosities.
    pub mu: &'a [f64],
    /// Body force per unit volume at every velocity unknown (capillary forcing,
    /// gravity `ρ_f g`, …).
    pub body_force: &'a [f64],
    /// Time step.
    pub dt: f64,
}

/// Reusable state of the projection method on one grid.
pub struct Projection {
    grid: MacGrid,
    options: ProjectionOptions,
    viscous_mg: Option<Multigrid>,
    pressure_mg: Option<Multigrid>,
}

impl Projection {
    /// A projection solver for `grid`.
    pub fn new(grid: &MacGrid, options: ProjectionOptions) -> Self {
        Self {
            grid: grid.clone(),
            options,
            viscous_mg: None,
            pressure_mg: None,
        }
    }

    /// The grid.
    pub fn grid(&self) -> &MacGrid {
        &self.grid
    }

    /// Advance `(u, p)` by one step.
    pub fn step(&mut self, u: &mut [f64], p: &mut [f64], input: StepInput<'_>) -> StepReport {
        let g = &self.grid;
        assert_eq!(u.len(), g.velocity_len());
        assert_eq!(p.len(), g.cell_count());
        let dt = input.dt;
        let umax = u.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        let cfl = umax * dt / g.h[0].min(g.h[1]);
        let advection = advection(g, u);
        let rho_face = g.face_mean_arithmetic(input.rho);
        let grad_p = g.gradient(p);

        let vop = ViscousOperator::new(g, input.mu, Some((input.rho, dt)));
        let source: Vec<f64> = (0..u.len())
            .map(|k| rho_face[k] * (u[k] / dt - advection[k]) - grad_p[k] + input.body_force[k])
            .collect();
        let b = vop.rhs(&source);
        match &mut self.viscous_mg {
            Some(mg) => mg.update(&vop.matrix),
            None => {
                self.viscous_mg = Some(Multigrid::new(
                    g,
                    &vop.matrix,
                    Unknowns::FaceVelocity,
                    MultigridOptions::default(),
                ))
            }
        }
        let mg = self.viscous_mg.as_ref().expect("built above");
        let o = self.options;
        let viscous = pcg(
            &vop.matrix,
            &b,
            u,
            mg,
            o.viscous_tolerance,
            o.max_iterations,
            false,
        );

        let pop = PressureOperator::new(g, input.rho);
        let div_star = g.divergence(u);
        let divergence_before = weighted_norm(&div_star, &pop.cell_volumes);
        let s: Vec<f64> = div_star.iter().map(|d| d / dt).collect();
        let bp = pop.rhs(&s);
        let options = MultigridOptions {
            constant_null_space: true,
            ..Default::default()
        };
        match &mut self.pressure_mg {
            Some(mg) => mg.update(&pop.matrix),
            None => {
                self.pressure_mg = Some(Multigrid::new(g, &pop.matrix, Unknowns::Cells, options))
            }
        }
        let mg = self.pressure_mg.as_ref().expect("built above");
        let mut phi = vec![0.0; g.cell_count()];
        let pressure = pcg(
            &pop.matrix,
            &bp,
            &mut phi,
            mg,
            o.pressure_tolerance,
            o.max_iterations,
            true,
        );
        pop.fix_mean(&mut phi);
        let grad_phi = g.gradient(&phi);
        for (k, uk) in u.iter_mut().enumerate() {
            *uk -= dt * pop.face_beta[k] * grad_phi[k];
        }
        p.iter_mut().zip(&phi).for_each(|(p, f)| *p += f);
        let divergence_after = weighted_norm(&g.divergence(u), &pop.cell_volumes);
        StepReport {
            viscous,
            pressure,
            divergence_before,
            divergence_after,
            cfl,
        }
    }
}

fn weighted_norm(d: &[f64], v: &[f64]) -> f64 {
    d.iter()
        .zip(v)
        .map(|(d, v)| (d * v).powi(2))
        .sum::<f64>()
        .sqrt()
}

/// Component `c` at face coordinate `f` along `c` and cell coordinate `t` along the
/// other axis, with wall faces zero and one ghost cell across a wall (odd mirror
/// about the wall velocity for no-slip, even for free-slip and the axis).
fn velocity_at(g: &MacGrid, u: &[f64], c: usize, f: i64, t: i64) -> f64 {
    if g.face_unknown(c, f).is_none() {
        return 0.0;
    }
    let o = 1 - c;
    let n = g.n[o] as i64;
    let value = |t: usize| g.velocity_index(c, f, t).map(|k| u[k]).unwrap_or(0.0);
    if g.periodic(o) {
        return value(t.rem_euclid(n) as usize);
    }
    if (0..n).contains(&t) {
        return value(t as usize);
    }
    let (side, mirror) = if t < 0 {
        (0, 0usize)
    } else {
        (1, (n - 1) as usize)
    };
    match g.boundaries[o][side] {
        FlowBoundary::NoSlip => 2.0 * g.wall_velocity[o][side] - value(mirror),
        FlowBoundary::FreeSlip | FlowBoundary::SymmetryAxis => value(mirror),
        FlowBoundary::Periodic => unreachable!("periodic axes wrap"),
    }
}

/// Centred advection `∇·(u u_c)` on every face control volume, per unit volume:
/// `(1/W_f) Σ_sides ±A (u·n) ū_c`, with the normal velocity and the transported
/// component averaged to the control volume's sides (cell centres along `c`,
/// corner nodes across).
pub fn advection(g: &MacGrid, u: &[f64]) -> Vec<f64> {
    let axisym = g.geometry == Geometry::Axisymmetric;
    // Area of a control-volume side normal to `a`; `r` is the side's radius (a = 0)
    // or the control volume's radial centre (a = 1).
    let area = |a: usize, r: f64| {
        let base = g.h[1 - a];
        if axisym {
            r * base
        } else {
            base
        }
    };
    (0..g.velocity_len())
        .map(|k| {
            let (c, f, t) = g.velocity_location(k);
            let o = 1 - c;
            let (f, t) = (f as i64, t as i64);
            let x = g.face_centre(c, f as usize, t as usize);
            let val = |comp: usize, ff: i64, tt: i64| velocity_at(g, u, comp, ff, tt);
            let mut net = 0.0;
            // Sides normal to c, at the cell centres f − 1/2 and f + 1/2.
            for (s, sign) in [(-1i64, -1.0), (0, 1.0)] {
                let ubar = 0.5 * (val(c, f + s, t) + val(c, f + s + 1, t));
                let radius = if c == 0 {
                    x[0] + (s as f64 + 0.5) * g.h[0]
                } else {
                    x[0]
                };
                net += sign * area(c, radius) * ubar * ubar;
            }
            // Sides normal to o, at the nodes t and t + 1.
            for (s, sign) in [(0i64, -1.0), (1, 1.0)] {
                let normal = 0.5 * (val(o, t + s, f - 1) + val(o, t + s, f));
                let carried = 0.5 * (val(c, f, t + s - 1) + val(c, f, t + s));
                let radius = if o == 0 {
                    g.lo[0] + (t + s) as f64 * g.h[0]
                } else {
                    x[0]
                };
                net += sign * area(o, radius) * normal * carried;
            }
            let w = g.face_volume(c, f as usize, t as usize);
            net / w
        })
        .collect()
}
