//! The 1D equilibrium profile between two phases at the potentials μ of an
//! equilibrium, and its interface energy by eq. 25:
//!
//! ```text
//! Ω[φ, x] = ∫ [ f(x, φ, φ') − Σ_j μ_j x_j − ω ] dz,    σ = min Ω.
//! ```
//!
//! At fixed μ the compositions at every point minimise `f − μ·x` locally (the
//! species carry no gradient energy), so `x(z)` solves `∂f/∂x_j = μ_j`
//! pointwise by Newton, and by the envelope theorem the reduced functional's
//! derivative is the model's `∂f/∂φ` at that composition. The independent phase
//! fields relax by the gradient flow
//!
//! ```text
//! ∂φ/∂t = −δΩ/δφ = −( ∂f/∂φ − d/dz ∂f/∂φ' )
//! ```
//!
//! on a uniform 1D mesh with the two bulk phases as Dirichlet ends, discretised
//! as the exact gradient of the discrete functional
//! `Ω_h = Σ_nodes h ω(φ_i) + Σ_faces h g(φ̄, (φ_{i+1} − φ_i)/h)` (`g` the gradient
//! energy at the face's mean φ̄, `∂f/∂φ'` from the model's `gradient_flux` at
//! faces, and `∂g/∂φ`, where the gradient coefficients depend on φ, half to
//! each of a face's nodes), stepped by
//! linearly implicit Euler in pseudo-time (`(I/Δt + J) δφ = −r`, `J` the block
//! tridiagonal Jacobian by central differences). Δt grows with the residual's
//! decrease up to a cap below the inverse bulk curvature, so the flow never
//! settles on a saddle: the phases other than the pair start from a small seeded
//! perturbation and are free to grow, and their maximum along the path is
//! reported. The explicit scheme's stable step `h²/κ` is reported beside the
//! steps taken, for comparison.

use super::equilibrium::Equilibrium;
use super::{Eval, InterfaceError};
use crate::model::Model;

/// Options of the profile relaxation and of the σ convergence study.
#[derive(Clone, Debug, PartialEq)]
pub struct ProfileOptions {
    /// Half-length of the domain in interface lengths `ℓ` (see [`SigmaStudy::length`]).
    pub half_length: f64,
    /// Cells per `ℓ` on the coarsest level.
    pub cells_per_length: f64,
    /// Number of levels of the convergence study, each halving h (at least 1).
    pub levels: usize,
    /// Amplitude of the seeded perturbation of the phases other than the pair.
    pub perturbation: f64,
    /// Seed of the perturbation.
    pub seed: u64,
    /// Convergence: max |δΩ/δφ| relative to the bulk curvature `κ/ℓ²`.
    pub tolerance: f64,
    /// Maximum pseudo-time steps per level.
    pub max_steps: usize,
    /// Cap of the pseudo-time step times the bulk curvature `κ/ℓ²` on the
    /// coarsest level, which starts from the perturbed tanh: below 1 so that
    /// unstable modes grow and the flow leaves a saddle.
    pub dt_cap: f64,
    /// The same cap on the finer levels, which start from the interpolated
    /// relaxed coarser profile (already off any saddle): large, so the steps
    /// approach Newton's, but finite so that the nearly free translation of the
    /// interface is not amplified.
    pub dt_cap_refined: f64,
    /// Constrain the path to the pair's binary edge (the other phases held at
    /// 0): the residual and Jacobian are projected on the edge direction. Off by
    /// default; for checks against quadrature along the edge.
    pub binary_edge: bool,
    /// The interface length `ℓ` that sets the mesh (domain `2 half_length ℓ`,
    /// `cells_per_length` cells per ℓ), instead of the straight path's: a mesh
    /// that does not move with the parameters, for sensitivities against finite
    /// differences of σ at one mesh. `None` by default.
    pub length: Option<f64>,
}

impl Default for ProfileOptions {
    fn default() -> Self {
        ProfileOptions {
            half_length: 20.0,
            cells_per_length: 4.0,
            levels: 3,
            perturbation: 1e-3,
            seed: 7,
            tolerance: 1e-10,
            max_steps: 3000,
            dt_cap: 0.5,
            dt_cap_refined: 1e3,
            binary_edge: false,
            length: None,
        }
    }
}

/// A relaxed 1D profile.
#[derive(Clone, Debug, PartialEq)]
pub struct PairProfile {
    /// The phase at z → −∞ and the one at z → +∞.
    pub ends: (String, String),
    /// Node coordinates.
    pub z: Vec<f64>,
    /// Independent phase fields per node.
    pub phi: Vec<Vec<f64>>,
    /// Every phase's value per node (origin phase first, as in the layout).
    pub phases: Vec<Vec<f64>>,
    /// Independent compositions per node.
    pub x: Vec<Vec<f64>>,
    /// Mesh spacing.
    pub h: f64,
    /// σ of this discrete profile (J/m² for the reference model).
    pub sigma: f64,
    /// Its bulk part `∫ (ω − ω_eq) dz`.
    pub excess_bulk: f64,
    /// Its gradient part `∫ g dz`; at equilibrium the 1D first integral
    /// `g = ω − ω_eq` makes the two parts equal (equipartition).
    pub excess_gradient: f64,
    /// Pseudo-time steps taken.
    pub steps: usize,
    /// Final max |δΩ/δφ| relative to the bulk curvature.
    pub residual: f64,
    /// Max over the path of |φ| of the phases other than the pair.
    pub third_phase_max: f64,
    /// Min over the path of every phase's value (negative: the path leaves
    /// the simplex, which the gradient flow does not forbid).
    pub phase_min: f64,
    /// The explicit scheme's stable pseudo-time step `h²/(2κ)` (unit mobility).
    pub explicit_dt: f64,
    /// Pseudo-time the implicit relaxation covered.
    pub pseudo_time: f64,
    /// The cap of the implicit pseudo-time step.
    pub dt_cap: f64,
}

/// One level of the σ convergence study.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct SigmaLevel {
    /// Mesh spacing (m).
    pub h: f64,
    /// Number of cells.
    pub cells: usize,
    /// σ on this mesh.
    pub sigma: f64,
    /// Pseudo-time steps to converge.
    pub steps: usize,
    /// Max of |φ| of the phases other than the pair along the path.
    pub third_phase_max: f64,
    /// `(∫g − ∫(ω − ω_eq)) / σ`: zero at equilibrium up to the discretisation.
    pub equipartition_defect: f64,
    /// Pseudo-time covered over the explicit scheme's stable step `h²/(2κ)`:
    /// on the coarsest level, which relaxes from the tanh with Δt capped below
    /// the inverse bulk curvature, a lower bound on the steps explicit Euler
    /// would need; on refined levels (Δt up to `dt_cap_refined`) it overstates
    /// what the already relaxed start needs.
    pub explicit_steps_equivalent: f64,
}

/// σ of one pair at successively halved h.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct SigmaStudy {
    /// Pair name (the two phase names in alphabetical order).
    pub pair: String,
    /// Interface length `ℓ = sqrt(κ / (32 ω_max))` along the straight path
    /// (for the double well `W φ²(1−φ)²` it is the tanh length `sqrt(κ/2W)`).
    pub length: f64,
    /// Domain length.
    pub domain: f64,
    /// The levels, coarsest first.
    pub levels: Vec<SigmaLevel>,
    /// `log2((σ_{h} − σ_{h/2}) / (σ_{h/2} − σ_{h/4}))` over the last three levels.
    pub observed_order: Option<f64>,
    /// Richardson extrapolation of the last two levels with the scheme's order 2:
    /// `σ_f + (σ_f − σ_c)/3`.
    pub extrapolated: f64,
    /// The returned σ: the extrapolated value (the finest level if only one).
    pub sigma: f64,
    /// Max of |φ| of the phases other than the pair on the finest level.
    pub third_phase_max: f64,
    /// Min of every phase's value on the finest level.
    pub phase_min: f64,
    /// The coarsest level's pseudo-time over the finest level's explicit stable
    /// step: a lower bound on the explicit Euler steps at the finest h from the
    /// tanh start (see [`SigmaLevel::explicit_steps_equivalent`]).
    pub explicit_steps_equivalent: f64,
    /// Pseudo-time steps taken over all levels.
    pub implicit_steps: usize,
}

/// SplitMix64: a tiny seeded generator so the perturbation is reproducible.
struct SplitMix(u64);
impl SplitMix {
    fn next_unit(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^= z >> 31;
        2.0 * ((z >> 11) as f64 / (1u64 << 53) as f64) - 1.0
    }
}

/// Scale of the straight path between two phases.
struct PathScale {
    length: f64,
    kappa: f64,
}

fn composition_tol() -> f64 {
    1e-14
}

fn path_scale(
    ev: &mut Eval,
    eq: &Equilibrium,
    a: usize,
    b: usize,
    fixed_length: Option<f64>,
) -> Result<PathScale, InterfaceError> {
    let m = ev.layout.n_phase_fields();
    let va = &eq.vertices[a];
    let vb = &eq.vertices[b];
    let dir: Vec<f64> = (0..m).map(|k| vb[k] - va[k]).collect();
    let mut omega_max = 0.0_f64;
    let mut x = eq.compositions[a].clone();
    let mut kappa = 0.0;
    for i in 1..20 {
        let s = i as f64 / 20.0;
        let phi: Vec<f64> = (0..m).map(|k| va[k] + s * dir[k]).collect();
        for (j, xj) in x.iter_mut().enumerate() {
            *xj = (1.0 - s) * eq.compositions[a][j] + s * eq.compositions[b][j];
        }
        ev.solve_composition(&phi, &eq.mu, &mut x, eq.energy_scale, composition_tol())?;
        omega_max = omega_max.max(ev.grand_potential(&phi, &x, &eq.mu) - eq.omega);
        if i == 10 {
            // κ = d·∂f/∂φ'(d) for the unit-speed path d: this is 2 g(d) for a
            // gradient energy quadratic in φ', without the cancellation of
            // `energy_density − bulk_energy` at an O(1) gradient.
            let mut flux = vec![0.0; m];
            ev.phase_flux(&phi, &x, &dir, &mut flux);
            kappa = flux.iter().zip(&dir).map(|(f, d)| f * d).sum();
        }
    }
    if omega_max <= 0.0 || kappa <= 0.0 || !omega_max.is_finite() || !kappa.is_finite() {
        return Err(InterfaceError::ProfileFailed(format!(
            "no barrier or no gradient energy on the path {}–{} (ω_max = {omega_max:e}, κ = {kappa:e})",
            eq.phases[a], eq.phases[b]
        )));
    }
    let length = match fixed_length {
        Some(l) if l.is_finite() && l > 0.0 => l,
        Some(l) => {
            return Err(InterfaceError::BadOption(format!(
                "the fixed interface length must be positive, got {l:e}"
            )))
        }
        None => (kappa / (32.0 * omega_max)).sqrt(),
    };
    Ok(PathScale { length, kappa })
}

/// Small dense helpers for m × m blocks (row-major).
fn mat_mul(a: &[f64], b: &[f64], m: usize, cols: usize, out: &mut [f64]) {
    for i in 0..m {
        for j in 0..cols {
            let mut s = 0.0;
            for k in 0..m {
                s += a[i * m + k] * b[k * cols + j];
            }
            out[i * cols + j] = s;
        }
    }
}

/// Solve the block-tridiagonal system `L_i δ_{i−1} + D_i δ_i + U_i δ_{i+1} = b_i`
/// by block Thomas elimination; `b` becomes δ. False if a pivot block is singular.
fn block_thomas(lo: &[f64], di: &[f64], up: &[f64], b: &mut [f64], m: usize) -> bool {
    let nb = b.len() / m;
    let mm = m * m;
    let mut c = vec![0.0; nb * mm];
    let mut g = vec![0.0; nb * m];
    let mut dprime = vec![0.0; mm];
    let mut tmp = vec![0.0; mm];
    let mut tmpv = vec![0.0; m];
    for i in 0..nb {
        dprime.copy_from_slice(&di[i * mm..(i + 1) * mm]);
        let mut rhs: Vec<f64> = b[i * m..(i + 1) * m].to_vec();
        if i > 0 {
            mat_mul(
                &lo[i * mm..(i + 1) * mm],
                &c[(i - 1) * mm..i * mm],
                m,
                m,
                &mut tmp,
            );
            for k in 0..mm {
                dprime[k] -= tmp[k];
            }
            mat_mul(
                &lo[i * mm..(i + 1) * mm],
                &g[(i - 1) * m..i * m],
                m,
                1,
                &mut tmpv,
            );
            for k in 0..m {
                rhs[k] -= tmpv[k];
            }
        }
        let mut a = dprime.clone();
        if !super::solve_dense(&mut a, &mut rhs, m) {
            return false;
        }
        g[i * m..(i + 1) * m].copy_from_slice(&rhs);
        if i + 1 < nb {
            for col in 0..m {
                let mut a = dprime.clone();
                let mut v: Vec<f64> = (0..m).map(|r| up[i * mm + r * m + col]).collect();
                if !super::solve_dense(&mut a, &mut v, m) {
                    return false;
                }
                for r in 0..m {
                    c[i * mm + r * m + col] = v[r];
                }
            }
        }
    }
    for i in (0..nb).rev() {
        let mut d: Vec<f64> = g[i * m..(i + 1) * m].to_vec();
        if i + 1 < nb {
            let next: Vec<f64> = b[(i + 1) * m..(i + 2) * m].to_vec();
            mat_mul(&c[i * mm..(i + 1) * mm], &next, m, 1, &mut tmpv);
            for k in 0..m {
                d[k] -= tmpv[k];
            }
        }
        b[i * m..(i + 1) * m].copy_from_slice(&d);
    }
    b.iter().all(|v| v.is_finite())
}

struct Relaxer<'e, 'm> {
    ev: &'e mut Eval<'m>,
    mu: Vec<f64>,
    omega: f64,
    escale: f64,
    m: usize,
    h: f64,
}

impl Relaxer<'_, '_> {
    fn solve_x(&mut self, phi: &[f64], x: &mut [f64]) -> Result<(), InterfaceError> {
        self.ev
            .solve_composition(phi, &self.mu, x, self.escale, composition_tol())
    }

    /// Compositions at every interior node (ends fixed).
    fn solve_all_x(&mut self, phi: &[Vec<f64>], x: &mut [Vec<f64>]) -> Result<(), InterfaceError> {
        let n = phi.len();
        for i in 1..n - 1 {
            self.solve_x(&phi[i], &mut x[i])?;
        }
        Ok(())
    }

    /// At the face between nodes with phase fields `pl`, `pr` and compositions
    /// `xl`, `xr`: the flux `F = ∂g/∂φ'` and `∂g/∂φ` (the gradient energy `g`
    /// at the face's mean φ and its difference quotient φ'). `∂g/∂φ` is
    /// `∂f/∂φ` at φ' minus at 0 (zero for constant gradient coefficients); each
    /// of the face's two nodes takes half of it, the exact gradient of the
    /// discrete functional's `h g(φ̄, φ')`.
    fn face_terms_at(
        &mut self,
        pl: &[f64],
        pr: &[f64],
        xl: &[f64],
        xr: &[f64],
        flux: &mut [f64],
        coupling: &mut [f64],
    ) {
        let m = self.m;
        let avg: Vec<f64> = (0..m).map(|k| 0.5 * (pl[k] + pr[k])).collect();
        let xa: Vec<f64> = xl.iter().zip(xr).map(|(a, b)| 0.5 * (a + b)).collect();
        let d: Vec<f64> = (0..m).map(|k| (pr[k] - pl[k]) / self.h).collect();
        self.ev.phase_flux(&avg, &xa, &d, flux);
        let mut at_zero = vec![0.0; m];
        self.local(&avg, &xa, &d, coupling);
        self.local(&avg, &xa, &vec![0.0; m], &mut at_zero);
        for (c, z) in coupling.iter_mut().zip(&at_zero) {
            *c -= z;
        }
    }

    fn local(&mut self, phi: &[f64], x: &[f64], dphi: &[f64], out: &mut [f64]) {
        let mut all = vec![0.0; self.ev.layout.n_fields];
        self.ev.potentials(phi, x, dphi, &mut all);
        for (a, &k) in self.ev.layout.phase_fields.iter().enumerate() {
            out[a] = all[k];
        }
    }

    /// `r_i = ∂ω/∂φ(φ_i) + (C_{i−1/2} + C_{i+1/2})/2 − (F_{i+1/2} − F_{i−1/2})/h` at
    /// interior nodes (`C = ∂g/∂φ`, `F = ∂g/∂φ'` at faces): the gradient of the
    /// discrete functional `Ω_h` over h.
    fn residual(&mut self, phi: &[Vec<f64>], x: &[Vec<f64>], r: &mut [f64]) {
        let n = phi.len();
        let m = self.m;
        let mut fluxes = vec![vec![0.0; m]; n - 1];
        let mut couplings = vec![vec![0.0; m]; n - 1];
        for i in 0..n - 1 {
            self.face_terms_at(
                &phi[i],
                &phi[i + 1],
                &x[i],
                &x[i + 1],
                &mut fluxes[i],
                &mut couplings[i],
            );
        }
        let mut loc = vec![0.0; m];
        let zero = vec![0.0; m];
        for i in 1..n - 1 {
            self.local(&phi[i], &x[i], &zero, &mut loc);
            for k in 0..m {
                r[(i - 1) * m + k] = loc[k] + 0.5 * (couplings[i - 1][k] + couplings[i][k])
                    - (fluxes[i][k] - fluxes[i - 1][k]) / self.h;
            }
        }
    }

    /// Block-tridiagonal Jacobian of the residual by central differences.
    fn jacobian(
        &mut self,
        phi: &[Vec<f64>],
        x: &[Vec<f64>],
        lo: &mut [f64],
        di: &mut [f64],
        up: &mut [f64],
    ) -> Result<(), InterfaceError> {
        let n = phi.len();
        let m = self.m;
        let mm = m * m;
        let eps = 1e-6;
        lo.iter_mut().for_each(|v| *v = 0.0);
        di.iter_mut().for_each(|v| *v = 0.0);
        up.iter_mut().for_each(|v| *v = 0.0);
        let mut fp = vec![0.0; m];
        let mut fm = vec![0.0; m];
        let mut cp = vec![0.0; m];
        let mut cm = vec![0.0; m];
        // Faces: ∂(F_i, C_i)/∂φ_i and ∂(F_i, C_i)/∂φ_{i+1}.
        for i in 0..n - 1 {
            for k in 0..m {
                for side in 0..2 {
                    let mut pl = phi[i].clone();
                    let mut pr = phi[i + 1].clone();
                    {
                        let p = if side == 0 { &mut pl } else { &mut pr };
                        p[k] += eps;
                    }
                    self.face_terms_at(&pl, &pr, &x[i], &x[i + 1], &mut fp, &mut cp);
                    {
                        let p = if side == 0 { &mut pl } else { &mut pr };
                        p[k] -= 2.0 * eps;
                    }
                    self.face_terms_at(&pl, &pr, &x[i], &x[i + 1], &mut fm, &mut cm);
                    // Derivative of F_i, C_i (row q) w.r.t. node (i + side), component k.
                    for q in 0..m {
                        let d = (fp[q] - fm[q]) / (2.0 * eps) / self.h;
                        let c = 0.5 * (cp[q] - cm[q]) / (2.0 * eps);
                        let node = i + side;
                        // r_i gets −F_i/h + C_i/2, r_{i+1} gets +F_i/h + C_i/2.
                        if i >= 1 {
                            let row = i - 1;
                            if node == i {
                                di[row * mm + q * m + k] += c - d;
                            } else if node < n - 1 {
                                up[row * mm + q * m + k] += c - d;
                            }
                        }
                        if i + 1 < n - 1 {
                            let row = i;
                            if node == i + 1 {
                                di[row * mm + q * m + k] += d + c;
                            } else if node >= 1 {
                                lo[row * mm + q * m + k] += d + c;
                            }
                        }
                    }
                }
            }
        }
        // Local part through the pointwise composition solve.
        let mut lp = vec![0.0; m];
        let mut lm = vec![0.0; m];
        let dc = vec![0.0; m];
        for i in 1..n - 1 {
            for k in 0..m {
                let mut p = phi[i].clone();
                p[k] += eps;
                let mut xp = x[i].clone();
                self.solve_x(&p, &mut xp)?;
                self.local(&p, &xp, &dc, &mut lp);
                p[k] -= 2.0 * eps;
                let mut xm = x[i].clone();
                self.solve_x(&p, &mut xm)?;
                self.local(&p, &xm, &dc, &mut lm);
                for q in 0..m {
                    di[(i - 1) * mm + q * m + k] += (lp[q] - lm[q]) / (2.0 * eps);
                }
            }
        }
        Ok(())
    }

    /// σ of the discrete profile: Σ_nodes w h (ω − ω_eq) + Σ_faces h g.
    /// The two parts `(Σ_nodes w h (ω − ω_eq), Σ_faces h g)`.
    fn sigma(&mut self, phi: &[Vec<f64>], x: &[Vec<f64>]) -> (f64, f64) {
        let n = phi.len();
        let m = self.m;
        let mut bulk = 0.0;
        for i in 0..n {
            let w = if i == 0 || i == n - 1 { 0.5 } else { 1.0 };
            bulk += w * self.h * (self.ev.grand_potential(&phi[i], &x[i], &self.mu) - self.omega);
        }
        let mut s = 0.0;
        for i in 0..n - 1 {
            let avg: Vec<f64> = (0..m).map(|k| 0.5 * (phi[i][k] + phi[i + 1][k])).collect();
            let xa: Vec<f64> = x[i]
                .iter()
                .zip(&x[i + 1])
                .map(|(a, b)| 0.5 * (a + b))
                .collect();
            let d: Vec<f64> = (0..m)
                .map(|k| (phi[i + 1][k] - phi[i][k]) / self.h)
                .collect();
            s += self.h * self.ev.gradient_energy(&avg, &xa, &d);
        }
        (bulk, s)
    }
}

/// Project every node's m-vector of `v` on the direction `d`.
fn project_nodes(v: &mut [f64], d: &[f64]) {
    let m = d.len();
    let dd: f64 = d.iter().map(|x| x * x).sum();
    for chunk in v.chunks_mut(m) {
        let c: f64 = chunk.iter().zip(d).map(|(a, b)| a * b).sum::<f64>() / dd;
        for (x, dk) in chunk.iter_mut().zip(d) {
            *x = c * dk;
        }
    }
}

/// Replace every m × m block B by `P B P`, `P = d dᵀ/|d|²`.
fn project_blocks(blocks: &mut [f64], d: &[f64]) {
    let m = d.len();
    let dd: f64 = d.iter().map(|x| x * x).sum();
    for b in blocks.chunks_mut(m * m) {
        let mut dbd = 0.0;
        for i in 0..m {
            for j in 0..m {
                dbd += d[i] * b[i * m + j] * d[j];
            }
        }
        for i in 0..m {
            for j in 0..m {
                b[i * m + j] = d[i] * d[j] * dbd / (dd * dd);
            }
        }
    }
}

fn max_abs(v: &[f64]) -> f64 {
    v.iter().fold(0.0_f64, |m, x| {
        if x.is_finite() {
            m.max(x.abs())
        } else {
            f64::INFINITY
        }
    })
}

/// Relax the profile from phase `a` (left) to phase `b` (right) of `eq` on
/// `cells` cells over `[−half, half]`, starting from `start` (interpolated from
/// a coarser profile) or from a tanh of length `length` with the other phases
/// perturbed by the seeded amplitude of `opts`.
#[allow(clippy::too_many_arguments)]
fn relax(
    ev: &mut Eval,
    eq: &Equilibrium,
    a: usize,
    b: usize,
    scale: &PathScale,
    cells: usize,
    start: Option<&PairProfile>,
    opts: &ProfileOptions,
) -> Result<PairProfile, InterfaceError> {
    let m = ev.layout.n_phase_fields();
    let half = opts.half_length * scale.length;
    let h = 2.0 * half / cells as f64;
    let n = cells + 1;
    let z: Vec<f64> = (0..n).map(|i| -half + i as f64 * h).collect();
    let va = eq.vertices[a].clone();
    let vb = eq.vertices[b].clone();
    let (mut phi, mut x): (Vec<Vec<f64>>, Vec<Vec<f64>>) = match start {
        Some(coarse) => {
            let mut phi = Vec::with_capacity(n);
            let mut x = Vec::with_capacity(n);
            let hc = coarse.h;
            for &zi in &z {
                let t = ((zi - coarse.z[0]) / hc).clamp(0.0, (coarse.z.len() - 1) as f64);
                let j = (t.floor() as usize).min(coarse.z.len() - 2);
                let w = t - j as f64;
                let lerp = |u: &[f64], v: &[f64]| -> Vec<f64> {
                    u.iter()
                        .zip(v)
                        .map(|(p, q)| (1.0 - w) * p + w * q)
                        .collect()
                };
                phi.push(lerp(&coarse.phi[j], &coarse.phi[j + 1]));
                x.push(lerp(&coarse.x[j], &coarse.x[j + 1]));
            }
            (phi, x)
        }
        None => {
            let np = ev.layout.phases.len();
            let mut rng = SplitMix(opts.seed);
            let mut phi = Vec::with_capacity(n);
            let mut x = Vec::with_capacity(n);
            // The pair's indices among all phases (origin 0, field k → k + 1).
            let pa = ev
                .layout
                .phase_index(&eq.phases[a])
                .expect("phase of the equilibrium");
            let pb = ev
                .layout
                .phase_index(&eq.phases[b])
                .expect("phase of the equilibrium");
            for &zi in &z {
                let s = 0.5 * (1.0 + (zi / (2.0 * scale.length)).tanh());
                let mut vals = vec![0.0; np];
                let mut others = 0.0;
                for (g, v) in vals.iter_mut().enumerate() {
                    if g != pa && g != pb {
                        let amplitude = if opts.binary_edge {
                            0.0
                        } else {
                            opts.perturbation
                        };
                        *v = amplitude * 4.0 * s * (1.0 - s) * (1.0 + 0.5 * rng.next_unit());
                        others += *v;
                    }
                }
                vals[pa] += (1.0 - others) * (1.0 - s);
                vals[pb] += (1.0 - others) * s;
                phi.push(vals[1..].to_vec());
                x.push(
                    (0..eq.mu.len())
                        .map(|j| (1.0 - s) * eq.compositions[a][j] + s * eq.compositions[b][j])
                        .collect(),
                );
            }
            (phi, x)
        }
    };
    phi[0] = va.clone();
    phi[n - 1] = vb.clone();
    x[0] = eq.compositions[a].clone();
    x[n - 1] = eq.compositions[b].clone();

    let curvature = scale.kappa / (scale.length * scale.length);
    let dt_cap = if start.is_some() {
        opts.dt_cap_refined
    } else {
        opts.dt_cap
    } / curvature;
    let explicit_dt = h * h / (2.0 * scale.kappa);
    let mut rel = Relaxer {
        ev,
        mu: eq.mu.clone(),
        omega: eq.omega,
        escale: eq.energy_scale,
        m,
        h,
    };
    rel.solve_all_x(&phi, &mut x)?;
    let nint = n - 2;
    let mut r = vec![0.0; nint * m];
    let mut lo = vec![0.0; nint * m * m];
    let mut di = vec![0.0; nint * m * m];
    let mut up = vec![0.0; nint * m * m];
    let edge: Vec<f64> = (0..m).map(|k| vb[k] - va[k]).collect();
    rel.residual(&phi, &x, &mut r);
    if opts.binary_edge {
        project_nodes(&mut r, &edge);
    }
    let mut norm = max_abs(&r) / curvature;
    let mut dt = dt_cap;
    let mut steps = 0;
    let mut pseudo_time = 0.0;
    while norm > opts.tolerance {
        if steps >= opts.max_steps {
            return Err(InterfaceError::ProfileFailed(format!(
                "{}–{}: no convergence in {} pseudo-time steps (h = {h:e}): relative residual {norm:.3e}",
                eq.phases[a], eq.phases[b], opts.max_steps
            )));
        }
        steps += 1;
        rel.jacobian(&phi, &x, &mut lo, &mut di, &mut up)?;
        if opts.binary_edge {
            project_blocks(&mut lo, &edge);
            project_blocks(&mut di, &edge);
            project_blocks(&mut up, &edge);
        }
        let mut accepted = false;
        for _ in 0..30 {
            let mut dmat = di.clone();
            for i in 0..nint {
                for k in 0..m {
                    dmat[i * m * m + k * m + k] += 1.0 / dt;
                }
            }
            let mut delta: Vec<f64> = r.iter().map(|v| -v).collect();
            if !block_thomas(&lo, &dmat, &up, &mut delta, m) {
                dt *= 0.5;
                continue;
            }
            let mut phi_new = phi.clone();
            for i in 0..nint {
                for k in 0..m {
                    phi_new[i + 1][k] += delta[i * m + k];
                }
            }
            let mut x_new = x.clone();
            if rel.solve_all_x(&phi_new, &mut x_new).is_err() {
                dt *= 0.5;
                continue;
            }
            let mut r_new = vec![0.0; nint * m];
            rel.residual(&phi_new, &x_new, &mut r_new);
            if opts.binary_edge {
                project_nodes(&mut r_new, &edge);
            }
            let norm_new = max_abs(&r_new) / curvature;
            if !norm_new.is_finite() {
                dt *= 0.5;
                continue;
            }
            // Switched evolution relaxation: Δt follows the residual's decrease.
            pseudo_time += dt;
            let ratio = (norm / norm_new).clamp(0.5, 2.0);
            dt = (dt * ratio).min(dt_cap);
            phi = phi_new;
            x = x_new;
            r = r_new;
            norm = norm_new;
            accepted = true;
            break;
        }
        if !accepted {
            return Err(InterfaceError::ProfileFailed(format!(
                "{}–{}: the implicit step failed even at Δt = {dt:e} (relative residual {norm:.3e})",
                eq.phases[a], eq.phases[b]
            )));
        }
    }
    let (excess_bulk, excess_gradient) = rel.sigma(&phi, &x);
    let sigma = excess_bulk + excess_gradient;
    let layout = &rel.ev.layout;
    let pa = layout.phase_index(&eq.phases[a]).expect("phase");
    let pb = layout.phase_index(&eq.phases[b]).expect("phase");
    let phases: Vec<Vec<f64>> = phi.iter().map(|p| layout.phase_values(p)).collect();
    let third_phase_max = phases
        .iter()
        .flat_map(|v| {
            v.iter()
                .enumerate()
                .filter(|(g, _)| *g != pa && *g != pb)
                .map(|(_, &val)| val.abs())
                .collect::<Vec<f64>>()
        })
        .fold(0.0_f64, f64::max);
    let phase_min = phases
        .iter()
        .flat_map(|v| v.iter().copied())
        .fold(f64::INFINITY, f64::min);
    Ok(PairProfile {
        phase_min,
        excess_bulk,
        excess_gradient,
        ends: (eq.phases[a].clone(), eq.phases[b].clone()),
        z,
        phi,
        phases,
        x,
        h,
        sigma,
        steps,
        residual: norm,
        third_phase_max,
        explicit_dt,
        pseudo_time,
        dt_cap,
    })
}

fn pair_indices(eq: &Equilibrium, a: &str, b: &str) -> Result<(usize, usize), InterfaceError> {
    let ia = eq
        .index(a)
        .ok_or_else(|| InterfaceError::BadOption(format!("no phase `{a}` in the equilibrium")))?;
    let ib = eq
        .index(b)
        .ok_or_else(|| InterfaceError::BadOption(format!("no phase `{b}` in the equilibrium")))?;
    if ia == ib {
        return Err(InterfaceError::BadOption(format!(
            "a pair needs two phases, got `{a}` twice"
        )));
    }
    Ok((ia, ib))
}

/// The relaxed profile from phase `a` to phase `b` at the coarsest resolution
/// of `opts` times `2^level`.
pub fn pair_profile(
    model: &dyn Model<1>,
    eq: &Equilibrium,
    a: &str,
    b: &str,
    level: usize,
    opts: &ProfileOptions,
) -> Result<PairProfile, InterfaceError> {
    let mut ev = Eval::new(model)?;
    let (ia, ib) = pair_indices(eq, a, b)?;
    let scale = path_scale(&mut ev, eq, ia, ib, opts.length)?;
    let cells = coarse_cells(opts)? << level;
    relax(&mut ev, eq, ia, ib, &scale, cells, None, opts)
}

fn coarse_cells(opts: &ProfileOptions) -> Result<usize, InterfaceError> {
    if !(opts.half_length > 0.0 && opts.cells_per_length > 0.0) || opts.levels == 0 {
        return Err(InterfaceError::BadOption(
            "half_length and cells_per_length must be positive and levels at least 1".into(),
        ));
    }
    Ok(((opts.half_length * opts.cells_per_length).round() as usize).max(2) * 2)
}

/// σ of the pair (a, b) on `opts.levels` meshes, each halving h and starting
/// from the interpolated coarser profile, with the observed order and the
/// Richardson extrapolation; also returns the finest profile.
pub fn sigma_study(
    model: &dyn Model<1>,
    eq: &Equilibrium,
    a: &str,
    b: &str,
    opts: &ProfileOptions,
) -> Result<(SigmaStudy, PairProfile), InterfaceError> {
    let (study, mut profiles) = sigma_study_profiles(model, eq, a, b, opts)?;
    let finest = profiles.pop().expect("at least one level");
    Ok((study, finest))
}

/// [`sigma_study`] with the relaxed profile of every level, coarsest first.
pub fn sigma_study_profiles(
    model: &dyn Model<1>,
    eq: &Equilibrium,
    a: &str,
    b: &str,
    opts: &ProfileOptions,
) -> Result<(SigmaStudy, Vec<PairProfile>), InterfaceError> {
    let mut ev = Eval::new(model)?;
    let (ia, ib) = pair_indices(eq, a, b)?;
    let scale = path_scale(&mut ev, eq, ia, ib, opts.length)?;
    let cells0 = coarse_cells(opts)?;
    let mut levels = Vec::new();
    let mut profiles: Vec<PairProfile> = Vec::new();
    let mut coarse_pseudo_time = None;
    for level in 0..opts.levels {
        let cells = cells0 << level;
        let prof = relax(&mut ev, eq, ia, ib, &scale, cells, profiles.last(), opts)?;
        if level == 0 {
            coarse_pseudo_time = Some(prof.pseudo_time);
        }
        levels.push(SigmaLevel {
            h: prof.h,
            cells,
            sigma: prof.sigma,
            steps: prof.steps,
            third_phase_max: prof.third_phase_max,
            equipartition_defect: (prof.excess_gradient - prof.excess_bulk) / prof.sigma,
            explicit_steps_equivalent: prof.pseudo_time / prof.explicit_dt,
        });
        profiles.push(prof);
    }
    let finest = profiles.last().expect("at least one level");
    let coarse_pseudo_time = coarse_pseudo_time.expect("at least one level");
    let k = levels.len();
    let observed_order = if k >= 3 {
        let d1 = levels[k - 3].sigma - levels[k - 2].sigma;
        let d2 = levels[k - 2].sigma - levels[k - 1].sigma;
        let q = d1 / d2;
        (q > 0.0 && q.is_finite()).then(|| q.log2())
    } else {
        None
    };
    let extrapolated = if k >= 2 {
        levels[k - 1].sigma + (levels[k - 1].sigma - levels[k - 2].sigma) / 3.0
    } else {
        levels[k - 1].sigma
    };
    let mut names = [eq.phases[ia].clone(), eq.phases[ib].clone()];
    names.sort();
    Ok((
        SigmaStudy {
            pair: names.concat(),
            length: scale.length,
            domain: 2.0 * opts.half_length * scale.length,
            observed_order,
            extrapolated,
            sigma: extrapolated,
            third_phase_max: finest.third_phase_max,
            phase_min: finest.phase_min,
            explicit_steps_equivalent: coarse_pseudo_time / finest.explicit_dt,
            implicit_steps: levels.iter().map(|l| l.steps).sum(),
            levels,
        },
        profiles,
    ))
}
