//! The bandwidth yardstick of the structured block sweeps: the plain kernel of
//! constant-coefficient Cartesian diffusion on one ghosted block,
//! `r = d Σ_a (u_{i+e_a} − 2u_i + u_{i−e_a})/Δx_a²`, and its sweep over many blocks
//! with the next blocks requested ahead; and the STREAM triad `a = b + s c` with the
//! alternating timer that pairs a kernel with it in one run, so both sides of a
//! ratio see nearly the same machine load. `benches/solver_fv.rs` times the kernels
//! against the triad; the generic model-driven path ([`super::operators::rates`])
//! is measured against them, and `onsager bench rhs` times it with the same triad.

use super::operators::for_rows;
use crate::mesh::{BlockData, BlockLayout, IVec};

/// The plain structured kernel of constant-coefficient Cartesian diffusion on one
/// ghosted block, `r = d Σ_a (u_{i+e_a} − 2u_i + u_{i−e_a})/Δx_a²` on the interior,
/// evaluated as `(−2 Σ_a w_a) u_i + Σ_a w_a (u_{i+e_a} + u_{i−e_a})` with
/// `w_a = d/Δx_a²`, the terms added in axis order (the bandwidth reference of the
/// generic path: equal to [`rates`](super::operators::rates) with `f = c²/2`, `J = −d∇μ` on a uniform
/// Cartesian block away from walls). Ghosts of `r` are untouched. Each interior row
/// along axis 0 is one branch-free pass over `2D + 1` contiguous input slices and one
/// output slice of the row's length, so the loop carries no bounds check and
/// vectorises; every cell is read and written once per row.
///
/// # Panics
/// If `u` or `r` is shorter than one component of `layout`.
pub fn diffusion_block<const D: usize>(
    layout: BlockLayout<D>,
    dx: [f64; D],
    d: f64,
    u: &[f64],
    r: &mut [f64],
) {
    diffusion_block_prefetching(layout, dx, d, u, r, None);
}

/// [`diffusion_block`] on component `k` of every block of `u` into `r`, all blocks of
/// cell size `dx`, in slice order. While one block is swept, the lines of the `u` and
/// `r` of the block about [`PREFETCH_BYTES`] further on are requested ahead, spread
/// over the rows: the blocks are separate allocations, and without the hint each
/// block's streams start cold (a single core's bandwidth is bounded by the misses it
/// has in flight).
///
/// # Panics
/// If `u` and `r` differ in length or a block has fewer than `k + 1` components.
pub fn diffusion_blocks<const D: usize>(
    layout: BlockLayout<D>,
    dx: [f64; D],
    d: f64,
    u: &[BlockData<D>],
    r: &mut [BlockData<D>],
    k: usize,
) {
    assert_eq!(u.len(), r.len(), "one output block per input block");
    let block_bytes = 2 * layout.cells_with_ghosts() * std::mem::size_of::<f64>();
    let by = (PREFETCH_BYTES / block_bytes).clamp(1, 8);
    for (i, ub) in u.iter().enumerate() {
        let (done, rest) = r.split_at_mut(i + 1);
        let ahead = u
            .get(i + by)
            .zip(rest.get(by - 1))
            .map(|(un, rn)| (un.component(k).as_ptr(), rn.component(k).as_ptr()));
        let rb = done[i].component_mut(k);
        diffusion_block_prefetching(layout, dx, d, ub.component(k), rb, ahead);
    }
}

/// [`diffusion_block`], requesting the component arrays at `ahead` (each
/// `layout.cells_with_ghosts()` values long) into the cache along the way.
fn diffusion_block_prefetching<const D: usize>(
    layout: BlockLayout<D>,
    dx: [f64; D],
    d: f64,
    u: &[f64],
    r: &mut [f64],
    ahead: Option<(*const f64, *const f64)>,
) {
    let cells = layout.cells_with_ghosts();
    let (u, r) = (&u[..cells], &mut r[..cells]);
    let strides: [usize; D] = std::array::from_fn(|a| layout.stride(a));
    let w: [f64; D] = std::array::from_fn(|a| d / (dx[a] * dx[a]));
    let centre: f64 = -2.0 * w.iter().sum::<f64>();
    // The spans the sweep touches, in bytes: `r` from the first to the last interior
    // cell, `u` one outermost stride beyond on either side (not the outer ghost layers).
    let interior = layout.interior();
    let (first, last) = (
        layout.offset(interior.lo),
        layout.offset(interior.hi - IVec::splat(1)),
    );
    let reach = strides[D - 1];
    let bytes = |o: usize| o * std::mem::size_of::<f64>();
    let r_lines = bytes(first) / CACHE_LINE..bytes(last) / CACHE_LINE + 1;
    let u_lines = bytes(first - reach) / CACHE_LINE..bytes(last + reach) / CACHE_LINE + 1;
    let rows = layout.n.pow(D as u32 - 1);
    let (r_per_row, u_per_row) = (r_lines.len().div_ceil(rows), u_lines.len().div_ceil(rows));
    let mut row = 0;
    for_rows(layout, interior, |o, len| {
        if let Some((nu, nr)) = ahead {
            let spread = |lines: &std::ops::Range<usize>, per_row: usize| {
                let start = lines.start + row * per_row;
                start.min(lines.end)..(start + per_row).min(lines.end)
            };
            for l in spread(&u_lines, u_per_row) {
                prefetch(nu, l * CACHE_LINE);
            }
            for l in spread(&r_lines, r_per_row) {
                prefetch(nr, l * CACHE_LINE);
            }
            row += 1;
        }
        let out = &mut r[o..o + len];
        let uc = &u[o..o + len];
        let up: [&[f64]; D] = std::array::from_fn(|a| &u[o + strides[a]..o + strides[a] + len]);
        let dn: [&[f64]; D] = std::array::from_fn(|a| &u[o - strides[a]..o - strides[a] + len]);
        diffusion_row(out, uc, up, dn, centre, w);
    });
}

/// How far ahead [`diffusion_blocks`] requests blocks, in bytes of `u` and `r`
/// (whole blocks, one to eight): measured on 32² blocks, requests one block ahead
/// recover about half of what two to four blocks do, and the distance stays well
/// inside a 2 MiB second-level cache for large blocks.
const PREFETCH_BYTES: usize = 96 * 1024;

/// Bytes of a cache line of the machines the prefetch distance is laid out for.
const CACHE_LINE: usize = 64;

/// A hint that the line `bytes` past `base` will be read soon; no effect on values.
#[inline(always)]
fn prefetch(base: *const f64, bytes: usize) {
    #[cfg(target_arch = "x86_64")]
    {
        use std::arch::x86_64::{_mm_prefetch, _MM_HINT_T0};
        let p = base.cast::<i8>().wrapping_add(bytes);
        // SAFETY: a prefetch never faults and writes nothing, whatever the address;
        // `wrapping_add` keeps the pointer arithmetic defined.
        unsafe { _mm_prefetch::<_MM_HINT_T0>(p) };
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        let _ = (base, bytes);
    }
}

/// One row of [`diffusion_block`]: `out_j = centre u_j + Σ_a w_a (up_a,j + dn_a,j)`.
/// Specialised for one, two and three axes as zipped iterators (no index, so no
/// bounds check); the same sums in the same order for any `D`.
#[inline(always)]
fn diffusion_row<const D: usize>(
    out: &mut [f64],
    uc: &[f64],
    up: [&[f64]; D],
    dn: [&[f64]; D],
    centre: f64,
    w: [f64; D],
) {
    match D {
        1 => {
            for ((x, c), (e, s)) in out.iter_mut().zip(uc).zip(up[0].iter().zip(dn[0])) {
                *x = centre * c + w[0] * (e + s);
            }
        }
        2 => {
            let (w0, w1) = (w[0], w[1]);
            for ((x, c), ((e0, s0), (e1, s1))) in out
                .iter_mut()
                .zip(uc)
                .zip(up[0].iter().zip(dn[0]).zip(up[1].iter().zip(dn[1])))
            {
                *x = centre * c + w0 * (e0 + s0) + w1 * (e1 + s1);
            }
        }
        3 => {
            let (w0, w1, w2) = (w[0], w[1], w[2]);
            for ((x, c), (((e0, s0), (e1, s1)), (e2, s2))) in out.iter_mut().zip(uc).zip(
                up[0]
                    .iter()
                    .zip(dn[0])
                    .zip(up[1].iter().zip(dn[1]))
                    .zip(up[2].iter().zip(dn[2])),
            ) {
                *x = centre * c + w0 * (e0 + s0) + w1 * (e1 + s1) + w2 * (e2 + s2);
            }
        }
        _ => {
            let len = out.len();
            let up: [&[f64]; D] = std::array::from_fn(|a| &up[a][..len]);
            let dn: [&[f64]; D] = std::array::from_fn(|a| &dn[a][..len]);
            for (j, (x, c)) in out.iter_mut().zip(&uc[..len]).enumerate() {
                let mut acc = centre * c;
                for a in 0..D {
                    acc += w[a] * (up[a][j] + dn[a][j]);
                }
                *x = acc;
            }
        }
    }
}

/// Bytes per element of the triad `a = b + s c` in the minimal traffic model (every
/// element read or written once: 24 B) and with write-allocate (each store also
/// reads its line first: 32 B).
pub const TRIAD_BYTES: [f64; 2] = [24.0, 32.0];

/// Bytes per interior cell of a one-field stencil sweep in the same two models
/// (read ψ, write ∂ψ/∂t: 16 B; with write-allocate 24 B).
pub const STENCIL_BYTES: [f64; 2] = [16.0, 24.0];

/// The STREAM triad `a = b + s c`.
pub fn triad(a: &mut [f64], b: &[f64], c: &[f64], s: f64) {
    for ((a, b), c) in a.iter_mut().zip(b).zip(c) {
        *a = b + s * c;
    }
}

/// Piece `p` of `pieces` of `0..len`.
pub fn piece(len: usize, p: usize, pieces: usize) -> std::ops::Range<usize> {
    len * p / pieces..len * (p + 1) / pieces
}

/// Piece `p` of `pieces` of the triad, with `s = 3` hidden from the optimiser.
pub fn triad_piece(a: &mut [f64], b: &[f64], c: &[f64], p: usize, pieces: usize) {
    let q = piece(a.len(), p, pieces);
    triad(
        &mut a[q.clone()],
        &b[q.clone()],
        &c[q],
        std::hint::black_box(3.0),
    );
}

/// Times `first(p)` and `second(p)` alternately for every piece `p < pieces`, `reps`
/// times round, after one untimed round: the `(seconds of first, seconds of second)`
/// of every pair, in order. A pair is timed within a short window, so load from
/// other processes, which changes over seconds, is nearly the same on both sides.
pub fn alternate(
    mut first: impl FnMut(usize),
    mut second: impl FnMut(usize),
    pieces: usize,
    reps: usize,
) -> Vec<(f64, f64)> {
    for p in 0..pieces {
        first(p);
        second(p);
    }
    let mut t = Vec::with_capacity(reps * pieces);
    for _ in 0..reps {
        for p in 0..pieces {
            let s = std::time::Instant::now();
            first(p);
            let a = s.elapsed().as_secs_f64();
            let s = std::time::Instant::now();
            second(p);
            t.push((a, s.elapsed().as_secs_f64()));
        }
    }
    t
}

/// The median of `v` (the upper one of an even count).
///
/// # Panics
/// If `v` is empty.
pub fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The kernel's definition cell by cell, through [`BlockData::get`]: the
    /// `(2D + 1)`-point sum in the documented order.
    fn diffusion_cellwise<const D: usize>(u: &BlockData<D>, dx: [f64; D], d: f64) -> Vec<f64> {
        let layout = u.layout();
        let w: [f64; D] = std::array::from_fn(|a| d / (dx[a] * dx[a]));
        let centre: f64 = -2.0 * w.iter().sum::<f64>();
        let mut r = vec![f64::NAN; layout.cells_with_ghosts()];
        for c in layout.interior().iter() {
            let mut x = centre * u.get(0, c);
            for (a, wa) in w.iter().enumerate() {
                let e = IVec::unit(a, 1);
                x += wa * (u.get(0, c + e) + u.get(0, c - e));
            }
            r[layout.offset(c)] = x;
        }
        r
    }

    fn check<const D: usize>(n: usize, dx: [f64; D], d: f64) {
        let layout = BlockLayout::<D>::new(n);
        let mut u = BlockData::zeros(layout, 1);
        // Values in the ghosts too, distinct everywhere (an irrational step, so no
        // two cells agree and every rounding is exercised).
        for (i, x) in u.as_mut_slice().iter_mut().enumerate() {
            *x = (0.7548776662466927 * i as f64).fract() - 0.5;
        }
        let slow = diffusion_cellwise(&u, dx, d);
        let mut fast = vec![f64::NAN; layout.cells_with_ghosts()];
        diffusion_block(layout, dx, d, u.component(0), &mut fast);
        let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        assert_eq!(bits(&fast), bits(&slow), "D = {D}, n = {n}");
    }

    #[test]
    fn structured_diffusion_rows_equal_the_cellwise_sum_bit_for_bit() {
        for n in [4, 6, 16, 34] {
            check::<1>(n, [0.03], 0.7);
            check::<2>(n, [0.03, 0.05], 0.7);
            check::<3>(n.min(16), [0.03, 0.05, 0.011], 1.3);
        }
        check::<4>(4, [0.5, 0.25, 0.2, 0.1], 2.0);
    }

    #[test]
    fn the_prefetching_sweep_equals_the_block_kernel_bit_for_bit() {
        let layout = BlockLayout::<2>::new(8);
        let (dx, d) = ([0.1, 0.2], 0.9);
        let u: Vec<BlockData<2>> = (0..5)
            .map(|b| {
                let mut u = BlockData::zeros(layout, 2);
                for (i, x) in u.as_mut_slice().iter_mut().enumerate() {
                    *x = (0.6180339887498949 * (i + 1000 * b) as f64).fract();
                }
                u
            })
            .collect();
        let mut swept = vec![BlockData::zeros(layout, 2); u.len()];
        diffusion_blocks(layout, dx, d, &u, &mut swept, 1);
        for (ub, sb) in u.iter().zip(&swept) {
            let mut one = BlockData::zeros(layout, 2);
            diffusion_block(layout, dx, d, ub.component(1), one.component_mut(1));
            assert_eq!(sb, &one);
        }
    }
}
