//! Binary checkpoints: the exact f64 bits of the domain, the leaf set, the cell data,
//! the clock (time, step, last and cached automatic Δt) and the stepping and regridding options, followed
//! by an FNV-1a 64 checksum. Restoring rebuilds the same mesh (the graph is a
//! deterministic function of the leaves), so a restarted run continues bit for bit.

use super::write_atomic;
use crate::model::Model;
use crate::solver::adapt::RegridPolicy;
use crate::solver::{
    BoundaryKind, CellKey, CellMesh, Domain, Geometry, Integrator, Simulation, SolverError,
    StepOptions,
};
use std::path::Path;

const MAGIC: &[u8; 8] = b"ONSGCKPT";
const VERSION: u32 = 1;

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

fn boundary_code(b: BoundaryKind) -> u8 {
    match b {
        BoundaryKind::Wall => 0,
        BoundaryKind::Symmetry => 1,
        BoundaryKind::Periodic => 2,
    }
}

fn boundary_from(c: u8) -> Result<BoundaryKind, SolverError> {
    match c {
        0 => Ok(BoundaryKind::Wall),
        1 => Ok(BoundaryKind::Symmetry),
        2 => Ok(BoundaryKind::Periodic),
        _ => Err(bad(format!("boundary code {c}"))),
    }
}

/// The checkpoint bytes of a run.
pub fn to_bytes<const D: usize, M: Model<D>>(sim: &Simulation<D, M>) -> Vec<u8> {
    let mut w = Writer::default();
    w.0.extend_from_slice(MAGIC);
    w.u32(VERSION);
    w.u32(D as u32);
    let info = sim.model.info();
    w.str(info.name);
    w.u32(info.fields.len() as u32);
    for f in info.fields {
        w.str(f.name);
    }
    let d = &sim.mesh().domain;
    w.u8(match d.geometry {
        Geometry::Cartesian => 0,
        Geometry::Axisymmetric => 1,
    });
    for a in 0..D {
        w.f64(d.lo[a]);
        w.f64(d.hi[a]);
        w.u64(d.base_cells[a] as u64);
        w.u8(boundary_code(d.boundary[a][0]));
        w.u8(boundary_code(d.boundary[a][1]));
    }
    let o = &sim.options;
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
    w.f64(sim.time());
    w.u64(sim.step_count());
    w.f64(sim.last_dt());
    w.opt_f64(sim.cached_dt());
    let mesh = sim.mesh();
    w.u64(mesh.len() as u64);
    for k in &mesh.leaves {
        w.u8(k.level);
        for a in 0..D {
            w.i64(k.index[a]);
        }
    }
    for &v in sim.state() {
        w.f64(v);
    }
    let sum = fnv1a(&w.0);
    w.u64(sum);
    w.0
}

/// Rebuild a run of `model` from checkpoint bytes; the model's name and field names
/// must match. A source term is not stored: set it again after restoring.
pub fn from_bytes<const D: usize, M: Model<D>>(
    model: M,
    bytes: &[u8],
) -> Result<Simulation<D, M>, SolverError> {
    if bytes.len() < MAGIC.len() + 8 || &bytes[..8] != MAGIC {
        return Err(bad("not an onsager checkpoint"));
    }
    let (body, tail) = bytes.split_at(bytes.len() - 8);
    if fnv1a(body) != u64::from_le_bytes(tail.try_into().unwrap()) {
        return Err(bad("checksum mismatch (corrupt or truncated file)"));
    }
    let mut r = Reader { b: body, at: 8 };
    let version = r.u32()?;
    if version != VERSION {
        return Err(bad(format!("version {version}, expected {VERSION}")));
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
        base_cells: [0; D],
        geometry,
        boundary: [[BoundaryKind::Wall; 2]; D],
    };
    for a in 0..D {
        domain.lo[a] = r.f64()?;
        domain.hi[a] = r.f64()?;
        domain.base_cells[a] = r.u64()? as usize;
        domain.boundary[a] = [boundary_from(r.u8()?)?, boundary_from(r.u8()?)?];
    }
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
    let cells = r.u64()? as usize;
    let mut leaves = Vec::with_capacity(cells.min(1 << 24));
    for _ in 0..cells {
        let level = r.u8()?;
        let mut index = [0i64; D];
        for i in index.iter_mut() {
            *i = r.i64()?;
        }
        leaves.push(CellKey { level, index });
    }
    let mut state = Vec::with_capacity((cells * n).min(1 << 26));
    for _ in 0..cells * n {
        state.push(r.f64()?);
    }
    if r.at != body.len() {
        return Err(bad("trailing bytes"));
    }
    let mesh = CellMesh::new(domain, leaves.clone())?;
    if mesh.leaves != leaves {
        return Err(bad("leaves are not in Morton order"));
    }
    let mut sim = Simulation::new(model, mesh, state)?;
    sim.options = options;
    sim.regrid = has_regrid.then_some(policy);
    sim.set_clock(time, step, dt);
    sim.set_cached_dt(cached);
    Ok(sim)
}

/// Write a checkpoint file atomically.
pub fn write<const D: usize, M: Model<D>>(
    path: &Path,
    sim: &Simulation<D, M>,
) -> std::io::Result<()> {
    write_atomic(path, &to_bytes(sim))
}

/// Read a checkpoint file.
pub fn read<const D: usize, M: Model<D>>(
    model: M,
    path: &Path,
) -> Result<Simulation<D, M>, SolverError> {
    let bytes = std::fs::read(path).map_err(|e| bad(format!("{}: {e}", path.display())))?;
    from_bytes(model, &bytes)
}
