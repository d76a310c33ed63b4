//! The edge-invariant variant of the reference model by hand
//! (`onsager_models::edge_invariant_wetting`), differentiated on paper in the
//! three phase fields and reduced to the independent `(phi_L, phi_S)` by the
//! chain rule `d/dphi_L = ∂_L − ∂_V`, `d/dphi_S = ∂_S − ∂_V` (and the same for
//! the gradients, `∇phi_V = −∇phi_L − ∇phi_S`):
//!
//! ```text
//! G_m = Σ_m h_m Ĝ^m + R T Σ_j x_j ln x_j + Σ_{ij} W_ij φ_i² φ_j² (1 + 4 φ_k) + W_LSV φ_L² φ_S² φ_V²
//! h(k; i, j) = P(k) + 30 (i j k³ (i + j) + i² j² k²)
//! f_grad = Σ_{ij} c_ij/2 (1 + 4 φ_k) |A_ij|²,  A_ij = φ_i ∇φ_j − φ_j ∇φ_i,  c_ij = eps_i² + eps_j²
//! ```
//!
//! The mobilities, density and viscosity are the reference's (the same hand
//! functions). Independent fields in kernel order: `phi_L, phi_S, x_A, x_B`.

use onsager_runtime::model::{
    DomainError, ForcingForm, Model, ModelDescription, ModelInfo, ParamError, Point,
};

use super::dissolutive_wetting::{self as reference, HandDissolutiveWetting, Params, State};
use super::{check_ln, interp_p, interp_p_prime};

/// `h(k; i, j)` and its partial derivatives `(∂_k, ∂_i, ∂_j)`:
///
/// ```text
/// ∂_k h = P'(k) + 30 (3 i j k² (i + j) + 2 i² j² k)
/// ∂_i h = 30 (j k³ (2i + j) + 2 i j² k²)
/// ∂_j h = 30 (i k³ (i + 2j) + 2 i² j k²)
/// ```
fn weight(k: f64, i: f64, j: f64) -> (f64, [f64; 3]) {
    let h = interp_p(k) + 30.0 * (i * j * k.powi(3) * (i + j) + i * i * j * j * k * k);
    let dk = interp_p_prime(k) + 30.0 * (3.0 * i * j * k * k * (i + j) + 2.0 * i * i * j * j * k);
    let di = 30.0 * (j * k.powi(3) * (2.0 * i + j) + 2.0 * i * j * j * k * k);
    let dj = 30.0 * (i * k.powi(3) * (i + 2.0 * j) + 2.0 * i * i * j * k * k);
    (h, [dk, di, dj])
}

/// The phase weights `(h_L, h_S, h_V)` and their partials in `(φ_L, φ_S, φ_V)`.
fn weights(s: &State) -> ([f64; 3], [[f64; 3]; 3]) {
    let (l, sv, v) = (s.phi_l, s.phi_s, s.phi_v());
    let (hl, [lk, li, lj]) = weight(l, sv, v);
    let (hs, [sk, si, sj]) = weight(sv, l, v);
    let (hv, [vk, vi, vj]) = weight(v, l, sv);
    ([hl, hs, hv], [[lk, li, lj], [si, sk, sj], [vi, vj, vk]])
}

/// `Σ_j x_j °G_j^m` of the liquid, solid and vapor.
fn reference_parts(p: &Params, s: &State) -> [f64; 3] {
    let xc = s.x_c();
    [
        s.x_a * p.G_A_L + s.x_b * p.G_B_L + xc * p.G_C_L,
        s.x_a * p.G_A_S + s.x_b * p.G_B_S + xc * p.G_C_S,
        s.x_a * p.G_A_V + s.x_b * p.G_B_V + xc * p.G_C_V,
    ]
}

/// The barriers `Σ W_ij φ_i² φ_j² (1 + 4 φ_k) + W_LSV φ_L² φ_S² φ_V²` and their
/// partials in `(φ_L, φ_S, φ_V)`: `∂_i = 2 W φ_i φ_j² (1 + 4 φ_k)`, `∂_k = 4 W φ_i² φ_j²`.
fn barrier(p: &Params, s: &State) -> (f64, [f64; 3]) {
    let phi = [s.phi_l, s.phi_s, s.phi_v()];
    let mut value = 0.0;
    let mut d = [0.0; 3];
    for (i, j, k, w) in [(0, 1, 2, p.W_LS), (0, 2, 1, p.W_LV), (1, 2, 0, p.W_SV)] {
        let (a, b, c) = (phi[i], phi[j], phi[k]);
        value += w * a * a * b * b * (1.0 + 4.0 * c);
        d[i] += 2.0 * w * a * b * b * (1.0 + 4.0 * c);
        d[j] += 2.0 * w * a * a * b * (1.0 + 4.0 * c);
        d[k] += 4.0 * w * a * a * b * b;
    }
    let (l, sv, v) = (phi[0], phi[1], phi[2]);
    value += p.W_LSV * l * l * sv * sv * v * v;
    d[0] += 2.0 * p.W_LSV * l * sv * sv * v * v;
    d[1] += 2.0 * p.W_LSV * l * l * sv * v * v;
    d[2] += 2.0 * p.W_LSV * l * l * sv * sv * v;
    (value, d)
}

/// The molar Gibbs energy `G_m`, J/mol.
pub fn molar_gibbs(p: &Params, s: &State) -> f64 {
    let (h, _) = weights(s);
    let g = reference_parts(p, s);
    let xc = s.x_c();
    let mixing = p.R * p.T * (s.x_a * s.x_a.ln() + s.x_b * s.x_b.ln() + xc * xc.ln());
    h[0] * g[0] + h[1] * g[1] + h[2] * g[2] + mixing + barrier(p, s).0
}

/// `∂(G_m/V_m)/∂(phi_L, phi_S, x_A, x_B)`; `∂G_m/∂x_A = Σ_m h_m (°G_A^m − °G_C^m)
/// + R T (ln x_A − ln x_C)` (the mixing energy is written once: `Σ h_m = 1`).
pub fn bulk_derivatives(p: &Params, s: &State) -> [f64; 4] {
    let (h, dh) = weights(s);
    let g = reference_parts(p, s);
    let (_, db) = barrier(p, s);
    // Partials of G_m in (φ_L, φ_S, φ_V).
    let mut d3 = db;
    for (m, gm) in g.iter().enumerate() {
        for (a, d) in d3.iter_mut().enumerate() {
            *d += dh[m][a] * gm;
        }
    }
    let g0 = [
        [p.G_A_L, p.G_B_L, p.G_C_L],
        [p.G_A_S, p.G_B_S, p.G_C_S],
        [p.G_A_V, p.G_B_V, p.G_C_V],
    ];
    let rt = p.R * p.T;
    let ln_c = s.x_c().ln();
    let mut d_x_a = rt * (s.x_a.ln() - ln_c);
    let mut d_x_b = rt * (s.x_b.ln() - ln_c);
    for m in 0..3 {
        d_x_a += h[m] * (g0[m][0] - g0[m][2]);
        d_x_b += h[m] * (g0[m][1] - g0[m][2]);
    }
    [
        (d3[0] - d3[2]) / p.V_m,
        (d3[1] - d3[2]) / p.V_m,
        d_x_a / p.V_m,
        d_x_b / p.V_m,
    ]
}

/// The pairs `(i, j, k, c_ij)` of the gradient energy in `(φ_L, φ_S, φ_V)` order.
fn pairs(p: &Params) -> [(usize, usize, usize, f64); 3] {
    [
        (0, 1, 2, p.eps_L2 + p.eps_S2),
        (0, 2, 1, p.eps_L2 + p.eps_V2),
        (1, 2, 0, p.eps_S2 + p.eps_V2),
    ]
}

/// The three phase fields and their gradients.
fn phases<const D: usize>(s: &State, grad: &[[f64; D]]) -> ([f64; 3], [[f64; D]; 3]) {
    let gv = std::array::from_fn(|a| -grad[0][a] - grad[1][a]);
    ([s.phi_l, s.phi_s, s.phi_v()], [grad[0], grad[1], gv])
}

/// `A_ij = φ_i ∇φ_j − φ_j ∇φ_i`.
fn cross<const D: usize>(phi: &[f64; 3], g: &[[f64; D]; 3], i: usize, j: usize) -> [f64; D] {
    std::array::from_fn(|a| phi[i] * g[j][a] - phi[j] * g[i][a])
}

fn dot<const D: usize>(a: &[f64; D], b: &[f64; D]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

/// The gradient energy `Σ c_ij/2 (1 + 4 φ_k) |A_ij|²`.
pub fn gradient_energy<const D: usize>(p: &Params, s: &State, grad: &[[f64; D]]) -> f64 {
    let (phi, g) = phases(s, grad);
    pairs(p)
        .iter()
        .map(|&(i, j, k, c)| {
            let a = cross(&phi, &g, i, j);
            0.5 * c * (1.0 + 4.0 * phi[k]) * dot(&a, &a)
        })
        .sum()
}

/// `∂f_grad/∂(phi_L, phi_S)` at fixed gradients: per pair `∂_i = c (1 + 4φ_k) A·∇φ_j`,
/// `∂_j = −c (1 + 4φ_k) A·∇φ_i`, `∂_k = 2 c |A|²`, then `∂_L − ∂_V`, `∂_S − ∂_V`.
pub fn gradient_energy_derivatives<const D: usize>(
    p: &Params,
    s: &State,
    grad: &[[f64; D]],
) -> [f64; 2] {
    let (phi, g) = phases(s, grad);
    let mut d = [0.0; 3];
    for (i, j, k, c) in pairs(p) {
        let a = cross(&phi, &g, i, j);
        let w = c * (1.0 + 4.0 * phi[k]);
        d[i] += w * dot(&a, &g[j]);
        d[j] -= w * dot(&a, &g[i]);
        d[k] += 2.0 * c * dot(&a, &a);
    }
    [d[0] - d[2], d[1] - d[2]]
}

/// `∂f_grad/∂∇(phi_L, phi_S)`: per pair `∂/∂∇φ_j = c (1 + 4φ_k) φ_i A`,
/// `∂/∂∇φ_i = −c (1 + 4φ_k) φ_j A`, then `∂_{∇L} − ∂_{∇V}`, `∂_{∇S} − ∂_{∇V}`; zero
/// for the species.
pub fn gradient_flux<const D: usize>(p: &Params, s: &State, grad: &[[f64; D]]) -> [[f64; D]; 4] {
    let (phi, g) = phases(s, grad);
    let mut d = [[0.0; D]; 3];
    for (i, j, k, c) in pairs(p) {
        let a = cross(&phi, &g, i, j);
        let w = c * (1.0 + 4.0 * phi[k]);
        for ax in 0..D {
            d[j][ax] += w * phi[i] * a[ax];
            d[i][ax] -= w * phi[j] * a[ax];
        }
    }
    let mut out = [[0.0; D]; 4];
    for ax in 0..D {
        out[0][ax] = d[0][ax] - d[2][ax];
        out[1][ax] = d[1][ax] - d[2][ax];
    }
    out
}

/// The hand-written edge-invariant model.
#[derive(Clone, Debug, Default)]
pub struct HandEdgeInvariantWetting {
    /// Its parameters (the reference's names and defaults).
    pub params: Params,
}

impl ModelDescription for HandEdgeInvariantWetting {
    fn info(&self) -> &'static ModelInfo {
        static INFO: std::sync::OnceLock<ModelInfo> = std::sync::OnceLock::new();
        INFO.get_or_init(|| ModelInfo {
            name: "HandEdgeInvariantWetting",
            description: "hand-written edge-invariant dissolutive-wetting variant",
            ..*HandDissolutiveWetting::default().info()
        })
    }
    fn param(&self, name: &str) -> Option<f64> {
        self.params.get(name)
    }
    fn set_param(&mut self, name: &str, value: f64) -> Result<(), ParamError> {
        self.params.set(name, value)
    }
}

impl<const D: usize> Model<D> for HandEdgeInvariantWetting {
    fn bulk_energy(&self, p: &Point<D>) -> f64 {
        molar_gibbs(&self.params, &State::from_values(p.value)) / self.params.V_m
    }
    fn energy_density(&self, p: &Point<D>) -> f64 {
        let s = State::from_values(p.value);
        molar_gibbs(&self.params, &s) / self.params.V_m + gradient_energy(&self.params, &s, p.grad)
    }
    fn local_potential(&self, p: &Point<D>, out: &mut [f64]) {
        let s = State::from_values(p.value);
        let mut d = bulk_derivatives(&self.params, &s);
        let g = gradient_energy_derivatives(&self.params, &s, p.grad);
        d[0] += g[0];
        d[1] += g[1];
        out[..4].copy_from_slice(&d);
    }
    fn gradient_flux(&self, p: &Point<D>, out: &mut [[f64; D]]) {
        let s = State::from_values(p.value);
        out[..4].copy_from_slice(&gradient_flux(&self.params, &s, p.grad));
    }
    fn allen_cahn_mobility(&self, _p: &Point<D>, out: &mut [f64]) {
        out[..4].copy_from_slice(&[self.params.M_phiL, self.params.M_phiS, 0.0, 0.0]);
    }
    fn conserved_flux(&self, p: &Point<D>, out: &mut [[f64; D]]) {
        let l = reference::onsager_matrix(&self.params, &State::from_values(p.value));
        let gm = p.grad_potential;
        out[0] = [0.0; D];
        out[1] = [0.0; D];
        for a in 0..D {
            out[2][a] = -self.params.V_m * (l[0][0] * gm[2][a] + l[0][1] * gm[3][a]);
            out[3][a] = -self.params.V_m * (l[1][0] * gm[2][a] + l[1][1] * gm[3][a]);
        }
    }
    fn onsager_matrix(&self, p: &Point<D>, out: &mut [f64]) {
        let l = reference::onsager_matrix(&self.params, &State::from_values(p.value));
        out[..16].fill(0.0);
        for i in 0..2 {
            for j in 0..2 {
                out[(i + 2) * 4 + j + 2] = l[i][j];
            }
        }
    }
    fn density(&self, p: &Point<D>) -> f64 {
        reference::density(&self.params, &State::from_values(p.value))
    }
    fn viscosity(&self, p: &Point<D>) -> f64 {
        reference::viscosity(&self.params, &State::from_values(p.value))
    }
    fn capillary_forcing(&self, p: &Point<D>, form: ForcingForm) -> [f64; D] {
        super::capillary_forcing(p, 4, form)
    }
    /// The ideal mixing energy needs `x_A, x_B, x_C > 0`.
    fn check_domain(&self, p: &Point<D>) -> Result<(), DomainError> {
        let s = State::from_values(p.value);
        check_ln("ln(x_A)", "x_A", "x_A > 0", s.x_a)?;
        check_ln("ln(x_B)", "x_B", "x_B > 0", s.x_b)?;
        check_ln("ln(x_C)", "x_C", "x_C > 0", s.x_c())
    }
}
