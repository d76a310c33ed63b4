onsager::model! {
    pub struct M;
    species x_A in (0, 1);
    dependent x_B = 1 - x_A in (0, 1);
    energy bulk = x_A * ln(x_A) + x_B * ln(x_B);
    evolve (x_A) = onsager(substitutional([x_A, x_B], [1.0, -3.0 * x_A]));
}

fn main() {}
