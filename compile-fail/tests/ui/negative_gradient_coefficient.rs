onsager::model! {
    pub struct M;
    param kappa = 1.0;
    phase phi;
    energy bulk = phi.powi(2) * (1 - phi).powi(2);
    energy gradient = -kappa / 2 * norm_sq(grad(phi));
    evolve phi = allen_cahn(1.0);
}

fn main() {}
