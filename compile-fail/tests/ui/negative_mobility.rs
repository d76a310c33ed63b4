onsager::model! {
    pub struct M;
    /// A mobility whose default is negative.
    param M_c = -2.0;
    phase phi;
    species c;
    energy bulk = phi.powi(2) + c.powi(2);
    evolve phi = allen_cahn(-1.0);
    evolve c = cahn_hilliard(M_c);
}

fn main() {}
