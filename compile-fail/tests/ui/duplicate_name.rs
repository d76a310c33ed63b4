onsager::model! {
    pub struct M;
    param W = 1;
    phase phi;
    param W = 2;
    energy bulk = W * phi.powi(2);
    evolve phi = allen_cahn(1);
}

fn main() {}
