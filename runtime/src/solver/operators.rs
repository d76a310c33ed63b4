//! The semi-discrete right-hand side of a model on a [`CellMesh`]:
//! `μ_k = ∂f/∂ψ_k − (1/V) Σ_faces ±A (∂f/∂∇ψ_k)·n`, then
//! `∂ψ_k/∂t = −M_k μ_k − (1/V) Σ_faces ±A J_k·n + s_k(x, t)`, with face values the
//! average of the two side values, the normal face gradient the two-point difference
//! and the transverse face gradient the average of the two cells' centre gradients.
//!
//! Walls and the symmetry axis have no face: their normal fluxes are zero, which is
//! the natural (variational) boundary condition `n·∂f/∂∇ψ = 0` and `n·J = 0`.
//! Cells and faces are processed in fixed-size chunks in parallel; every output entry
//! is computed by one task in a fixed order, so results do not depend on the number
//! of threads.

use super::cells::CellMesh;
use crate::model::{Model, Point};
use rayon::prelude::*;

/// Number of cells or faces per parallel task (fixed so reductions are reproducible).
pub const CHUNK: usize = 256;

/// An optional manufactured source `s(x, t)`, written per field into `out`.
pub type Source<const D: usize> = dyn Fn([f64; D], f64, &mut [f64]) + Send + Sync;

/// Scratch arrays of one right-hand-side evaluation; allocated once per mesh.
#[derive(Clone, Debug, Default)]
pub struct Workspace<const D: usize> {
    /// Centre gradients of ψ, `[cell * n + k]`.
    pub grad: Vec<[f64; D]>,
    /// Potentials μ at centres, `[cell * n + k]`.
    pub potential: Vec<f64>,
    /// Centre gradients of μ.
    pub grad_potential: Vec<[f64; D]>,
    /// Normal component of a face flux, `[face * n + k]`.
    pub face_flux: Vec<f64>,
}

impl<const D: usize> Workspace<D> {
    /// Sized for `mesh` and `n` fields.
    pub fn new(mesh: &CellMesh<D>, n: usize) -> Self {
        Workspace {
            grad: vec![[0.0; D]; mesh.len() * n],
            potential: vec![0.0; mesh.len() * n],
            grad_potential: vec![[0.0; D]; mesh.len() * n],
            face_flux: vec![0.0; mesh.faces.len() * n],
        }
    }
}

/// Centre gradients of every field of a cell-major array `u` (n fields) into `out`.
pub fn centre_gradients<const D: usize>(
    mesh: &CellMesh<D>,
    u: &[f64],
    n: usize,
    out: &mut [[f64; D]],
) {
    out.par_chunks_mut(CHUNK * n)
        .enumerate()
        .for_each(|(chunk, out)| {
            for (i, g) in out.chunks_mut(n).enumerate() {
                let c = chunk * CHUNK + i;
                for (k, gk) in g.iter_mut().enumerate() {
                    for (a, ga) in gk.iter_mut().enumerate() {
                        *ga = mesh.cell_grad.apply(c * D + a, u, n, k);
                    }
                }
            }
        });
}

/// Value and full gradient of field `k` of `u` at face `f`.
#[inline(always)]
fn face_sample<const D: usize>(
    mesh: &CellMesh<D>,
    f: usize,
    u: &[f64],
    grad: &[[f64; D]],
    n: usize,
    k: usize,
) -> (f64, [f64; D]) {
    let face = &mesh.faces[f];
    let lo = mesh.face_lo.apply(f, u, n, k);
    let hi = mesh.face_hi.apply(f, u, n, k);
    let (cl, ch) = (face.lo as usize, face.hi as usize);
    let mut g: [f64; D] =
        std::array::from_fn(|a| 0.5 * (grad[cl * n + k][a] + grad[ch * n + k][a]));
    g[face.axis] = (hi - lo) / face.distance;
    (0.5 * (lo + hi), g)
}

/// Normal components of `∂f/∂∇ψ` on every face into `face_flux`.
fn gradient_face_fluxes<const D: usize, M: Model<D>>(
    model: &M,
    mesh: &CellMesh<D>,
    u: &[f64],
    grad: &[[f64; D]],
    n: usize,
    face_flux: &mut [f64],
) {
    face_flux
        .par_chunks_mut(CHUNK * n)
        .enumerate()
        .for_each(|(chunk, out)| {
            let mut value = vec![0.0; n];
            let mut g = vec![[0.0; D]; n];
            let zeros = vec![0.0; n];
            let zgrad = vec![[0.0; D]; n];
            let mut flux = vec![[0.0; D]; n];
            for (i, o) in out.chunks_mut(n).enumerate() {
                let f = chunk * CHUNK + i;
                for k in 0..n {
                    (value[k], g[k]) = face_sample(mesh, f, u, grad, n, k);
                }
                let p = Point {
                    value: &value,
                    grad: &g,
                    potential: &zeros,
                    grad_potential: &zgrad,
                    coord: mesh.faces[f].centre,
                };
                model.gradient_flux(&p, &mut flux);
                let axis = mesh.faces[f].axis;
                for k in 0..n {
                    o[k] = flux[k][axis];
                }
            }
        });
}

/// `(1/V) Σ_faces ±A F·n` for field `k` of cell `c`.
#[inline]
fn divergence<const D: usize>(
    mesh: &CellMesh<D>,
    face_flux: &[f64],
    n: usize,
    c: usize,
    k: usize,
) -> f64 {
    let s = mesh.cell_faces(c).iter().fold(0.0, |acc, &(f, sign)| {
        acc + sign * mesh.faces[f as usize].area * face_flux[f as usize * n + k]
    });
    s / mesh.volumes[c]
}

/// Potentials `μ_k = ∂f/∂ψ_k − ∇·(∂f/∂∇ψ_k)` at every centre into `ws.potential`
/// (also leaves `ws.grad` holding the centre gradients of ψ).
pub fn potentials<const D: usize, M: Model<D>>(
    model: &M,
    mesh: &CellMesh<D>,
    u: &[f64],
    ws: &mut Workspace<D>,
) {
    let n = model.info().fields.len();
    centre_gradients(mesh, u, n, &mut ws.grad);
    gradient_face_fluxes(model, mesh, u, &ws.grad, n, &mut ws.face_flux);
    let grad = &ws.grad;
    let face_flux = &ws.face_flux;
    ws.potential
        .par_chunks_mut(CHUNK * n)
        .enumerate()
        .for_each(|(chunk, out)| {
            let zeros = vec![0.0; n];
            let zgrad = vec![[0.0; D]; n];
            for (i, o) in out.chunks_mut(n).enumerate() {
                let c = chunk * CHUNK + i;
                let p = Point {
                    value: &u[c * n..(c + 1) * n],
                    grad: &grad[c * n..(c + 1) * n],
                    potential: &zeros,
                    grad_potential: &zgrad,
                    coord: mesh.centres[c],
                };
                model.local_potential(&p, o);
                for (k, ok) in o.iter_mut().enumerate() {
                    *ok -= divergence(mesh, face_flux, n, c, k);
                }
            }
        });
}

/// The rate `∂ψ/∂t` of every field at every centre into `rate` (cell-major).
pub fn rates<const D: usize, M: Model<D>>(
    model: &M,
    mesh: &CellMesh<D>,
    u: &[f64],
    time: f64,
    source: Option<&Source<D>>,
    ws: &mut Workspace<D>,
    rate: &mut [f64],
) {
    let n = model.info().fields.len();
    potentials(model, mesh, u, ws);
    centre_gradients(mesh, &ws.potential, n, &mut ws.grad_potential);
    let (grad, mu, gmu) = (&ws.grad, &ws.potential, &ws.grad_potential);
    ws.face_flux
        .par_chunks_mut(CHUNK * n)
        .enumerate()
        .for_each(|(chunk, out)| {
            let mut value = vec![0.0; n];
            let mut g = vec![[0.0; D]; n];
            let mut pot = vec![0.0; n];
            let mut gpot = vec![[0.0; D]; n];
            let mut flux = vec![[0.0; D]; n];
            for (i, o) in out.chunks_mut(n).enumerate() {
                let f = chunk * CHUNK + i;
                for k in 0..n {
                    (value[k], g[k]) = face_sample(mesh, f, u, grad, n, k);
                    (pot[k], gpot[k]) = face_sample(mesh, f, mu, gmu, n, k);
                }
                let p = Point {
                    value: &value,
                    grad: &g,
                    potential: &pot,
                    grad_potential: &gpot,
                    coord: mesh.faces[f].centre,
                };
                model.conserved_flux(&p, &mut flux);
                let axis = mesh.faces[f].axis;
                for k in 0..n {
                    o[k] = flux[k][axis];
                }
            }
        });
    let face_flux = &ws.face_flux;
    rate.par_chunks_mut(CHUNK * n)
        .enumerate()
        .for_each(|(chunk, out)| {
            let mut mob = vec![0.0; n];
            let mut src = vec![0.0; n];
            for (i, o) in out.chunks_mut(n).enumerate() {
                let c = chunk * CHUNK + i;
                let p = Point {
                    value: &u[c * n..(c + 1) * n],
                    grad: &grad[c * n..(c + 1) * n],
                    potential: &mu[c * n..(c + 1) * n],
                    grad_potential: &gmu[c * n..(c + 1) * n],
                    coord: mesh.centres[c],
                };
                model.allen_cahn_mobility(&p, &mut mob);
                if let Some(s) = source {
                    s(mesh.centres[c], time, &mut src);
                }
                for k in 0..n {
                    o[k] = -mob[k] * mu[c * n + k] - divergence(mesh, face_flux, n, c, k) + src[k];
                }
            }
        });
}

/// `Σ_c V_c g(c)` summed in fixed chunks, reproducible for any thread count.
pub fn volume_sum<const D: usize>(mesh: &CellMesh<D>, g: impl Fn(usize) -> f64 + Sync) -> f64 {
    let partial: Vec<f64> = (0..mesh.len().div_ceil(CHUNK))
        .into_par_iter()
        .map(|chunk| {
            let end = ((chunk + 1) * CHUNK).min(mesh.len());
            (chunk * CHUNK..end).fold(0.0, |acc, c| acc + mesh.volumes[c] * g(c))
        })
        .collect();
    partial.iter().sum()
}

/// Total free energy `∫ f dV` of the cell-major state `u` in the discrete form whose
/// variation the potentials are: `Σ_c V_c f_bulk(ψ_c) + Σ_faces A d f_grad(ψ_f, n ∂_nψ)`,
/// with `f_grad = f − f_bulk` evaluated on each face with its normal gradient only
/// (so `κ|∇ψ|²/2` becomes the sum over axes of `κ (∂_aψ)²/2` on the faces normal to
/// `a`). On meshes without coarse–fine faces, explicit Allen–Cahn and Cahn–Hilliard
/// steps are then discrete gradient flows of exactly this quantity.
pub fn total_energy<const D: usize, M: Model<D>>(model: &M, mesh: &CellMesh<D>, u: &[f64]) -> f64 {
    let n = model.info().fields.len();
    let zeros = vec![0.0; n];
    let zgrad = vec![[0.0; D]; n];
    let bulk = volume_sum(mesh, |c| {
        model.bulk_energy(&Point {
            value: &u[c * n..(c + 1) * n],
            grad: &zgrad,
            potential: &zeros,
            grad_potential: &zgrad,
            coord: mesh.centres[c],
        })
    });
    let partial: Vec<f64> = (0..mesh.faces.len().div_ceil(CHUNK))
        .into_par_iter()
        .map(|chunk| {
            let end = ((chunk + 1) * CHUNK).min(mesh.faces.len());
            let mut value = vec![0.0; n];
            let mut g = vec![[0.0; D]; n];
            (chunk * CHUNK..end).fold(0.0, |acc, f| {
                let face = &mesh.faces[f];
                for k in 0..n {
                    let lo = mesh.face_lo.apply(f, u, n, k);
                    let hi = mesh.face_hi.apply(f, u, n, k);
                    value[k] = 0.5 * (lo + hi);
                    g[k] = [0.0; D];
                    g[k][face.axis] = (hi - lo) / face.distance;
                }
                let p = Point {
                    value: &value,
                    grad: &g,
                    potential: &zeros,
                    grad_potential: &zgrad,
                    coord: face.centre,
                };
                acc + face.area * face.distance * (model.energy_density(&p) - model.bulk_energy(&p))
            })
        })
        .collect();
    bulk + partial.iter().sum::<f64>()
}
