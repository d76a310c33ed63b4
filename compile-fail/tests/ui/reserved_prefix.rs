onsager::model! {
    pub struct M;
    param mu_L = 1;
    phase phi;
    energy bulk = mu_L * phi.powi(2);
    evolve phi = allen_cahn(1);
}

fn main() {}
