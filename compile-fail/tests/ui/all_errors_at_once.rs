onsager::model! {
    pub struct M;
    param W = 1;
    param W = 2;
    phase phi;
    species x;
    energy bulk = W * phi ^ 2 + y / 0;
    evolve phi = allen_cahn(1);
}

fn main() {}
