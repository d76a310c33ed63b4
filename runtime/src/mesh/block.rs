//! One block: a patch of `n^D` interior cells surrounded by `GHOSTS` layers of ghost
//! cells, stored as one contiguous array per component (structure of arrays) with
//! axis 0 fastest, so cell `i` (block-local, `−G ≤ i_a < n + G`) of component `c` is at
//! `c · stride_c + Σ_a (i_a + G) (n + 2G)^a`. Owned storage ([`BlockData`]) is
//! separate from borrowed views ([`BlockView`], [`BlockViewMut`]) that point kernels
//! take together with cell indices.

use super::index::{IBox, IVec};

/// Ghost layers on every side of a block. Two layers hold the stencils of a
/// second-order finite-volume update whose face fluxes need cell gradients (a face
/// gradient of a gradient-energy term reaches one cell past the face's neighbours).
pub const GHOSTS: usize = 2;

/// Default interior cells per axis. 16 keeps the ghost overhead `((16 + 4)/16)² ≈ 1.56`
/// in 2D while a 20 nm root block reaches ≈ 6 cells per nm interface at level 3.
pub const DEFAULT_BLOCK_CELLS: usize = 16;

/// The shape of a block: `n` interior cells per axis plus [`GHOSTS`] layers.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
pub struct BlockLayout<const D: usize> {
    /// Interior cells per axis (even, ≥ 2·GHOSTS so a ghost region is covered by one
    /// coarse block).
    pub n: usize,
}

impl<const D: usize> BlockLayout<D> {
    /// A layout of `n` interior cells per axis.
    ///
    /// # Panics
    /// If `n` is odd or below `2 · GHOSTS`.
    pub fn new(n: usize) -> Self {
        assert!(
            n.is_multiple_of(2) && n >= 2 * GHOSTS,
            "block size {n} must be even and at least {}",
            2 * GHOSTS
        );
        BlockLayout { n }
    }

    /// Cells per axis including ghosts, `n + 2G`.
    pub fn padded(&self) -> usize {
        self.n + 2 * GHOSTS
    }

    /// Number of values per component, `(n + 2G)^D`.
    pub fn cells_with_ghosts(&self) -> usize {
        self.padded().pow(D as u32)
    }

    /// Number of interior cells, `n^D`.
    pub fn interior_cells(&self) -> usize {
        self.n.pow(D as u32)
    }

    /// Interior cell indices `[0, n)^D`.
    pub fn interior(&self) -> IBox<D> {
        IBox::cube(0, self.n as i64)
    }

    /// All cell indices including ghosts `[−G, n + G)^D`.
    pub fn with_ghosts(&self) -> IBox<D> {
        IBox::cube(-(GHOSTS as i64), self.padded() as i64)
    }

    /// Linear stride of `axis` within one component.
    pub fn stride(&self, axis: usize) -> usize {
        self.padded().pow(axis as u32)
    }

    /// Linear offset of cell `i` within one component.
    pub fn offset(&self, i: IVec<D>) -> usize {
        debug_assert!(self.with_ghosts().contains(i), "cell {i:?} outside block");
        let p = self.padded() as i64;
        let g = GHOSTS as i64;
        let mut off = 0i64;
        for a in (0..D).rev() {
            off = off * p + (i.0[a] + g);
        }
        off as usize
    }
}

/// Owned values of `ncomp` components on one block including ghosts.
#[derive(Clone, Debug, PartialEq)]
pub struct BlockData<const D: usize> {
    layout: BlockLayout<D>,
    ncomp: usize,
    values: Vec<f64>,
}

impl<const D: usize> BlockData<D> {
    /// Zero-filled storage.
    pub fn zeros(layout: BlockLayout<D>, ncomp: usize) -> Self {
        BlockData {
            layout,
            ncomp,
            values: vec![0.0; ncomp * layout.cells_with_ghosts()],
        }
    }

    /// The shape.
    pub fn layout(&self) -> BlockLayout<D> {
        self.layout
    }

    /// Number of components.
    pub fn ncomp(&self) -> usize {
        self.ncomp
    }

    /// Value of component `c` at cell `i`.
    pub fn get(&self, c: usize, i: IVec<D>) -> f64 {
        self.values[c * self.layout.cells_with_ghosts() + self.layout.offset(i)]
    }

    /// Sets component `c` at cell `i`.
    pub fn set(&mut self, c: usize, i: IVec<D>, v: f64) {
        let k = c * self.layout.cells_with_ghosts() + self.layout.offset(i);
        self.values[k] = v;
    }

    /// Contiguous values of component `c` (ghosts included), indexed by
    /// [`BlockLayout::offset`].
    pub fn component(&self, c: usize) -> &[f64] {
        let m = self.layout.cells_with_ghosts();
        &self.values[c * m..(c + 1) * m]
    }

    /// Mutable contiguous values of component `c`.
    pub fn component_mut(&mut self, c: usize) -> &mut [f64] {
        let m = self.layout.cells_with_ghosts();
        &mut self.values[c * m..(c + 1) * m]
    }

    /// All values, component after component.
    pub fn as_slice(&self) -> &[f64] {
        &self.values
    }

    /// All values mutably, component after component.
    pub fn as_mut_slice(&mut self) -> &mut [f64] {
        &mut self.values
    }

    /// A borrowed view.
    pub fn view(&self) -> BlockView<'_, D> {
        BlockView {
            layout: self.layout,
            ncomp: self.ncomp,
            values: &self.values,
        }
    }

    /// A mutable borrowed view.
    pub fn view_mut(&mut self) -> BlockViewMut<'_, D> {
        BlockViewMut {
            layout: self.layout,
            ncomp: self.ncomp,
            values: &mut self.values,
        }
    }
}

/// A read-only view of a block's values (all components, ghosts included).
#[derive(Clone, Copy, Debug)]
pub struct BlockView<'a, const D: usize> {
    layout: BlockLayout<D>,
    ncomp: usize,
    values: &'a [f64],
}

impl<'a, const D: usize> BlockView<'a, D> {
    /// A view over `values` laid out as `ncomp` components of `layout`.
    ///
    /// # Panics
    /// If the length does not match.
    pub fn new(layout: BlockLayout<D>, ncomp: usize, values: &'a [f64]) -> Self {
        assert_eq!(values.len(), ncomp * layout.cells_with_ghosts());
        BlockView {
            layout,
            ncomp,
            values,
        }
    }

    /// The shape.
    pub fn layout(&self) -> BlockLayout<D> {
        self.layout
    }

    /// Number of components.
    pub fn ncomp(&self) -> usize {
        self.ncomp
    }

    /// Value of component `c` at cell `i`.
    #[inline]
    pub fn get(&self, c: usize, i: IVec<D>) -> f64 {
        self.values[c * self.layout.cells_with_ghosts() + self.layout.offset(i)]
    }

    /// Contiguous values of component `c`.
    pub fn component(&self, c: usize) -> &'a [f64] {
        let m = self.layout.cells_with_ghosts();
        &self.values[c * m..(c + 1) * m]
    }
}

/// A mutable view of a block's values.
#[derive(Debug)]
pub struct BlockViewMut<'a, const D: usize> {
    layout: BlockLayout<D>,
    ncomp: usize,
    values: &'a mut [f64],
}

impl<'a, const D: usize> BlockViewMut<'a, D> {
    /// A mutable view over `values` laid out as `ncomp` components of `layout`.
    ///
    /// # Panics
    /// If the length does not match.
    pub fn new(layout: BlockLayout<D>, ncomp: usize, values: &'a mut [f64]) -> Self {
        assert_eq!(values.len(), ncomp * layout.cells_with_ghosts());
        BlockViewMut {
            layout,
            ncomp,
            values,
        }
    }

    /// The shape.
    pub fn layout(&self) -> BlockLayout<D> {
        self.layout
    }

    /// Number of components.
    pub fn ncomp(&self) -> usize {
        self.ncomp
    }

    /// Value of component `c` at cell `i`.
    #[inline]
    pub fn get(&self, c: usize, i: IVec<D>) -> f64 {
        self.values[c * self.layout.cells_with_ghosts() + self.layout.offset(i)]
    }

    /// Sets component `c` at cell `i`.
    #[inline]
    pub fn set(&mut self, c: usize, i: IVec<D>, v: f64) {
        let k = c * self.layout.cells_with_ghosts() + self.layout.offset(i);
        self.values[k] = v;
    }

    /// Mutable contiguous values of component `c`.
    pub fn component_mut(&mut self, c: usize) -> &mut [f64] {
        let m = self.layout.cells_with_ghosts();
        &mut self.values[c * m..(c + 1) * m]
    }

    /// A read-only reborrow.
    pub fn as_view(&self) -> BlockView<'_, D> {
        BlockView {
            layout: self.layout,
            ncomp: self.ncomp,
            values: self.values,
        }
    }
}

/// Owned face-centred values (a staggered, MAC-type field) of `ncomp` components on
/// one block: for each axis `a` the faces normal to `a`, face `i` lying between
/// cells `i − e_a` and `i` (so it is the low face of cell `i`), with
/// `−G ≤ i_a ≤ n + G` and `−G ≤ i_b < n + G` along the other axes. Stored axis after
/// axis, each component contiguous within its axis, axis 0 fastest.
#[derive(Clone, Debug, PartialEq)]
pub struct FaceData<const D: usize> {
    layout: BlockLayout<D>,
    ncomp: usize,
    values: Vec<f64>,
}

impl<const D: usize> FaceData<D> {
    /// Zero-filled storage.
    pub fn zeros(layout: BlockLayout<D>, ncomp: usize) -> Self {
        let per_axis = Self::faces_of(layout, 0).len();
        FaceData {
            layout,
            ncomp,
            values: vec![0.0; D * ncomp * per_axis],
        }
    }

    fn faces_of(layout: BlockLayout<D>, axis: usize) -> IBox<D> {
        let mut b = layout.with_ghosts();
        b.hi.0[axis] += 1;
        b
    }

    /// The shape.
    pub fn layout(&self) -> BlockLayout<D> {
        self.layout
    }

    /// Number of components.
    pub fn ncomp(&self) -> usize {
        self.ncomp
    }

    /// Every face index normal to `axis`, ghosts included.
    pub fn faces(&self, axis: usize) -> IBox<D> {
        Self::faces_of(self.layout, axis)
    }

    /// The faces normal to `axis` bounding interior cells, `[0, n]` along `axis`.
    pub fn interior_faces(&self, axis: usize) -> IBox<D> {
        let mut b = self.layout.interior();
        b.hi.0[axis] += 1;
        b
    }

    fn index(&self, comp: usize, axis: usize, i: IVec<D>) -> usize {
        let faces = self.faces(axis);
        debug_assert!(faces.contains(i), "face {i:?} outside block");
        (axis * self.ncomp + comp) * faces.len() + faces.linear_index(i)
    }

    /// Value of component `comp` on face `i` normal to `axis`.
    pub fn get(&self, comp: usize, axis: usize, i: IVec<D>) -> f64 {
        self.values[self.index(comp, axis, i)]
    }

    /// Sets component `comp` on face `i` normal to `axis`.
    pub fn set(&mut self, comp: usize, axis: usize, i: IVec<D>, v: f64) {
        let k = self.index(comp, axis, i);
        self.values[k] = v;
    }

    /// Contiguous values of component `comp` normal to `axis`, in the order of
    /// [`IBox::iter`] over [`FaceData::faces`].
    pub fn component(&self, comp: usize, axis: usize) -> &[f64] {
        let m = self.faces(axis).len();
        let s = (axis * self.ncomp + comp) * m;
        &self.values[s..s + m]
    }

    /// All values.
    pub fn as_slice(&self) -> &[f64] {
        &self.values
    }
}
