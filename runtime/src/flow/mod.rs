//! Incompressible flow on a uniform block: the MAC grid ([`mac`]), the pressure
//! operator `∇·(ρ⁻¹∇p)` ([`poisson`]), the implicit viscous operator
//! `(ρ/Δt)u − ∇·[μ(∇u+∇uᵀ)]` ([`viscous`]), their sparse storage ([`sparse`]),
//! geometric multigrid preconditioned CG ([`multigrid`]) and faer's sparse direct
//! solver as the reference ([`direct`]); the same discretisation on the composite
//! grid of an adaptive forest ([`forest_mac`], [`forest_pressure`],
//! [`forest_viscous`]) with multigrid over the forest's hierarchy ([`forest_multigrid`]), momentum advection on it
//! ([`momentum`]) and one projection step on it ([`forest_projection`]); the
//! validation problems with analytic answers on adapted and uniform forests
//! ([`validation`]); a generated model coupled to the flow ([`coupled`]); with the feature `mpi`, the
//! multigrid-preconditioned CG split over MPI ranks (`distributed`).

pub mod advection;
pub mod coupled;
pub mod diagnostics;
pub mod direct;
#[cfg(feature = "mpi")]
pub mod distributed;
pub mod envelope;
pub mod forest_mac;
pub mod forest_multigrid;
pub mod forest_pressure;
pub mod forest_projection;
pub mod forest_viscous;
pub mod mac;
pub mod momentum;
pub mod multicolour;
pub mod multigrid;
pub mod poisson;
pub mod sparse;
pub mod timestep;
pub mod validation;
pub mod viscous;
