onsager::model! {
    pub struct M;
    phase phi;
    energy bulk = norm_sq(grad(phi));
    evolve phi = allen_cahn(1);
}

fn main() {}
