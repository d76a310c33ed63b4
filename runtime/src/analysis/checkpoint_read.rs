//! A checkpoint read back as an analysis frame: the forest and every leaf's interior
//! cell values it stores, the model's dependent fields evaluated from them, and for a
//! coupled run the cell-centred velocity `u_0`, `u_1` (the mean of each cell's two
//! faces normal to it, [`CompositeGrid::cell_velocity`]) and the pressure `p` — the
//! fields of the `.vtu` frame a run writes at the same step, from the same f64
//! values, on the checkpoint's own domain and boundaries.

use std::path::Path;

use super::{AnalysisError, CellFields};
use crate::flow::forest_mac::CompositeGrid;
use crate::io::checkpoint;
use crate::model::Model;

/// One checkpoint as a frame.
#[derive(Clone, Debug)]
pub struct CheckpointFrame {
    /// The checkpoint's time, s.
    pub time: f64,
    /// Its step.
    pub step: u64,
    /// Its fields on its forest.
    pub fields: CellFields,
}

/// Read the checkpoint at `path`, written by a 2D run of `model` (its name and
/// field names must match the file's), as a frame.
pub fn read_checkpoint<M: Model<2>>(
    model: M,
    path: &Path,
) -> Result<CheckpointFrame, AnalysisError> {
    let bad = |what: String| AnalysisError::Mesh(format!("{}: {what}", path.display()));
    let (sim, flow) = checkpoint::read_with::<2, M>(model, path).map_err(|e| bad(e.to_string()))?;
    let forest = sim.forest();
    let mut extra = Vec::new();
    if let Some(flow) = flow {
        let grid = CompositeGrid::from_forest(forest, flow.settings.boundary)
            .map_err(|e| bad(e.to_string()))?;
        if flow.velocity.len() != grid.velocity_len() || flow.pressure.len() != grid.cell_count() {
            return Err(bad(format!(
                "{} velocities and {} pressures for a grid of {} faces and {} cells",
                flow.velocity.len(),
                flow.pressure.len(),
                grid.velocity_len(),
                grid.cell_count()
            )));
        }
        let u = grid.cell_velocity(&flow.velocity);
        for a in 0..2 {
            extra.push((
                format!("u_{a}"),
                u.iter().skip(a).step_by(3).copied().collect(),
            ));
        }
        extra.push(("p".to_string(), flow.pressure));
    }
    let fields = CellFields::from_blocks(forest, sim.blocks(), sim.model.info(), extra)?;
    Ok(CheckpointFrame {
        time: sim.time(),
        step: sim.step_count(),
        fields,
    })
}
