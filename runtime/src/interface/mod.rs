//! The 1D interface-equilibrium tool (spec §7): the all-phase common-tangent
//! equilibrium, the 1D equilibrium profile of every pair of phases at its
//! potentials with σ by eq. 25, and the estimates, angles, time scales and
//! Péclet numbers derived from them, for any model implementing [`Model<1>`].
//!
//! The phases of a model are the vertices of its phase-field simplex: with
//! independent phase fields `p_1 … p_m` and (optionally) a dependent phase field
//! `p_0 = 1 − Σ p_k`, phase `k` is `p_k = 1`, the others 0, and the dependent
//! phase is the origin. A phase is named by the suffix after the last `_` of its
//! field's name (`phi_L` → `L`); the origin of a model without a dependent phase
//! field is named `0`. Compositions are the species fields.
//!
//! All energies are the model's densities (J/m³ for the reference model): the
//! diffusion potentials are `μ_j = ∂f/∂x_j` and the grand-potential density is
//! `ω = f − Σ_j μ_j x_j`.

pub mod equilibrium;
pub mod estimates;
pub mod fit;
pub mod profile;
pub mod sensitivity;

pub use equilibrium::{solve_equilibrium, Equilibrium, EquilibriumOptions, EquilibriumStart};
pub use estimates::{
    interfaces_report, Angle, Angles, InterfaceOptions, InterfaceReport, ParameterMap,
    PecletNumbers,
};
pub use fit::{fit, FitError, FitOptions, FitResult, Quantity, Target};
pub use profile::{
    pair_profile, sigma_study, sigma_study_profiles, PairProfile, ProfileOptions, SigmaLevel,
    SigmaStudy,
};
pub use sensitivity::{
    equilibrium_sensitivity, profile_sensitivity, sigma_sensitivity, EnergySensitivity,
    EquilibriumSensitivity, SigmaSensitivity,
};

use crate::model::{DependentInfo, FieldKind, Model, Point};

/// Why the interface tool could not produce a result.
#[derive(Clone, Debug, PartialEq)]
pub enum InterfaceError {
    /// The model's fields do not fit the tool (e.g. no phase field).
    Unsupported(String),
    /// The common-tangent Newton iteration did not converge.
    EquilibriumFailed(String),
    /// A pointwise composition solve `∂f/∂x_j = μ_j` did not converge.
    CompositionFailed(String),
    /// A 1D profile relaxation did not converge.
    ProfileFailed(String),
    /// A parameter the estimates need is missing from the model.
    MissingParameter {
        /// What the parameter is (e.g. `molar volume V_m`).
        role: String,
        /// The name looked up with `Model::param`.
        name: String,
    },
    /// An option is invalid.
    BadOption(String),
    /// A parameter derivative of the energy could not be evaluated.
    SensitivityFailed(String),
}

impl std::fmt::Display for InterfaceError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            InterfaceError::Unsupported(m) => write!(f, "model not supported: {m}"),
            InterfaceError::EquilibriumFailed(m) => write!(f, "phase equilibrium failed: {m}"),
            InterfaceError::CompositionFailed(m) => write!(f, "composition solve failed: {m}"),
            InterfaceError::ProfileFailed(m) => write!(f, "interface profile failed: {m}"),
            InterfaceError::MissingParameter { role, name } => write!(
                f,
                "the model has no parameter `{name}` ({role}); set its name in the parameter map"
            ),
            InterfaceError::BadOption(m) => write!(f, "bad option: {m}"),
            InterfaceError::SensitivityFailed(m) => write!(f, "parameter sensitivity failed: {m}"),
        }
    }
}

impl std::error::Error for InterfaceError {}

/// One phase: a vertex of the phase-field simplex.
#[derive(Clone, Debug, PartialEq)]
pub struct Phase {
    /// Name (suffix of its phase field's name).
    pub name: String,
    /// Values of the independent phase fields at the vertex.
    pub vertex: Vec<f64>,
}

/// Where the phase and species unknowns sit among a model's independent fields.
#[derive(Clone, Debug)]
pub struct Layout {
    /// Number of independent fields.
    pub n_fields: usize,
    /// Independent phase-field indices.
    pub phase_fields: Vec<usize>,
    /// Independent species-field indices.
    pub species_fields: Vec<usize>,
    /// Names of the independent species fields.
    pub species_names: Vec<String>,
    /// Dependent species fields.
    pub dependent_species: Vec<DependentInfo>,
    /// Dependent phase fields.
    pub dependent_phases: Vec<DependentInfo>,
    /// The phases, origin (dependent phase) first.
    pub phases: Vec<Phase>,
}

fn suffix(name: &str) -> String {
    match name.rfind('_') {
        Some(i) if i + 1 < name.len() => name[i + 1..].to_string(),
        _ => name.to_string(),
    }
}

impl Layout {
    /// The layout of a model; fails for a model without phase fields or whose
    /// species carry gradient energy (the pointwise composition solve needs
    /// `f` to depend on compositions only locally).
    pub fn of(model: &dyn Model<1>) -> Result<Layout, InterfaceError> {
        let info = model.info();
        let mut phase_fields = Vec::new();
        let mut species_fields = Vec::new();
        let mut species_names = Vec::new();
        for (k, field) in info.fields.iter().enumerate() {
            match field.kind {
                FieldKind::Phase => phase_fields.push(k),
                FieldKind::Species => {
                    if field.has_gradient_energy {
                        return Err(InterfaceError::Unsupported(format!(
                            "species field `{}` has gradient energy; the tool solves ∂f/∂x = μ pointwise",
                            field.name
                        )));
                    }
                    species_fields.push(k);
                    species_names.push(field.name.to_string());
                }
            }
        }
        if phase_fields.is_empty() {
            return Err(InterfaceError::Unsupported(format!(
                "model `{}` has no phase field",
                info.name
            )));
        }
        let dependent_species: Vec<DependentInfo> = info
            .dependent
            .iter()
            .filter(|d| d.kind == FieldKind::Species)
            .copied()
            .collect();
        let dependent_phases: Vec<DependentInfo> = info
            .dependent
            .iter()
            .filter(|d| d.kind == FieldKind::Phase)
            .copied()
            .collect();
        let m = phase_fields.len();
        let origin_name = dependent_phases
            .first()
            .map(|d| suffix(d.name))
            .unwrap_or_else(|| "0".to_string());
        let mut phases = vec![Phase {
            name: origin_name,
            vertex: vec![0.0; m],
        }];
        for (a, &k) in phase_fields.iter().enumerate() {
            let mut vertex = vec![0.0; m];
            vertex[a] = 1.0;
            phases.push(Phase {
                name: suffix(info.fields[k].name),
                vertex,
            });
        }
        let mut names: Vec<&str> = phases.iter().map(|p| p.name.as_str()).collect();
        names.sort_unstable();
        names.dedup();
        if names.len() != phases.len() {
            return Err(InterfaceError::Unsupported(
                "two phase fields share a name suffix".to_string(),
            ));
        }
        Ok(Layout {
            n_fields: info.fields.len(),
            phase_fields,
            species_fields,
            species_names,
            dependent_species,
            dependent_phases,
            phases,
        })
    }

    /// Number of independent species.
    pub fn n_species(&self) -> usize {
        self.species_fields.len()
    }

    /// Number of independent phase fields.
    pub fn n_phase_fields(&self) -> usize {
        self.phase_fields.len()
    }

    /// Index of the phase with this name.
    pub fn phase_index(&self, name: &str) -> Option<usize> {
        self.phases.iter().position(|p| p.name == name)
    }

    /// Full field vector from phase-field values and species values.
    pub fn assemble(&self, phi: &[f64], x: &[f64], out: &mut [f64]) {
        for (a, &k) in self.phase_fields.iter().enumerate() {
            out[k] = phi[a];
        }
        for (j, &k) in self.species_fields.iter().enumerate() {
            out[k] = x[j];
        }
    }

    /// Values of every phase (origin first) at independent phase values `phi`.
    pub fn phase_values(&self, phi: &[f64]) -> Vec<f64> {
        let mut values = Vec::with_capacity(self.phases.len());
        let full = self.full_from_phase(phi);
        values.push(match self.dependent_phases.first() {
            Some(d) => d.value(&full),
            None => 1.0 - phi.iter().sum::<f64>(),
        });
        values.extend_from_slice(phi);
        values
    }

    fn full_from_phase(&self, phi: &[f64]) -> Vec<f64> {
        let mut full = vec![0.0; self.n_fields];
        for (a, &k) in self.phase_fields.iter().enumerate() {
            full[k] = phi[a];
        }
        full
    }

    /// Every species (independent then dependent) by name, from independent values.
    pub fn all_species(&self, x: &[f64]) -> Vec<(String, f64)> {
        let mut full = vec![0.0; self.n_fields];
        for (j, &k) in self.species_fields.iter().enumerate() {
            full[k] = x[j];
        }
        let mut out: Vec<(String, f64)> = self
            .species_names
            .iter()
            .cloned()
            .zip(x.iter().copied())
            .collect();
        for d in &self.dependent_species {
            out.push((d.name.to_string(), d.value(&full)));
        }
        out
    }
}

/// Point evaluations of a 1D model with scratch storage.
pub(crate) struct Eval<'m> {
    pub model: &'m dyn Model<1>,
    pub layout: Layout,
    values: Vec<f64>,
    grads: Vec<[f64; 1]>,
    zeros: Vec<f64>,
    zero_grads: Vec<[f64; 1]>,
    out: Vec<f64>,
    out_flux: Vec<[f64; 1]>,
}

impl<'m> Eval<'m> {
    pub fn new(model: &'m dyn Model<1>) -> Result<Self, InterfaceError> {
        let layout = Layout::of(model)?;
        let n = layout.n_fields;
        Ok(Eval {
            model,
            layout,
            values: vec![0.0; n],
            grads: vec![[0.0]; n],
            zeros: vec![0.0; n],
            zero_grads: vec![[0.0]; n],
            out: vec![0.0; n],
            out_flux: vec![[0.0]; n],
        })
    }

    fn load(&mut self, phi: &[f64], x: &[f64], dphi: &[f64]) {
        self.layout.assemble(phi, x, &mut self.values);
        for g in self.grads.iter_mut() {
            *g = [0.0];
        }
        for (a, &k) in self.layout.phase_fields.iter().enumerate() {
            self.grads[k] = [dphi[a]];
        }
    }

    fn point(&self) -> Point<'_, 1> {
        Point {
            value: &self.values,
            grad: &self.grads,
            potential: &self.zeros,
            grad_potential: &self.zero_grads,
            coord: [0.0],
        }
    }

    /// Whether (φ, x) is inside the domain of the model's expressions
    /// (`Model::check_domain`, e.g. every mole fraction of an `ln` positive).
    pub fn in_domain(&mut self, phi: &[f64], x: &[f64]) -> bool {
        let zero = vec![0.0; phi.len()];
        self.load(phi, x, &zero);
        self.model.check_domain(&self.point()).is_ok()
    }

    /// Bulk free-energy density at (φ, x).
    pub fn bulk(&mut self, phi: &[f64], x: &[f64]) -> f64 {
        let zero = vec![0.0; phi.len()];
        self.load(phi, x, &zero);
        self.model.bulk_energy(&self.point())
    }

    /// Gradient energy density `f − f_bulk` at (φ, x) with phase gradients `dphi`.
    pub fn gradient_energy(&mut self, phi: &[f64], x: &[f64], dphi: &[f64]) -> f64 {
        self.load(phi, x, dphi);
        let p = self.point();
        self.model.energy_density(&p) - self.model.bulk_energy(&p)
    }

    /// `∂f/∂ψ` of every independent field, into `out` (length `n_fields`).
    pub fn potentials(&mut self, phi: &[f64], x: &[f64], dphi: &[f64], out: &mut [f64]) {
        self.load(phi, x, dphi);
        let p = Point {
            value: &self.values,
            grad: &self.grads,
            potential: &self.zeros,
            grad_potential: &self.zero_grads,
            coord: [0.0],
        };
        self.model.local_potential(&p, &mut self.out);
        out.copy_from_slice(&self.out);
    }

    /// `∂f/∂φ'` of the phase fields, into `out` (length `n_phase_fields`).
    pub fn phase_flux(&mut self, phi: &[f64], x: &[f64], dphi: &[f64], out: &mut [f64]) {
        self.load(phi, x, dphi);
        let p = Point {
            value: &self.values,
            grad: &self.grads,
            potential: &self.zeros,
            grad_potential: &self.zero_grads,
            coord: [0.0],
        };
        self.model.gradient_flux(&p, &mut self.out_flux);
        for (a, &k) in self.layout.phase_fields.iter().enumerate() {
            out[a] = self.out_flux[k][0];
        }
    }

    /// Diffusion potentials `∂f/∂x_j` at (φ, x) with zero gradients.
    pub fn diffusion_potentials(&mut self, phi: &[f64], x: &[f64], out: &mut [f64]) {
        let zero = vec![0.0; phi.len()];
        let mut all = vec![0.0; self.layout.n_fields];
        self.potentials(phi, x, &zero, &mut all);
        for (j, &k) in self.layout.species_fields.iter().enumerate() {
            out[j] = all[k];
        }
    }

    /// Grand-potential density `ω = f_bulk − Σ μ_j x_j`.
    pub fn grand_potential(&mut self, phi: &[f64], x: &[f64], mu: &[f64]) -> f64 {
        let f = self.bulk(phi, x);
        f - mu.iter().zip(x).map(|(m, v)| m * v).sum::<f64>()
    }

    /// A start composition with every species (independent and dependent) equal
    /// where the constraint allows it (1/3 each for a ternary), else 0.5.
    pub fn centroid_composition(&self) -> Vec<f64> {
        let n = self.layout.n_species();
        let c = match self.layout.dependent_species.first() {
            Some(d) => {
                let s: f64 = d.terms.iter().map(|t| t.0).sum();
                if (1.0 - s).abs() > 1e-12 {
                    d.constant / (1.0 - s)
                } else {
                    0.5
                }
            }
            None => 0.5,
        };
        vec![c; n]
    }

    /// Solve `∂f/∂x_j(x, φ) = μ_j` for the compositions at fixed phase fields by
    /// damped Newton (FD Hessian of the model's potentials, backtracking that
    /// rejects non-finite values), starting from `x`, which it overwrites.
    pub fn solve_composition(
        &mut self,
        phi: &[f64],
        mu: &[f64],
        x: &mut [f64],
        scale: f64,
        tol: f64,
    ) -> Result<(), InterfaceError> {
        let n = x.len();
        if n == 0 {
            return Ok(());
        }
        let mut g = vec![0.0; n];
        let mut gt = vec![0.0; n];
        let mut hess = vec![0.0; n * n];
        let mut xt = vec![0.0; n];
        let residual = |ev: &mut Self, xv: &[f64], out: &mut [f64]| -> f64 {
            if !ev.in_domain(phi, xv) {
                return f64::INFINITY;
            }
            ev.diffusion_potentials(phi, xv, out);
            let mut s = 0.0;
            for j in 0..n {
                out[j] -= mu[j];
                s += out[j] * out[j];
            }
            s.sqrt() / scale
        };
        let mut norm = residual(self, x, &mut g);
        if !norm.is_finite() {
            return Err(InterfaceError::CompositionFailed(format!(
                "non-finite potentials at the start composition {x:?} (φ = {phi:?})"
            )));
        }
        for _ in 0..100 {
            if norm <= tol {
                return Ok(());
            }
            self.composition_hessian(phi, x, &mut hess);
            let mut step: Vec<f64> = g.iter().map(|v| -v).collect();
            if !solve_dense(&mut hess, &mut step, n) {
                return Err(InterfaceError::CompositionFailed(format!(
                    "singular composition Hessian at x = {x:?} (φ = {phi:?})"
                )));
            }
            let mut t = 1.0;
            let mut accepted = false;
            for _ in 0..60 {
                for j in 0..n {
                    xt[j] = x[j] + t * step[j];
                }
                let nt = residual(self, &xt, &mut gt);
                if nt.is_finite() && nt < (1.0 - 1e-4 * t) * norm {
                    x.copy_from_slice(&xt);
                    g.copy_from_slice(&gt);
                    norm = nt;
                    accepted = true;
                    break;
                }
                t *= 0.5;
            }
            if !accepted {
                if norm <= tol * 1e3 {
                    return Ok(());
                }
                return Err(InterfaceError::CompositionFailed(format!(
                    "line search stalled at x = {x:?}, relative residual {norm:.3e} (φ = {phi:?}, μ = {mu:?})"
                )));
            }
        }
        if norm <= tol {
            Ok(())
        } else {
            Err(InterfaceError::CompositionFailed(format!(
                "no convergence in 100 Newton steps at x = {x:?}, relative residual {norm:.3e}"
            )))
        }
    }

    /// `H_jk = ∂²f/∂x_j∂x_k` by central differences of the model's potentials.
    pub fn composition_hessian(&mut self, phi: &[f64], x: &[f64], hess: &mut [f64]) {
        let n = x.len();
        let mut xp = x.to_vec();
        let mut gp = vec![0.0; n];
        let mut gm = vec![0.0; n];
        for k in 0..n {
            let h = fd_step(x[k], self.composition_floor(x));
            xp[k] = x[k] + h;
            self.diffusion_potentials(phi, &xp, &mut gp);
            xp[k] = x[k] - h;
            self.diffusion_potentials(phi, &xp, &mut gm);
            xp[k] = x[k];
            for j in 0..n {
                hess[j * n + k] = (gp[j] - gm[j]) / (2.0 * h);
            }
        }
        // Symmetrise: f is a potential, so H is symmetric up to the FD error.
        for j in 0..n {
            for k in 0..j {
                let s = 0.5 * (hess[j * n + k] + hess[k * n + j]);
                hess[j * n + k] = s;
                hess[k * n + j] = s;
            }
        }
    }

    /// The smallest |value| among the species (independent and dependent): the
    /// FD step must stay well inside it so that logarithms stay defined.
    fn composition_floor(&self, x: &[f64]) -> f64 {
        let mut m = f64::INFINITY;
        for v in self.layout.all_species(x) {
            m = m.min(v.1.abs());
        }
        m
    }
}

/// A central-difference step for a value `v` whose smallest neighbouring
/// species magnitude is `floor`.
fn fd_step(v: f64, floor: f64) -> f64 {
    let base = 1e-6 * v.abs().max(1e-3);
    if floor.is_finite() && floor > 0.0 {
        base.min(1e-3 * floor)
    } else {
        base
    }
}

/// Solve the dense `n × n` system `a · x = b` in place (`b` becomes `x`) by
/// Gaussian elimination with partial pivoting; false if singular.
pub(crate) fn solve_dense(a: &mut [f64], b: &mut [f64], n: usize) -> bool {
    for col in 0..n {
        let mut piv = col;
        let mut best = a[col * n + col].abs();
        for r in col + 1..n {
            let v = a[r * n + col].abs();
            if v > best {
                best = v;
                piv = r;
            }
        }
        if best == 0.0 || !best.is_finite() {
            return false;
        }
        if piv != col {
            for c in 0..n {
                a.swap(col * n + c, piv * n + c);
            }
            b.swap(col, piv);
        }
        let d = a[col * n + col];
        for r in col + 1..n {
            let factor = a[r * n + col] / d;
            if factor != 0.0 {
                for c in col..n {
                    a[r * n + c] -= factor * a[col * n + c];
                }
                b[r] -= factor * b[col];
            }
        }
    }
    for col in (0..n).rev() {
        let mut s = b[col];
        for c in col + 1..n {
            s -= a[col * n + c] * b[c];
        }
        b[col] = s / a[col * n + col];
    }
    b.iter().all(|v| v.is_finite())
}
