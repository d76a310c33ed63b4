//! The adaptive mesh in layers (as in AMReX and p4est): integer index algebra
//! ([`index`]), the metric of cells ([`geometry`]), one block with ghost layers and
//! its views ([`block`]), the 2^D-tree forest in Morton order ([`forest`]), ghost
//! filling ([`ghost`], from a plan compiled once per forest, [`ghost_plan`]),
//! conservative transfer between levels ([`transfer`]), refinement indicators and regridding ([`adapt`]), the
//! partition of the leaves over ranks ([`partition`]), and plain slow twins of the
//! optimised operations for testing ([`reference`]).
//!
//! The forest owns no field data: the caller keeps one [`BlockData`] per leaf, in
//! leaf order, and passes both to the operations. A finite-volume sweep over the
//! spec's axisymmetric 60 × 80 nm domain:
//!
//! ```
//! use onsager_runtime::mesh::*;
//!
//! let domain = Domain {
//!     lo: [0.0, 0.0],
//!     hi: [60.0, 80.0],
//!     boundaries: [
//!         [Boundary::SymmetryAxis, Boundary::Wall],
//!         [Boundary::Wall, Boundary::Wall],
//!     ],
//!     geometry: Geometry::Axisymmetric,
//! };
//! let layout = BlockLayout::new(DEFAULT_BLOCK_CELLS);
//! let forest = Forest::uniform(domain, [3, 4], layout, 1).unwrap();
//! let mut data: Vec<BlockData<2>> = forest
//!     .ids()
//!     .map(|id| {
//!         let geom = forest.geometry(id);
//!         let mut b = BlockData::zeros(layout, 1);
//!         for c in layout.interior().iter() {
//!             b.set(0, c, geom.cell_centroid(c)[1]); // u = z
//!         }
//!         b
//!     })
//!     .collect();
//! fill_ghosts(&forest, &mut data, &[(0, Parity::EVEN)]);
//! // Net flux of ∇u through every cell: Σ_faces ± A_f (u₊ − u₋)/Δx.
//! let mut net = 0.0;
//! for id in forest.ids() {
//!     let (geom, u) = (forest.geometry(id), data[id.0].view());
//!     for c in layout.interior().iter() {
//!         for a in 0..2 {
//!             let e = IVec::unit(a, 1);
//!             let lo = geom.face_area(c, a) * (u.get(0, c) - u.get(0, c - e));
//!             let hi = geom.face_area(c + e, a) * (u.get(0, c + e) - u.get(0, c));
//!             net += (hi - lo) / geom.dx[a];
//!         }
//!     }
//! }
//! // Walls are zero-flux (mirror ghosts), so interior fluxes cancel in pairs.
//! assert!(net.abs() < 1e-9);
//! ```

pub mod adapt;
pub mod block;
pub mod forest;
pub mod geometry;
pub mod ghost;
pub mod ghost_plan;
pub mod index;
pub mod partition;
pub mod reference;
pub mod transfer;

pub use adapt::{regrid, RefinementCriteria};
pub use block::{
    BlockData, BlockLayout, BlockView, BlockViewMut, FaceData, DEFAULT_BLOCK_CELLS, GHOSTS,
};
pub use forest::{
    BlockId, BlockKey, Boundary, CoarseFineFace, Domain, Forest, Mark, MeshError, Neighbour,
    Touching,
};
pub use geometry::{BlockGeometry, Geometry};
pub use ghost::{fill_ghosts, fill_ghosts_cellwise, mirror_image, Composite, Mirrors, Parity};
pub use ghost_plan::{GhostPlan, GhostReach, LocalGhostPlan};
pub use index::{Face, IBox, IVec, Side, MAX_LEVEL};
pub use partition::{cell_weights, Partition, PartitionError, RepartitionRule};
pub use transfer::{
    prolong_conservative, restrict_conservative, restrict_faces_conservative, LinearReconstruction,
};
