//! Integer index algebra of the block-structured mesh: cell and block coordinates
//! `IVec<D>` in ℤ^D, half-open boxes `[lo, hi)` iterated with axis 0 fastest,
//! Morton (Z-order) keys by bit interleaving, the parent/child arithmetic of a
//! 2^D-tree (`parent = ⌊c / 2⌋`, `child = 2c + b`, `b ∈ {0, 1}^D`) and faces.

use std::ops::{Add, Mul, Neg, Sub};

/// Deepest refinement level below a root block. Morton keys of local coordinates at
/// this level take `D · MAX_LEVEL ≤ 60` bits for `D ≤ 3`.
pub const MAX_LEVEL: u8 = 20;

/// An integer vector in ℤ^D (cell or block coordinates).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct IVec<const D: usize>(pub [i64; D]);

impl<const D: usize> IVec<D> {
    /// Every component equal to `v`.
    pub const fn splat(v: i64) -> Self {
        IVec([v; D])
    }

    /// The zero vector.
    pub const fn zero() -> Self {
        IVec([0; D])
    }

    /// The unit vector along `axis` times `s`.
    pub fn unit(axis: usize, s: i64) -> Self {
        let mut v = [0; D];
        v[axis] = s;
        IVec(v)
    }

    /// Component-wise map.
    pub fn map(self, f: impl Fn(i64) -> i64) -> Self {
        IVec(self.0.map(f))
    }

    /// Component-wise combination.
    pub fn zip(self, o: Self, f: impl Fn(i64, i64) -> i64) -> Self {
        let mut v = self.0;
        for (a, b) in v.iter_mut().zip(o.0) {
            *a = f(*a, b);
        }
        IVec(v)
    }

    /// `⌊self / 2^k⌋` component-wise (arithmetic shift, so floor for negatives too).
    pub fn coarsen(self, k: u32) -> Self {
        self.map(|c| c >> k)
    }

    /// `self · 2^k` component-wise.
    pub fn refine(self, k: u32) -> Self {
        self.map(|c| c << k)
    }

    /// The coordinates of the parent in a 2^D-tree: `⌊c / 2⌋`.
    pub fn parent(self) -> Self {
        self.coarsen(1)
    }

    /// The coordinates of child `b` (bit `a` of `b` is the offset along axis `a`):
    /// `2c + b`.
    pub fn child(self, b: usize) -> Self {
        let mut v = self.0;
        for (a, c) in v.iter_mut().enumerate() {
            *c = 2 * *c + ((b >> a) & 1) as i64;
        }
        IVec(v)
    }

    /// Which child of its parent this is (inverse of [`IVec::child`]).
    pub fn child_index(self) -> usize {
        self.0
            .iter()
            .enumerate()
            .map(|(a, &c)| ((c & 1) as usize) << a)
            .sum()
    }

    /// Product of the components (a box volume in cells).
    pub fn product(self) -> i64 {
        self.0.iter().product()
    }
}

impl<const D: usize> serde::Serialize for IVec<D> {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        self.0.as_slice().serialize(s)
    }
}

impl<'de, const D: usize> serde::Deserialize<'de> for IVec<D> {
    fn deserialize<De: serde::Deserializer<'de>>(d: De) -> Result<Self, De::Error> {
        let v = Vec::<i64>::deserialize(d)?;
        let n = v.len();
        v.try_into().map(IVec).map_err(|_| {
            <De::Error as serde::de::Error>::custom(format!("expected {D} coordinates, found {n}"))
        })
    }
}

impl<const D: usize> Add for IVec<D> {
    type Output = Self;
    fn add(self, o: Self) -> Self {
        self.zip(o, |a, b| a + b)
    }
}

impl<const D: usize> Sub for IVec<D> {
    type Output = Self;
    fn sub(self, o: Self) -> Self {
        self.zip(o, |a, b| a - b)
    }
}

impl<const D: usize> Neg for IVec<D> {
    type Output = Self;
    fn neg(self) -> Self {
        self.map(|a| -a)
    }
}

impl<const D: usize> Mul<i64> for IVec<D> {
    type Output = Self;
    fn mul(self, s: i64) -> Self {
        self.map(|a| a * s)
    }
}

/// A half-open box `[lo, hi)` of integer coordinates.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct IBox<const D: usize> {
    /// Inclusive lower corner.
    pub lo: IVec<D>,
    /// Exclusive upper corner.
    pub hi: IVec<D>,
}

impl<const D: usize> IBox<D> {
    /// The box `[lo, hi)`.
    pub const fn new(lo: IVec<D>, hi: IVec<D>) -> Self {
        IBox { lo, hi }
    }

    /// The cube `[lo, lo + n)^D`.
    pub fn cube(lo: i64, n: i64) -> Self {
        IBox::new(IVec::splat(lo), IVec::splat(lo + n))
    }

    /// Extent per axis (zero if empty).
    pub fn shape(&self) -> IVec<D> {
        (self.hi - self.lo).map(|e| e.max(0))
    }

    /// Number of points.
    pub fn len(&self) -> usize {
        self.shape().product() as usize
    }

    /// Whether it holds no point.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Whether `p` lies inside.
    pub fn contains(&self, p: IVec<D>) -> bool {
        (0..D).all(|a| self.lo.0[a] <= p.0[a] && p.0[a] < self.hi.0[a])
    }

    /// Intersection (possibly empty).
    pub fn intersect(&self, o: &Self) -> Self {
        IBox::new(self.lo.zip(o.lo, i64::max), self.hi.zip(o.hi, i64::min))
    }

    /// The box grown by `g` on every side.
    pub fn grow(&self, g: i64) -> Self {
        IBox::new(self.lo - IVec::splat(g), self.hi + IVec::splat(g))
    }

    /// The box translated by `d`.
    pub fn shift(&self, d: IVec<D>) -> Self {
        IBox::new(self.lo + d, self.hi + d)
    }

    /// Position of `p` in the iteration order of [`IBox::iter`] (axis 0 fastest).
    pub fn linear_index(&self, p: IVec<D>) -> usize {
        let s = self.shape();
        let mut idx = 0i64;
        for a in (0..D).rev() {
            idx = idx * s.0[a] + (p.0[a] - self.lo.0[a]);
        }
        idx as usize
    }

    /// Points in a fixed order: axis 0 fastest, axis D−1 slowest.
    pub fn iter(&self) -> IBoxIter<D> {
        IBoxIter {
            b: *self,
            cur: self.lo,
            done: self.is_empty(),
        }
    }
}

/// Iterator over the points of an [`IBox`], axis 0 fastest.
#[derive(Clone, Debug)]
pub struct IBoxIter<const D: usize> {
    b: IBox<D>,
    cur: IVec<D>,
    done: bool,
}

impl<const D: usize> Iterator for IBoxIter<D> {
    type Item = IVec<D>;
    fn next(&mut self) -> Option<IVec<D>> {
        if self.done {
            return None;
        }
        let out = self.cur;
        let mut a = 0;
        loop {
            if a == D {
                self.done = true;
                break;
            }
            self.cur.0[a] += 1;
            if self.cur.0[a] < self.b.hi.0[a] {
                break;
            }
            self.cur.0[a] = self.b.lo.0[a];
            a += 1;
        }
        Some(out)
    }
}

/// Which end of an axis.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Side {
    /// The low end (towards −∞).
    Lo,
    /// The high end (towards +∞).
    Hi,
}

impl Side {
    /// −1 for `Lo`, +1 for `Hi`.
    pub fn sign(self) -> i64 {
        match self {
            Side::Lo => -1,
            Side::Hi => 1,
        }
    }

    /// The other side.
    pub fn opposite(self) -> Side {
        match self {
            Side::Lo => Side::Hi,
            Side::Hi => Side::Lo,
        }
    }

    /// 0 for `Lo`, 1 for `Hi` (index into per-side arrays).
    pub fn index(self) -> usize {
        match self {
            Side::Lo => 0,
            Side::Hi => 1,
        }
    }
}

/// A face direction of a box: the side of an axis.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct Face {
    /// Normal axis.
    pub axis: usize,
    /// Which end.
    pub side: Side,
}

impl Face {
    /// All `2D` faces, ordered (axis 0 Lo, axis 0 Hi, axis 1 Lo, …).
    pub fn all<const D: usize>() -> impl Iterator<Item = Face> {
        (0..D).flat_map(|axis| {
            [Side::Lo, Side::Hi]
                .into_iter()
                .map(move |side| Face { axis, side })
        })
    }

    /// The outward unit offset `±e_axis`.
    pub fn direction<const D: usize>(self) -> IVec<D> {
        IVec::unit(self.axis, self.side.sign())
    }

    /// The same axis, other side.
    pub fn opposite(self) -> Face {
        Face {
            axis: self.axis,
            side: self.side.opposite(),
        }
    }
}

/// The `3^D − 1` non-zero offsets in `{−1, 0, 1}^D` (faces, edges and corners), in
/// the order of [`IBox::iter`] over `[−1, 2)^D`.
pub fn neighbour_offsets<const D: usize>() -> Vec<IVec<D>> {
    IBox::<D>::cube(-1, 3)
        .iter()
        .filter(|d| *d != IVec::zero())
        .collect()
}

/// The Morton (Z-order) key of non-negative coordinates below `2^MAX_LEVEL`: bit `b`
/// of axis `a` goes to bit `b·D + a`.
pub fn morton_encode<const D: usize>(c: [u32; D]) -> u64 {
    let mut key = 0u64;
    for b in 0..MAX_LEVEL as usize {
        for (a, &x) in c.iter().enumerate() {
            key |= (((x >> b) & 1) as u64) << (b * D + a);
        }
    }
    key
}

/// Inverse of [`morton_encode`].
pub fn morton_decode<const D: usize>(key: u64) -> [u32; D] {
    let mut c = [0u32; D];
    for b in 0..MAX_LEVEL as usize {
        for (a, x) in c.iter_mut().enumerate() {
            *x |= (((key >> (b * D + a)) & 1) as u32) << b;
        }
    }
    c
}
