onsager::model! {
    pub struct M;
    phase phi;
    energy bulk = phi.powi(2);
    energy gradient = grad(phi);
    evolve phi = allen_cahn(1);
}

fn main() {}
