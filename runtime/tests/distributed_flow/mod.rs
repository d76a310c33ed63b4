//! Multigrid-preconditioned CG with every level split over the ranks against the
//! serial multicolour solve of the same hierarchy, which every rank also runs: the
//! viscous operator (viscosity ratio 1e5, with the mass term) and the pressure
//! operator (density ratio 10, constants the null space) on adapted forests,
//! Cartesian and axisymmetric; the finest level cut by the leaves' Morton ranges
//! (`unknown_starts` of `Partition::by_cells`), evenly, by skewed weights and all
//! on the last rank. Checked bit for bit on each rank's rows: every level's operator
//! (the Galerkin products computed split) against the serial one, the colouring of
//! every smoothed level against the serial greedy colouring, the operator's product, one
//! V-cycle, and the solve's iterate, iteration count and residual.

use super::flow_forest_common::{bits, cases, coefficients, grid, random_forest, random_vec, Case};
use super::Check;
use mpi::traits::Communicator;
use onsager_runtime::flow::distributed::{
    DistributedCsr, DistributedMultigrid, DistributedSolverError, RowPartition, SplitSolves,
};
use onsager_runtime::flow::forest_multigrid::{unknown_starts, CompositeMultigrid};
use onsager_runtime::flow::forest_pressure::CompositePressure;
use onsager_runtime::flow::forest_projection::{
    ForestFlow, ForestFlowOptions, ForestStepInput, PreviousStep,
};
use onsager_runtime::flow::forest_viscous::CompositeViscous;
use onsager_runtime::flow::multicolour::Colouring;
use onsager_runtime::flow::multigrid::{MultigridOptions, Preconditioner, Smoother, Unknowns};
use onsager_runtime::flow::sparse::CsrMatrix;
use onsager_runtime::mesh::Partition;

/// `n` rows cut where the running weight `1 + 3 (i mod 7)` passes each `k/parts` of
/// the total (cuts that differ from the even ones).
fn skewed(n: usize, parts: usize) -> RowPartition {
    let w: Vec<usize> = (0..n)
        .map(|i| 1 + 3 * (i % 7) + 5 * (i * parts / n.max(1)))
        .collect();
    let total: usize = w.iter().sum();
    let mut starts = vec![0];
    let mut acc = 0;
    for (i, wi) in w.iter().enumerate() {
        acc += wi;
        while starts.len() < parts && acc * parts >= total * starts.len() {
            starts.push(i + 1);
        }
    }
    while starts.len() <= parts {
        starts.push(n);
    }
    *starts.last_mut().expect("parts + 1 starts") = n;
    RowPartition::from_starts(starts).expect("non-decreasing")
}

/// Every row on the last rank.
fn all_on_last(n: usize, parts: usize) -> RowPartition {
    let mut starts = vec![0; parts];
    starts.push(n);
    RowPartition::from_starts(starts).expect("non-decreasing")
}

/// The first entry of `got` (this rank's rows from `start`) whose bits differ from
/// the serial `want`.
fn same_bits(what: &str, got: &[f64], want: &[f64], start: usize) -> Check {
    let want = &want[start..start + got.len()];
    match bits(got).iter().zip(bits(want)).position(|(g, w)| *g != w) {
        None => Ok(()),
        Some(k) => Err(format!(
            "{what}: row {}: {:e}, serial {:e}",
            start + k,
            got[k],
            want[k]
        )),
    }
}

/// The serial colour of every row of `a`.
fn serial_colours(a: &CsrMatrix) -> Vec<usize> {
    let c = Colouring::greedy(a);
    let mut colour = vec![usize::MAX; a.nrows()];
    for k in 0..c.colours() {
        for &i in c.colour(k) {
            colour[i] = k;
        }
    }
    colour
}

/// One operator and hierarchy split by `finest` on the finest level (the coarser
/// levels evenly) against the serial multicolour solve.
fn against_serial<C: Communicator>(
    comm: &C,
    a: &CsrMatrix,
    b: &[f64],
    serial: &CompositeMultigrid,
    finest: RowPartition,
) -> Check {
    let (rank, parts) = (comm.rank() as usize, comm.size() as usize);
    let mg = serial.preconditioner();
    let sizes = mg.level_sizes();
    let mut partitions = vec![finest];
    partitions.extend(sizes[1..].iter().map(|&n| RowPartition::even(n, parts)));
    let dm = DistributedMultigrid::from_serial(comm, mg, partitions.clone())
        .map_err(|e| e.to_string())?;
    let rows = dm.owned_rows();
    // Every collective first, on every rank whatever it finds: a rank that stopped
    // at its first mismatch would leave the others waiting in a later collective.
    let x0 = random_vec(a.ncols(), 71);
    let own = DistributedCsr::from_global(comm, a, &partitions[0], &partitions[0]);
    let mut product = vec![0.0; rows.len()];
    own.mul_vec(comm, &x0[rows.clone()], &mut product);
    let r = random_vec(a.nrows(), 72);
    let mut cycle = vec![0.0; rows.len()];
    dm.apply(comm, &r[rows.clone()], &mut cycle);
    let guess = random_vec(a.nrows(), 73);
    let mut solution = guess[rows.clone()].to_vec();
    let d = dm.solve(comm, &b[rows.clone()], &mut solution, 1e-8, 100);
    // The serial twins.
    if parts > 1 && !rows.is_empty() && rows.len() < a.nrows() && dm.operator().halo_len() == 0 {
        return Err("rank owns part of the rows but reads no halo".into());
    }
    for (level, op) in mg.operators().iter().enumerate() {
        let range = partitions[level].range(rank);
        let want: Vec<(usize, usize, u64)> = op
            .triplets()
            .into_iter()
            .filter(|t| range.contains(&t.0))
            .map(|(i, j, v)| (i, j, v.to_bits()))
            .collect();
        let got: Vec<(usize, usize, u64)> = dm
            .level_operator(level)
            .triplets()
            .into_iter()
            .map(|(i, j, v)| (i, j, v.to_bits()))
            .collect();
        if got != want {
            return Err(format!(
                "level {level}: the operator's rows {range:?} differ from the serial Galerkin product's"
            ));
        }
    }
    let serial_counts: Vec<usize> = mg.operators()[..mg.levels() - 1]
        .iter()
        .map(|op| Colouring::greedy(op).colours())
        .collect();
    if dm.colours() != serial_counts {
        return Err(format!(
            "colours per level {:?}, serial {serial_counts:?}",
            dm.colours()
        ));
    }
    for (level, op) in mg.operators()[..mg.levels() - 1].iter().enumerate() {
        let want = serial_colours(op);
        let range = partitions[level].range(rank);
        if dm.owned_colours(level) != want[range.clone()] {
            return Err(format!(
                "level {level}: the colouring of rows {range:?} differs"
            ));
        }
    }
    let mut want = vec![0.0; a.nrows()];
    a.mul_vec(&x0, &mut want);
    same_bits("A x", &product, &want, rows.start)?;
    let mut want = vec![0.0; a.nrows()];
    mg.apply(&r, &mut want);
    same_bits("V-cycle", &cycle, &want, rows.start)?;
    let mut want = guess.clone();
    let s = serial.solve(a, b, &mut want, 1e-8, 100);
    if !s.converged || s.iterations < 3 {
        return Err(format!("the serial solve is no test: {s:?}"));
    }
    if d.iterations != s.iterations
        || d.relative_residual.to_bits() != s.relative_residual.to_bits()
        || d.converged != s.converged
    {
        return Err(format!("distributed {d:?}, serial {s:?}"));
    }
    same_bits("solution", &solution, &want, rows.start)
}

/// Every check of this file, labelled.
pub fn multigrid_checks<C: Communicator>(comm: &C) -> Vec<(String, Check)> {
    let parts = comm.size() as usize;
    let multicolour = |o: MultigridOptions| MultigridOptions {
        smoother: Smoother::Multicolour,
        ..o
    };
    let pressure = MultigridOptions {
        constant_null_space: true,
        ..Default::default()
    };
    let mut out = Vec::new();
    for (case, seed) in [(cases()[3], 41u64), (cases()[1], 42), (cases()[2], 43)] {
        let forest = random_forest(case.domain, [3, 4], 8, 2, 3, seed);
        let g = grid(&case, &forest);
        let (rho, mu) = coefficients(&g);
        let viscous = CompositeViscous::new(&g, &mu, Some((&rho, 1e-3)));
        let pressure_op = CompositePressure::new(&g, &rho);
        for (name, a, b, unknowns, options) in [
            (
                "viscous",
                &viscous.matrix,
                viscous.rhs(&random_vec(g.velocity_len(), seed)),
                Unknowns::FaceVelocity,
                multicolour(MultigridOptions::default()),
            ),
            (
                "pressure",
                &pressure_op.matrix,
                pressure_op.rhs(&random_vec(g.cell_count(), seed)),
                Unknowns::Cells,
                multicolour(pressure),
            ),
        ] {
            let serial = CompositeMultigrid::new(&g, a, unknowns, options);
            let n = a.nrows();
            let by_leaves = RowPartition::from_starts(unknown_starts(
                &g,
                &Partition::by_cells(&forest, parts),
                unknowns,
            ))
            .expect("non-decreasing");
            for (cut, finest) in [
                ("the leaves' Morton ranges", by_leaves),
                ("even", RowPartition::even(n, parts)),
                ("skewed", skewed(n, parts)),
                ("all on the last rank", all_on_last(n, parts)),
            ] {
                let label = format!(
                    "MG-PCG, {name}, {}, {} levels {:?}, {cut}",
                    case.name,
                    serial.level_sizes().len(),
                    serial.level_sizes()
                );
                out.push((label, against_serial(comm, a, &b, &serial, finest)));
            }
        }
    }
    // A hierarchy and partitions that do not fit are refused by name.
    let case = cases()[3];
    let forest = random_forest(case.domain, [3, 4], 8, 2, 3, 41);
    let g = grid(&case, &forest);
    let (rho, _) = coefficients(&g);
    let op = CompositePressure::new(&g, &rho);
    let serial = CompositeMultigrid::new(&g, &op.matrix, Unknowns::Cells, pressure);
    let one = vec![RowPartition::even(op.matrix.nrows(), parts)];
    let refused = match DistributedMultigrid::from_serial(comm, serial.preconditioner(), one) {
        Err(DistributedSolverError::Levels {
            partitions: 1,
            levels,
        }) if levels > 1 => Ok(()),
        Err(e) => Err(format!("refused for another reason: {e}")),
        Ok(_) => Err("one partition for a hierarchy of several levels accepted".into()),
    };
    out.push((
        "MG-PCG, partitions of the wrong levels refused".into(),
        refused,
    ));
    out
}

/// Projection steps of [`ForestFlow`] with its Krylov solves split over the ranks
/// ([`SplitSolves`]) against the same steps solved serially on every rank, bit for
/// bit: the balancing pressure, then five steps (backward Euler, then BDF2 with Δt
/// changing) whose viscosity moves by 1 % a step and then jumps, with the coarse
/// levels kept within 5 % drift (so the split hierarchy is cut from stale coarse
/// levels too) and the pressure warm-started.
fn projection_against_serial<C: Communicator>(comm: &C, case: Case, seed: u64) -> Check {
    let forest = random_forest(case.domain, [3, 4], 8, 2, 3, seed);
    let g = grid(&case, &forest);
    let (rho, mu) = coefficients(&g);
    let options = ForestFlowOptions {
        viscous_tolerance: 1e-8,
        pressure_tolerance: 1e-8,
        max_iterations: 100,
        coarse_refresh_drift: 0.05,
        warm_start_pressure: true,
        smoother: Smoother::Multicolour,
        ..Default::default()
    };
    let mut serial = ForestFlow::new(&g, options);
    let mut split = ForestFlow::new(&g, options);
    if split
        .set_split_solves(Box::new(SplitSolves::new(comm)))
        .is_err()
    {
        return Err("the split solves refused with the multicolour smoother".into());
    }
    let force = random_vec(g.velocity_len(), seed + 1);
    // Every collective first, on every rank: the first mismatch is kept, not returned.
    let mut mismatch: Option<String> = None;
    let note = |mismatch: &mut Option<String>, what: String, got: &[f64], want: &[f64]| {
        if mismatch.is_none() && bits(got) != bits(want) {
            *mismatch = Some(what);
        }
    };
    let (p_serial, s) = serial
        .balance_pressure(&rho, &force, 0.0)
        .map_err(|e| e.to_string())?;
    let (p_split, d) = split
        .balance_pressure(&rho, &force, 0.0)
        .map_err(|e| e.to_string())?;
    note(
        &mut mismatch,
        format!("balancing pressure ({s:?}, split {d:?})"),
        &p_split,
        &p_serial,
    );
    let (mut us, mut ps) = (random_vec(g.velocity_len(), seed + 2), p_serial);
    let (mut ud, mut pd) = (us.clone(), p_split);
    let mut before: Option<(Vec<f64>, Vec<f64>, f64)> = None;
    let mut refreshed = 0;
    for step in 0..5 {
        let scale = if step == 3 {
            1.5
        } else {
            1.0 + 0.01 * step as f64
        };
        let mu_now: Vec<f64> = mu.iter().map(|m| m * scale).collect();
        let dt = 1e-3 * (1.0 + 0.25 * step as f64);
        fn previous(
            b: &Option<(Vec<f64>, Vec<f64>, f64)>,
            split: bool,
        ) -> Option<PreviousStep<'_>> {
            b.as_ref().map(|(s, d, dt)| PreviousStep {
                velocity: if split { d } else { s },
                dt: *dt,
            })
        }
        let input = |previous| ForestStepInput {
            rho: &rho,
            mu: &mu_now,
            body_force: &force,
            dt,
            time: step as f64 * dt,
            previous,
        };
        let (old_s, old_d) = (us.clone(), ud.clone());
        let rs = serial
            .step(&mut us, &mut ps, input(previous(&before, false)))
            .map_err(|e| e.to_string())?;
        let rd = split
            .step(&mut ud, &mut pd, input(previous(&before, true)))
            .map_err(|e| e.to_string())?;
        before = Some((old_s, old_d, dt));
        if mismatch.is_none() && (rs.viscous != rd.viscous || rs.pressure != rd.pressure) {
            mismatch = Some(format!("step {step}: solves {rd:?}, serial {rs:?}"));
        }
        note(&mut mismatch, format!("step {step}: velocity"), &ud, &us);
        note(&mut mismatch, format!("step {step}: pressure"), &pd, &ps);
        refreshed = serial.coarse_refreshes()[0];
    }
    if let Some(m) = mismatch {
        return Err(m);
    }
    // The first build, the jump and the step after it (1.5 against 1.03 and 1.04):
    // the steps between reused stale coarse levels.
    if !(2..5).contains(&refreshed) {
        return Err(format!(
            "{refreshed} viscous coarse refreshes over 5 steps: the stale levels are no test"
        ));
    }
    Ok(())
}

/// The projection checks of this file, labelled.
pub fn projection_checks<C: Communicator>(comm: &C) -> Vec<(String, Check)> {
    [(cases()[3], 51u64), (cases()[2], 52)]
        .into_iter()
        .map(|(case, seed)| {
            (
                format!(
                    "projection steps with split solves, {}, against serial",
                    case.name
                ),
                projection_against_serial(comm, case, seed),
            )
        })
        .collect()
}
