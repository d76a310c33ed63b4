onsager::model! {
    pub struct M;
    phase phi_L;
    phase phi_S;
    dependent phi_V = phi_L * phi_S;
    energy bulk = phi_L * phi_S * phi_V;
    evolve (phi_L, phi_S) = allen_cahn(1);
}

fn main() {}
