onsager::model! {
    pub struct M;
    phase phi;
    energy bulk = phi.powi(2);
    evolve phi = allen_cahn(exp(grad(phi)));
}

fn main() {}
