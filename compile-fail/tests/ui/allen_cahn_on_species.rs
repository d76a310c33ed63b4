onsager::model! {
    pub struct M;
    species x;
    energy bulk = x * ln(x);
    evolve x = allen_cahn(1);
}

fn main() {}
