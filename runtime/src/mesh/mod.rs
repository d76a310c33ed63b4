//! The adaptive mesh in layers (as in AMReX and p4est): integer index algebra
//! ([`index`]), the metric of cells ([`geometry`]), one block with ghost layers and
//! its views ([`block`]), the 2^D-tree forest in Morton order ([`forest`]), ghost
//! filling ([`ghost`]), conservative transfer between levels ([`transfer`]),
//! refinement indicators and regridding ([`adapt`]), and plain slow twins of the
//! optimised operations for testing ([`reference`]).

pub mod adapt;
pub mod block;
pub mod forest;
pub mod geometry;
pub mod ghost;
pub mod index;
pub mod reference;
pub mod transfer;

pub use adapt::{regrid, RefinementCriteria};
pub use block::{BlockData, BlockLayout, BlockView, BlockViewMut, DEFAULT_BLOCK_CELLS, GHOSTS};
pub use forest::{
    BlockId, BlockKey, Boundary, CoarseFineFace, Domain, Forest, Mark, MeshError, Neighbour,
    Touching,
};
pub use geometry::{BlockGeometry, Geometry};
pub use ghost::{fill_ghosts, Composite, Parity};
pub use index::{Face, IBox, IVec, Side, MAX_LEVEL};
pub use transfer::{prolong_conservative, restrict_conservative, LinearReconstruction};
