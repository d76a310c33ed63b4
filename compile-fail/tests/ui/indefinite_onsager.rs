onsager::model! {
    pub struct M;
    species a;
    species b;
    energy bulk = a.powi(2) + b.powi(2);
    evolve (a, b) = onsager([[1.0, 2.0], [2.0, 1.0]]);
}

fn main() {}
