//! Block sweeps: the finite-volume right-hand side of a 2D model on one block's
//! interior, as straight loops over rows with constant strides, emitted from the
//! compiled point kernels. With face values `ψ_f = (ψ_lo + ψ_hi)/2`, normal face
//! gradients `(ψ_hi − ψ_lo)/Δx`, transverse face gradients the mean of the two
//! centred cell gradients `(ψ_{c+e} − ψ_{c−e})/(2Δx)`, and the metric of
//! `SweepBlock` (`V`, `A` per cell and face),
//!
//! ```text
//! μ_k      = ∂f/∂ψ_k − (1/V) Σ_faces ±A (∂f/∂∇ψ_k)·n
//! ∂ψ_k/∂t  = −M_k μ_k − (1/V) Σ_faces ±A J_k·n
//! ```
//!
//! the same operations in the same order as the runtime's point-kernel path, so a
//! sweep equals it to the sign of a zero. Each row is three loops: the `n + 1`
//! faces normal to axis 0 into a row buffer, the `n` faces normal to axis 1 above
//! the row into a second buffer (the faces below are the previous row's, kept), and
//! the `n` cells, each face flux evaluated once and every expensive subexpression of
//! a kernel (a logarithm of a mole fraction) once per cell or face for all fields.
//! The field count, which outputs each face needs (the normal component only; the
//! kernels are pruned to it) and the geometry (a const parameter, the metric read
//! from per-index arrays hoisted out of the cell loops) are fixed at compile time.
//! A model without conserved fields gets one fused sweep that keeps `μ` in
//! registers; a model with conserved fields two, with the runtime filling the
//! ghosts of `μ` between them (the conserved flux needs `μ` at the neighbours).
//! The model reports which ghost cells of ψ and of μ its loops read
//! (`sweep_reach`: the layers and whether the ring's corners, from every row read
//! and loop range emitted), so the runtime fills only those. On x86-64 each sweep
//! is compiled twice, the second time with AVX2 enabled (four f64 lanes per
//! instruction instead of SSE2's two), and the processor's run-time features choose
//! (`wide_simd`); no fused multiply–add is enabled, so both give the same bits.

use std::cell::RefCell;
use std::collections::HashMap;
use std::fmt;

use proc_macro2::{Ident, Literal, TokenStream};
use quote::{format_ident, quote};

use crate::cse::{Leaf, Operand, Program};
use crate::emit::{emit_program, f64_literal};
use crate::expr::Name;
use crate::model::{potential_name, FieldKind, LinearConstraint, ModelSpec};
use crate::pipeline::Compiled;
use crate::schedule::{renumber, renumber_stmt};

/// Why no sweep is emitted.
#[derive(Clone, Debug, PartialEq)]
pub enum SweepError {
    /// Sweeps are emitted for 2D derivations only (1D and 3D use the point path).
    Dimension(usize),
    /// A kernel the sweep is built from is missing from the compiled bundle.
    MissingKernel(&'static str),
}

impl fmt::Display for SweepError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            SweepError::Dimension(d) => write!(f, "block sweeps are emitted in 2D only, not {d}D"),
            SweepError::MissingKernel(k) => write!(f, "no compiled kernel `{k}`"),
        }
    }
}

impl std::error::Error for SweepError {}

/// The program computing only `keep` of `p`'s outputs (in that order), without the
/// statements none of them reads; every kept statement is the same operation on
/// the same operands, so each kept output is the same f64 bit for bit.
pub fn prune(p: &Program, keep: &[usize]) -> Program {
    let mut live = vec![false; p.stmts.len()];
    let mark = |o: &Operand, live: &mut Vec<bool>| {
        if let Operand::Stmt(i) = o {
            live[*i] = true;
        }
    };
    for &k in keep {
        mark(&p.outputs[k], &mut live);
    }
    for i in (0..p.stmts.len()).rev() {
        if live[i] {
            for o in p.stmts[i].operands() {
                mark(o, &mut live);
            }
        }
    }
    let mut new_index = vec![usize::MAX; p.stmts.len()];
    let mut stmts = Vec::new();
    for (i, s) in p.stmts.iter().enumerate() {
        if !live[i] {
            continue;
        }
        let s = renumber_stmt(s, &new_index);
        new_index[i] = stmts.len();
        stmts.push(s);
    }
    let outputs = keep
        .iter()
        .map(|&k| renumber(&p.outputs[k], &new_index))
        .collect();
    Program { stmts, outputs }
}

/// Which values a stencil read takes: the state ψ or the potentials μ.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
enum Array {
    State,
    Potential,
}

/// Where a program is evaluated within a row loop over `i`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Site {
    /// Cell `(i, j)`.
    Cell,
    /// The low face normal to `axis` of cell `(i, j)` (for axis 1, `j` is the
    /// face row `jf`).
    Face(usize),
}

/// The row slices one loop reads: `(array, field, di, dj)` → slice `s{index}`
/// starting at the loop's `base` shifted by `di + dj · row`.
#[derive(Default)]
struct RowReads {
    slices: Vec<(Array, usize, i64, i64)>,
}

impl RowReads {
    fn slice(&mut self, a: Array, k: usize, di: i64, dj: i64) -> Ident {
        let key = (a, k, di, dj);
        let i = match self.slices.iter().position(|s| *s == key) {
            Some(i) => i,
            None => {
                self.slices.push(key);
                self.slices.len() - 1
            }
        };
        format_ident!("s{}", i)
    }

    /// `let sK: &[f64] = &arr_k[base + … ..][..len];` for every slice read.
    fn prelude(&self, len: &TokenStream) -> TokenStream {
        let mut t = TokenStream::new();
        for (i, &(a, k, di, dj)) in self.slices.iter().enumerate() {
            let id = format_ident!("s{}", i);
            let arr = component_ident(a, k);
            let plus_i = Literal::usize_unsuffixed(di.max(0) as usize);
            let minus_i = Literal::usize_unsuffixed((-di).max(0) as usize);
            let plus_j = Literal::usize_unsuffixed(dj.max(0) as usize);
            let minus_j = Literal::usize_unsuffixed((-dj).max(0) as usize);
            t.extend(quote! {
                let #id: &[f64] =
                    &#arr[base + #plus_i + #plus_j * row - #minus_i - #minus_j * row..][..#len];
            });
        }
        t
    }
}

/// The ghost cells the loops of the emitted sweeps read, of the state and of the
/// potentials: `(layers, whether cells outside the interior along both axes)`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
struct Reach {
    width: i64,
    corners: bool,
}

impl Reach {
    /// The reads `reads` of a loop over `i ∈ [0, n + e₀)`, `j ∈ [0, n + e₁)` (a face
    /// loop normal to axis `a` has `e_a = 1`): read `(di, dj)` touches cells
    /// `[di, n − 1 + e₀ + di] × [dj, n − 1 + e₁ + dj]`, so `max(−d, 0)` ghost layers
    /// below and `max(d + e, 0)` above along each axis.
    fn add(&mut self, reads: &RowReads, array: Array, e: (i64, i64)) {
        for &(a, _, di, dj) in &reads.slices {
            if a != array {
                continue;
            }
            let layers = |d: i64, e: i64| (-d).max(d + e).max(0);
            let (li, lj) = (layers(di, e.0), layers(dj, e.1));
            self.width = self.width.max(li).max(lj);
            self.corners |= li > 0 && lj > 0;
        }
    }

    fn tokens(&self) -> TokenStream {
        let width = Literal::usize_unsuffixed(self.width as usize);
        let corners = self.corners;
        quote! {
            ::onsager::__private::GhostReach { width: #width, corners: #corners }
        }
    }
}

fn component_ident(a: Array, k: usize) -> Ident {
    match a {
        Array::State => format_ident!("u_{}", k),
        Array::Potential => format_ident!("m_{}", k),
    }
}

/// How the leaves of the model's kernels resolve: field and potential indices and
/// the constraints of the dependent fields.
struct Fields {
    field: HashMap<Name, usize>,
    potential: HashMap<Name, usize>,
    dependent: HashMap<Name, LinearConstraint>,
}

/// What the cell site binds its potentials to: zero (the local potential, whose
/// point kernel receives none), registers `mu_k` computed in the sweep, or the
/// stored array.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Potentials {
    Zero,
    Registers,
    Stored,
}

/// The tokens of the leaf reads of one program at one site.
struct SiteReads<'a> {
    fields: &'a Fields,
    site: Site,
    potentials: Potentials,
    reads: &'a RefCell<RowReads>,
}

fn unit(axis: usize) -> (i64, i64) {
    if axis == 0 {
        (1, 0)
    } else {
        (0, 1)
    }
}

impl SiteReads<'_> {
    fn at(&self, a: Array, k: usize, di: i64, dj: i64) -> TokenStream {
        let s = self.reads.borrow_mut().slice(a, k, di, dj);
        quote!(#s[i])
    }

    /// The value of component `k` of `a` at the site.
    fn value(&self, a: Array, k: usize) -> TokenStream {
        match self.site {
            Site::Cell => self.at(a, k, 0, 0),
            Site::Face(axis) => {
                let (ei, ej) = unit(axis);
                let lo = self.at(a, k, -ei, -ej);
                let hi = self.at(a, k, 0, 0);
                quote!(0.5 * (#lo + #hi))
            }
        }
    }

    /// The centred gradient along `b` of the cell at `(di, dj)` from the site's cell.
    fn centred(&self, a: Array, k: usize, b: usize, di: i64, dj: i64) -> TokenStream {
        let (ei, ej) = unit(b);
        let p = self.at(a, k, di + ei, dj + ej);
        let q = self.at(a, k, di - ei, dj - ej);
        let h = format_ident!("h{}", b);
        quote!((#p - #q) * #h)
    }

    /// Gradient component `b` of component `k` of `a` at the site.
    fn grad(&self, a: Array, k: usize, b: usize) -> TokenStream {
        match self.site {
            Site::Cell => self.centred(a, k, b, 0, 0),
            Site::Face(axis) => {
                let (ei, ej) = unit(axis);
                if b == axis {
                    let lo = self.at(a, k, -ei, -ej);
                    let hi = self.at(a, k, 0, 0);
                    let inv = format_ident!("inv{}", axis);
                    quote!((#hi - #lo) * #inv)
                } else {
                    let lo = self.centred(a, k, b, -ei, -ej);
                    let hi = self.centred(a, k, b, 0, 0);
                    quote!(0.5 * (#lo + #hi))
                }
            }
        }
    }

    fn coord(&self, c: usize) -> TokenStream {
        let index = |c: usize| if c == 0 { quote!(i) } else { quote!(j) };
        match self.site {
            Site::Face(axis) if axis == c => {
                let f = format_ident!("f{}", c);
                let ix = if c == 0 { quote!(i) } else { quote!(jf) };
                quote!(#f[#ix])
            }
            Site::Cell | Site::Face(_) => {
                let cc = format_ident!("c{}", c);
                let ix = index(c);
                quote!(#cc[#ix])
            }
        }
    }

    fn leaf(&self, l: &Leaf) -> TokenStream {
        let f = self.fields;
        match l {
            Leaf::Param(n) => {
                let id = format_ident!("{}", &**n);
                quote!(self.params.#id)
            }
            Leaf::Coord(c) => self.coord(*c),
            Leaf::Field(n) => {
                if let Some(&k) = f.field.get(n) {
                    self.value(Array::State, k)
                } else if let Some(&k) = f.potential.get(n) {
                    match (self.site, self.potentials) {
                        (_, Potentials::Zero) => quote!(0.0f64),
                        (Site::Cell, Potentials::Registers) => {
                            let id = format_ident!("mu_{}", k);
                            quote!(#id)
                        }
                        (Site::Face(_), Potentials::Registers) | (_, Potentials::Stored) => {
                            self.value(Array::Potential, k)
                        }
                    }
                } else if let Some(c) = f.dependent.get(n) {
                    let c0 = f64_literal(c.constant);
                    let terms = c.terms.iter().map(|(coef, g)| {
                        let v = self.value(Array::State, f.field[g]);
                        let coef = f64_literal(*coef);
                        quote!(+ #coef * #v)
                    });
                    quote!((#c0 #(#terms)*))
                } else {
                    unreachable!("lowering resolves every field name")
                }
            }
            Leaf::Grad(n, b) => {
                if let Some(&k) = f.field.get(n) {
                    self.grad(Array::State, k, *b)
                } else if let Some(&k) = f.potential.get(n) {
                    match self.potentials {
                        // The point path passes zero potential gradients where it
                        // has none (the local potential; rates without conserved
                        // fields).
                        Potentials::Zero | Potentials::Registers => quote!(0.0f64),
                        Potentials::Stored => self.grad(Array::Potential, k, *b),
                    }
                } else {
                    unreachable!(
                        "gradients of dependent fields are lowered through their constraint"
                    )
                }
            }
        }
    }
}

/// A program at a site, `let #name: [f64; m] = { … };`, its row slices joining
/// those of `rows` (every program of one loop reads the same slices).
fn evaluate(
    program: &Program,
    fields: &Fields,
    site: Site,
    potentials: Potentials,
    name: &Ident,
    rows: &RefCell<RowReads>,
) -> TokenStream {
    let reads = SiteReads {
        fields,
        site,
        potentials,
        reads: rows,
    };
    let m = program.outputs.len();
    let body = emit_program(program, &|l| reads.leaf(l), &|i, v| quote!(__r[#i] = #v;));
    let t = quote! {
        let #name: [f64; #m] = {
            let mut __r = [0.0f64; #m];
            #body
            __r
        };
    };
    t
}

fn program<'a>(compiled: &'a Compiled, name: &'static str) -> Result<&'a Program, SweepError> {
    compiled
        .programs
        .iter()
        .find(|(n, _)| n == name)
        .map(|(_, p)| p)
        .ok_or(SweepError::MissingKernel(name))
}

/// Which flux a face loop evaluates.
#[derive(Clone, Copy)]
enum Flux {
    /// `∂f/∂∇ψ` of the fields with gradient energy.
    GradientEnergy,
    /// The conserved flux of the species.
    Conserved,
}

/// The emitter of one model's sweeps.
struct Emitter<'a> {
    fields: Fields,
    n: usize,
    /// Fields with gradient energy, and the conserved fields.
    gradient: Vec<usize>,
    conserved: Vec<usize>,
    compiled: &'a Compiled,
    /// What the loops emitted so far read, `[state, potentials]`.
    reach: RefCell<[Reach; 2]>,
}

impl Emitter<'_> {
    /// Joins the reads of one loop (extent `n + e` along each axis) to the reach.
    fn record(&self, reads: &RowReads, e: (i64, i64)) {
        let mut r = self.reach.borrow_mut();
        r[0].add(reads, Array::State, e);
        r[1].add(reads, Array::Potential, e);
    }

    /// The face-flux loop normal to `axis` of the fields `which` of `flux` into the
    /// row buffers `buf_g` (`A F·n`), for row `j` (axis 0, `n + 1` faces) or face
    /// row `jf` (axis 1, `n` faces).
    fn face_loop(&self, flux: Flux, axis: usize, buf: &str) -> Result<TokenStream, SweepError> {
        let (kernel, which, potentials) = match flux {
            Flux::GradientEnergy => ("gradient_flux", &self.gradient, Potentials::Zero),
            Flux::Conserved => ("conserved_flux", &self.conserved, Potentials::Stored),
        };
        let p = program(self.compiled, kernel)?;
        let keep: Vec<usize> = which.iter().map(|&k| k * 2 + axis).collect();
        let pruned = prune(p, &keep);
        let out = format_ident!("__f");
        let reads = RefCell::new(RowReads::default());
        let eval = evaluate(
            &pruned,
            &self.fields,
            Site::Face(axis),
            potentials,
            &out,
            &reads,
        );
        let reads = reads.into_inner();
        self.record(&reads, unit(axis));
        let (len, base, area) = if axis == 0 {
            (
                quote!(n + 1),
                quote!(first + j * row),
                quote!(if AXI {
                    ::core::primitive::f64::abs(f0[i]) * e1[j]
                } else {
                    e1[j]
                }),
            )
        } else {
            (
                quote!(n),
                quote!(first + jf * row),
                quote!(if AXI { rho[i] } else { e0[i] }),
            )
        };
        let prelude = reads.prelude(&len);
        let bufs: Vec<Ident> = (0..which.len())
            .map(|g| format_ident!("{}_{}", buf, g))
            .collect();
        let stores = bufs
            .iter()
            .enumerate()
            .map(|(g, b)| quote!(#b[i] = area * #out[#g];));
        let cut = bufs.iter().map(|b| quote!(let #b = &mut #b[..#len];));
        // The point path stores a literal zero on walls and the axis.
        let walls = if axis == 0 {
            let lo = bufs.iter().map(|b| quote!(#b[0] = 0.0;));
            let hi = bufs.iter().map(|b| quote!(#b[n] = 0.0;));
            quote! {
                if b.zero_flux[0][0] { #(#lo)* }
                if b.zero_flux[0][1] { #(#hi)* }
            }
        } else {
            TokenStream::new()
        };
        Ok(quote! {
            {
                let base = #base;
                #prelude
                #(#cut)*
                for i in 0..#len {
                    #eval
                    let area: f64 = #area;
                    #(#stores)*
                }
                #walls
            }
        })
    }

    /// Splits `rows` into the per-field row buffers `fx_g` (`n + 1`), `fy_lo_g`,
    /// `fy_hi_g` (`n` each) of `count` fields.
    fn buffers(count: usize) -> TokenStream {
        if count == 0 {
            return TokenStream::new();
        }
        let mut t = quote! {
            rows.clear();
            rows.resize(#count * (3 * n + 1), 0.0);
            let rest: &mut [f64] = &mut rows[..];
        };
        for g in 0..count {
            let (fx, lo, hi) = (
                format_ident!("fx_{}", g),
                format_ident!("fy_lo_{}", g),
                format_ident!("fy_hi_{}", g),
            );
            t.extend(quote! {
                let (#fx, rest) = rest.split_at_mut(n + 1);
                let (mut #lo, rest) = rest.split_at_mut(n);
                let (mut #hi, rest) = rest.split_at_mut(n);
            });
        }
        t.extend(quote!(let _ = rest;));
        t
    }

    /// The common head of a sweep: sizes, metric arrays and component slices.
    fn head(&self, potentials: bool) -> TokenStream {
        let n_fields = self.n;
        let comps = (0..self.n).map(|k| {
            let id = component_ident(Array::State, k);
            quote!(let #id: &[f64] = &u[#k * cells..(#k + 1) * cells];)
        });
        let pots = (0..self.n).filter(|_| potentials).map(|k| {
            let id = component_ident(Array::Potential, k);
            quote!(let #id: &[f64] = &mu[#k * cells..(#k + 1) * cells];)
        });
        quote! {
            let n = b.n;
            let cells = b.cells;
            let first = b.first;
            let row = b.strides[1];
            ::core::debug_assert_eq!(b.strides[0], 1);
            ::core::assert!(u.len() >= #n_fields * cells && out.len() >= #n_fields * cells);
            let (inv0, inv1) = (b.inv_dx[0], b.inv_dx[1]);
            let (h0, h1) = (b.half_inv_dx[0], b.half_inv_dx[1]);
            let e0: &[f64] = &b.extent[0][..n];
            let e1: &[f64] = &b.extent[1][..n];
            let c0: &[f64] = &b.centroid[0][..n];
            let c1: &[f64] = &b.centroid[1][..n];
            let f0: &[f64] = &b.face[0][..n + 1];
            let f1: &[f64] = &b.face[1][..n + 1];
            let rho: &[f64] = if AXI { &b.radial[..n] } else { e0 };
            #(#comps)*
            #(#pots)*
            let _ = (inv0, inv1, h0, h1, c0, c1, f0, f1, rho);
        }
    }

    /// The output component slices `w_k` of `out`.
    fn outputs(&self) -> TokenStream {
        let mut t = quote!(let rest: &mut [f64] = &mut out[..];);
        for k in 0..self.n {
            let w = format_ident!("w_{}", k);
            t.extend(quote!(let (#w, rest) = rest.split_at_mut(cells);));
        }
        t.extend(quote!(let _ = rest;));
        t
    }

    /// The row loop skeleton around `cell_loop` with the face loops of `flux` over
    /// the fields of `count` buffers.
    fn rows(
        &self,
        flux: Flux,
        count: usize,
        cell_loop: TokenStream,
    ) -> Result<TokenStream, SweepError> {
        let buffers = Self::buffers(count);
        if count == 0 {
            return Ok(quote! {
                for j in 0..n {
                    #cell_loop
                }
            });
        }
        let x = self.face_loop(flux, 0, "fx")?;
        let y_lo = self.face_loop(flux, 1, "fy_lo")?;
        let y_hi = self.face_loop(flux, 1, "fy_hi")?;
        let zero = |name: &str| {
            let b = (0..count).map(|g| format_ident!("{}_{}", name, g));
            quote!(#(#b.fill(0.0);)*)
        };
        let (zero_lo, zero_hi) = (zero("fy_lo"), zero("fy_hi"));
        let swaps = (0..count).map(|g| {
            let (lo, hi) = (format_ident!("fy_lo_{}", g), format_ident!("fy_hi_{}", g));
            quote!(::core::mem::swap(&mut #lo, &mut #hi);)
        });
        Ok(quote! {
            #buffers
            {
                let jf = 0usize;
                if b.zero_flux[1][0] { #zero_lo } else { #y_lo }
            }
            for j in 0..n {
                #x
                {
                    let jf = j + 1;
                    if jf == n && b.zero_flux[1][1] { #zero_hi } else { #y_hi }
                }
                #cell_loop
                #(#swaps)*
            }
        })
    }

    /// `div_g = ((F₀(i+1) − F₀(i)) + (F₁(j+1) − F₁(j))) / V` for buffer field `g`.
    fn divergence(g: usize) -> TokenStream {
        let (fx, lo, hi) = (
            format_ident!("fx_{}", g),
            format_ident!("fy_lo_{}", g),
            format_ident!("fy_hi_{}", g),
        );
        quote!(((#fx[i + 1] - #fx[i]) + (#hi[i] - #lo[i])) / vol)
    }

    fn read_buffers(count: usize) -> TokenStream {
        let t = (0..count).map(|g| {
            let (fx, lo, hi) = (
                format_ident!("fx_{}", g),
                format_ident!("fy_lo_{}", g),
                format_ident!("fy_hi_{}", g),
            );
            quote! {
                let #fx: &[f64] = &#fx[..n + 1];
                let #lo: &[f64] = &#lo[..n];
                let #hi: &[f64] = &#hi[..n];
            }
        });
        quote!(#(#t)*)
    }

    /// The potential sweep: `μ` into `out`, or with `fused` the Allen–Cahn rates
    /// `−M μ` (μ in registers) of a model without conserved fields.
    fn potential_sweep(&self, fused: bool) -> Result<TokenStream, SweepError> {
        let reads = RefCell::new(RowReads::default());
        let local = program(self.compiled, "local_potential")?;
        let eval_local = evaluate(
            local,
            &self.fields,
            Site::Cell,
            Potentials::Zero,
            &format_ident!("__l"),
            &reads,
        );
        let mus = (0..self.n).map(|k| {
            let mu = format_ident!("mu_{}", k);
            match self.gradient.iter().position(|&g| g == k) {
                Some(g) => {
                    let div = Self::divergence(g);
                    quote!(let #mu: f64 = __l[#k] - #div;)
                }
                None => quote!(let #mu: f64 = __l[#k];),
            }
        });
        let mus = quote!(#(#mus)*);
        let (eval_mob, writes) = if fused {
            let mob = program(self.compiled, "allen_cahn_mobility")?;
            let t = evaluate(
                mob,
                &self.fields,
                Site::Cell,
                Potentials::Registers,
                &format_ident!("__m"),
                &reads,
            );
            let writes = (0..self.n).map(|k| {
                let (w, mu) = (format_ident!("w_{}", k), format_ident!("mu_{}", k));
                quote!(#w[i] = -__m[#k] * #mu;)
            });
            (t, quote!(#(#writes)*))
        } else {
            let writes = (0..self.n).map(|k| {
                let (w, mu) = (format_ident!("w_{}", k), format_ident!("mu_{}", k));
                quote!(#w[i] = #mu;)
            });
            (TokenStream::new(), quote!(#(#writes)*))
        };
        let reads = reads.into_inner();
        self.record(&reads, (0, 0));
        let prelude = reads.prelude(&quote!(n));
        let cells = quote!(#eval_local #mus #eval_mob #writes);
        self.assemble(
            false,
            Flux::GradientEnergy,
            self.gradient.len(),
            prelude,
            cells,
        )
    }

    /// The rate sweep of a model with conserved fields: `−M μ − ∇·J` into `out`
    /// from the stored potentials `mu` (ghosts filled).
    fn rate_sweep(&self) -> Result<TokenStream, SweepError> {
        let reads = RefCell::new(RowReads::default());
        let mob = program(self.compiled, "allen_cahn_mobility")?;
        let eval_mob = evaluate(
            mob,
            &self.fields,
            Site::Cell,
            Potentials::Stored,
            &format_ident!("__m"),
            &reads,
        );
        let mus: Vec<TokenStream> = (0..self.n)
            .map(|k| {
                let mu = format_ident!("mu_{}", k);
                let at = reads.borrow_mut().slice(Array::Potential, k, 0, 0);
                quote!(let #mu: f64 = #at[i];)
            })
            .collect();
        let writes = (0..self.n).map(|k| {
            let (w, mu) = (format_ident!("w_{}", k), format_ident!("mu_{}", k));
            match self.conserved.iter().position(|&c| c == k) {
                Some(g) => {
                    let div = Self::divergence(g);
                    quote!(#w[i] = -__m[#k] * #mu - #div;)
                }
                None => quote!(#w[i] = -__m[#k] * #mu;),
            }
        });
        let reads = reads.into_inner();
        self.record(&reads, (0, 0));
        let prelude = reads.prelude(&quote!(n));
        let cells = quote!(#eval_mob #(#mus)* #(#writes)*);
        self.assemble(true, Flux::Conserved, self.conserved.len(), prelude, cells)
    }

    /// A sweep's items around the body `cells` of its cell loop: per row, the row
    /// reads `prelude`, the `count` face-flux buffers of `flux` and the output rows
    /// cut to the interior; per cell, the volume `V` (Cartesian `e₀ e₁`,
    /// axisymmetric `ρ e₁`) before `cells`.
    fn assemble(
        &self,
        stored_potentials: bool,
        flux: Flux,
        count: usize,
        prelude: TokenStream,
        cells: TokenStream,
    ) -> Result<TokenStream, SweepError> {
        let read = Self::read_buffers(count);
        let cut = (0..self.n).map(|k| {
            let w = format_ident!("w_{}", k);
            quote!(let #w: &mut [f64] = &mut #w[base..][..n];)
        });
        let cell_loop = quote! {
            {
                let base = first + j * row;
                let e1j = e1[j];
                #prelude
                #read
                #(#cut)*
                for i in 0..n {
                    let vol: f64 = if AXI { rho[i] * e1j } else { e0[i] * e1j };
                    let _ = vol;
                    #cells
                }
            }
        };
        let head = self.head(stored_potentials);
        let outputs = self.outputs();
        let body = self.rows(flux, count, cell_loop)?;
        Ok(quote! {
            #head
            #outputs
            #body
        })
    }
}

/// The block-sweep items of a model's 2D implementation: hidden inherent
/// functions on `ty` (one per sweep, const-generic over the geometry) and the
/// `Model<2>` methods `has_block_sweeps`, `sweep_potentials` and `sweep_rates`
/// that dispatch to them, as `(inherent impl items, trait methods)`.
pub fn sweep_items(
    spec: &ModelSpec,
    compiled: &Compiled,
) -> Result<(TokenStream, TokenStream), SweepError> {
    let d = spec.dim;
    if d != 2 {
        return Err(SweepError::Dimension(d));
    }
    let mut field = HashMap::new();
    let mut potential = HashMap::new();
    let mut conserved = Vec::new();
    for (k, f) in spec.independent().enumerate() {
        field.insert(f.name.clone(), k);
        potential.insert(potential_name(&f.name), k);
        match f.kind {
            FieldKind::Species => conserved.push(k),
            FieldKind::Phase => {}
            FieldKind::Dependent(_) => unreachable!("independent fields only"),
        }
    }
    let dependent = spec
        .fields
        .iter()
        .filter_map(|f| match &f.kind {
            FieldKind::Dependent(c) => Some((f.name.clone(), c.clone())),
            FieldKind::Phase | FieldKind::Species => None,
        })
        .collect();
    let n = field.len();
    // A field has gradient energy when its simplified ∂f/∂∇ψ is not identically 0.
    let gflux = program(compiled, "gradient_flux")?;
    let gradient: Vec<usize> = (0..n)
        .filter(|&k| {
            gflux.outputs[k * d..(k + 1) * d]
                .iter()
                .any(|o| !matches!(o, Operand::Num(v) if *v == 0.0))
        })
        .collect();
    let e = Emitter {
        fields: Fields {
            field,
            potential,
            dependent,
        },
        n,
        gradient,
        conserved,
        compiled,
        reach: RefCell::new([Reach::default(); 2]),
    };
    // The hidden inherent function of one sweep, const-generic over the geometry:
    // `(&self, b, u, <inputs> out, rows)`.
    let sweep_fn = |name: &str, inputs: TokenStream, body: TokenStream| {
        let name = format_ident!("{}", name);
        quote! {
            #[doc(hidden)]
            #[inline(always)]
            #[allow(clippy::all, unused_variables, unused_mut, non_snake_case)]
            fn #name<const AXI: bool>(
                &self,
                b: &::onsager::__private::SweepBlock<2>,
                u: &[f64],
                #inputs
                out: &mut [f64],
                rows: &mut ::std::vec::Vec<f64>,
            ) {
                #body
            }
        }
    };
    // The same sweep compiled a second time with AVX2 enabled (four f64 lanes
    // instead of SSE2's two), chosen at run time where the processor has it. No
    // fused multiply–add is enabled, so both compute the same IEEE operations and
    // give the same bits.
    let wide_fn = |name: &str, inputs: TokenStream, args: TokenStream| {
        let wide = format_ident!("{}_avx2", name);
        let name = format_ident!("{}", name);
        quote! {
            #[doc(hidden)]
            #[cfg(target_arch = "x86_64")]
            #[target_feature(enable = "avx2")]
            #[allow(clippy::all, unused_variables, unused_mut, non_snake_case)]
            unsafe fn #wide<const AXI: bool>(
                &self,
                b: &::onsager::__private::SweepBlock<2>,
                u: &[f64],
                #inputs
                out: &mut [f64],
                rows: &mut ::std::vec::Vec<f64>,
            ) {
                self.#name::<AXI>(b, u, #args out, rows)
            }
        }
    };
    let potentials = e.potential_sweep(false)?;
    let mut inherent = sweep_fn("__onsager_sweep_potentials", TokenStream::new(), potentials);
    inherent.extend(wide_fn(
        "__onsager_sweep_potentials",
        TokenStream::new(),
        TokenStream::new(),
    ));
    // `Self::name::<AXI>(self, args)` for the block's geometry, the AVX2 twin
    // where the processor has it (the `unsafe` call is sound: `wide_simd()` is
    // true only where AVX2 was detected).
    let dispatch = |name: &str, args: TokenStream| {
        let wide = format_ident!("{}_avx2", name);
        let name = format_ident!("{}", name);
        quote! {
            match (b.geometry, ::onsager::__private::wide_simd()) {
                #[cfg(target_arch = "x86_64")]
                (::onsager::__private::Geometry::Cartesian, true) => unsafe {
                    Self::#wide::<false>(self, #args)
                },
                #[cfg(target_arch = "x86_64")]
                (::onsager::__private::Geometry::Axisymmetric, true) => unsafe {
                    Self::#wide::<true>(self, #args)
                },
                (::onsager::__private::Geometry::Cartesian, _) => Self::#name::<false>(self, #args),
                (::onsager::__private::Geometry::Axisymmetric, _) => Self::#name::<true>(self, #args),
            }
        }
    };
    let pot_call = dispatch("__onsager_sweep_potentials", quote!(b, u, mu, rows));
    let rates_body = if e.conserved.is_empty() {
        let fused = e.potential_sweep(true)?;
        inherent.extend(sweep_fn("__onsager_sweep_rates", TokenStream::new(), fused));
        inherent.extend(wide_fn(
            "__onsager_sweep_rates",
            TokenStream::new(),
            TokenStream::new(),
        ));
        let call = dispatch("__onsager_sweep_rates", quote!(b, u, rate, rows));
        // Without conserved fields the rates need no stored μ: the fused sweep
        // recomputes it in registers, bit for bit the stored value.
        quote! {
            let _ = mu;
            #call;
            true
        }
    } else {
        let rates = e.rate_sweep()?;
        inherent.extend(sweep_fn(
            "__onsager_sweep_rates",
            quote!(mu: &[f64],),
            rates,
        ));
        inherent.extend(wide_fn(
            "__onsager_sweep_rates",
            quote!(mu: &[f64],),
            quote!(mu,),
        ));
        let call = dispatch("__onsager_sweep_rates", quote!(b, u, mu, rate, rows));
        quote! {
            match mu {
                ::core::option::Option::Some(mu) => {
                    #call;
                    true
                }
                ::core::option::Option::None => false,
            }
        }
    };
    // Both sweeps are emitted: the reach is that of every loop of either.
    let [state, potential] = *e.reach.borrow();
    let (state, potential) = (state.tokens(), potential.tokens());
    let methods = quote! {
        fn has_block_sweeps(&self) -> bool {
            true
        }
        fn sweep_reach(&self) -> ::onsager::__private::SweepReach {
            ::onsager::__private::SweepReach {
                state: #state,
                potential: #potential,
            }
        }
        fn sweep_potentials(
            &self,
            b: &::onsager::__private::SweepBlock<2>,
            u: &[f64],
            mu: &mut [f64],
            rows: &mut ::std::vec::Vec<f64>,
        ) -> bool {
            #pot_call;
            true
        }
        fn sweep_rates(
            &self,
            b: &::onsager::__private::SweepBlock<2>,
            u: &[f64],
            mu: ::core::option::Option<&[f64]>,
            rate: &mut [f64],
            rows: &mut ::std::vec::Vec<f64>,
        ) -> bool {
            #rates_body
        }
    };
    Ok((inherent, methods))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::cse::straight_line;
    use crate::expr::Expr;

    /// `x²·ln y`, `x² + 3`, `ln y − x`: pruned to outputs 2 and 0, the program
    /// keeps only what they read and gives the same values bit for bit.
    #[test]
    fn pruning_keeps_the_kept_outputs_bit_for_bit_and_drops_the_rest() {
        let (x, y) = (Expr::field("x"), Expr::field("y"));
        let x2 = x.clone().powi(2);
        let ln = y.clone().ln();
        let outputs = [x2.clone() * ln.clone(), x2 + Expr::num(3.0), ln - x];
        let full = straight_line(&outputs);
        let pruned = prune(&full, &[2, 0]);
        assert!(
            pruned.stmts.len() < full.stmts.len(),
            "the `+ 3` is dropped"
        );
        for (xv, yv) in [(0.3, 0.7), (-1.25, 2.5), (4.0, 1e-3)] {
            let leaf = |l: &Leaf| match l {
                Leaf::Field(n) if &**n == "x" => xv,
                Leaf::Field(n) if &**n == "y" => yv,
                other => panic!("unexpected leaf {other:?}"),
            };
            let all = full.eval_with(&leaf);
            let kept = pruned.eval_with(&leaf);
            assert_eq!(kept[0].to_bits(), all[2].to_bits());
            assert_eq!(kept[1].to_bits(), all[0].to_bits());
        }
    }
}
