onsager::model! {
    pub struct M;
    phase phi;
    energy bulk = log(phi);
    evolve phi = allen_cahn(1);
}

fn main() {}
