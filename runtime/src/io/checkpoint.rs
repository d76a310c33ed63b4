//! Binary checkpoints: the exact f64 bits of the domain, the forest (roots, block
//! size, leaves in forest order), every leaf's interior cell data, the clock (time,
//! step, last and cached automatic Δt) and the stepping and regridding options, then
//! (version 3) a flag and, for a coupled run, the flow's section: the coupling's
//! [`CoupledSettings`] field by field (version 4: with the model's sub-step cap;
//! version 5: with the capillary criterion and its smallest viscosity; version 6:
//! with the splitting; version 7: with the multigrid smoother), the face velocities
//! and the cell pressures (version 6: then a flag and the step before); followed by
//! an FNV-1a 64 checksum.
//! Restoring rebuilds the same forest (checked by [`Forest::from_leaves`]) and the
//! ghosts are refilled from the interiors before any use, so a restarted run
//! continues bit for bit.
//!
//! Version 6 files load with the lexicographic smoother, version 5 files also with
//! the Lie splitting, version 4 files also with the Brackbill capillary criterion,
//! version 3 files also with no model sub-steps (they had no slot for them). Version
//! 2 files (no flow section) still load, as runs without flow; a run with flow
//! refuses them with a message saying so.

use super::write_atomic;
use crate::flow::advection::Limiter;
use crate::flow::coupled::{CoupledSettings, CoupledSimulation, Splitting};
use crate::flow::mac::FlowBoundary;
use crate::flow::multigrid::Smoother;
use crate::flow::timestep::CapillaryLimit;
use crate::mesh::{BlockData, BlockKey, BlockLayout, Boundary, Domain, Forest, Geometry, IVec};
use crate::model::{ForcingForm, Model, ModelInfo};
use crate::solver::{Integrator, RegridPolicy, Simulation, SolverError, StepOptions};
use std::path::Path;

const MAGIC: &[u8; 8] = b"ONSGCKPT";
const VERSION: u32 = 7;
/// The last version whose flow section has no smoother, still read.
const VERSION_WITHOUT_SMOOTHER: u32 = 6;
/// The last version whose flow section has no splitting and no step before, still
/// read.
const VERSION_WITHOUT_SPLITTING: u32 = 5;
/// The last version whose flow section has no capillary criterion, still read.
const VERSION_WITHOUT_CAPILLARY: u32 = 4;
/// The last version whose flow section has no model sub-step cap, still read.
const VERSION_WITHOUT_SUBSTEPS: u32 = 3;
/// The last version without a flow section, still read.
const VERSION_WITHOUT_FLOW: u32 = 2;

/// The flow's section of a coupled run's checkpoint: the coupling's settings as they
/// are, the normal velocity on every velocity unknown (the composite grid's face
/// order) and the pressure on every leaf cell (its cell order).
#[derive(Clone, Debug, PartialEq)]
pub struct FlowSection {
    /// The coupling's settings (from a version-3 file with
    /// [`CoupledSettings::model_substeps`] `None`).
    pub settings: CoupledSettings,
    /// Face velocities.
    pub velocity: Vec<f64>,
    /// Cell pressures.
    pub pressure: Vec<f64>,
    /// The step before (`uⁿ⁻¹`, `Δtⁿ⁻¹`) of [`Splitting::SecondOrder`] (from
    /// version 6; `None` before, and for a run that keeps none).
    pub previous: Option<(Vec<f64>, f64)>,
}

fn flow_boundary_code(b: FlowBoundary) -> u8 {
    match b {
        FlowBoundary::NoSlip => 0,
        FlowBoundary::FreeSlip => 1,
        FlowBoundary::SymmetryAxis => 2,
        FlowBoundary::Periodic => 3,
    }
}

fn capillary_code(c: CapillaryLimit) -> u8 {
    match c {
        CapillaryLimit::Brackbill => 0,
        CapillaryLimit::GalusinskiVigneaux => 1,
    }
}

fn splitting_code(s: Splitting) -> u8 {
    match s {
        Splitting::Lie => 0,
        Splitting::SecondOrder => 1,
    }
}

fn splitting_from(c: u8) -> Result<Splitting, SolverError> {
    match c {
        0 => Ok(Splitting::Lie),
        1 => Ok(Splitting::SecondOrder),
        _ => Err(bad(format!("splitting code {c}"))),
    }
}

fn smoother_code(s: Smoother) -> u8 {
    match s {
        Smoother::Lexicographic => 0,
        Smoother::Multicolour => 1,
    }
}

fn smoother_from(c: u8) -> Result<Smoother, SolverError> {
    match c {
        0 => Ok(Smoother::Lexicographic),
        1 => Ok(Smoother::Multicolour),
        _ => Err(bad(format!("smoother code {c}"))),
    }
}

fn capillary_from(c: u8) -> Result<CapillaryLimit, SolverError> {
    match c {
        0 => Ok(CapillaryLimit::Brackbill),
        1 => Ok(CapillaryLimit::GalusinskiVigneaux),
        _ => Err(bad(format!("capillary limit code {c}"))),
    }
}

fn flow_boundary_from(c: u8) -> Result<FlowBoundary, SolverError> {
    match c {
        0 => Ok(FlowBoundary::NoSlip),
        1 => Ok(FlowBoundary::FreeSlip),
        2 => Ok(FlowBoundary::SymmetryAxis),
        3 => Ok(FlowBoundary::Periodic),
        _ => Err(bad(format!("flow boundary code {c}"))),
    }
}

const LIMITERS: [Limiter; 6] = [
    Limiter::Upwind,
    Limiter::Minmod,
    Limiter::VanLeer,
    Limiter::MonotonizedCentral,
    Limiter::Koren,
    Limiter::Superbee,
];

fn limiter_code(l: Limiter) -> u8 {
    match l {
        Limiter::Upwind => 0,
        Limiter::Minmod => 1,
        Limiter::VanLeer => 2,
        Limiter::MonotonizedCentral => 3,
        Limiter::Koren => 4,
        Limiter::Superbee => 5,
    }
}

fn forcing_code(f: ForcingForm) -> u8 {
    match f {
        ForcingForm::PhiGradMu => 0,
        ForcingForm::MuGradPhi => 1,
    }
}

impl Writer {
    fn f64s(&mut self, v: &[f64]) {
        self.u64(v.len() as u64);
        for &x in v {
            self.f64(x);
        }
    }

    /// The flow section: the settings field by field, then the velocities and
    /// pressures.
    fn flow(
        &mut self,
        f: &CoupledSettings,
        velocity: &[f64],
        pressure: &[f64],
        previous: Option<(&[f64], f64)>,
    ) {
        for sides in &f.boundary {
            for &b in sides {
                self.u8(flow_boundary_code(b));
            }
        }
        self.u8(forcing_code(f.forcing));
        self.f64(f.gravity[0]);
        self.f64(f.gravity[1]);
        self.u8(limiter_code(f.limiter));
        self.f64(f.viscous_tolerance);
        self.f64(f.pressure_tolerance);
        self.u64(f.max_iterations as u64);
        self.f64(f.cfl);
        self.f64(f.rho[0]);
        self.f64(f.rho[1]);
        self.opt_f64(f.surface_tension);
        self.opt_f64(f.ceiling);
        self.u64(f.regrid_every);
        // 0: no sub-steps (a cap is at least 1).
        self.u64(f.model_substeps.map_or(0, u64::from));
        self.u8(capillary_code(f.capillary));
        self.opt_f64(f.mu_min);
        self.u8(splitting_code(f.splitting));
        self.u8(smoother_code(f.smoother));
        self.f64s(velocity);
        self.f64s(pressure);
        match previous {
            None => self.u8(0),
            Some((u, dt)) => {
                self.u8(1);
                self.f64s(u);
                self.f64(dt);
            }
        }
    }
}

impl Reader<'_> {
    fn f64s(&mut self) -> Result<Vec<f64>, SolverError> {
        let n = self.u64()? as usize;
        if n > (self.b.len() - self.at) / 8 {
            return Err(bad("truncated"));
        }
        (0..n).map(|_| self.f64()).collect()
    }

    fn flow(&mut self, version: u32) -> Result<FlowSection, SolverError> {
        let mut boundaries = [[FlowBoundary::NoSlip; 2]; 2];
        for sides in boundaries.iter_mut() {
            for b in sides.iter_mut() {
                *b = flow_boundary_from(self.u8()?)?;
            }
        }
        let forcing = match self.u8()? {
            0 => ForcingForm::PhiGradMu,
            1 => ForcingForm::MuGradPhi,
            c => return Err(bad(format!("forcing code {c}"))),
        };
        let gravity = [self.f64()?, self.f64()?];
        let code = self.u8()?;
        let limiter = *LIMITERS
            .get(code as usize)
            .ok_or_else(|| bad(format!("limiter code {code}")))?;
        let settings = CoupledSettings {
            boundary: boundaries,
            forcing,
            gravity,
            limiter,
            viscous_tolerance: self.f64()?,
            pressure_tolerance: self.f64()?,
            max_iterations: self.u64()? as usize,
            cfl: self.f64()?,
            rho: [self.f64()?, self.f64()?],
            surface_tension: self.opt_f64()?,
            ceiling: self.opt_f64()?,
            regrid_every: self.u64()?,
            model_substeps: if version > VERSION_WITHOUT_SUBSTEPS {
                match self.u64()? {
                    0 => None,
                    n => {
                        Some(u32::try_from(n).map_err(|_| bad(format!("model sub-step cap {n}")))?)
                    }
                }
            } else {
                None
            },
            capillary: CapillaryLimit::Brackbill,
            mu_min: None,
            splitting: Splitting::Lie,
            smoother: Smoother::Lexicographic,
        };
        let settings = if version > VERSION_WITHOUT_CAPILLARY {
            CoupledSettings {
                capillary: capillary_from(self.u8()?)?,
                mu_min: self.opt_f64()?,
                ..settings
            }
        } else {
            settings
        };
        let with_splitting = version > VERSION_WITHOUT_SPLITTING;
        let settings = if with_splitting {
            CoupledSettings {
                splitting: splitting_from(self.u8()?)?,
                ..settings
            }
        } else {
            settings
        };
        let settings = if version > VERSION_WITHOUT_SMOOTHER {
            CoupledSettings {
                smoother: smoother_from(self.u8()?)?,
                ..settings
            }
        } else {
            settings
        };
        let (velocity, pressure) = (self.f64s()?, self.f64s()?);
        // From version 6: a flag byte, then the step before if it is 1.
        let previous = if with_splitting && self.u8()? != 0 {
            Some((self.f64s()?, self.f64()?))
        } else {
            None
        };
        Ok(FlowSection {
            settings,
            velocity,
            pressure,
            previous,
        })
    }
}

fn fnv1a(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf29ce484222325u64, |h, &b| {
        (h ^ b as u64).wrapping_mul(0x100000001b3)
    })
}

#[derive(Default)]
struct Writer(Vec<u8>);

impl Writer {
    fn u8(&mut self, v: u8) {
        self.0.push(v);
    }
    fn u32(&mut self, v: u32) {
        self.0.extend_from_slice(&v.to_le_bytes());
    }
    fn u64(&mut self, v: u64) {
        self.0.extend_from_slice(&v.to_le_bytes());
    }
    fn i64(&mut self, v: i64) {
        self.0.extend_from_slice(&v.to_le_bytes());
    }
    fn f64(&mut self, v: f64) {
        self.u64(v.to_bits());
    }
    fn str(&mut self, s: &str) {
        self.u32(s.len() as u32);
        self.0.extend_from_slice(s.as_bytes());
    }
    fn opt_f64(&mut self, v: Option<f64>) {
        self.u8(v.is_some() as u8);
        self.f64(v.unwrap_or(0.0));
    }
}

struct Reader<'a> {
    b: &'a [u8],
    at: usize,
}

fn bad(msg: impl Into<String>) -> SolverError {
    SolverError::Invalid(format!("checkpoint: {}", msg.into()))
}

impl Reader<'_> {
    fn take(&mut self, n: usize) -> Result<&[u8], SolverError> {
        let s = self
            .b
            .get(self.at..self.at + n)
            .ok_or_else(|| bad("truncated"))?;
        self.at += n;
        Ok(s)
    }
    fn u8(&mut self) -> Result<u8, SolverError> {
        Ok(self.take(1)?[0])
    }
    fn u32(&mut self) -> Result<u32, SolverError> {
        Ok(u32::from_le_bytes(self.take(4)?.try_into().unwrap()))
    }
    fn u64(&mut self) -> Result<u64, SolverError> {
        Ok(u64::from_le_bytes(self.take(8)?.try_into().unwrap()))
    }
    fn i64(&mut self) -> Result<i64, SolverError> {
        Ok(i64::from_le_bytes(self.take(8)?.try_into().unwrap()))
    }
    fn f64(&mut self) -> Result<f64, SolverError> {
        Ok(f64::from_bits(self.u64()?))
    }
    fn str(&mut self) -> Result<String, SolverError> {
        let n = self.u32()? as usize;
        String::from_utf8(self.take(n)?.to_vec()).map_err(|_| bad("bad string"))
    }
    fn opt_f64(&mut self) -> Result<Option<f64>, SolverError> {
        let some = self.u8()? != 0;
        let v = self.f64()?;
        Ok(some.then_some(v))
    }
}

fn boundary_code(b: Boundary) -> u8 {
    match b {
        Boundary::Wall => 0,
        Boundary::SymmetryAxis => 1,
        Boundary::Periodic => 2,
    }
}

fn boundary_from(c: u8) -> Result<Boundary, SolverError> {
    match c {
        0 => Ok(Boundary::Wall),
        1 => Ok(Boundary::SymmetryAxis),
        2 => Ok(Boundary::Periodic),
        _ => Err(bad(format!("boundary code {c}"))),
    }
}

/// What a checkpoint of a phase-field run stores, borrowed from wherever it lives:
/// a [`Simulation`], or the whole field of a run split over ranks gathered onto the
/// rank that writes (its bytes are then the serial run's).
pub struct PhaseState<'a, const D: usize> {
    /// The model's metadata (its name and field names are checked on restore).
    pub info: &'a ModelInfo,
    /// The forest.
    pub forest: &'a Forest<D>,
    /// One block per leaf in forest order (the interiors are stored).
    pub blocks: &'a [BlockData<D>],
    /// Stepping options.
    pub options: &'a StepOptions,
    /// Refinement policy.
    pub regrid: Option<RegridPolicy>,
    /// Time (s).
    pub time: f64,
    /// Steps taken.
    pub step: u64,
    /// Last Δt (s).
    pub last_dt: f64,
    /// The cached automatic Δt.
    pub cached_dt: Option<f64>,
}

impl<'a, const D: usize> PhaseState<'a, D> {
    /// The state of `sim`.
    pub fn of<M: Model<D>>(sim: &'a Simulation<D, M>) -> Self {
        PhaseState {
            info: sim.model.info(),
            forest: sim.forest(),
            blocks: sim.blocks(),
            options: &sim.options,
            regrid: sim.regrid,
            time: sim.time(),
            step: sim.step_count(),
            last_dt: sim.last_dt(),
            cached_dt: sim.cached_dt(),
        }
    }
}

/// The checkpoint bytes of a run without flow.
pub fn to_bytes<const D: usize, M: Model<D>>(sim: &Simulation<D, M>) -> Vec<u8> {
    state_to_bytes(&PhaseState::of(sim))
}

/// The checkpoint bytes of a run without flow from its state.
pub fn state_to_bytes<const D: usize>(state: &PhaseState<'_, D>) -> Vec<u8> {
    encode(state, None::<fn(&mut Writer)>)
}

/// The checkpoint bytes of a coupled run: the phase simulation's, then the flow's
/// section ([`FlowSection`]).
pub fn to_bytes_coupled<M: Model<2>>(sim: &CoupledSimulation<M>) -> Vec<u8> {
    encode(
        &PhaseState::of(sim.phase()),
        Some(|w: &mut Writer| {
            w.flow(
                sim.settings(),
                sim.velocity(),
                sim.pressure(),
                sim.previous_step(),
            )
        }),
    )
}

/// The phase simulation's bytes, the flow flag and the flow's section (written by
/// `flow`), the checksum.
fn encode<const D: usize>(
    sim: &PhaseState<'_, D>,
    flow: Option<impl FnOnce(&mut Writer)>,
) -> Vec<u8> {
    let mut w = Writer::default();
    w.0.extend_from_slice(MAGIC);
    w.u32(VERSION);
    w.u32(D as u32);
    let info = sim.info;
    let n_fields = info.fields.len();
    w.str(info.name);
    w.u32(info.fields.len() as u32);
    for f in info.fields {
        w.str(f.name);
    }
    let forest = sim.forest;
    let d = forest.domain();
    w.u8(match d.geometry {
        Geometry::Cartesian => 0,
        Geometry::Axisymmetric => 1,
    });
    for a in 0..D {
        w.f64(d.lo[a]);
        w.f64(d.hi[a]);
        w.u64(forest.roots()[a] as u64);
        w.u8(boundary_code(d.boundaries[a][0]));
        w.u8(boundary_code(d.boundaries[a][1]));
    }
    w.u64(forest.layout().n as u64);
    let o = sim.options;
    w.u8(o.integrator.code());
    w.f64(o.cfl);
    w.f64(o.dt_max);
    w.opt_f64(o.dt_fixed);
    w.u64(o.dt_every);
    w.u64(o.regrid_every);
    w.u8(sim.regrid.is_some() as u8);
    let r = sim.regrid.unwrap_or(RegridPolicy {
        max_level: 0,
        band: [0.0, 0.0],
        gradient_threshold: None,
        buffer: 0,
    });
    w.u8(r.max_level);
    w.f64(r.band[0]);
    w.f64(r.band[1]);
    w.opt_f64(r.gradient_threshold);
    w.u64(r.buffer as u64);
    w.f64(sim.time);
    w.u64(sim.step);
    w.f64(sim.last_dt);
    w.opt_f64(sim.cached_dt);
    w.u64(forest.len() as u64);
    for k in forest.leaves() {
        w.u8(k.level);
        for a in 0..D {
            w.i64(k.coords.0[a]);
        }
    }
    let interior = forest.layout().interior();
    for b in sim.blocks {
        for k in 0..n_fields {
            for c in interior.iter() {
                w.f64(b.get(k, c));
            }
        }
    }
    w.u8(flow.is_some() as u8);
    if let Some(section) = flow {
        section(&mut w);
    }
    let sum = fnv1a(&w.0);
    w.u64(sum);
    w.0
}

/// Rebuild a run of `model` without flow from checkpoint bytes; the model's name and
/// field names must match. A source term is not stored: set it again after
/// restoring. A checkpoint of a coupled run is refused.
pub fn from_bytes<const D: usize, M: Model<D>>(
    model: M,
    bytes: &[u8],
) -> Result<Simulation<D, M>, SolverError> {
    match from_bytes_with(model, bytes)? {
        (sim, None) => Ok(sim),
        (_, Some(_)) => Err(bad(
            "written by a run with flow; resume it with its [flow] section",
        )),
    }
}

/// Rebuild a run of `model` from checkpoint bytes, with the flow's section if the
/// checkpoint has one (version 2 files have none).
pub fn from_bytes_with<const D: usize, M: Model<D>>(
    model: M,
    bytes: &[u8],
) -> Result<(Simulation<D, M>, Option<FlowSection>), SolverError> {
    if bytes.len() < MAGIC.len() + 8 || &bytes[..8] != MAGIC {
        return Err(bad("not an onsager checkpoint"));
    }
    let (body, tail) = bytes.split_at(bytes.len() - 8);
    if fnv1a(body) != u64::from_le_bytes(tail.try_into().unwrap()) {
        return Err(bad("checksum mismatch (corrupt or truncated file)"));
    }
    let mut r = Reader { b: body, at: 8 };
    let version = r.u32()?;
    if !(VERSION_WITHOUT_FLOW..=VERSION).contains(&version) {
        return Err(bad(format!(
            "version {version}, expected {VERSION} (or {VERSION_WITHOUT_SPLITTING}, \
             {VERSION_WITHOUT_CAPILLARY}, {VERSION_WITHOUT_SUBSTEPS}, or \
             {VERSION_WITHOUT_FLOW} without flow)"
        )));
    }
    let dim = r.u32()? as usize;
    if dim != D {
        return Err(bad(format!("written in {dim} dimensions, reading in {D}")));
    }
    let info = model.info();
    let name = r.str()?;
    if name != info.name {
        return Err(bad(format!("model `{name}`, expected `{}`", info.name)));
    }
    let n = r.u32()? as usize;
    if n != info.fields.len() {
        return Err(bad(format!("{n} fields, model has {}", info.fields.len())));
    }
    for f in info.fields {
        let got = r.str()?;
        if got != f.name {
            return Err(bad(format!("field `{got}`, model has `{}`", f.name)));
        }
    }
    let geometry = match r.u8()? {
        0 => Geometry::Cartesian,
        1 => Geometry::Axisymmetric,
        g => return Err(bad(format!("geometry code {g}"))),
    };
    let mut domain = Domain {
        lo: [0.0; D],
        hi: [0.0; D],
        boundaries: [[Boundary::Wall; 2]; D],
        geometry,
    };
    let mut roots = [0usize; D];
    for (a, root) in roots.iter_mut().enumerate() {
        domain.lo[a] = r.f64()?;
        domain.hi[a] = r.f64()?;
        *root = r.u64()? as usize;
        domain.boundaries[a] = [boundary_from(r.u8()?)?, boundary_from(r.u8()?)?];
    }
    let block_n = r.u64()? as usize;
    if !(block_n.is_multiple_of(2) && block_n >= 2 * crate::mesh::GHOSTS) {
        return Err(bad(format!("block size {block_n}")));
    }
    let layout = BlockLayout::<D>::new(block_n);
    let code = r.u8()?;
    let options = StepOptions {
        integrator: Integrator::from_code(code).ok_or_else(|| bad(format!("integrator {code}")))?,
        cfl: r.f64()?,
        dt_max: r.f64()?,
        dt_fixed: r.opt_f64()?,
        dt_every: r.u64()?,
        regrid_every: r.u64()?,
    };
    let has_regrid = r.u8()? != 0;
    let policy = RegridPolicy {
        max_level: r.u8()?,
        band: [r.f64()?, r.f64()?],
        gradient_threshold: r.opt_f64()?,
        buffer: r.u64()? as usize,
    };
    let (time, step, dt) = (r.f64()?, r.u64()?, r.f64()?);
    let cached = r.opt_f64()?;
    let count = r.u64()? as usize;
    let mut leaves = Vec::with_capacity(count.min(1 << 20));
    for _ in 0..count {
        let level = r.u8()?;
        let mut coords = [0i64; D];
        for c in coords.iter_mut() {
            *c = r.i64()?;
        }
        leaves.push(BlockKey {
            level,
            coords: IVec(coords),
        });
    }
    let forest = Forest::from_leaves(domain, roots, layout, leaves.clone())?;
    if forest.leaves() != leaves.as_slice() {
        return Err(bad("leaves are not in forest order"));
    }
    let interior = layout.interior();
    let mut blocks = Vec::with_capacity(count);
    for _ in 0..count {
        let mut b = BlockData::zeros(layout, n);
        for k in 0..n {
            for c in interior.iter() {
                b.set(k, c, r.f64()?);
            }
        }
        blocks.push(b);
    }
    let flow = if version > VERSION_WITHOUT_FLOW && r.u8()? != 0 {
        Some(r.flow(version)?)
    } else {
        None
    };
    if r.at != body.len() {
        return Err(bad("trailing bytes"));
    }
    let mut sim = Simulation::new(model, forest, blocks)?;
    sim.options = options;
    sim.regrid = has_regrid.then_some(policy);
    sim.set_clock(time, step, dt);
    sim.set_cached_dt(cached);
    Ok((sim, flow))
}

/// Write a checkpoint file atomically.
pub fn write<const D: usize, M: Model<D>>(
    path: &Path,
    sim: &Simulation<D, M>,
) -> std::io::Result<()> {
    write_atomic(path, &to_bytes(sim))
}

/// Write a checkpoint file of a coupled run atomically.
pub fn write_coupled<M: Model<2>>(path: &Path, sim: &CoupledSimulation<M>) -> std::io::Result<()> {
    write_atomic(path, &to_bytes_coupled(sim))
}

/// Read a checkpoint file of a run without flow.
pub fn read<const D: usize, M: Model<D>>(
    model: M,
    path: &Path,
) -> Result<Simulation<D, M>, SolverError> {
    let bytes = std::fs::read(path).map_err(|e| bad(format!("{}: {e}", path.display())))?;
    from_bytes(model, &bytes)
}

/// Read a checkpoint file, with the flow's section if it has one.
pub fn read_with<const D: usize, M: Model<D>>(
    model: M,
    path: &Path,
) -> Result<(Simulation<D, M>, Option<FlowSection>), SolverError> {
    let bytes = std::fs::read(path).map_err(|e| bad(format!("{}: {e}", path.display())))?;
    from_bytes_with(model, &bytes)
}
