onsager::model! {
    pub struct M;
    phase phi;
    fn P(p) = p.powi(3) * (10 - 15 * p + 6 * p.powi(2));
    energy bulk = P(phi, 2);
    evolve phi = allen_cahn(1);
}

fn main() {}
