onsager::model! {
    pub struct M;
    species a in (0, 1);
    species b in (0, 1);
    energy bulk = a * ln(a) + b * ln(b);
    evolve (a, b) = onsager([[1.0, 0.5 * a], [0.5, 1.0]]);
}

fn main() {}
