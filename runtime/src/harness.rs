//! The verification harness every generated model carries (`Model::verify`): at
//! seeded states of the model's declared domain it compares
//!
//! - every emitted kernel with the reference twin, the unsimplified derivation
//!   evaluated straight-line;
//! - ∂f/∂ψ and ∂f/∂∇ψ with Richardson-extrapolated central differences of the
//!   emitted energy density;
//! - δF/δψ with the discrete energy `E = Σ_c h^D f(ψ_c, ∇_h ψ_c)` (central
//!   differences `∇_h`) on a small periodic random field, by the Taylor test: the
//!   remainder `|E(ψ + εv) − E(ψ) − ε ⟨∇E, v⟩|` falls as ε² (slope 2) when
//!   `∂E/∂ψ_c = h^D [∂f/∂ψ − ∇_h·(∂f/∂∇ψ)]_c` is assembled from the emitted
//!   `local_potential` and `gradient_flux`;
//! - the conserved fluxes with `−s L ∇μ` from the emitted Onsager matrix, which
//!   must be symmetric and positive semi-definite;
//! - one small explicit step of the discrete dynamics (no flow): `dE/dt ≤ 0` for
//!   each law, the step's `ΔE` is `Δt dE/dt` to first order, species are conserved.
//!
//! A comparison passes when `|a − b| ≤ atol + rtol |b|` for every output; `atol` is
//! `rtol` times the output's scale, the largest `|b|` of that output over the
//! states, so an output that cancels to ~0 at one state is judged against its
//! size elsewhere.

use std::fmt;

use serde::Serialize;

use crate::model::{FieldKind, ForcingForm, Model, ModelDescription, ModelInfo, Point};

/// The declared domain of one field (`phase NAME in (lo, hi);`).
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Bound {
    /// The field (independent or dependent).
    pub field: &'static str,
    /// Lower end.
    pub lo: f64,
    /// Upper end.
    pub hi: f64,
    /// Whether `lo` is excluded.
    pub lo_open: bool,
    /// Whether `hi` is excluded.
    pub hi_open: bool,
}

/// What the reference twin provides besides the `Model` kernels.
pub trait Reference<const D: usize>: Model<D> {
    /// `out[k] = s_k`, the rate factor of conserved field `k` (0 for Allen–Cahn ones).
    fn rate_factor(&self, p: &Point<D>, out: &mut [f64]);
}

/// A fault injected into one output of one emitted kernel: `value · (1 + relative)`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Fault {
    /// The kernel, a `Model` method name (`local_potential`, `conserved_flux`, …).
    pub kernel: &'static str,
    /// The output index (for vector kernels `field * D + axis`).
    pub output: usize,
    /// The relative perturbation.
    pub relative: f64,
}

/// The kernel names a [`Fault`] may name.
pub const KERNELS: [&str; 10] = [
    "bulk_energy",
    "energy_density",
    "local_potential",
    "gradient_flux",
    "allen_cahn_mobility",
    "conserved_flux",
    "onsager_matrix",
    "density",
    "viscosity",
    "capillary_forcing",
];

/// One comparison over all states.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Comparison {
    /// What is compared.
    pub name: String,
    /// Relative tolerance.
    pub rtol: f64,
    /// Worst `|a − b| / (atol + rtol |b|)`; the comparison passes when ≤ 1.
    pub worst_ratio: f64,
    /// Worst `|a − b| / |b|` over outputs with `|b| > atol`.
    pub worst_relative: f64,
    /// Where the worst ratio is: output and state.
    pub worst_at: String,
    /// Whether every output is within tolerance.
    pub pass: bool,
}

/// The Taylor test of δF/δψ.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Taylor {
    /// The steps ε (the direction v scaled to 1 % of each field's range).
    pub steps: Vec<f64>,
    /// The remainders `|E(ψ + εv) − E(ψ) − ε ⟨∇E, v⟩|`.
    pub remainders: Vec<f64>,
    /// `log2(r(ε) / r(ε/2))` between successive steps above the rounding floor.
    pub slopes: Vec<f64>,
    /// Whether the last two slopes are within 2 ± 0.1.
    pub pass: bool,
}

/// One explicit step of the discrete dynamics.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Dissipation {
    /// dE/dt of the Allen–Cahn laws, `−Σ h^D M μ²`.
    pub de_dt_allen_cahn: f64,
    /// dE/dt of the conserved laws, `Σ h^D μ ψ̇`.
    pub de_dt_conserved: f64,
    /// The step.
    pub dt: f64,
    /// `E(ψ + Δt ψ̇) − E(ψ)`.
    pub delta_e: f64,
    /// `Δt dE/dt`.
    pub predicted: f64,
    /// Worst `|Σ_c ψ̇_k| / Σ_c |ψ̇_k|` over conserved fields.
    pub mass_drift: f64,
    /// Whether dE/dt ≤ 0 for each law, ΔE ≤ 0, ΔE agrees with Δt dE/dt to 1 % and
    /// the species are conserved to 1e-12.
    pub pass: bool,
}

/// What [`verify`] found.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct VerifyReport {
    /// The model.
    pub model: &'static str,
    /// Seeded states compared.
    pub states: usize,
    /// The seed.
    pub seed: u64,
    /// The length scale `ℓ = √(K/B)` of the gradient steps and the Taylor grid.
    pub length_scale: f64,
    /// The injected fault, if any.
    pub fault: Option<Fault>,
    /// Every pointwise comparison.
    pub comparisons: Vec<Comparison>,
    /// The Taylor test.
    pub taylor: Taylor,
    /// The explicit step.
    pub dissipation: Dissipation,
}

impl VerifyReport {
    /// Whether every check passed.
    pub fn passed(&self) -> bool {
        self.comparisons.iter().all(|c| c.pass) && self.taylor.pass && self.dissipation.pass
    }
    /// Panic with the report unless every check passed.
    #[track_caller]
    pub fn assert_ok(&self) {
        assert!(self.passed(), "{self}");
    }
}

impl fmt::Display for VerifyReport {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let mark = |ok: bool| if ok { "ok  " } else { "FAIL" };
        writeln!(
            f,
            "{}: {} states, seed {}, ℓ = {:.3e}{}",
            self.model,
            self.states,
            self.seed,
            self.length_scale,
            match &self.fault {
                Some(x) => format!(
                    " (fault injected: {}[{}] × (1 + {:e}))",
                    x.kernel, x.output, x.relative
                ),
                None => String::new(),
            }
        )?;
        for c in &self.comparisons {
            writeln!(
                f,
                "  {} {:<44} worst |a−b|/(atol+rtol|b|) = {:.2e} (rtol {:.0e}), worst relative {:.2e}{}",
                mark(c.pass),
                c.name,
                c.worst_ratio,
                c.rtol,
                c.worst_relative,
                if c.pass {
                    String::new()
                } else {
                    format!("\n       at {}", c.worst_at)
                }
            )?;
        }
        let slopes: Vec<String> = self
            .taylor
            .slopes
            .iter()
            .map(|s| format!("{s:.3}"))
            .collect();
        writeln!(
            f,
            "  {} Taylor test of δF/δψ: slopes {} (need 2 ± 0.1)",
            mark(self.taylor.pass),
            slopes.join(", ")
        )?;
        let d = &self.dissipation;
        write!(
            f,
            "  {} one explicit step: dE/dt = {:.3e} (Allen–Cahn) + {:.3e} (conserved), ΔE = {:.3e} vs Δt dE/dt = {:.3e}, mass drift {:.1e}",
            mark(d.pass),
            d.de_dt_allen_cahn,
            d.de_dt_conserved,
            d.delta_e,
            d.predicted,
            d.mass_drift
        )
    }
}

/// splitmix64: the seeded stream of states.
struct Stream(u64);

impl Stream {
    fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }
    /// Uniform in (0, 1).
    fn unit(&mut self) -> f64 {
        ((self.next_u64() >> 11) as f64 + 0.5) / (1u64 << 53) as f64
    }
    /// Uniform in (−1, 1).
    fn signed(&mut self) -> f64 {
        2.0 * self.unit() - 1.0
    }
}

/// Half-width of the range sampled for a field without a declared domain.
const UNBOUNDED_HALF_WIDTH: f64 = 2.0;

/// The sampled range `[lo, hi]` of every independent field: its declared interval
/// less `margin` of its width at open ends, else `±UNBOUNDED_HALF_WIDTH`.
struct Ranges {
    lo: Vec<f64>,
    hi: Vec<f64>,
}

impl Ranges {
    fn new(info: &ModelInfo, domain: &[Bound], margin: f64) -> Self {
        let mut lo = Vec::new();
        let mut hi = Vec::new();
        for f in info.fields {
            match domain.iter().find(|b| b.field == f.name) {
                Some(b) => {
                    let w = b.hi - b.lo;
                    lo.push(b.lo + if b.lo_open { margin * w } else { 0.0 });
                    hi.push(b.hi - if b.hi_open { margin * w } else { 0.0 });
                }
                None => {
                    lo.push(-UNBOUNDED_HALF_WIDTH);
                    hi.push(UNBOUNDED_HALF_WIDTH);
                }
            }
        }
        Ranges { lo, hi }
    }
    fn width(&self, k: usize) -> f64 {
        self.hi[k] - self.lo[k]
    }
}

/// Whether the dependents of `value` are inside their declared (shrunk) domains.
fn dependents_inside(info: &ModelInfo, domain: &[Bound], value: &[f64], margin: f64) -> bool {
    info.dependent.iter().all(|d| {
        let v = d.value(value);
        match domain.iter().find(|b| b.field == d.name) {
            Some(b) => {
                let w = b.hi - b.lo;
                let lo = b.lo + if b.lo_open { margin * w } else { 0.0 };
                let hi = b.hi - if b.hi_open { margin * w } else { 0.0 };
                v >= lo && v <= hi && (v > b.lo || !b.lo_open) && (v < b.hi || !b.hi_open)
            }
            None => true,
        }
    })
}

/// Field values drawn in the ranges, dependents inside theirs (rejection).
fn draw_values(
    rng: &mut Stream,
    info: &ModelInfo,
    domain: &[Bound],
    ranges: &Ranges,
    margin: f64,
) -> Vec<f64> {
    let n = info.fields.len();
    for _ in 0..10_000 {
        let v: Vec<f64> = (0..n)
            .map(|k| ranges.lo[k] + ranges.width(k) * rng.unit())
            .collect();
        if dependents_inside(info, domain, &v, margin) {
            return v;
        }
    }
    // The declared intervals of the dependents exclude (nearly) every draw: the
    // centre of the ranges, which the checks then report on.
    (0..n)
        .map(|k| 0.5 * (ranges.lo[k] + ranges.hi[k]))
        .collect()
}

/// One owned evaluation point.
#[derive(Clone, Debug)]
struct State<const D: usize> {
    value: Vec<f64>,
    grad: Vec<[f64; D]>,
    potential: Vec<f64>,
    grad_potential: Vec<[f64; D]>,
    coord: [f64; D],
}

impl<const D: usize> State<D> {
    fn point(&self) -> Point<'_, D> {
        Point {
            value: &self.value,
            grad: &self.grad,
            potential: &self.potential,
            grad_potential: &self.grad_potential,
            coord: self.coord,
        }
    }
    fn describe(&self, info: &ModelInfo) -> String {
        let mut parts = Vec::new();
        for (k, f) in info.fields.iter().enumerate() {
            parts.push(format!("{} = {:.6e}", f.name, self.value[k]));
        }
        for d in info.dependent {
            parts.push(format!("{} = {:.6e}", d.name, d.value(&self.value)));
        }
        for (k, f) in info.fields.iter().enumerate() {
            let g: Vec<String> = self.grad[k].iter().map(|v| format!("{v:.3e}")).collect();
            parts.push(format!("∇{} = ({})", f.name, g.join(", ")));
        }
        parts.join(", ")
    }
}

/// An emitted model with one kernel output perturbed.
struct Faulty<'a, M> {
    model: &'a M,
    fault: Option<Fault>,
}

impl<M> Faulty<'_, M> {
    fn hit(&self, kernel: &str, out: &mut [f64]) {
        if let Some(f) = &self.fault {
            if f.kernel == kernel {
                if let Some(v) = out.get_mut(f.output) {
                    *v *= 1.0 + f.relative;
                }
            }
        }
    }
    fn hit_scalar(&self, kernel: &str, v: f64) -> f64 {
        let mut o = [v];
        self.hit(kernel, &mut o);
        o[0]
    }
    fn hit_vectors<const D: usize>(&self, kernel: &str, out: &mut [[f64; D]]) {
        let mut flat: Vec<f64> = out.iter().flatten().copied().collect();
        self.hit(kernel, &mut flat);
        for (i, v) in flat.into_iter().enumerate() {
            out[i / D][i % D] = v;
        }
    }
}

impl<M: ModelDescription> ModelDescription for Faulty<'_, M> {
    fn info(&self) -> &'static ModelInfo {
        self.model.info()
    }
    fn param(&self, name: &str) -> Option<f64> {
        self.model.param(name)
    }
    fn set_param(&mut self, _: &str, _: f64) -> Result<(), crate::model::ParamError> {
        Err(crate::model::ParamError::Unknown(
            "the harness does not set parameters".into(),
        ))
    }
}

impl<const D: usize, M: Model<D>> Model<D> for Faulty<'_, M> {
    fn bulk_energy(&self, p: &Point<D>) -> f64 {
        self.hit_scalar("bulk_energy", self.model.bulk_energy(p))
    }
    fn energy_density(&self, p: &Point<D>) -> f64 {
        self.hit_scalar("energy_density", self.model.energy_density(p))
    }
    fn local_potential(&self, p: &Point<D>, out: &mut [f64]) {
        self.model.local_potential(p, out);
        self.hit("local_potential", out);
    }
    fn gradient_flux(&self, p: &Point<D>, out: &mut [[f64; D]]) {
        self.model.gradient_flux(p, out);
        self.hit_vectors("gradient_flux", out);
    }
    fn allen_cahn_mobility(&self, p: &Point<D>, out: &mut [f64]) {
        self.model.allen_cahn_mobility(p, out);
        self.hit("allen_cahn_mobility", out);
    }
    fn conserved_flux(&self, p: &Point<D>, out: &mut [[f64; D]]) {
        self.model.conserved_flux(p, out);
        self.hit_vectors("conserved_flux", out);
    }
    fn onsager_matrix(&self, p: &Point<D>, out: &mut [f64]) {
        self.model.onsager_matrix(p, out);
        self.hit("onsager_matrix", out);
    }
    fn density(&self, p: &Point<D>) -> f64 {
        self.hit_scalar("density", self.model.density(p))
    }
    fn viscosity(&self, p: &Point<D>) -> f64 {
        self.hit_scalar("viscosity", self.model.viscosity(p))
    }
    fn capillary_forcing(&self, p: &Point<D>, form: ForcingForm) -> [f64; D] {
        let mut r = self.model.capillary_forcing(p, form);
        self.hit("capillary_forcing", &mut r);
        r
    }
}

/// Accumulates one floor-aware comparison over outputs and states.
struct Tally {
    name: String,
    rtol: f64,
    /// `(output, state, a, b)`.
    rows: Vec<(usize, usize, f64, f64)>,
    /// Extra absolute floor (the rounding of a finite difference).
    floor: f64,
}

impl Tally {
    fn new(name: impl Into<String>, rtol: f64) -> Self {
        Tally {
            name: name.into(),
            rtol,
            rows: Vec::new(),
            floor: 0.0,
        }
    }
    fn push(&mut self, output: usize, state: usize, a: f64, b: f64) {
        self.rows.push((output, state, a, b));
    }
    fn finish(
        self,
        describe: &dyn Fn(usize) -> String,
        output_name: &dyn Fn(usize) -> String,
    ) -> Comparison {
        let outputs = self.rows.iter().map(|r| r.0 + 1).max().unwrap_or(0);
        let mut scale = vec![0.0f64; outputs];
        for &(o, _, _, b) in &self.rows {
            if b.is_finite() {
                scale[o] = scale[o].max(b.abs());
            }
        }
        let mut worst_ratio = 0.0f64;
        let mut worst_relative = 0.0f64;
        let mut worst_at = String::new();
        for &(o, s, a, b) in &self.rows {
            let atol = self.rtol * scale[o] + self.floor;
            let tol = atol + self.rtol * b.abs();
            let err = (a - b).abs();
            let ratio = if a == b {
                0.0
            } else if err.is_nan() || tol == 0.0 {
                f64::INFINITY
            } else {
                err / tol
            };
            if b.abs() > atol && err.is_finite() {
                worst_relative = worst_relative.max(err / b.abs());
            }
            if ratio > worst_ratio || (ratio.is_nan() && !worst_ratio.is_nan()) {
                worst_ratio = ratio;
                worst_at = format!(
                    "{}: emitted {a:e}, expected {b:e} at {}",
                    output_name(o),
                    describe(s)
                );
            }
        }
        Comparison {
            name: self.name,
            rtol: self.rtol,
            worst_ratio,
            worst_relative,
            worst_at,
            pass: worst_ratio <= 1.0,
        }
    }
}

/// Agreement of simplified and unsimplified kernels (rounding of reordered
/// arithmetic only).
const TWIN_RTOL: f64 = 1e-9;
/// Agreement of a kernel with a fourth-order (Richardson) central difference.
const FD_RTOL: f64 = 1e-6;
/// Agreement of two assemblies of the same emitted pieces.
const ASSEMBLY_RTOL: f64 = 1e-10;
/// Interior margin of open domain ends, as a fraction of the width.
const MARGIN: f64 = 1e-2;
/// Relative step of the finite differences.
const FD_STEP: f64 = 1e-4;

/// Run every check of the module documentation on `model` against `reference` at
/// `states` seeded states of `domain`; `fault` perturbs one emitted kernel output.
pub fn verify<const D: usize>(
    model: &impl Model<D>,
    reference: &impl Reference<D>,
    domain: &[Bound],
    states: usize,
    seed: u64,
    fault: Option<Fault>,
) -> VerifyReport {
    let fast = Faulty { model, fault };
    let info = model.info();
    let n = info.fields.len();
    let ranges = Ranges::new(info, domain, MARGIN);
    let mut rng = Stream(seed);

    // ℓ = √(K/B): K the largest ∂(∂f/∂∇ψ_k)/∂(∇ψ_k) and B the largest ∂²f/∂ψ_k² at
    // a first seeded state, so gradients ~ range/ℓ weigh like the bulk.
    let first = draw_values(&mut rng, info, domain, &ranges, MARGIN);
    let length_scale = length_scale(&fast, &first, &ranges);

    let sampled: Vec<State<D>> = (0..states.max(1))
        .map(|_| {
            let value = draw_values(&mut rng, info, domain, &ranges, MARGIN);
            let grad: Vec<[f64; D]> = (0..n)
                .map(|k| std::array::from_fn(|_| rng.signed() * ranges.width(k) / length_scale))
                .collect();
            let mut local = vec![0.0; n];
            let probe = State {
                value: value.clone(),
                grad: grad.clone(),
                potential: vec![0.0; n],
                grad_potential: vec![[0.0; D]; n],
                coord: [0.5; D],
            };
            fast.local_potential(&probe.point(), &mut local);
            let mu_scale: Vec<f64> = local.iter().map(|m| m.abs().max(1.0)).collect();
            State {
                value,
                grad,
                potential: (0..n).map(|k| rng.signed() * mu_scale[k]).collect(),
                grad_potential: (0..n)
                    .map(|k| std::array::from_fn(|_| rng.signed() * mu_scale[k] / length_scale))
                    .collect(),
                coord: std::array::from_fn(|_| 0.1 + rng.unit()),
            }
        })
        .collect();
    let describe = |s: usize| sampled[s].describe(info);
    let field_name = |k: usize| info.fields[k].name.to_string();
    let vec_name = |i: usize| format!("{}[{}]", info.fields[i / D].name, i % D);
    let pair_name =
        |i: usize| format!("[{}, {}]", info.fields[i / n].name, info.fields[i % n].name);
    let scalar_name = |_: usize| String::new();

    let mut comparisons = Vec::new();
    comparisons.extend(twin_comparisons(
        &fast,
        reference,
        &sampled,
        &describe,
        &field_name,
        &vec_name,
        &pair_name,
        &scalar_name,
    ));
    comparisons.extend(derivative_comparisons(
        &fast,
        &sampled,
        &ranges,
        length_scale,
        &describe,
        &field_name,
        &vec_name,
    ));
    comparisons.extend(onsager_comparisons(
        &fast, reference, &sampled, &describe, &vec_name, &pair_name,
    ));

    let grid = Grid::new(&fast, domain, &ranges, length_scale, &mut rng);
    let taylor = grid.taylor(&fast, &ranges, &mut rng);
    let dissipation = grid.dissipation(&fast);

    VerifyReport {
        model: info.name,
        states: sampled.len(),
        seed,
        length_scale,
        fault,
        comparisons,
        taylor,
        dissipation,
    }
}

fn length_scale<const D: usize>(model: &impl Model<D>, centre: &[f64], ranges: &Ranges) -> f64 {
    let n = centre.len();
    let zero_grad = vec![[0.0; D]; n];
    let zeros = vec![0.0; n];
    let point = |value: &[f64], grad: &[[f64; D]]| -> (Vec<f64>, Vec<[f64; D]>) {
        let p = Point {
            value,
            grad,
            potential: &zeros,
            grad_potential: &zero_grad,
            coord: [0.5; D],
        };
        let mut local = vec![0.0; n];
        let mut flux = vec![[0.0; D]; n];
        model.local_potential(&p, &mut local);
        model.gradient_flux(&p, &mut flux);
        (local, flux)
    };
    let mut k_max = 0.0f64;
    let mut b_max = 0.0f64;
    for k in 0..n {
        let h = FD_STEP * ranges.width(k);
        let (mut up, mut down) = (centre.to_vec(), centre.to_vec());
        up[k] += h;
        down[k] -= h;
        let b = (point(&up, &zero_grad).0[k] - point(&down, &zero_grad).0[k]) / (2.0 * h);
        b_max = b_max.max(b.abs());
        let mut g = zero_grad.clone();
        g[k][0] = 1.0;
        let gk = point(centre, &g).1[k][0] - point(centre, &zero_grad).1[k][0];
        k_max = k_max.max(gk.abs());
    }
    if k_max > 0.0 && b_max > 0.0 && (k_max / b_max).is_finite() {
        (k_max / b_max).sqrt()
    } else {
        1.0
    }
}

/// Every emitted kernel against the reference twin.
#[allow(clippy::too_many_arguments)]
fn twin_comparisons<const D: usize>(
    fast: &impl Model<D>,
    slow: &impl Model<D>,
    states: &[State<D>],
    describe: &dyn Fn(usize) -> String,
    field_name: &dyn Fn(usize) -> String,
    vec_name: &dyn Fn(usize) -> String,
    pair_name: &dyn Fn(usize) -> String,
    scalar_name: &dyn Fn(usize) -> String,
) -> Vec<Comparison> {
    let n = fast.info().fields.len();
    let compare = |name: &str,
                   out_name: &dyn Fn(usize) -> String,
                   eval: &dyn Fn(&dyn Model<D>, &Point<D>) -> Vec<f64>| {
        let mut t = Tally::new(format!("{name} = reference twin"), TWIN_RTOL);
        for (s, st) in states.iter().enumerate() {
            let p = st.point();
            let a = eval(fast, &p);
            let b = eval(slow, &p);
            for (o, (a, b)) in a.into_iter().zip(b).enumerate() {
                t.push(o, s, a, b);
            }
        }
        t.finish(describe, out_name)
    };
    let cells = |m: &dyn Model<D>, p: &Point<D>, f: fn(&dyn Model<D>, &Point<D>, &mut [f64])| {
        let mut o = vec![0.0; n];
        f(m, p, &mut o);
        o
    };
    let faces =
        |m: &dyn Model<D>, p: &Point<D>, f: fn(&dyn Model<D>, &Point<D>, &mut [[f64; D]])| {
            let mut o = vec![[0.0; D]; n];
            f(m, p, &mut o);
            o.into_iter().flatten().collect::<Vec<f64>>()
        };
    vec![
        compare("bulk_energy", scalar_name, &|m, p| vec![m.bulk_energy(p)]),
        compare("energy_density", scalar_name, &|m, p| {
            vec![m.energy_density(p)]
        }),
        compare("local_potential", field_name, &|m, p| {
            cells(m, p, |m, p, o| m.local_potential(p, o))
        }),
        compare("gradient_flux", vec_name, &|m, p| {
            faces(m, p, |m, p, o| m.gradient_flux(p, o))
        }),
        compare("allen_cahn_mobility", field_name, &|m, p| {
            cells(m, p, |m, p, o| m.allen_cahn_mobility(p, o))
        }),
        compare("conserved_flux", vec_name, &|m, p| {
            faces(m, p, |m, p, o| m.conserved_flux(p, o))
        }),
        compare("onsager_matrix", pair_name, &|m, p| {
            let mut o = vec![0.0; n * n];
            m.onsager_matrix(p, &mut o);
            o
        }),
        compare("density", scalar_name, &|m, p| vec![m.density(p)]),
        compare("viscosity", scalar_name, &|m, p| vec![m.viscosity(p)]),
        compare(
            "capillary_forcing (−Σ ψ ∇μ)",
            &scalar_axis,
            &|m, p| m.capillary_forcing(p, ForcingForm::PhiGradMu).to_vec(),
        ),
        compare("capillary_forcing (Σ μ ∇ψ)", &scalar_axis, &|m, p| {
            m.capillary_forcing(p, ForcingForm::MuGradPhi).to_vec()
        }),
    ]
}

fn scalar_axis(a: usize) -> String {
    format!("axis {a}")
}

/// The fourth-order central difference `(8[g(h) − g(−h)] − [g(2h) − g(−2h)]) / 12h`.
fn richardson(g: &dyn Fn(f64) -> f64, h: f64) -> f64 {
    (8.0 * (g(h) - g(-h)) - (g(2.0 * h) - g(-2.0 * h))) / (12.0 * h)
}

/// ∂f/∂ψ and ∂f/∂∇ψ against differences of the emitted energy density.
fn derivative_comparisons<const D: usize>(
    model: &impl Model<D>,
    states: &[State<D>],
    ranges: &Ranges,
    length_scale: f64,
    describe: &dyn Fn(usize) -> String,
    field_name: &dyn Fn(usize) -> String,
    vec_name: &dyn Fn(usize) -> String,
) -> Vec<Comparison> {
    let n = model.info().fields.len();
    let mut local = Tally::new("∂f/∂ψ = finite differences of f", FD_RTOL);
    let mut flux = Tally::new("∂f/∂∇ψ = finite differences of f", FD_RTOL);
    let mut f_max = 0.0f64;
    let mut h_min = f64::INFINITY;
    for (s, st) in states.iter().enumerate() {
        let p = st.point();
        f_max = f_max.max(model.energy_density(&p).abs());
        let mut mu = vec![0.0; n];
        model.local_potential(&p, &mut mu);
        let mut g = vec![[0.0; D]; n];
        model.gradient_flux(&p, &mut g);
        for k in 0..n {
            let h = FD_STEP * ranges.width(k);
            h_min = h_min.min(h);
            let at = |d: f64| {
                let mut q = st.clone();
                q.value[k] += d;
                model.energy_density(&q.point())
            };
            local.push(k, s, mu[k], richardson(&at, h));
            for (a, &g_ka) in g[k].iter().enumerate() {
                let hg = FD_STEP * ranges.width(k) / length_scale;
                let at = |d: f64| {
                    let mut q = st.clone();
                    q.grad[k][a] += d;
                    model.energy_density(&q.point())
                };
                flux.push(k * D + a, s, g_ka, richardson(&at, hg));
            }
        }
    }
    // Rounding of a difference quotient: a few ulps of f over the step.
    local.floor = 64.0 * f64::EPSILON * f_max / h_min;
    flux.floor = 64.0 * f64::EPSILON * f_max * length_scale / h_min;
    vec![
        local.finish(describe, field_name),
        flux.finish(describe, vec_name),
    ]
}

/// The conserved fluxes against −s L ∇μ, and L symmetric and positive semi-definite.
fn onsager_comparisons<const D: usize>(
    model: &impl Model<D>,
    reference: &impl Reference<D>,
    states: &[State<D>],
    describe: &dyn Fn(usize) -> String,
    vec_name: &dyn Fn(usize) -> String,
    pair_name: &dyn Fn(usize) -> String,
) -> Vec<Comparison> {
    let n = model.info().fields.len();
    let mut flux = Tally::new("conserved flux = −s L ∇μ", ASSEMBLY_RTOL);
    let mut symmetry = Tally::new("L symmetric", ASSEMBLY_RTOL);
    let mut psd = Tally::new("L positive semi-definite (λ_min ≥ 0)", ASSEMBLY_RTOL);
    for (s, st) in states.iter().enumerate() {
        let p = st.point();
        let mut l = vec![0.0; n * n];
        model.onsager_matrix(&p, &mut l);
        let mut rate = vec![0.0; n];
        reference.rate_factor(&p, &mut rate);
        let mut j = vec![[0.0; D]; n];
        model.conserved_flux(&p, &mut j);
        for k in 0..n {
            for (a, &j_ka) in j[k].iter().enumerate() {
                let assembled: f64 = -rate[k]
                    * (0..n)
                        .map(|m| l[k * n + m] * st.grad_potential[m][a])
                        .sum::<f64>();
                flux.push(k * D + a, s, j_ka, assembled);
            }
            for m in 0..n {
                symmetry.push(k * n + m, s, l[k * n + m], l[m * n + k]);
            }
        }
        let eigen = symmetric_eigenvalues(&l, n);
        let scale = eigen.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        let min = eigen.iter().copied().fold(f64::INFINITY, f64::min);
        // λ_min compared with max(λ_min, 0), against the scale of the spectrum.
        psd.floor = psd.floor.max(ASSEMBLY_RTOL * scale);
        psd.push(0, s, min, min.max(0.0));
    }
    vec![
        flux.finish(describe, vec_name),
        symmetry.finish(describe, pair_name),
        psd.finish(describe, &|_| "λ_min".to_string()),
    ]
}

/// The eigenvalues of the symmetric part `(A + Aᵀ)/2` of the n×n row-major
/// matrix `a`, ascending (nalgebra's `SymmetricEigen`: Householder
/// tridiagonalisation and implicit QR); all NaN when an entry is not finite or
/// the iteration does not converge.
pub fn symmetric_eigenvalues(a: &[f64], n: usize) -> Vec<f64> {
    if a[..n * n].iter().any(|v| !v.is_finite()) {
        return vec![f64::NAN; n];
    }
    let sym = nalgebra::DMatrix::from_fn(n, n, |i, j| 0.5 * (a[i * n + j] + a[j * n + i]));
    match nalgebra::SymmetricEigen::try_new(sym, f64::EPSILON, 10_000) {
        Some(eigen) => {
            let mut values: Vec<f64> = eigen.eigenvalues.iter().copied().collect();
            values.sort_by(f64::total_cmp);
            values
        }
        None => vec![f64::NAN; n],
    }
}

/// Cells per axis of the periodic Taylor grid.
const GRID: usize = 6;

/// A small periodic random field on a uniform grid of spacing ℓ.
struct Grid<const D: usize> {
    h: f64,
    cells: usize,
    /// `value[c][k]`.
    value: Vec<Vec<f64>>,
}

impl<const D: usize> Grid<D> {
    fn new(
        model: &impl Model<D>,
        domain: &[Bound],
        ranges: &Ranges,
        h: f64,
        rng: &mut Stream,
    ) -> Self {
        let info = model.info();
        let cells = GRID.pow(D as u32);
        // Values in the middle 80 % of each range, so ψ + εv stays inside.
        let inner = Ranges {
            lo: (0..info.fields.len())
                .map(|k| ranges.lo[k] + 0.1 * ranges.width(k))
                .collect(),
            hi: (0..info.fields.len())
                .map(|k| ranges.hi[k] - 0.1 * ranges.width(k))
                .collect(),
        };
        let value = (0..cells)
            .map(|_| draw_values(rng, info, domain, &inner, 0.1))
            .collect();
        Grid { h, cells, value }
    }
    fn neighbour(&self, c: usize, axis: usize, step: isize) -> usize {
        let stride = GRID.pow(axis as u32);
        let i = (c / stride) % GRID;
        let j = (i as isize + step).rem_euclid(GRID as isize) as usize;
        c - i * stride + j * stride
    }
    fn volume(&self) -> f64 {
        self.h.powi(D as i32)
    }
    /// ∇_h ψ at cell `c`, central differences.
    fn gradient(&self, value: &[Vec<f64>], c: usize) -> Vec<[f64; D]> {
        let n = value[c].len();
        (0..n)
            .map(|k| {
                std::array::from_fn(|a| {
                    (value[self.neighbour(c, a, 1)][k] - value[self.neighbour(c, a, -1)][k])
                        / (2.0 * self.h)
                })
            })
            .collect()
    }
    fn point_at<'a>(
        value: &'a [f64],
        grad: &'a [[f64; D]],
        zeros: &'a [f64],
        zero_grad: &'a [[f64; D]],
    ) -> Point<'a, D> {
        Point {
            value,
            grad,
            potential: zeros,
            grad_potential: zero_grad,
            coord: [0.5; D],
        }
    }
    /// `E = Σ_c h^D f(ψ_c, ∇_h ψ_c)` and its magnitude `Σ_c h^D |f|`.
    fn energy(&self, model: &impl Model<D>, value: &[Vec<f64>]) -> (f64, f64) {
        let n = value[0].len();
        let (zeros, zero_grad) = (vec![0.0; n], vec![[0.0; D]; n]);
        let mut e = 0.0;
        let mut magnitude = 0.0;
        for c in 0..self.cells {
            let g = self.gradient(value, c);
            let f = model.energy_density(&Self::point_at(&value[c], &g, &zeros, &zero_grad));
            e += self.volume() * f;
            magnitude += self.volume() * f.abs();
        }
        (e, magnitude)
    }
    /// `μ_c = [∂f/∂ψ − ∇_h·(∂f/∂∇ψ)]_c`, so that `∂E/∂ψ_c = h^D μ_c`.
    fn potential(&self, model: &impl Model<D>, value: &[Vec<f64>]) -> Vec<Vec<f64>> {
        let n = value[0].len();
        let (zeros, zero_grad) = (vec![0.0; n], vec![[0.0; D]; n]);
        let mut local = vec![vec![0.0; n]; self.cells];
        let mut flux = vec![vec![[0.0; D]; n]; self.cells];
        for c in 0..self.cells {
            let g = self.gradient(value, c);
            let p = Self::point_at(&value[c], &g, &zeros, &zero_grad);
            model.local_potential(&p, &mut local[c]);
            model.gradient_flux(&p, &mut flux[c]);
        }
        (0..self.cells)
            .map(|c| {
                (0..n)
                    .map(|k| {
                        let div: f64 = (0..D)
                            .map(|a| {
                                (flux[self.neighbour(c, a, 1)][k][a]
                                    - flux[self.neighbour(c, a, -1)][k][a])
                                    / (2.0 * self.h)
                            })
                            .sum();
                        local[c][k] - div
                    })
                    .collect()
            })
            .collect()
    }
    fn taylor(&self, model: &impl Model<D>, ranges: &Ranges, rng: &mut Stream) -> Taylor {
        let n = self.value[0].len();
        let direction: Vec<Vec<f64>> = (0..self.cells)
            .map(|_| {
                (0..n)
                    .map(|k| 0.01 * ranges.width(k) * rng.signed())
                    .collect()
            })
            .collect();
        let (e0, magnitude) = self.energy(model, &self.value);
        let mu = self.potential(model, &self.value);
        let slope_term: f64 = (0..self.cells)
            .map(|c| {
                (0..n)
                    .map(|k| self.volume() * mu[c][k] * direction[c][k])
                    .sum::<f64>()
            })
            .sum();
        // Rounding of E: a few ulps of Σ h^D |f| per evaluation.
        let floor = 1e3 * f64::EPSILON * magnitude;
        let mut steps = Vec::new();
        let mut remainders: Vec<f64> = Vec::new();
        let mut slopes = Vec::new();
        for j in 0..12 {
            let eps = 0.5f64.powi(j);
            let moved: Vec<Vec<f64>> = (0..self.cells)
                .map(|c| {
                    (0..n)
                        .map(|k| self.value[c][k] + eps * direction[c][k])
                        .collect()
                })
                .collect();
            let (e1, _) = self.energy(model, &moved);
            let r = (e1 - e0 - eps * slope_term).abs();
            if r < floor {
                break;
            }
            if let Some(&prev) = remainders.last() {
                let prev: f64 = prev;
                slopes.push((prev / r).log2());
            }
            steps.push(eps);
            remainders.push(r);
        }
        let pass = slopes.len() >= 2
            && slopes[slopes.len() - 2..]
                .iter()
                .all(|s| (s - 2.0).abs() <= 0.1);
        Taylor {
            steps,
            remainders,
            slopes,
            pass,
        }
    }
    fn dissipation(&self, model: &impl Model<D>) -> Dissipation {
        let info = model.info();
        let n = info.fields.len();
        let h = self.h;
        let mu = self.potential(model, &self.value);
        let zeros = vec![0.0; n];
        let zero_grad = vec![[0.0; D]; n];
        let mut rate = vec![vec![0.0; n]; self.cells];
        // Allen–Cahn: ψ̇ = −M μ at cells.
        for c in 0..self.cells {
            let g = self.gradient(&self.value, c);
            let mut m = vec![0.0; n];
            model.allen_cahn_mobility(
                &Self::point_at(&self.value[c], &g, &zeros, &zero_grad),
                &mut m,
            );
            for k in 0..n {
                if info.fields[k].kind == FieldKind::Phase {
                    rate[c][k] = -m[k] * mu[c][k];
                }
            }
        }
        // Conserved: ψ̇ = −∇_h·(s J) with the face flux from the face mean state and
        // the normal difference of μ (tangential components 0: only the normal
        // flux enters the divergence).
        for c in 0..self.cells {
            for a in 0..D {
                let e = self.neighbour(c, a, 1);
                let value: Vec<f64> = (0..n)
                    .map(|k| 0.5 * (self.value[c][k] + self.value[e][k]))
                    .collect();
                let mut grad = vec![[0.0; D]; n];
                let mut grad_mu = vec![[0.0; D]; n];
                let mut potential = vec![0.0; n];
                for k in 0..n {
                    grad[k][a] = (self.value[e][k] - self.value[c][k]) / h;
                    grad_mu[k][a] = (mu[e][k] - mu[c][k]) / h;
                    potential[k] = 0.5 * (mu[c][k] + mu[e][k]);
                }
                let p = Point {
                    value: &value,
                    grad: &grad,
                    potential: &potential,
                    grad_potential: &grad_mu,
                    coord: [0.5; D],
                };
                let mut j = vec![[0.0; D]; n];
                model.conserved_flux(&p, &mut j);
                for k in 0..n {
                    if info.fields[k].kind == FieldKind::Species {
                        rate[c][k] -= j[k][a] / h;
                        rate[e][k] += j[k][a] / h;
                    }
                }
            }
        }
        let v = self.volume();
        let part = |kind: FieldKind| -> (f64, f64) {
            let mut sum = 0.0;
            let mut magnitude = 0.0;
            for c in 0..self.cells {
                for k in 0..n {
                    if info.fields[k].kind == kind {
                        sum += v * mu[c][k] * rate[c][k];
                        magnitude += v * (mu[c][k] * rate[c][k]).abs();
                    }
                }
            }
            (sum, magnitude)
        };
        let (de_ac, mag_ac) = part(FieldKind::Phase);
        let (de_cons, mag_cons) = part(FieldKind::Species);
        let mut mass_drift = 0.0f64;
        for (k, field) in info.fields.iter().enumerate().take(n) {
            if field.kind == FieldKind::Species {
                let total: f64 = (0..self.cells).map(|c| rate[c][k]).sum();
                let magnitude: f64 = (0..self.cells).map(|c| rate[c][k].abs()).sum();
                if magnitude > 0.0 {
                    mass_drift = mass_drift.max(total.abs() / magnitude);
                }
            }
        }
        // Δt moves the fastest field by 1e-4 of its range.
        let ranges: Vec<f64> = (0..n)
            .map(|k| {
                let (lo, hi) = (0..self.cells).fold((f64::INFINITY, f64::NEG_INFINITY), |m, c| {
                    (m.0.min(self.value[c][k]), m.1.max(self.value[c][k]))
                });
                (hi - lo).max(f64::MIN_POSITIVE)
            })
            .collect();
        let speed = (0..self.cells)
            .flat_map(|c| (0..n).map(move |k| (c, k)))
            .map(|(c, k)| rate[c][k].abs() / ranges[k])
            .fold(0.0f64, f64::max);
        let dt = if speed > 0.0 { 1e-4 / speed } else { 0.0 };
        let stepped: Vec<Vec<f64>> = (0..self.cells)
            .map(|c| (0..n).map(|k| self.value[c][k] + dt * rate[c][k]).collect())
            .collect();
        let (e0, magnitude) = self.energy(model, &self.value);
        let (e1, _) = self.energy(model, &stepped);
        let delta_e = e1 - e0;
        let predicted = dt * (de_ac + de_cons);
        let rounding = 1e3 * f64::EPSILON * magnitude;
        let pass = de_ac <= 1e-12 * mag_ac
            && de_cons <= 1e-12 * mag_cons
            && delta_e <= rounding
            && (delta_e - predicted).abs() <= 1e-2 * predicted.abs() + rounding
            && mass_drift <= 1e-12;
        Dissipation {
            de_dt_allen_cahn: de_ac,
            de_dt_conserved: de_cons,
            dt,
            delta_e,
            predicted,
            mass_drift,
            pass,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn eigenvalues_of_symmetric_matrices() {
        let mut e = symmetric_eigenvalues(&[2.0, 1.0, 1.0, 2.0], 2);
        e.sort_by(f64::total_cmp);
        assert!((e[0] - 1.0).abs() < 1e-14 && (e[1] - 3.0).abs() < 1e-14);
        let mut e = symmetric_eigenvalues(&[1.0, 2.0, 0.0, 2.0, 1.0, 0.0, 0.0, 0.0, 5.0], 3);
        e.sort_by(f64::total_cmp);
        for (a, b) in e.iter().zip([-1.0, 3.0, 5.0]) {
            assert!((a - b).abs() < 1e-13, "{a} vs {b}");
        }
    }

    #[test]
    fn richardson_difference_is_fourth_order() {
        let g = |x: f64| (1.0 + x).ln();
        let e1 = (richardson(&g, 1e-2) - 1.0).abs();
        let e2 = (richardson(&g, 5e-3) - 1.0).abs();
        assert!((e1 / e2).log2() > 3.8, "{e1} {e2}");
    }

    #[test]
    fn floor_aware_tally_judges_against_the_output_scale() {
        let mut t = Tally::new("t", 1e-6);
        t.push(0, 0, 1.0, 1.0 + 1e-7);
        t.push(0, 1, 1e-9, 0.0);
        let c = t.finish(&|_| String::new(), &|_| String::new());
        assert!(c.pass, "{c:?}");
        let mut t = Tally::new("t", 1e-6);
        t.push(0, 0, 1.0, 1.0 + 1e-5);
        assert!(!t.finish(&|_| String::new(), &|_| String::new()).pass);
    }
}
