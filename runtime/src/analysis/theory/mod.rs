//! Sharp-interface theories the simulated contact line is compared with (spec §9):
//! Cox's dynamic angle with the Hoffman–Voinov–Tanner limit ([`cox`]) and the
//! creeping flow in two wedges on an inclined substrate ([`huh_scriven`]).

pub mod cox;
pub mod huh_scriven;

pub use cox::{cox_g, cox_integrand, cox_theta_d, hvt_theta_d, CoxError};
pub use huh_scriven::{sign_change_alpha1, Fluid, Frame, HuhScriven, HuhScrivenError};
