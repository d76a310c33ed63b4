//! Analysis of frames of multi-phase fields on the adaptive forest: cell-centred
//! fields as continuous functions of position ([`fields`]), the triple junction of
//! three phases ([`junction`]), circle probes and interface angles ([`probe`]), the
//! diagnostics of a drop wetting a substrate over consecutive frames ([`wetting`]),
//! the frames a run wrote read back ([`vtu_read`]) and its checkpoints read as frames
//! ([`checkpoint_read`]), and the sharp-interface theories they are compared with ([`theory`]).

pub mod checkpoint_read;
pub mod fields;
pub mod junction;
pub mod probe;
pub mod theory;
pub mod vtu_read;
pub mod wetting;

pub use checkpoint_read::{read_checkpoint, CheckpointFrame};
pub use fields::CellFields;
pub use junction::{find_junction, Junction, JunctionSearch};
pub use probe::{circle_crossings, CircleCrossings, Crossing, InterfaceAngles, Phases};
pub use wetting::{
    frame_diagnostics, phase_change_profile, FrameDiagnostics, FrameRates, WettingProbeSpec,
    WettingScales, WettingTracker,
};

/// Why a frame could not be analysed.
#[derive(Clone, Debug, PartialEq)]
pub enum AnalysisError {
    /// A field the configuration names is not in the frame.
    MissingField {
        /// The missing name.
        name: String,
        /// The frame's fields.
        known: Vec<String>,
    },
    /// A model parameter the scales need is missing.
    MissingParameter(String),
    /// The probe circle leaves the domain.
    RadiusLeavesDomain {
        /// Its radius.
        radius: f64,
        /// Its centre.
        centre: [f64; 2],
        /// The domain's low corner.
        lo: [f64; 2],
        /// The domain's high corner.
        hi: [f64; 2],
    },
    /// The mesh or the cell arrays are inconsistent.
    Mesh(String),
}

impl std::fmt::Display for AnalysisError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            AnalysisError::MissingField { name, known } => write!(
                f,
                "no field `{name}` in the frame (it has {}); a wetting analysis needs the \
                 liquid, solid and vapour phase fields and the species it probes",
                known.join(", ")
            ),
            AnalysisError::MissingParameter(p) => write!(f, "the model has no parameter `{p}`"),
            AnalysisError::RadiusLeavesDomain {
                radius,
                centre,
                lo,
                hi,
            } => write!(
                f,
                "the probe circle of radius {radius:e} m about ({:e}, {:e}) leaves the domain \
                 [{:e}, {:e}] × [{:e}, {:e}]",
                centre[0], centre[1], lo[0], hi[0], lo[1], hi[1]
            ),
            AnalysisError::Mesh(m) => write!(f, "{m}"),
        }
    }
}

impl std::error::Error for AnalysisError {}

#[cfg(test)]
mod tests;
