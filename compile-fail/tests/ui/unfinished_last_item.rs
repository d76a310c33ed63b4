onsager::model! {
    pub struct M;
    phase phi;
    energy bulk = phi.powi(2) * (1 - phi).powi(2);
    evolve phi = allen_cahn(1)
}

fn main() {}
