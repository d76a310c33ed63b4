//! The memory a run's mesh needs, estimated before it is allocated, against a limit:
//! a fraction of the machine's physical memory ([`MEMORY_FRACTION`] of `MemTotal` in
//! `/proc/meminfo`), or the configuration's `mesh.memory_limit_gib`, or the
//! environment variable [`MEMORY_LIMIT_ENV`] (GiB; it overrides both).
//!
//! A leaf cell costs at least `8 n (b + 2g)^D / b^D` bytes per array of `n` fields on
//! blocks of `b^D` cells with `g` ghost layers, and a simulation holds at least
//! [`ARRAYS_PER_FIELD`] such arrays (the state, the integrator's three stages, the
//! potentials): [`bytes_per_cell`] is that lower bound. The level-0 grid is checked
//! from `base_cells` alone, before its forest exists; each refinement level of the
//! initial conditions is checked from the leaf count of the adapted forest (block keys
//! only) before its field data are sampled ([`super::initial`]), so that a grid that
//! cannot fit is refused with its estimate and the limit instead of aborting on
//! allocation.

use super::schema::RunConfig;
use super::validate::ConfigError;
use crate::mesh::GHOSTS;

/// The environment variable overriding the memory limit, in GiB.
pub const MEMORY_LIMIT_ENV: &str = "ONSAGER_MEMORY_LIMIT_GIB";

/// The fraction of physical memory a run may plan to use by default.
pub const MEMORY_FRACTION: f64 = 0.75;

/// The limit where `/proc/meminfo` cannot be read (not Linux), GiB.
pub const FALLBACK_LIMIT_GIB: f64 = 8.0;

/// Field arrays per cell that every simulation holds: the state, the integrator's
/// stages `k`, `y1`, `y2` and the potentials μ.
pub const ARRAYS_PER_FIELD: usize = 5;

const GIB: f64 = (1u64 << 30) as f64;

/// The memory limit of a run and where it comes from.
#[derive(Clone, Debug, PartialEq)]
pub struct MemoryLimit {
    /// Bytes.
    pub bytes: f64,
    /// Where it was set, for messages.
    pub source: String,
}

impl MemoryLimit {
    /// The limit of `config`: [`MEMORY_LIMIT_ENV`] if set, else
    /// `mesh.memory_limit_gib`, else [`MEMORY_FRACTION`] of `MemTotal`.
    pub fn of(config: &RunConfig) -> Result<Self, ConfigError> {
        if let Ok(text) = std::env::var(MEMORY_LIMIT_ENV) {
            return match text.trim().parse::<f64>() {
                Ok(g) if g.is_finite() && g > 0.0 => Ok(MemoryLimit {
                    bytes: g * GIB,
                    source: format!("{MEMORY_LIMIT_ENV}={text}"),
                }),
                _ => Err(ConfigError(vec![format!(
                    "{MEMORY_LIMIT_ENV}={text}: must be a positive number of GiB"
                )])),
            };
        }
        if let Some(g) = config.mesh.memory_limit_gib {
            return Ok(MemoryLimit {
                bytes: g * GIB,
                source: "mesh.memory_limit_gib".into(),
            });
        }
        Ok(match physical_memory() {
            Some(total) => MemoryLimit {
                bytes: MEMORY_FRACTION * total,
                source: format!(
                    "{:.0} % of the {:.1} GiB of physical memory (set mesh.memory_limit_gib \
                     or {MEMORY_LIMIT_ENV} to change it)",
                    100.0 * MEMORY_FRACTION,
                    total / GIB
                ),
            },
            None => MemoryLimit {
                bytes: FALLBACK_LIMIT_GIB * GIB,
                source: format!(
                    "the default of {FALLBACK_LIMIT_GIB} GiB (/proc/meminfo unreadable; set \
                     mesh.memory_limit_gib or {MEMORY_LIMIT_ENV} to change it)"
                ),
            },
        })
    }

    /// Refuse `cells` leaf cells of `bytes_per_cell` each, described by `what`, if
    /// they exceed the limit.
    pub fn check(&self, what: &str, cells: f64, bytes_per_cell: f64) -> Result<(), ConfigError> {
        let bytes = cells * bytes_per_cell;
        if bytes <= self.bytes {
            return Ok(());
        }
        Err(ConfigError(vec![format!(
            "{what} {cells:.3e} leaf cells, which need at least {:.3} GiB ({bytes_per_cell:.0} bytes \
             per cell), above the limit of {:.3} GiB ({}); use fewer base cells or a lower \
             mesh.max_level",
            bytes / GIB,
            self.bytes / GIB,
            self.source
        )]))
    }
}

/// `MemTotal` of `/proc/meminfo`, bytes.
pub fn physical_memory() -> Option<f64> {
    let text = std::fs::read_to_string("/proc/meminfo").ok()?;
    let line = text.lines().find(|l| l.starts_with("MemTotal:"))?;
    let kib: f64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kib * 1024.0)
}

/// The lower bound of the bytes per leaf cell of a `dim`-dimensional run of `fields`
/// fields on blocks of `block_cells^dim` cells (module documentation).
pub fn bytes_per_cell(dim: usize, fields: usize, block_cells: usize) -> f64 {
    let b = block_cells.max(1) as f64;
    let with_ghosts = (b + 2.0 * GHOSTS as f64) / b;
    8.0 * fields as f64 * with_ghosts.powi(dim as i32) * ARRAYS_PER_FIELD as f64
}

/// The level-0 cells of `config` (a float: an absurd product must not overflow).
pub fn base_cells(config: &RunConfig) -> f64 {
    config.domain.base_cells.iter().map(|&n| n as f64).product()
}
