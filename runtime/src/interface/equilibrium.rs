//! The multi-phase equilibrium of a model: the common tangent plane of the bulk
//! free energies `f^α(x) = f(x, φ = vertex α)`, i.e. compositions `x^α` of every
//! phase with equal diffusion potentials `μ_j = ∂f^α/∂x_j(x^α)` and equal grand
//! potentials `ω = f^α(x^α) − Σ_j μ_j x^α_j`, solved by Newton.
//!
//! With P phases and n independent species there are `P n + n` unknowns (the
//! compositions and μ) and `P n + P − 1` equations: the system is square for
//! `P = n + 1` (three phases of a ternary); for fewer phases the Gibbs phase rule
//! leaves `n + 1 − P` degrees of freedom, which the caller closes by fixing as
//! many diffusion potentials.

use super::{solve_dense, Eval, InterfaceError};
use crate::model::Model;

/// Where the Newton iteration starts.
#[derive(Clone, Debug, PartialEq, Default)]
pub enum EquilibriumStart {
    /// Each phase at the minimum of its own bulk energy (`∂f^α/∂x = 0`), μ = 0.
    #[default]
    PhaseMinima,
    /// Every phase at the centroid composition (all species equal), μ = 0.
    Centroid,
    /// Given independent compositions, one vector per phase in the order of
    /// [`EquilibriumOptions::phases`], and a start μ.
    Given {
        /// Independent compositions per phase.
        compositions: Vec<Vec<f64>>,
        /// Start diffusion potentials.
        mu: Vec<f64>,
    },
}

/// Options of [`solve_equilibrium`].
#[derive(Clone, Debug, PartialEq)]
pub struct EquilibriumOptions {
    /// The phases in equilibrium, by name; empty means every phase of the model.
    pub phases: Vec<String>,
    /// Diffusion potentials held fixed, `(species field name, μ)`: exactly
    /// `n + 1 − P` of them.
    pub fixed_potentials: Vec<(String, f64)>,
    /// Start of the iteration.
    pub start: EquilibriumStart,
    /// Convergence: max residual relative to the energy scale.
    pub tolerance: f64,
    /// Maximum Newton steps.
    pub max_iterations: usize,
}

impl Default for EquilibriumOptions {
    fn default() -> Self {
        EquilibriumOptions {
            phases: Vec::new(),
            fixed_potentials: Vec::new(),
            start: EquilibriumStart::PhaseMinima,
            tolerance: 1e-12,
            max_iterations: 200,
        }
    }
}

/// The solved equilibrium.
#[derive(Clone, Debug, PartialEq)]
pub struct Equilibrium {
    /// Phase names, in the order of the other vectors.
    pub phases: Vec<String>,
    /// Values of the independent phase fields at each phase's vertex.
    pub vertices: Vec<Vec<f64>>,
    /// Independent species compositions per phase.
    pub compositions: Vec<Vec<f64>>,
    /// Every species (independent then dependent) by name, per phase.
    pub species: Vec<Vec<(String, f64)>>,
    /// Diffusion potentials `μ_j = ∂f/∂x_j` (energy density units).
    pub mu: Vec<f64>,
    /// Grand-potential density `ω`, the same in every phase.
    pub omega: f64,
    /// Newton steps taken.
    pub iterations: usize,
    /// Final max residual relative to the energy scale.
    pub residual: f64,
    /// The energy scale the residuals were divided by.
    pub energy_scale: f64,
}

impl Equilibrium {
    /// Index of a phase by name.
    pub fn index(&self, name: &str) -> Option<usize> {
        self.phases.iter().position(|p| p == name)
    }
}

struct System {
    n: usize,
    vertices: Vec<Vec<f64>>,
    free_mu: Vec<usize>,
    mu_fixed: Vec<f64>,
    scale: f64,
}

impl System {
    fn n_unknowns(&self) -> usize {
        self.vertices.len() * self.n + self.free_mu.len()
    }

    fn unpack(&self, u: &[f64]) -> (Vec<Vec<f64>>, Vec<f64>) {
        let p = self.vertices.len();
        let xs = (0..p)
            .map(|a| u[a * self.n..(a + 1) * self.n].to_vec())
            .collect();
        let mut mu = self.mu_fixed.clone();
        for (i, &j) in self.free_mu.iter().enumerate() {
            mu[j] = u[p * self.n + i];
        }
        (xs, mu)
    }

    /// Residuals and, if asked, the Jacobian (row-major).
    fn evaluate(&self, ev: &mut Eval, u: &[f64], r: &mut [f64], jac: Option<&mut [f64]>) {
        let n = self.n;
        let p = self.vertices.len();
        let nu = self.n_unknowns();
        let (xs, mu) = self.unpack(u);
        let mut grads = vec![vec![0.0; n]; p];
        let mut omegas = vec![0.0; p];
        for a in 0..p {
            ev.diffusion_potentials(&self.vertices[a], &xs[a], &mut grads[a]);
            omegas[a] = ev.grand_potential(&self.vertices[a], &xs[a], &mu);
            for j in 0..n {
                r[a * n + j] = (grads[a][j] - mu[j]) / self.scale;
            }
        }
        for a in 1..p {
            r[p * n + a - 1] = (omegas[a] - omegas[0]) / self.scale;
        }
        let Some(jac) = jac else { return };
        jac.iter_mut().for_each(|v| *v = 0.0);
        let mut hess = vec![0.0; n * n];
        for a in 0..p {
            ev.composition_hessian(&self.vertices[a], &xs[a], &mut hess);
            for j in 0..n {
                let row = a * n + j;
                for k in 0..n {
                    jac[row * nu + a * n + k] = hess[j * n + k] / self.scale;
                }
                for (i, &jm) in self.free_mu.iter().enumerate() {
                    if jm == j {
                        jac[row * nu + p * n + i] = -1.0 / self.scale;
                    }
                }
            }
        }
        // ∂ω^α/∂x^α_k = ∂f/∂x_k − μ_k; ∂ω^α/∂μ_k = −x^α_k.
        for a in 1..p {
            let row = p * n + a - 1;
            for k in 0..n {
                jac[row * nu + a * n + k] = (grads[a][k] - mu[k]) / self.scale;
                jac[row * nu + k] = -(grads[0][k] - mu[k]) / self.scale;
            }
            for (i, &k) in self.free_mu.iter().enumerate() {
                jac[row * nu + p * n + i] = (xs[0][k] - xs[a][k]) / self.scale;
            }
        }
    }
}

fn max_abs(v: &[f64]) -> f64 {
    v.iter().fold(0.0_f64, |m, x| {
        if x.is_finite() {
            m.max(x.abs())
        } else {
            f64::INFINITY
        }
    })
}

/// Solve the common tangent plane of the chosen phases of `model` by Newton with
/// the analytic Jacobian of the tangent conditions (the composition Hessians by
/// central differences of the model's potentials) and a backtracking line search
/// on the residual that rejects non-finite trial points.
pub fn solve_equilibrium(
    model: &dyn Model<1>,
    opts: &EquilibriumOptions,
) -> Result<Equilibrium, InterfaceError> {
    let mut ev = Eval::new(model)?;
    let layout = ev.layout.clone();
    let n = layout.n_species();
    let phase_ids: Vec<usize> = if opts.phases.is_empty() {
        (0..layout.phases.len()).collect()
    } else {
        opts.phases
            .iter()
            .map(|name| {
                layout.phase_index(name).ok_or_else(|| {
                    InterfaceError::BadOption(format!("the model has no phase `{name}`"))
                })
            })
            .collect::<Result<_, _>>()?
    };
    let p = phase_ids.len();
    if p == 0 {
        return Err(InterfaceError::BadOption("no phase to equilibrate".into()));
    }
    if n == 0 {
        return phase_only_equilibrium(&mut ev, &phase_ids, opts.tolerance);
    }
    if p > n + 1 {
        return Err(InterfaceError::BadOption(format!(
            "{p} phases of a system of {n} independent species: the phase rule allows at most {}",
            n + 1
        )));
    }
    if opts.fixed_potentials.len() != n + 1 - p {
        return Err(InterfaceError::BadOption(format!(
            "{p} phases with {n} independent species leave {} degree(s) of freedom, but {} potential(s) are fixed",
            n + 1 - p,
            opts.fixed_potentials.len()
        )));
    }
    let mut mu_fixed = vec![0.0; n];
    let mut is_fixed = vec![false; n];
    for (name, value) in &opts.fixed_potentials {
        let j = layout
            .species_names
            .iter()
            .position(|s| s == name)
            .ok_or_else(|| {
                InterfaceError::BadOption(format!("`{name}` is not an independent species field"))
            })?;
        if is_fixed[j] || !value.is_finite() {
            return Err(InterfaceError::BadOption(format!(
                "fixed potential of `{name}` repeated or not finite"
            )));
        }
        is_fixed[j] = true;
        mu_fixed[j] = *value;
    }
    let free_mu: Vec<usize> = (0..n).filter(|&j| !is_fixed[j]).collect();
    let vertices: Vec<Vec<f64>> = phase_ids
        .iter()
        .map(|&a| layout.phases[a].vertex.clone())
        .collect();

    // Start point.
    let (x0, mu0): (Vec<Vec<f64>>, Vec<f64>) = match &opts.start {
        EquilibriumStart::PhaseMinima => {
            let mut xs = Vec::new();
            for v in &vertices {
                let mut x = ev.centroid_composition();
                let mut g = vec![0.0; n];
                ev.diffusion_potentials(v, &x, &mut g);
                let sc = max_abs(&g).max(ev.bulk(v, &x).abs()).max(1e-300);
                ev.solve_composition(v, &vec![0.0; n], &mut x, sc, 1e-13)?;
                xs.push(x);
            }
            (xs, mu_fixed.clone())
        }
        EquilibriumStart::Centroid => (vec![ev.centroid_composition(); p], mu_fixed.clone()),
        EquilibriumStart::Given { compositions, mu } => {
            if compositions.len() != p || compositions.iter().any(|c| c.len() != n) || mu.len() != n
            {
                return Err(InterfaceError::BadOption(format!(
                    "the given start needs {p} compositions of {n} species and {n} potentials"
                )));
            }
            let mut m = mu.clone();
            for j in 0..n {
                if is_fixed[j] {
                    m[j] = mu_fixed[j];
                }
            }
            (compositions.clone(), m)
        }
    };
    for ((v, x), &a) in vertices.iter().zip(&x0).zip(&phase_ids) {
        if !ev.in_domain(v, x) {
            return Err(InterfaceError::BadOption(format!(
                "the start composition {x:?} of phase {} is outside the model's domain",
                layout.phases[a].name
            )));
        }
    }
    // Energy scale: the largest energy or potential magnitude at the start.
    let mut scale = 0.0_f64;
    for (v, x) in vertices.iter().zip(&x0) {
        let mut g = vec![0.0; n];
        ev.diffusion_potentials(v, x, &mut g);
        scale = scale.max(max_abs(&g)).max(ev.bulk(v, x).abs());
    }
    if !scale.is_finite() {
        return Err(InterfaceError::EquilibriumFailed(
            "non-finite energy at the start compositions".into(),
        ));
    }
    if scale == 0.0 {
        scale = 1.0;
    }
    let sys = System {
        n,
        vertices: vertices.clone(),
        free_mu: free_mu.clone(),
        mu_fixed,
        scale,
    };
    let nu = sys.n_unknowns();
    let mut u = vec![0.0; nu];
    for a in 0..p {
        u[a * n..(a + 1) * n].copy_from_slice(&x0[a]);
    }
    for (i, &j) in free_mu.iter().enumerate() {
        u[p * n + i] = mu0[j];
    }
    let mut r = vec![0.0; nu];
    let mut rt = vec![0.0; nu];
    let mut jac = vec![0.0; nu * nu];
    let mut ut = vec![0.0; nu];
    sys.evaluate(&mut ev, &u, &mut r, None);
    let mut norm = max_abs(&r);
    let mut iterations = 0;
    while norm > opts.tolerance {
        if iterations >= opts.max_iterations {
            return Err(InterfaceError::EquilibriumFailed(format!(
                "no convergence in {} Newton steps: relative residual {norm:.3e} at compositions {:?}",
                opts.max_iterations,
                sys.unpack(&u).0
            )));
        }
        iterations += 1;
        sys.evaluate(&mut ev, &u, &mut r, Some(&mut jac));
        let mut step: Vec<f64> = r.iter().map(|v| -v).collect();
        if !solve_dense(&mut jac, &mut step, nu) {
            return Err(InterfaceError::EquilibriumFailed(format!(
                "singular Jacobian at compositions {:?} (phases with identical energies?)",
                sys.unpack(&u).0
            )));
        }
        let mut t = 1.0;
        let mut accepted = false;
        for _ in 0..60 {
            for i in 0..nu {
                ut[i] = u[i] + t * step[i];
            }
            let (xs_trial, _) = sys.unpack(&ut);
            let inside = vertices
                .iter()
                .zip(&xs_trial)
                .all(|(v, x)| ev.in_domain(v, x));
            let nt = if inside {
                sys.evaluate(&mut ev, &ut, &mut rt, None);
                max_abs(&rt)
            } else {
                f64::INFINITY
            };
            if nt.is_finite() && nt < (1.0 - 1e-4 * t) * norm {
                u.copy_from_slice(&ut);
                r.copy_from_slice(&rt);
                norm = nt;
                accepted = true;
                break;
            }
            t *= 0.5;
        }
        if !accepted {
            return Err(InterfaceError::EquilibriumFailed(format!(
                "line search stalled after {iterations} Newton steps: relative residual {norm:.3e} at compositions {:?}; try another start",
                sys.unpack(&u).0
            )));
        }
    }
    let (xs, mu) = sys.unpack(&u);
    let omega = ev.grand_potential(&vertices[0], &xs[0], &mu);
    Ok(Equilibrium {
        phases: phase_ids
            .iter()
            .map(|&a| layout.phases[a].name.clone())
            .collect(),
        vertices,
        species: xs.iter().map(|x| layout.all_species(x)).collect(),
        compositions: xs,
        mu,
        omega,
        iterations,
        residual: norm,
        energy_scale: scale,
    })
}

/// Without species the phases coexist only if their bulk energies are equal.
fn phase_only_equilibrium(
    ev: &mut Eval,
    phase_ids: &[usize],
    tolerance: f64,
) -> Result<Equilibrium, InterfaceError> {
    let layout = ev.layout.clone();
    let vertices: Vec<Vec<f64>> = phase_ids
        .iter()
        .map(|&a| layout.phases[a].vertex.clone())
        .collect();
    let omegas: Vec<f64> = vertices.iter().map(|v| ev.bulk(v, &[])).collect();
    let mut scale = max_abs(&omegas);
    if scale == 0.0 {
        scale = 1.0;
    }
    let residual = omegas
        .iter()
        .map(|w| (w - omegas[0]).abs() / scale)
        .fold(0.0, f64::max);
    if residual.is_nan() || residual > tolerance {
        return Err(InterfaceError::EquilibriumFailed(format!(
            "without species the phases coexist only at equal energies, got {omegas:?}"
        )));
    }
    Ok(Equilibrium {
        phases: phase_ids
            .iter()
            .map(|&a| layout.phases[a].name.clone())
            .collect(),
        vertices,
        compositions: vec![Vec::new(); phase_ids.len()],
        species: vec![Vec::new(); phase_ids.len()],
        mu: Vec::new(),
        omega: omegas[0],
        iterations: 0,
        residual,
        energy_scale: scale,
    })
}
