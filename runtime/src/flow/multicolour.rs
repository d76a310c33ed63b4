//! Multicolour Gauss–Seidel for `A x = b` with `A` sparse: a greedy colouring of the
//! graph of `A` (unknowns `i`, `j` adjacent when `A_ij ≠ 0` or `A_ji ≠ 0`, every
//! unknown the smallest colour none of its lower-numbered neighbours has) splits the
//! unknowns into independent sets, and one sweep updates the sets in turn,
//! `x_i ← (b_i − Σ_{j≠i} A_ij x_j) / A_ii` for every `i` of a set at once. Within a
//! set no update reads another, so the rows of a set are split across threads and
//! every `x_i` is computed by one task in the fixed order of its row: the result is
//! the same for any thread count. A sweep is ordinary Gauss–Seidel for the ordering
//! "by colour, then by index", so a forward sweep before and a backward sweep (the
//! colours in reverse) after a coarse correction keep the V-cycle symmetric.
//!
//! The colouring depends only on the pattern, so it is computed once per operator
//! pattern. On the structured stencils of the flow operators the greedy colouring in
//! index order is red–black for the 5-point pressure stencil and a few colours for
//! the Galerkin and viscous stencils (`Colouring::colours`).
//!
//! [`ColourOrdered`] is the fast form of the sweep: the rows and the unknowns renumbered
//! colour by colour, so a colour is one contiguous range of rows and of `x` (the
//! strided access of [`Colouring::sweep`] over unknowns in grid order cost more than
//! a second core gained). Each row keeps its entries in the original column order, so
//! `b_i − Σ_{j≠i} A_ij x_j` is summed in the same order and the sweep equals
//! [`Colouring::sweep`], its twin, bit for bit. A call of several colours runs as one
//! region on every thread of the pool, the threads meeting at a barrier after each
//! colour ([`ColourOrdered::sweeps_spread`]): a fork and join per colour costs more
//! than a coarse level's small colour holds, so without the region such colours run on
//! one thread.

use super::sparse::{gather_into, CsrMatrix};
use rayon::prelude::*;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};

/// Rows of a colour below this count are updated serially (a rayon task costs about
/// as much as a few thousand multiply–adds).
const PARALLEL_ROWS: usize = 256;

/// A colour of [`ColourOrdered`] with fewer stored entries than this is updated
/// serially: one parallel region per colour and sweep costs a fork and a join (of the
/// order of 10 µs with two threads), which a colour pays back only above some tens of
/// thousands of multiply–adds.
pub const PARALLEL_ENTRIES: usize = 1 << 15;

/// A call of [`ColourOrdered::sweeps`] on a matrix of at least this many stored
/// entries runs on every thread of the pool at once ([`ColourOrdered::sweeps_spread`]):
/// one region for the whole call, the threads meeting at a spin barrier after each
/// colour, so the colours below [`PARALLEL_ENTRIES`] (all those of the coarse levels)
/// are shared too. Measured on the paper set-up to 100 t_c with two threads (release,
/// one run each): 6 min 2 s with this threshold against 6 min 55 s with regions only
/// for matrices of 16 k entries or more per colour on average (the model kernels and
/// the advection the same in both). Timed one level at a time, the small levels'
/// regions alone lose to their serial sweeps (the region's start wakes the pool's
/// threads), but with every level spread the threads stay busy through the V-cycle.
pub const SPREAD_ENTRIES: usize = 1 << 12;

/// A colour with fewer stored entries than this is updated by the first thread of a
/// spread sweep alone (the others go on to the barrier): below it a share costs less
/// than the cache lines it would move between cores.
const SPREAD_SHARE_ENTRIES: usize = 1 << 9;

/// Set while a spread sweep runs: a second one started meanwhile (from another task
/// of the pool) takes the per-colour path, so two regions never wait at their
/// barriers for each other's threads.
static SPREAD_RUNNING: AtomicBool = AtomicBool::new(false);

/// [`SPREAD_RUNNING`] held: set when taken, cleared when dropped (a panic included).
struct SpreadClaim;

impl SpreadClaim {
    fn take() -> Option<Self> {
        SPREAD_RUNNING
            .compare_exchange(false, true, Ordering::Acquire, Ordering::Relaxed)
            .is_ok()
            .then_some(Self)
    }
}

impl Drop for SpreadClaim {
    fn drop(&mut self) {
        SPREAD_RUNNING.store(false, Ordering::Release);
    }
}

/// A reusable barrier for the `threads` threads of one region: the last to arrive
/// starts the next generation; the others spin on it, yielding the processor after
/// 256 spins (about 6 µs here): with no other thread to run a yield returns at once,
/// and in an oversubscribed run (several MPI ranks on few cores) the thread being
/// waited for gets the core.
struct SpinBarrier {
    threads: usize,
    arrived: AtomicUsize,
    generation: AtomicUsize,
}

impl SpinBarrier {
    fn new(threads: usize) -> Self {
        Self {
            threads,
            arrived: AtomicUsize::new(0),
            generation: AtomicUsize::new(0),
        }
    }

    /// Return once every thread has called `wait` as often as this one; what a thread
    /// wrote before its call is visible to every thread after theirs.
    fn wait(&self) {
        let generation = self.generation.load(Ordering::Acquire);
        if self.arrived.fetch_add(1, Ordering::AcqRel) + 1 == self.threads {
            self.arrived.store(0, Ordering::Relaxed);
            self.generation.fetch_add(1, Ordering::Release);
            return;
        }
        let mut spins = 0u32;
        while self.generation.load(Ordering::Acquire) == generation {
            if spins < 1 << 8 {
                std::hint::spin_loop();
                spins += 1;
            } else {
                std::thread::yield_now();
            }
        }
    }
}

/// A vector shared by the threads of a region, each writing only entries no other
/// thread reads or writes between two barriers.
#[derive(Clone, Copy)]
struct SharedVec(*mut f64);

// SAFETY: the regions that use it write disjoint entries between barriers and read
// only entries nobody writes in that phase (see `ColourOrdered::sweeps_spread`).
unsafe impl Send for SharedVec {}
unsafe impl Sync for SharedVec {}

impl SharedVec {
    /// Entry `i`.
    ///
    /// # Safety
    /// `i` is in bounds and no other thread writes entry `i` in this phase.
    unsafe fn get(self, i: usize) -> f64 {
        unsafe { *self.0.add(i) }
    }

    /// Entry `i` ← `v`.
    ///
    /// # Safety
    /// `i` is in bounds and no other thread reads or writes entry `i` in this phase.
    unsafe fn set(self, i: usize, v: f64) {
        unsafe { *self.0.add(i) = v }
    }
}

/// The `t`-th of `threads` even shares of `range`.
fn share(range: std::ops::Range<usize>, t: usize, threads: usize) -> std::ops::Range<usize> {
    let n = range.len();
    range.start + n * t / threads..range.start + n * (t + 1) / threads
}

/// The unknowns of a matrix grouped into independent sets, each in increasing order.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Colouring {
    /// `rows[ptr[c]..ptr[c + 1]]`: the unknowns of colour `c`, increasing.
    ptr: Vec<usize>,
    rows: Vec<usize>,
}

impl Colouring {
    /// The greedy colouring of the graph of `a` (the pattern symmetrised) in index
    /// order.
    pub fn greedy(a: &CsrMatrix) -> Self {
        let n = a.nrows();
        assert_eq!(n, a.ncols(), "a colouring needs a square matrix");
        // The symmetrised adjacency: row i's columns and the rows that have i.
        let mut transposed: Vec<Vec<usize>> = vec![Vec::new(); n];
        for i in 0..n {
            for (j, _) in a.row(i) {
                if j != i {
                    transposed[j].push(i);
                }
            }
        }
        let mut colour = vec![usize::MAX; n];
        let mut taken: Vec<usize> = Vec::new();
        for i in 0..n {
            taken.clear();
            let neighbours = a
                .row(i)
                .map(|(j, _)| j)
                .chain(transposed[i].iter().copied());
            for j in neighbours {
                if j != i && colour[j] != usize::MAX {
                    taken.push(colour[j]);
                }
            }
            taken.sort_unstable();
            taken.dedup();
            let c = taken
                .iter()
                .enumerate()
                .find(|&(k, &c)| k != c)
                .map_or(taken.len(), |(k, _)| k);
            colour[i] = c;
        }
        let count = colour.iter().map(|&c| c + 1).max().unwrap_or(0);
        let mut ptr = vec![0usize; count + 1];
        for &c in &colour {
            ptr[c + 1] += 1;
        }
        for c in 0..count {
            ptr[c + 1] += ptr[c];
        }
        let mut next = ptr.clone();
        let mut rows = vec![0usize; n];
        for (i, &c) in colour.iter().enumerate() {
            rows[next[c]] = i;
            next[c] += 1;
        }
        Self { ptr, rows }
    }

    /// Number of colours.
    pub fn colours(&self) -> usize {
        self.ptr.len() - 1
    }

    /// The unknowns of colour `c`, increasing.
    pub fn colour(&self, c: usize) -> &[usize] {
        &self.rows[self.ptr[c]..self.ptr[c + 1]]
    }

    /// Whether no two unknowns of one colour are coupled by `a` (a check for tests).
    pub fn is_proper(&self, a: &CsrMatrix) -> bool {
        let mut colour = vec![usize::MAX; a.nrows()];
        for c in 0..self.colours() {
            for &i in self.colour(c) {
                colour[i] = c;
            }
        }
        colour.iter().all(|&c| c != usize::MAX)
            && (0..a.nrows()).all(|i| a.row(i).all(|(j, _)| j == i || colour[j] != colour[i]))
    }

    /// One multicolour Gauss–Seidel sweep for `A x = b`: the colours in increasing
    /// order (forward) or decreasing order (`backward`); `scratch` is resized as
    /// needed.
    pub fn sweep(
        &self,
        a: &CsrMatrix,
        b: &[f64],
        x: &mut [f64],
        backward: bool,
        scratch: &mut Vec<f64>,
    ) {
        let update = |x: &[f64], i: usize| {
            let mut s = b[i];
            let mut d = 0.0;
            for (j, v) in a.row(i) {
                if j == i {
                    d = v;
                } else {
                    s -= v * x[j];
                }
            }
            s / d
        };
        let mut one = |c: usize| {
            let rows = self.colour(c);
            if rows.len() < PARALLEL_ROWS {
                for &i in rows {
                    x[i] = update(x, i);
                }
                return;
            }
            scratch.resize(rows.len(), 0.0);
            let xs: &[f64] = x;
            scratch
                .par_iter_mut()
                .zip(rows.par_iter())
                .for_each(|(s, &i)| *s = update(xs, i));
            for (&i, &s) in rows.iter().zip(scratch.iter()) {
                x[i] = s;
            }
        };
        if backward {
            (0..self.colours()).rev().for_each(&mut one);
        } else {
            (0..self.colours()).for_each(&mut one);
        }
    }
}

/// A matrix stored by colour for the multicolour sweep: position `p` holds unknown
/// `order[p]`, the unknowns of colour `c` at positions `ptr[c]..ptr[c + 1]`, and row
/// `p` stores the off-diagonal entries of row `order[p]` of `A` in their original
/// order with columns renumbered to positions, its diagonal apart.
#[derive(Clone, Debug)]
pub struct ColourOrdered {
    ptr: Vec<usize>,
    order: Vec<usize>,
    /// The position of every unknown (`order` inverted).
    position: Vec<usize>,
    row_ptr: Vec<usize>,
    cols: Vec<u32>,
    vals: Vec<f64>,
    diagonal: Vec<f64>,
    /// Where every stored value comes from in `A`'s values (`vals[k] = A.values()
    /// [value_source[k]]`), for refilling when only the values change.
    value_source: Vec<usize>,
    /// Where every diagonal comes from in `A`'s values (`None`: no stored diagonal).
    diagonal_source: Vec<Option<usize>>,
}

impl ColourOrdered {
    /// `a` stored by the colours of `colouring` (a colouring of `a`'s pattern).
    pub fn new(colouring: &Colouring, a: &CsrMatrix) -> Self {
        let n = a.nrows();
        assert!(
            u32::try_from(n).is_ok(),
            "positions are stored as u32: {n} unknowns"
        );
        let order = colouring.rows.clone();
        let mut position = vec![0usize; n];
        for (p, &i) in order.iter().enumerate() {
            position[i] = p;
        }
        let mut row_ptr = Vec::with_capacity(n + 1);
        row_ptr.push(0);
        let mut cols = Vec::with_capacity(a.nnz());
        let mut value_source = Vec::with_capacity(a.nnz());
        let mut diagonal_source = Vec::with_capacity(n);
        for &i in &order {
            let start = a.row_start(i);
            let mut diagonal = None;
            for (k, (j, _)) in a.row(i).enumerate() {
                if j == i {
                    diagonal = Some(start + k);
                } else {
                    cols.push(position[j] as u32);
                    value_source.push(start + k);
                }
            }
            diagonal_source.push(diagonal);
            row_ptr.push(cols.len());
        }
        let mut m = Self {
            ptr: colouring.ptr.clone(),
            order,
            position,
            row_ptr,
            cols,
            vals: vec![0.0; value_source.len()],
            diagonal: vec![0.0; n],
            value_source,
            diagonal_source,
        };
        m.refill(a);
        m
    }

    /// Number of colours.
    pub fn colours(&self) -> usize {
        self.ptr.len() - 1
    }

    /// The off-diagonal entries stored for the rows of colour `c` (a colour is swept
    /// in parallel from [`PARALLEL_ENTRIES`] on).
    pub fn colour_entries(&self, c: usize) -> usize {
        self.row_ptr[self.ptr[c + 1]] - self.row_ptr[self.ptr[c]]
    }

    /// Take the values of `a`, which has the pattern this storage was built for.
    pub fn refill(&mut self, a: &CsrMatrix) {
        let values = a.values();
        gather_into(&mut self.vals, values, &self.value_source);
        for (d, k) in self.diagonal.iter_mut().zip(&self.diagonal_source) {
            *d = k.map_or(0.0, |k| values[k]);
        }
    }

    /// `sweeps` multicolour Gauss–Seidel sweeps for `A x = b`, the colours in
    /// increasing order (forward) or decreasing order (`backward`): the same bits as
    /// that many [`Colouring::sweep`]s.
    ///
    /// From [`SPREAD_ENTRIES`] stored entries on, with more than one thread in the
    /// pool, the call is one region on every thread ([`Self::sweeps_spread`]); else
    /// each large colour is a parallel loop of its own.
    pub fn sweeps(&self, b: &[f64], x: &mut [f64], sweeps: usize, backward: bool) {
        if sweeps == 0 {
            return;
        }
        if self.cols.len() >= SPREAD_ENTRIES && rayon::current_num_threads() > 1 {
            if let Some(_running) = SpreadClaim::take() {
                self.sweeps_spread(b, x, sweeps, backward, |region| {
                    rayon::broadcast(|ctx| region(ctx.index(), ctx.num_threads()));
                });
                return;
            }
        }
        let mut bp = vec![0.0; b.len()];
        gather_into(&mut bp, b, &self.order);
        let mut xp = vec![0.0; x.len()];
        gather_into(&mut xp, x, &self.order);
        let mut scratch = Vec::new();
        let colours = self.ptr.len() - 1;
        for _ in 0..sweeps {
            for k in 0..colours {
                let c = if backward { colours - 1 - k } else { k };
                self.colour_update(c, &bp, &mut xp, &mut scratch);
            }
        }
        gather_into(x, &xp, &self.position);
    }

    /// [`Self::sweeps`] as one region: `run(region)` must call `region(t, threads)`
    /// once on each of `threads` threads at once (`t = 0..threads`). Thread `t` takes
    /// the `t`-th even share of the gathers into colour order, of every colour's
    /// positions (the whole colour on thread 0 below [`SPREAD_SHARE_ENTRIES`]) and of
    /// the scatter back, with a barrier after each. A colour's updates read only the
    /// other colours' entries, which nobody writes in that phase, and each position is
    /// computed by one thread in its row's order: the bits of [`Self::sweeps`] on one
    /// thread, whatever `threads`.
    pub fn sweeps_spread(
        &self,
        b: &[f64],
        x: &mut [f64],
        sweeps: usize,
        backward: bool,
        run: impl FnOnce(&(dyn Fn(usize, usize) + Sync)),
    ) {
        let n = self.order.len();
        assert!(
            b.len() == n && x.len() == n,
            "one value per unknown: {n} unknowns, {} and {} given",
            b.len(),
            x.len()
        );
        let mut bp = vec![0.0; n];
        let mut xp = vec![0.0; n];
        let (bp_at, xp_at, x_at) = (
            SharedVec(bp.as_mut_ptr()),
            SharedVec(xp.as_mut_ptr()),
            SharedVec(x.as_mut_ptr()),
        );
        let colours = self.colours();
        let barrier = std::sync::OnceLock::new();
        let region = |t: usize, threads: usize| {
            let barrier = barrier.get_or_init(|| SpinBarrier::new(threads));
            assert_eq!(barrier.threads, threads, "one thread count per region");
            // SAFETY (every access below): the gathers write positions `share(0..n)`
            // of `bp`, `xp` (disjoint shares) and read `b`, `x`, which nobody writes
            // before the last barrier; a colour's phase writes its positions of `xp`
            // (disjoint shares) and reads `bp` and the other colours' positions; the
            // scatter writes `x[order[p]]` for its share of `p` (`order` is a
            // permutation) and reads `xp`, written before the barrier.
            for p in share(0..n, t, threads) {
                let i = self.order[p];
                unsafe {
                    bp_at.set(p, b[i]);
                    xp_at.set(p, x_at.get(i));
                }
            }
            barrier.wait();
            for _ in 0..sweeps {
                for k in 0..colours {
                    let c = if backward { colours - 1 - k } else { k };
                    let range = self.ptr[c]..self.ptr[c + 1];
                    let mine = if self.colour_entries(c) < SPREAD_SHARE_ENTRIES {
                        if t == 0 {
                            range
                        } else {
                            0..0
                        }
                    } else {
                        share(range, t, threads)
                    };
                    for p in mine {
                        let x_p =
                            self.updated(p, unsafe { bp_at.get(p) }, |q| unsafe { xp_at.get(q) });
                        unsafe { xp_at.set(p, x_p) };
                    }
                    barrier.wait();
                }
            }
            for p in share(0..n, t, threads) {
                unsafe { x_at.set(self.order[p], xp_at.get(p)) };
            }
        };
        run(&region);
    }

    /// `(b_p − Σ_q A_pq x_q) / A_pp` for position `p`, summed in its row's order (one
    /// form for every path, so they give the same bits).
    #[inline(always)]
    fn updated(&self, p: usize, b_p: f64, x: impl Fn(usize) -> f64) -> f64 {
        let mut s = b_p;
        let row = self.row_ptr[p]..self.row_ptr[p + 1];
        for (&q, &v) in self.cols[row.clone()].iter().zip(&self.vals[row]) {
            s -= v * x(q as usize);
        }
        s / self.diagonal[p]
    }

    /// `x_p ← (b_p − Σ_q A_pq x_q) / A_pp` for every position `p` of colour `c`.
    fn colour_update(&self, c: usize, b: &[f64], x: &mut [f64], scratch: &mut Vec<f64>) {
        let range = self.ptr[c]..self.ptr[c + 1];
        let entries = self.colour_entries(c);
        let update = |x: &[f64], p: usize| self.updated(p, b[p], |q| x[q]);
        if entries < PARALLEL_ENTRIES {
            for p in range {
                x[p] = update(x, p);
            }
            return;
        }
        scratch.resize(range.len(), 0.0);
        let xs: &[f64] = x;
        scratch
            .par_iter_mut()
            .with_min_len(PARALLEL_ROWS)
            .zip(range.clone().into_par_iter())
            .for_each(|(s, p)| *s = update(xs, p));
        x[range].copy_from_slice(scratch);
    }
}
