//! A two-phase Cahn–Hilliard fluid: `f = (3σ/ℓ) c²(1 − c)² + 3σℓ |∇c|²`, so the
//! double-well height is `W = 3σ/ℓ`, the gradient coefficient `κ = 6σℓ`, the planar
//! equilibrium `c = ½[1 + tanh(x/(2ℓ))]` and its excess energy `√(2κW)/6 = σ`;
//! `∂c/∂t = ∇·(M ∇μ)`, `μ = δF/δc`; density and viscosity linear in `c` clipped to
//! `[0, 1]`.
//!
//! Why clipped: Cahn–Hilliard has no maximum principle, `c` overshoots `[0, 1]` by
//! `O(ℓ/R)` near curved interfaces, and with a viscosity ratio of `10⁵` the linear
//! law extrapolated to `c = −0.01` would give a negative viscosity. Clipping keeps
//! `ρ` and `μ` within the pure phases' values; the kink at `c = 0, 1` lies outside
//! the interface, where `c` is (nearly) uniform.

onsager_dsl::model! {
    /// Two-phase Cahn–Hilliard fluid of surface tension sigma and interface length ell.
    pub struct BinaryFluid;

    /// Surface tension σ (energy per area; force per length in 2D).
    param sigma = 1.0;
    /// Interface length ℓ: the planar profile is c = ½[1 + tanh(x/(2ℓ))] (length).
    param ell = 0.01;
    /// Cahn–Hilliard mobility M (length² per time per energy density).
    param M = 1.0;
    /// Density of phase 0 (c = 0), mass per volume.
    param rho_0 = 1.0;
    /// Density of phase 1 (c = 1), mass per volume.
    param rho_1 = 1.0;
    /// Dynamic viscosity η_0 of phase 0 (c = 0); `mu_` names are the potentials μ_ψ.
    param eta_0 = 1.0;
    /// Dynamic viscosity of phase 1 (c = 1).
    param eta_1 = 1.0;

    /// Volume fraction of phase 1 (1 inside phase 1, 0 inside phase 0).
    species c;

    let c_clip = c.max(0).min(1);

    energy bulk = 3 * sigma / ell * c.powi(2) * (1 - c).powi(2);
    energy gradient = 3 * sigma * ell * norm_sq(grad(c));

    evolve c = cahn_hilliard(M);

    density = rho_0 + (rho_1 - rho_0) * c_clip;
    viscosity = eta_0 + (eta_1 - eta_0) * c_clip;
}

#[cfg(test)]
mod tests {
    use super::*;
    use onsager::model::{ForcingForm, Point};
    use onsager::{Model, ModelDescription};

    fn point<'a>(value: &'a [f64], grad: &'a [[f64; 2]]) -> Point<'a, 2> {
        Point::new(value, grad, &[0.0], &[[0.0; 2]]).at([0.3, 0.4])
    }

    #[test]
    fn energy_is_the_double_well_of_height_three_sigma_over_ell_and_kappa_six_sigma_ell() {
        let mut m = BinaryFluid::default();
        m.set_param("sigma", 0.7).unwrap();
        m.set_param("ell", 0.05).unwrap();
        let (w, kappa) = (3.0 * 0.7 / 0.05, 6.0 * 0.7 * 0.05);
        for &(c, g) in &[(0.3, [0.5, -1.5]), (0.9, [2.0, 0.1]), (-0.05, [0.0, 0.0])] {
            let grad = [g];
            let value = [c];
            let p = point(&value, &grad);
            let bulk = w * c * c * (1.0 - c) * (1.0 - c);
            let total = bulk + 0.5 * kappa * (g[0] * g[0] + g[1] * g[1]);
            assert!((Model::<2>::bulk_energy(&m, &p) - bulk).abs() <= 1e-12 * bulk.max(1.0));
            assert!((Model::<2>::energy_density(&m, &p) - total).abs() <= 1e-12 * total.max(1.0));
            let mut flux = [[0.0; 2]];
            Model::<2>::gradient_flux(&m, &p, &mut flux);
            for a in 0..2 {
                assert!((flux[0][a] - kappa * g[a]).abs() <= 1e-12 * kappa);
            }
        }
    }

    #[test]
    fn density_and_viscosity_are_linear_in_c_and_clipped_to_the_phases() {
        let mut m = BinaryFluid::default();
        for (name, v) in [
            ("rho_0", 2.0),
            ("rho_1", 10.0),
            ("eta_0", 1e-3),
            ("eta_1", 1e2),
        ] {
            m.set_param(name, v).unwrap();
        }
        let g = [[0.0; 2]];
        for &(c, rho, mu) in &[
            (0.0, 2.0, 1e-3),
            (1.0, 10.0, 1e2),
            (0.25, 4.0, 1e-3 + 0.25 * (1e2 - 1e-3)),
            (-0.1, 2.0, 1e-3),
            (1.2, 10.0, 1e2),
        ] {
            let value = [c];
            let p = point(&value, &g);
            assert!((Model::<2>::density(&m, &p) - rho).abs() <= 1e-14 * rho);
            assert!((Model::<2>::viscosity(&m, &p) - mu).abs() <= 1e-14 * mu);
        }
    }

    #[test]
    fn capillary_forcing_is_mu_grad_c_or_minus_c_grad_mu() {
        let m = BinaryFluid::default();
        let p = Point::new(&[0.3], &[[1.5, -2.0]], &[0.7], &[[-0.4, 0.9]]).at([0.1, 0.2]);
        let f = Model::<2>::capillary_forcing(&m, &p, ForcingForm::MuGradPhi);
        let g = Model::<2>::capillary_forcing(&m, &p, ForcingForm::PhiGradMu);
        for a in 0..2 {
            assert!((f[a] - 0.7 * p.grad[0][a]).abs() <= 1e-15);
            assert!((g[a] + 0.3 * p.grad_potential[0][a]).abs() <= 1e-15);
        }
    }
}
