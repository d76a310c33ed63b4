onsager::model! {
    pub struct M;
    phase phi;
    species x;
    energy bulk = phi.powi(2) + x * ln(x);
    evolve phi = allen_cahn(1);
}

fn main() {}
