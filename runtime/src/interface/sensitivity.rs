//! Parameter sensitivities of the interface energies by the envelope theorem.
//!
//! σ of a pair is the minimum of the discrete grand-potential functional
//! (`profile`): `σ_h(p) = min_φ Ω_h[φ; p]`, with the compositions at every node
//! stationary for `f − μ·x` and the ends held at the two phases. At the relaxed
//! profile the derivative through φ and x vanishes, so only the explicit
//! dependence on `p` remains:
//!
//! ```text
//! dσ_h/dp = Σ_nodes w h [ ∂f_bulk/∂p(φ_i, x_i) − Σ_j (dμ_j/dp) x_ij − dω_eq/dp ]
//!         + Σ_faces h ∂f_grad/∂p(φ̄, φ')
//! ```
//!
//! The equilibrium potentials move with the parameters that change the phases'
//! bulk energies (the °G, R T, V_m) and not with those that vanish at the
//! vertices (the barriers `W φ_i² φ_j²`, the gradient coefficients): `dμ/dp` and
//! `dω_eq/dp = ∂f^α/∂p(x^α) − (dμ/dp)·x^α` come from the common-tangent
//! conditions linearised in `p`,
//!
//! ```text
//! Σ_k H^α_jk dx^α_k/dp − dμ_j/dp = −∂²f^α/∂x_j∂p
//! Σ_j (x^0_j − x^α_j) dμ_j/dp     = −(∂f^α/∂p − ∂f^0/∂p)
//! ```
//!
//! (`H^α` the composition Hessian; the grand potentials' `x` derivatives vanish
//! at the tangent). The Richardson-extrapolated σ of the convergence study has
//! the derivative `(4 dσ_f − dσ_c)/3` of its last two levels.
//!
//! The theorem needs the relaxed profile to be a stationary point of `Ω_h`
//! itself: the relaxer's residual is `Ω_h`'s exact gradient when the gradient
//! energy reads no field value (only the phase gradients), which is checked.
//! The symbolic derivatives come from the model's description through an
//! [`EnergySensitivity`] (the facade's implementation evaluates
//! `codegen::sensitivity` through the IR interpreter).

use super::equilibrium::Equilibrium;
use super::profile::{sigma_study_profiles, PairProfile, ProfileOptions, SigmaStudy};
use super::{solve_dense, Eval, InterfaceError};
use crate::model::Model;

/// The derivatives of a model's energy density with respect to a list of its
/// parameters, at independent field values in the model's field order.
pub trait EnergySensitivity {
    /// The parameters, in the order of every output below.
    fn parameters(&self) -> &[String];
    /// The independent fields whose values the gradient energy reads (empty
    /// when its coefficients are constants).
    fn gradient_energy_reads(&self) -> &[String];
    /// Take the model's current parameter values.
    fn bind(&mut self, model: &dyn Model<1>) -> Result<(), InterfaceError>;
    /// `∂f_bulk/∂p_k` into `bulk[k]` and `∂f_grad/∂p_k` into `gradient[k]` at
    /// field values `values` and 1D gradients `grads` (one per field).
    fn energy(
        &self,
        values: &[f64],
        grads: &[f64],
        bulk: &mut [f64],
        gradient: &mut [f64],
    ) -> Result<(), InterfaceError>;
    /// `∂²f_bulk/∂ψ_i∂p_k` into `out[k * n_fields + i]`.
    fn bulk_field(&self, values: &[f64], out: &mut [f64]) -> Result<(), InterfaceError>;
}

/// How the common-tangent equilibrium moves with the parameters.
#[derive(Clone, Debug, PartialEq)]
pub struct EquilibriumSensitivity {
    /// `dμ_j/dp_k`, one vector of species per parameter.
    pub potentials: Vec<Vec<f64>>,
    /// `dω_eq/dp_k`.
    pub grand_potential: Vec<f64>,
    /// `dx^α_j/dp_k`: per parameter, per phase of the equilibrium, per species.
    pub compositions: Vec<Vec<Vec<f64>>>,
}

fn full_values(ev: &Eval, phi: &[f64], x: &[f64]) -> Vec<f64> {
    let mut v = vec![0.0; ev.layout.n_fields];
    ev.layout.assemble(phi, x, &mut v);
    v
}

/// The derivatives of the equilibrium `eq` of `model` with respect to every
/// parameter of `sens` (bound to the model's values by the caller).
pub fn equilibrium_sensitivity(
    model: &dyn Model<1>,
    eq: &Equilibrium,
    sens: &dyn EnergySensitivity,
) -> Result<EquilibriumSensitivity, InterfaceError> {
    let mut ev = Eval::new(model)?;
    let n = ev.layout.n_species();
    let nf = ev.layout.n_fields;
    let np = sens.parameters().len();
    let p = eq.phases.len();
    // ∂f^α/∂p and ∂²f^α/∂x_j∂p at every phase.
    let mut df = vec![vec![0.0; np]; p];
    let mut dfx = vec![vec![0.0; np * nf]; p];
    let mut scratch = vec![0.0; np];
    for a in 0..p {
        let values = full_values(&ev, &eq.vertices[a], &eq.compositions[a]);
        let zero = vec![0.0; nf];
        sens.energy(&values, &zero, &mut df[a], &mut scratch)?;
        sens.bulk_field(&values, &mut dfx[a])?;
    }
    if n == 0 {
        // Without species the phases coexist only at equal energies, which a
        // parameter keeps only if it moves every phase's energy alike.
        for (k, name) in sens.parameters().iter().enumerate() {
            for a in 1..p {
                let (d0, da) = (df[0][k], df[a][k]);
                if (da - d0).abs() > 1e-12 * d0.abs().max(da.abs()) {
                    return Err(InterfaceError::Unsupported(format!(
                        "`{}` moves the energies of phases {} and {} apart ({d0:e} against {da:e}): they no longer coexist",
                        name, eq.phases[0], eq.phases[a]
                    )));
                }
            }
        }
        return Ok(EquilibriumSensitivity {
            potentials: vec![Vec::new(); np],
            grand_potential: df[0].clone(),
            compositions: vec![vec![Vec::new(); p]; np],
        });
    }
    if p != n + 1 {
        return Err(InterfaceError::Unsupported(format!(
            "sensitivities of an equilibrium of {p} phases with {n} species (fixed potentials) are not derived; \
             they need the all-phase equilibrium of n + 1 phases"
        )));
    }
    // Unknowns (x^0, …, x^{P−1}, μ); rows (∂f^α/∂x_j − μ_j) then (ω^α − ω^0), α ≥ 1.
    let nu = p * n + n;
    let mut jac = vec![0.0; nu * nu];
    let mut hess = vec![0.0; n * n];
    for a in 0..p {
        ev.composition_hessian(&eq.vertices[a], &eq.compositions[a], &mut hess);
        for j in 0..n {
            let row = a * n + j;
            for k in 0..n {
                jac[row * nu + a * n + k] = hess[j * n + k];
            }
            jac[row * nu + p * n + j] = -1.0;
        }
    }
    for a in 1..p {
        let row = p * n + a - 1;
        for j in 0..n {
            jac[row * nu + p * n + j] = eq.compositions[0][j] - eq.compositions[a][j];
        }
    }
    let species = &ev.layout.species_fields;
    let mut out = EquilibriumSensitivity {
        potentials: Vec::with_capacity(np),
        grand_potential: Vec::with_capacity(np),
        compositions: Vec::with_capacity(np),
    };
    for k in 0..np {
        let mut rhs = vec![0.0; nu];
        for a in 0..p {
            for (j, &field) in species.iter().enumerate() {
                rhs[a * n + j] = -dfx[a][k * nf + field];
            }
        }
        for a in 1..p {
            rhs[p * n + a - 1] = -(df[a][k] - df[0][k]);
        }
        let mut m = jac.clone();
        if !solve_dense(&mut m, &mut rhs, nu) {
            return Err(InterfaceError::EquilibriumFailed(
                "singular linearised common-tangent system".into(),
            ));
        }
        let dmu = rhs[p * n..].to_vec();
        let domega = df[0][k]
            - dmu
                .iter()
                .zip(&eq.compositions[0])
                .map(|(d, x)| d * x)
                .sum::<f64>();
        out.compositions
            .push((0..p).map(|a| rhs[a * n..(a + 1) * n].to_vec()).collect());
        out.potentials.push(dmu);
        out.grand_potential.push(domega);
    }
    Ok(out)
}

/// `dσ_h/dp_k` of one relaxed discrete profile, for every parameter of `sens`.
pub fn profile_sensitivity(
    model: &dyn Model<1>,
    eq_sens: &EquilibriumSensitivity,
    profile: &PairProfile,
    sens: &dyn EnergySensitivity,
) -> Result<Vec<f64>, InterfaceError> {
    if let Some(field) = sens.gradient_energy_reads().first() {
        return Err(InterfaceError::Unsupported(format!(
            "the gradient energy reads the value of `{field}`: the relaxed profile is then not \
             an exact stationary point of the discrete functional, and the envelope theorem \
             does not give dσ/dp"
        )));
    }
    let ev = Eval::new(model)?;
    let nf = ev.layout.n_fields;
    let np = sens.parameters().len();
    let m = ev.layout.n_phase_fields();
    let nodes = profile.z.len();
    let h = profile.h;
    let mut total = vec![0.0; np];
    let mut bulk = vec![0.0; np];
    let mut gradient = vec![0.0; np];
    let zero = vec![0.0; nf];
    for i in 0..nodes {
        let w = if i == 0 || i == nodes - 1 { 0.5 } else { 1.0 };
        let values = full_values(&ev, &profile.phi[i], &profile.x[i]);
        sens.energy(&values, &zero, &mut bulk, &mut gradient)?;
        for k in 0..np {
            let dmu_x: f64 = eq_sens.potentials[k]
                .iter()
                .zip(&profile.x[i])
                .map(|(d, x)| d * x)
                .sum();
            total[k] += w * h * (bulk[k] - dmu_x - eq_sens.grand_potential[k]);
        }
    }
    let mut grads = vec![0.0; nf];
    for i in 0..nodes - 1 {
        let avg: Vec<f64> = (0..m)
            .map(|q| 0.5 * (profile.phi[i][q] + profile.phi[i + 1][q]))
            .collect();
        let xa: Vec<f64> = profile.x[i]
            .iter()
            .zip(&profile.x[i + 1])
            .map(|(a, b)| 0.5 * (a + b))
            .collect();
        let values = full_values(&ev, &avg, &xa);
        for (q, &field) in ev.layout.phase_fields.iter().enumerate() {
            grads[field] = (profile.phi[i + 1][q] - profile.phi[i][q]) / h;
        }
        sens.energy(&values, &grads, &mut bulk, &mut gradient)?;
        for k in 0..np {
            total[k] += h * gradient[k];
        }
    }
    Ok(total)
}

/// σ of one pair with its derivatives.
#[derive(Clone, Debug, PartialEq)]
pub struct SigmaSensitivity {
    /// The convergence study (its `sigma` the Richardson-extrapolated value).
    pub study: SigmaStudy,
    /// `dσ/dp_k` of the extrapolated σ, in the order of the parameters.
    pub derivative: Vec<f64>,
    /// `dσ_h/dp_k` of each level, coarsest first.
    pub level_derivatives: Vec<Vec<f64>>,
}

/// σ of the pair (a, b) (as [`super::sigma_study`]) and its derivative with
/// respect to every parameter of `sens`, bound here to the model's values.
pub fn sigma_sensitivity(
    model: &dyn Model<1>,
    eq: &Equilibrium,
    eq_sens: &EquilibriumSensitivity,
    a: &str,
    b: &str,
    opts: &ProfileOptions,
    sens: &dyn EnergySensitivity,
) -> Result<SigmaSensitivity, InterfaceError> {
    let (study, profiles) = sigma_study_profiles(model, eq, a, b, opts)?;
    let level_derivatives = profiles
        .iter()
        .map(|p| profile_sensitivity(model, eq_sens, p, sens))
        .collect::<Result<Vec<_>, _>>()?;
    let k = level_derivatives.len();
    let derivative = if k >= 2 {
        level_derivatives[k - 1]
            .iter()
            .zip(&level_derivatives[k - 2])
            .map(|(f, c)| (4.0 * f - c) / 3.0)
            .collect()
    } else {
        level_derivatives[k - 1].clone()
    };
    Ok(SigmaSensitivity {
        study,
        derivative,
        level_derivatives,
    })
}
