onsager::model! {
    pub struct M;
    species x;
    energy bulk = x * ln(x, 2);
    evolve x = diffusion(1);
}

fn main() {}
