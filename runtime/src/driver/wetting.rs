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
use crate::io::csv::{ColumnInfo, Value};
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

    fn column_info(&self, _: &ModelInfo) -> Vec<ColumnInfo> {
        self.tracker
            .column_names()
            .into_iter()
            .map(|name| {
                let (unit, what) = wetting_unit(&name);
                ColumnInfo::new(name, unit, what)
            })
            .collect()
    }

    fn values(&mut self, state: &FieldState<'_, 2>) -> Vec<Value> {
        self.tracker
            .columns(state.forest, state.blocks, state.model.info(), state.time)
            .into_iter()
            .map(|(_, v)| v.map_or(Value::Empty, Value::Real))
            .collect()
    }
}

/// The unit and meaning of a wetting column (empty where the diagnostic is undefined
/// at a row).
fn wetting_unit(name: &str) -> (String, String) {
    let (unit, what) = match name {
        "tj_r" => ("m", "r of the triple junction"),
        "tj_z" => ("m", "z of the triple junction"),
        "tj_residual" => ("1", "Σ (φ_i − 1/3)² at the junction"),
        "tj_exact" => (
            "1",
            "1 where every φ_i is 1/3 at the junction (R = 0), 0 for the least-R point",
        ),
        "theta_1" => ("degree", "θ₁: the LV interface against the horizontal, inside the liquid, on the k δ circle"),
        "theta_2" => ("degree", "θ₂: the LS interface below the horizontal, on the k δ circle"),
        "theta_3" => ("degree", "θ₃: the SV interface against the horizontal, on the k δ circle"),
        "theta_L" => ("degree", "θ_L = θ₁ + θ₂"),
        "base_radius" => ("m", "the drop's base radius (r of the junction)"),
        "contact_line_speed" => ("m/s", "dR/dt of the base radius, backward difference between rows"),
        "capillary_number" => ("1", "Ca = μ_L U_CL / σ_LV"),
        "theta_apparent" => (
            "degree",
            "the apparent angle of a spherical cap fitted to the φ_L = ½ contour away from the junction",
        ),
        "volume_liquid" | "volume_solid" | "volume_vapour" => (
            "m³",
            "∫ φ dV of the phase (the full body of revolution in axisymmetric geometry)",
        ),
        _ => {
            let species = name.rsplit_once('_').map_or(name, |(s, _)| s);
            let place = if name.ends_with("_centre") {
                "at the drop's centre"
            } else {
                "near the triple junction"
            };
            return (format!("[{species}]"), format!("{species} {place}"));
        }
    };
    (unit.to_string(), what.to_string())
}
