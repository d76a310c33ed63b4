onsager::model! {
    pub struct M;
    species x in (1, 0);
    phase phi in 0..1;
    energy bulk = x.powi(2) + phi.powi(2);
    evolve x = diffusion(1.0);
    evolve phi = allen_cahn(1.0);
}

fn main() {}
