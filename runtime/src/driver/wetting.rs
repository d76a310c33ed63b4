//! The wetting diagnostics of spec §8 (triple junction, angles on the `k δ` circle,
//! base radius, contact-line speed `U_CL = dR/dt` by backward differences between
//! rows, capillary number, compositions at the drop's centre and near the junction,
//! phase volumes) as CSV columns of a 2D run: [`crate::analysis::WettingTracker`]
//! behind the schedule's [`Columns`] hook. Undefined values are empty cells.
//!
//! The tracker follows the junction from row to row; a resumed run starts it afresh,
//! so its first row has no contact-line speed (the rates need two rows of one run).

use super::schedule::{Columns, FieldState};
use super::RunError;
use crate::analysis::{WettingProbeSpec, WettingScales, WettingTracker};
use crate::interface::ParameterMap;
use crate::io::csv::Value;
use crate::model::{Model, ModelInfo};
use crate::solver::SolverError;

/// The wetting tracker of a run, as CSV columns.
pub struct WettingColumns {
    tracker: WettingTracker,
}

impl WettingColumns {
    /// The columns of `spec` for `model` (parameters set): δ and σ_LV from the
    /// model's parameters (spec §7 estimates) unless `spec` gives δ.
    pub fn new(model: &dyn Model<2>, spec: &WettingProbeSpec) -> Result<Self, RunError> {
        let scales =
            WettingScales::estimate(&|n| model.param(n), &ParameterMap::default(), spec)
                .map_err(|e| RunError::Solver(SolverError::Invalid(format!("wetting: {e}"))))?;
        Ok(WettingColumns {
            tracker: WettingTracker::new(spec.clone(), scales),
        })
    }
}

impl Columns<2> for WettingColumns {
    fn names(&self, _: &ModelInfo) -> Vec<String> {
        self.tracker.column_names()
    }

    fn values(&mut self, state: &FieldState<'_, 2>) -> Vec<Value> {
        self.tracker
            .columns(state.forest, state.blocks, state.model.info(), state.time)
            .into_iter()
            .map(|(_, v)| v.map_or(Value::Empty, Value::Real))
            .collect()
    }
}
