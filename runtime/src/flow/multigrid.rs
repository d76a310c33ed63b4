//! Geometric multigrid on the MAC grid as a preconditioner for conjugate gradients:
//! grid-transfer `P` by tensor-product interpolation (bilinear in cell coordinates for
//! pressure and tangential velocity, linear along the normal for face velocities),
//! Galerkin coarse operators `A_c = Pᵀ A P`, symmetric Gauss–Seidel smoothing
//! (forward before, backward after the coarse correction; lexicographic and serial by
//! default, or multicolour and parallel, [`super::multicolour`]) and a
//! Cholesky solve on the coarsest grid (in envelope storage, [`super::envelope`]), so
//! that one V-cycle is a symmetric positive definite map and preconditions CG.
//!
//! Galerkin rather than rediscretised coarse operators: with a 1e5 viscosity jump or a
//! density ratio, rediscretising needs a coarse coefficient (the harmonic or arithmetic
//! mean of the fine ones, depending on the stencil entry and the jump's orientation),
//! whereas `Pᵀ A P` is the energy-optimal coarse correction for the given `P`, is SPD
//! whenever `A` is, and needs no per-operator knowledge; it is also what an adaptive
//! hierarchy of leaf blocks can build from the assembled fine operator. Measured in
//! `benches/flow_multigrid.rs` (axisymmetric, ρ ratio 10, μ ratio 1e5, 2 sweeps,
//! to 1e-8): Galerkin took 5–6 pressure and 8–10 viscous iterations for n = 32…256;
//! rediscretised coarse operators (ρ averaged arithmetically, μ harmonically per 2×2
//! block) took 9–10 pressure and 92 (n = 32), 284 (n = 64) and more than 500
//! (n ≥ 128) viscous iterations.
//!
//! The hierarchy (the prolongations) is built once per grid and reused; a new
//! coefficient field only recomputes the Galerkin products ([`Multigrid::update`]).
//! Each solve returns its iteration count ([`SolveStats`]).

use super::envelope::EnvelopeCholesky;
use super::mac::MacGrid;
use super::multicolour::{ColourOrdered, Colouring};
use super::sparse::{zip_update, CsrMatrix, ProductPattern};

/// Which unknowns a hierarchy acts on.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Unknowns {
    /// Cell-centred scalars (the pressure).
    Cells,
    /// Stacked face velocities `[u_0; u_1]`.
    FaceVelocity,
}

/// The smoother of the V-cycle: Gauss–Seidel in one of two orderings, forward before
/// and backward after the coarse correction.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Smoother {
    /// Unknowns by colour of a greedy colouring ([`Colouring`]), the rows of a colour
    /// in parallel, stored by colour ([`ColourOrdered`]): deterministic for any thread
    /// count.
    Multicolour,
    /// Unknowns in index order, serial (the default, and the twin of
    /// [`Smoother::Multicolour`]).
    #[default]
    Lexicographic,
}

/// Options of the V-cycle.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MultigridOptions {
    /// The Gauss–Seidel ordering. Default [`Smoother::Lexicographic`] (the outputs of
    /// earlier runs unchanged). With the rows stored by colour, on the paper's set-up
    /// to 100 t_c (3 200 steps, one run each, README) [`Smoother::Multicolour`] took
    /// 0.084 s of viscous solve per step on two threads against 0.095 s
    /// lexicographic, and 0.129 s on one thread, with 9.05 against 9.12 iterations;
    /// before, with the colour-strided access over unknowns in grid order, it had
    /// cost more than the second core gained (0.364 s against 0.208 s per step on 40
    /// steps).
    pub smoother: Smoother,
    /// Symmetric Gauss–Seidel sweeps before (forward) and after (backward) the coarse
    /// correction. Default 2: in `benches/flow_multigrid.rs` (axisymmetric, ρ ratio 10,
    /// μ ratio 1e5, n = 32…256) 1/2/3 sweeps took 7–8/5–6/5 pressure and 11–15/8–10/6–9
    /// viscous iterations to 1e-8: a third sweep adds half the smoothing work per cycle
    /// (6 instead of 4 fine sweeps) and saves only 10–20 % of the iterations.
    pub sweeps: usize,
    /// Stop coarsening at or below this many unknowns.
    pub coarsest_unknowns: usize,
    /// The constants are the null space (pure Neumann pressure).
    pub constant_null_space: bool,
}

impl Default for MultigridOptions {
    fn default() -> Self {
        Self {
            smoother: Smoother::default(),
            sweeps: 2,
            coarsest_unknowns: 64,
            constant_null_space: false,
        }
    }
}

/// What one Krylov solve did.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SolveStats {
    /// Iterations taken.
    pub iterations: usize,
    /// Final `‖b − A x‖ / ‖b‖`.
    pub relative_residual: f64,
    /// Whether the tolerance was reached.
    pub converged: bool,
}

/// A preconditioner `z = M⁻¹ r`, symmetric positive definite for CG.
pub trait Preconditioner {
    /// `z = M⁻¹ r`.
    fn apply(&self, r: &[f64], z: &mut [f64]);
}

/// No preconditioning (plain CG).
pub struct Identity;

impl Preconditioner for Identity {
    fn apply(&self, r: &[f64], z: &mut [f64]) {
        z.copy_from_slice(r);
    }
}

/// 1D interpolation weights `fine index → [(coarse index, weight)]`.
type Interp1d = Vec<Vec<(usize, f64)>>;

/// Bilinear cell-centred weights (3/4, 1/4); at a non-periodic end the outside
/// neighbour is clamped (constant extrapolation, which keeps constants exact).
fn interp_cells(n_fine: usize, periodic: bool) -> Interp1d {
    let nc = n_fine / 2;
    (0..n_fine)
        .map(|i| {
            let c = i / 2;
            let other = if i % 2 == 0 {
                c as i64 - 1
            } else {
                c as i64 + 1
            };
            let other = if periodic {
                other.rem_euclid(nc as i64) as usize
            } else {
                other.clamp(0, nc as i64 - 1) as usize
            };
            if other == c {
                vec![(c, 1.0)]
            } else {
                vec![(c, 0.75), (other, 0.25)]
            }
        })
        .collect()
}

/// Linear weights along the normal of face unknowns: coincident faces copy, faces
/// midway average; wall faces (not unknowns) are zero.
fn interp_faces(grid_f: &MacGrid, grid_c: &MacGrid, axis: usize) -> Interp1d {
    (0..grid_f.normal_faces(axis))
        .map(|k| {
            let f = grid_f.face_coordinate(axis, k) as i64;
            let coarse = |fc: i64| grid_c.face_unknown(axis, fc);
            if f % 2 == 0 {
                coarse(f / 2).map(|c| vec![(c, 1.0)]).unwrap_or_default()
            } else {
                [(f - 1) / 2, (f + 1) / 2]
                    .into_iter()
                    .filter_map(coarse)
                    .map(|c| (c, 0.5))
                    .collect()
            }
        })
        .collect()
}

fn kron(
    rows0: &Interp1d,
    rows1: &Interp1d,
    ncols0: usize,
    row_offset: usize,
    col_offset: usize,
    triplets: &mut Vec<(usize, usize, f64)>,
) {
    for (k1, w1s) in rows1.iter().enumerate() {
        for (k0, w0s) in rows0.iter().enumerate() {
            let row = row_offset + k1 * rows0.len() + k0;
            for &(c1, w1) in w1s {
                for &(c0, w0) in w0s {
                    triplets.push((row, col_offset + c1 * ncols0 + c0, w0 * w1));
                }
            }
        }
    }
}

/// The prolongation from `coarse` to `fine` (= `coarse` refined by two per axis).
pub fn prolongation(fine: &MacGrid, coarse: &MacGrid, unknowns: Unknowns) -> CsrMatrix {
    let mut triplets = Vec::new();
    match unknowns {
        Unknowns::Cells => {
            let w0 = interp_cells(fine.n[0], fine.periodic(0));
            let w1 = interp_cells(fine.n[1], fine.periodic(1));
            kron(&w0, &w1, coarse.n[0], 0, 0, &mut triplets);
            CsrMatrix::from_triplets(fine.cell_count(), coarse.cell_count(), triplets)
        }
        Unknowns::FaceVelocity => {
            for c in 0..2 {
                let per_axis = [0, 1].map(|a| {
                    if a == c {
                        interp_faces(fine, coarse, a)
                    } else {
                        interp_cells(fine.n[a], fine.periodic(a))
                    }
                });
                kron(
                    &per_axis[0],
                    &per_axis[1],
                    coarse.component_shape(c)[0],
                    fine.component_offset(c),
                    coarse.component_offset(c),
                    &mut triplets,
                );
            }
            CsrMatrix::from_triplets(fine.velocity_len(), coarse.velocity_len(), triplets)
        }
    }
}

/// A multigrid hierarchy: the operator on every level (finest first) and the
/// prolongations between them.
#[derive(Clone, Debug)]
pub struct Multigrid {
    operators: Vec<CsrMatrix>,
    prolongations: Vec<CsrMatrix>,
    restrictions: Vec<CsrMatrix>,
    coarse: Option<EnvelopeCholesky>,
    /// The colouring of every level but the coarsest (empty for the lexicographic
    /// smoother), recomputed when the patterns change.
    colourings: Vec<Colouring>,
    /// Those levels' operators stored by colour (the smoother's form), refilled when
    /// their values change.
    ordered: Vec<ColourOrdered>,
    options: MultigridOptions,
    /// The symbolic Galerkin products (`None` for caller-supplied operators).
    galerkin: Option<GalerkinPatterns>,
}

/// The symbolic products `A_l P_l` and `R_l (A_l P_l)` of every level for the
/// pattern of the fine operator `operators[0]`: a new fine operator of that pattern
/// refills the coarse operators' values only (no sorting, no allocation), bit for
/// bit as [`CsrMatrix::matmul`] computes them.
#[derive(Clone, Debug)]
struct GalerkinPatterns {
    levels: Vec<GalerkinLevel>,
}

#[derive(Clone, Debug)]
struct GalerkinLevel {
    a_p: ProductPattern,
    a_p_values: CsrMatrix,
    r_a_p: ProductPattern,
}

impl Multigrid {
    /// Build the hierarchy of `grid` for the fine operator `a`.
    pub fn new(
        grid: &MacGrid,
        a: &CsrMatrix,
        unknowns: Unknowns,
        options: MultigridOptions,
    ) -> Self {
        let mut prolongations = Vec::new();
        let mut g = grid.clone();
        let mut size = a.nrows();
        while size > options.coarsest_unknowns {
            let Some(c) = g.coarsen() else { break };
            let p = prolongation(&g, &c, unknowns);
            size = p.ncols();
            prolongations.push(p);
            g = c;
        }
        Self::from_prolongations(a, prolongations, options)
    }

    /// The Galerkin hierarchy of the fine operator `a` for given prolongations
    /// (finest first, `prolongations[l]` from level `l + 1` to level `l`), e.g. those
    /// of an adaptive forest ([`super::forest_multigrid`]).
    pub fn from_prolongations(
        a: &CsrMatrix,
        prolongations: Vec<CsrMatrix>,
        options: MultigridOptions,
    ) -> Self {
        let restrictions = prolongations.iter().map(CsrMatrix::transpose).collect();
        let mut mg = Self {
            operators: Vec::new(),
            prolongations,
            restrictions,
            coarse: None,
            colourings: Vec::new(),
            ordered: Vec::new(),
            options,
            galerkin: None,
        };
        mg.update(a);
        mg
    }

    /// A hierarchy with caller-supplied operators on every level (finest first), e.g.
    /// rediscretised ones; `operators.len()` must be the number of levels
    /// [`Multigrid::new`] builds for `grid` and `options`.
    pub fn with_operators(
        grid: &MacGrid,
        operators: Vec<CsrMatrix>,
        unknowns: Unknowns,
        options: MultigridOptions,
    ) -> Self {
        let mut mg = Self::new(grid, &operators[0], unknowns, options);
        assert_eq!(operators.len(), mg.levels(), "one operator per level");
        mg.coarse = Some(EnvelopeCholesky::new(
            operators.last().expect("coarsest level"),
            options.constant_null_space,
        ));
        mg.operators = operators;
        mg.refresh_colourings();
        // Not Galerkin: a later update starts from scratch.
        mg.galerkin = None;
        mg
    }

    /// The grids of every level, finest first.
    pub fn level_grids(
        grid: &MacGrid,
        fine_unknowns: usize,
        options: MultigridOptions,
        unknowns: Unknowns,
    ) -> Vec<MacGrid> {
        let mut grids = vec![grid.clone()];
        let mut size = fine_unknowns;
        while size > options.coarsest_unknowns {
            let Some(c) = grids.last().expect("finest").coarsen() else {
                break;
            };
            size = match unknowns {
                Unknowns::Cells => c.cell_count(),
                Unknowns::FaceVelocity => c.velocity_len(),
            };
            grids.push(c);
        }
        grids
    }

    /// Recompute the Galerkin operators for a new fine operator on the same grid:
    /// numerically only if `a` has the pattern of the previous fine operator
    /// ([`Multigrid::update_slow`] otherwise, which also records the patterns).
    pub fn update(&mut self, a: &CsrMatrix) {
        // operators[0] is the previous fine operator.
        let reusable = self.galerkin.is_some() && self.operators[0].same_pattern(a);
        if !reusable {
            self.update_slow(a);
            let mut levels = Vec::new();
            for ((p, r), op) in self
                .prolongations
                .iter()
                .zip(&self.restrictions)
                .zip(&self.operators)
            {
                let a_p = op.product_pattern(p);
                let a_p_values = a_p.pattern().clone();
                let r_a_p = r.product_pattern(&a_p_values);
                levels.push(GalerkinLevel {
                    a_p,
                    a_p_values,
                    r_a_p,
                });
            }
            self.galerkin = Some(GalerkinPatterns { levels });
            return;
        }
        let galerkin = self.galerkin.as_mut().expect("checked above");
        self.operators[0].values_mut().copy_from_slice(a.values());
        for (l, level) in galerkin.levels.iter_mut().enumerate() {
            let (finer, coarser) = self.operators.split_at_mut(l + 1);
            level
                .a_p
                .refill(&finer[l], &self.prolongations[l], &mut level.a_p_values);
            level
                .r_a_p
                .refill(&self.restrictions[l], &level.a_p_values, &mut coarser[0]);
        }
        self.coarse = Some(EnvelopeCholesky::new(
            self.operators.last().expect("coarsest level"),
            self.options.constant_null_space,
        ));
        self.refill_ordered();
    }

    /// The colour-ordered operators take the current operators' values.
    fn refill_ordered(&mut self) {
        for (ordered, a) in self.ordered.iter_mut().zip(&self.operators) {
            ordered.refill(a);
        }
    }

    /// The colourings of the current operators' patterns (none for the lexicographic
    /// smoother).
    fn refresh_colourings(&mut self) {
        self.colourings = match self.options.smoother {
            Smoother::Multicolour => {
                let smoothed = self.operators.len().saturating_sub(1);
                self.operators[..smoothed]
                    .iter()
                    .map(Colouring::greedy)
                    .collect()
            }
            Smoother::Lexicographic => Vec::new(),
        };
        self.ordered = self
            .colourings
            .iter()
            .zip(&self.operators)
            .map(|(c, a)| ColourOrdered::new(c, a))
            .collect();
    }

    /// Number of colours of the smoother on every level but the coarsest (empty for
    /// the lexicographic smoother).
    pub fn colours(&self) -> Vec<usize> {
        self.colourings.iter().map(Colouring::colours).collect()
    }

    /// Give the finest level a new operator of the same pattern and keep the coarse
    /// operators and the coarsest factor: the smoother and the residual act on `a`,
    /// the coarse correction on the Galerkin products of an earlier operator. The
    /// V-cycle stays a symmetric positive definite map (every level's operator is),
    /// so CG on `a` converges to its tolerance; a stale coarse correction can only
    /// cost iterations.
    pub fn update_finest(&mut self, a: &CsrMatrix) {
        assert!(
            self.operators[0].same_pattern(a),
            "the finest operator keeps its pattern"
        );
        self.operators[0].values_mut().copy_from_slice(a.values());
        if let Some(ordered) = self.ordered.first_mut() {
            ordered.refill(a);
        }
    }

    /// Recompute the Galerkin operators from scratch with [`CsrMatrix::matmul`] (the
    /// twin of the numeric refill of [`Multigrid::update`]).
    pub fn update_slow(&mut self, a: &CsrMatrix) {
        let mut ops = vec![a.clone()];
        for (p, r) in self.prolongations.iter().zip(&self.restrictions) {
            let last = ops.last().expect("finest level");
            ops.push(r.matmul(&last.matmul(p)));
        }
        self.coarse = Some(EnvelopeCholesky::new(
            ops.last().expect("coarsest level"),
            self.options.constant_null_space,
        ));
        self.operators = ops;
        self.refresh_colourings();
    }

    /// Number of levels, the finest included.
    pub fn levels(&self) -> usize {
        self.operators.len()
    }

    /// Unknowns per level, finest first.
    pub fn level_sizes(&self) -> Vec<usize> {
        self.operators.iter().map(CsrMatrix::nrows).collect()
    }

    /// The operators of every level, finest first.
    pub fn operators(&self) -> &[CsrMatrix] {
        &self.operators
    }

    /// The prolongations, finest first (`prolongations()[l]` from level `l + 1` to
    /// level `l`).
    pub fn prolongations(&self) -> &[CsrMatrix] {
        &self.prolongations
    }

    /// The restrictions `R_l = P_lᵀ`, finest first.
    pub fn restrictions(&self) -> &[CsrMatrix] {
        &self.restrictions
    }

    /// The options the hierarchy was built with.
    pub fn options(&self) -> MultigridOptions {
        self.options
    }

    fn vcycle(&self, level: usize, b: &[f64], x: &mut [f64]) {
        if level + 1 == self.operators.len() {
            self.coarse.as_ref().expect("factored").solve(b, x);
            return;
        }
        let a = &self.operators[level];
        x.iter_mut().for_each(|v| *v = 0.0);
        let sweeps = self.options.sweeps;
        let smooth = |x: &mut [f64], backward: bool| match self.options.smoother {
            Smoother::Multicolour => self.ordered[level].sweeps(b, x, sweeps, backward),
            Smoother::Lexicographic => {
                for _ in 0..sweeps {
                    gauss_seidel(a, b, x, backward);
                }
            }
        };
        smooth(x, false);
        let mut r = vec![0.0; b.len()];
        a.mul_vec(x, &mut r);
        zip_update(&mut r, b, |r, b| *r = b - *r);
        let restriction = &self.restrictions[level];
        let mut rc = vec![0.0; restriction.nrows()];
        restriction.mul_vec(&r, &mut rc);
        let mut ec = vec![0.0; rc.len()];
        self.vcycle(level + 1, &rc, &mut ec);
        let mut e = vec![0.0; b.len()];
        self.prolongations[level].mul_vec(&ec, &mut e);
        zip_update(x, &e, |x, e| *x += e);
        smooth(x, true);
    }
}

impl Preconditioner for Multigrid {
    fn apply(&self, r: &[f64], z: &mut [f64]) {
        self.vcycle(0, r, z);
    }
}

/// One Gauss–Seidel sweep for `A x = b`, forward or backward.
fn gauss_seidel(a: &CsrMatrix, b: &[f64], x: &mut [f64], backward: bool) {
    let n = a.nrows();
    let mut sweep = |i: usize| {
        let mut s = b[i];
        let mut d = 0.0;
        for (j, v) in a.row(i) {
            if j == i {
                d = v;
            } else {
                s -= v * x[j];
            }
        }
        x[i] = s / d;
    };
    if backward {
        (0..n).rev().for_each(&mut sweep);
    } else {
        (0..n).for_each(&mut sweep);
    }
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(a, b)| a * b).sum()
}

fn remove_mean(v: &mut [f64]) {
    let m = v.iter().sum::<f64>() / v.len() as f64;
    v.iter_mut().for_each(|x| *x -= m);
}

/// Preconditioned conjugate gradients for `A x = b` from the initial guess `x`, to
/// `‖b − A x‖ ≤ tol ‖b‖`. With `constant_null_space` the residual and the
/// preconditioned residual are kept on `1^⊥` (`b` must already be there).
pub fn pcg(
    a: &CsrMatrix,
    b: &[f64],
    x: &mut [f64],
    preconditioner: &dyn Preconditioner,
    tol: f64,
    max_iterations: usize,
    constant_null_space: bool,
) -> SolveStats {
    let n = b.len();
    let norm_b = dot(b, b).sqrt();
    if norm_b == 0.0 {
        x.iter_mut().for_each(|v| *v = 0.0);
        return SolveStats {
            iterations: 0,
            relative_residual: 0.0,
            converged: true,
        };
    }
    let mut r = vec![0.0; n];
    a.mul_vec(x, &mut r);
    r.iter_mut().zip(b).for_each(|(r, b)| *r = b - *r);
    if constant_null_space {
        remove_mean(&mut r);
    }
    let mut z = vec![0.0; n];
    preconditioner.apply(&r, &mut z);
    if constant_null_space {
        remove_mean(&mut z);
    }
    let mut p = z.clone();
    let mut rz = dot(&r, &z);
    let mut q = vec![0.0; n];
    let mut rel = dot(&r, &r).sqrt() / norm_b;
    let mut it = 0;
    while rel > tol && it < max_iterations {
        a.mul_vec(&p, &mut q);
        let alpha = rz / dot(&p, &q);
        zip_update(x, &p, |x, p| *x += alpha * p);
        zip_update(&mut r, &q, |r, q| *r -= alpha * q);
        it += 1;
        rel = dot(&r, &r).sqrt() / norm_b;
        if rel <= tol {
            break;
        }
        preconditioner.apply(&r, &mut z);
        if constant_null_space {
            remove_mean(&mut z);
        }
        let rz_new = dot(&r, &z);
        let beta = rz_new / rz;
        rz = rz_new;
        zip_update(&mut p, &z, |p, z| *p = z + beta * *p);
    }
    let converged = rel <= tol;
    // The recursive residual drifts from the true one; report the true one.
    a.mul_vec(x, &mut r);
    r.iter_mut().zip(b).for_each(|(r, b)| *r = b - *r);
    if constant_null_space {
        remove_mean(&mut r);
    }
    let rel = dot(&r, &r).sqrt() / norm_b;
    SolveStats {
        iterations: it,
        relative_residual: rel,
        converged,
    }
}
