onsager::model! {
    pub struct M;
    param W = 1;
    phase phi;
    energy bulk = W * phi.powi(2) * (1 - phii).powi(2);
    evolve phi = allen_cahn(1);
}

fn main() {}
