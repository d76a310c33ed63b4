onsager::model! {
    pub struct M;
    phase phi in [0, 1];
    energy bulk = 1 / phi + sqrt(phi - 0.5);
    evolve phi = allen_cahn(1.0);
}

fn main() {}
