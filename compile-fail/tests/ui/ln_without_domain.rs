onsager::model! {
    pub struct M;
    species x;
    energy bulk = x * ln(x) + (1 - x) * ln(1 - x);
    evolve x = diffusion(1.0);
}

fn main() {}
