//! Flow validation on the adaptive forest: steady states of the implicit viscous
//! operator `−∇·[μ(∇u+∇uᵀ)] = f` on the composite MAC grid, solved by
//! multigrid-preconditioned CG over the forest hierarchy, against analytic profiles
//! (the problems, their forests and error measures are
//! `onsager_runtime::flow::validation`; the criteria are here).
//!
//! - `poiseuille`: a body force along a plane channel (`u = G y(1 − y)/(2μ)`) and a
//!   pipe (`u_z = G(1 − r²)/(4μ)`) on the three adapted layouts (strip, band, patch:
//!   coarse–fine faces normal and parallel to the walls, two levels with corners),
//!   same tree, blocks of `n × n` cells at successive doublings of `n`. Four checks:
//!   per geometry the largest relative L2 error (face-volume weighted) over the
//!   layouts at the finest `n`, ≤ 1e-3 (`poiseuille_plane_l2`, `poiseuille_pipe_l2`),
//!   and the observed order farthest from 2 over layouts and doublings, within
//!   2 ± 0.2 (`poiseuille_plane_order`, `poiseuille_pipe_order`).
//! - `couette`: two layers of viscosities 1 and 1e5 (each one below in turn) between a
//!   wall at rest and one moving at `U`, on the three adapted layouts, each of which
//!   crosses the layer interface `y = 1/2` with coarse–fine faces; the profile is
//!   piecewise linear and lies in the discrete space, so the error is the solve's
//!   residual. One check (`couette`): the largest `|u − u_exact| / U` over layouts,
//!   layer orders and sizes, ≤ `COUETTE_TOLERANCE` = 1e-8 (measured ≤ 1.8e-9).
//! - `adapted_vs_uniform`: the same problem on the adapted forest and on the uniform
//!   forest at the adapted forest's finest depth. Couette (strip layout, both layer
//!   orders): `max |u_adapted − u_uniform| / U ≤ COUETTE_TOLERANCE` (both answers are
//!   exact up to the solve; measured 2.0e-10) (`adapted_vs_uniform_couette`).
//!   Poiseuille, plane and pipe (patch layout, two levels): the relative L2 distance from the
//!   adapted to the uniform answer is at most the discretisation error of the uniform
//!   forest at the adapted forest's coarsest depth; the figure is their ratio, ≤ 1
//!   (`adapted_vs_uniform_plane`, `adapted_vs_uniform_pipe`). The static drop
//!   ([`super::two_phase::adapted_vs_uniform_drop`]): the pressure jump on the adapted
//!   forest against the uniform finest and coarsest (`adapted_vs_uniform_drop_2d`,
//!   `adapted_vs_uniform_drop_axisymmetric`).

use onsager_runtime::flow::forest_mac::CompositeGrid;
use onsager_runtime::flow::validation::{
    couette as couette_flow, forest, grid, max_distance, observed_orders,
    poiseuille as poiseuille_flow, relative_l2_distance, uniform_forest, Channel, Layout,
    COUETTE_TOLERANCE, COUETTE_WALL_SPEED,
};

use super::{Case, CaseReport, Check, Options, Size};

/// The registered flow cases, in the order they run.
pub const CASES: &[Case] = &[
    Case {
        name: "poiseuille",
        summary: "body-force-driven plane channel and pipe on adapted forests against the \
                  parabola: L2 error ≤ 1e-3 and observed order 2 ± 0.2",
        run: poiseuille,
        judged_small: true,
    },
    Case {
        name: "couette",
        summary: "two-layer shear flow, viscosity ratio 1e5, on adapted forests whose \
                  refinement crosses the layer interface, against the piecewise-linear \
                  profile: max error ≤ 1e-8 of the wall speed (exact up to the solve)",
        run: couette,
        judged_small: true,
    },
    Case {
        name: "static_drop",
        summary: "BinaryFluid drop at rest, 2D and axisymmetric, on an adapted forest: \
                  pressure jump within 2 % of σ/R and 2σ/R (σ from the 1D profile), spurious \
                  μ max|u|/σ ≤ 1e-4 after 100 capillary times",
        run: super::two_phase::static_drop,
        judged_small: true,
    },
    Case {
        name: "adapted_vs_uniform",
        summary: "Couette, Poiseuille and the static drop on the adapted and the uniform \
                  forest agree to the discretisation error",
        run: adapted_vs_uniform,
        judged_small: true,
    },
    super::dynamics::DROP_OSCILLATION,
    super::dynamics::RISING_BUBBLE,
];

/// The composite grid of `channel` with `layout` and blocks of `n × n` cells.
fn layout_grid(channel: Channel, layout: Layout, n: usize) -> Result<CompositeGrid, String> {
    grid(channel, &forest(channel, layout, n)?)
}

/// The uniform grid of `channel` with blocks of `n × n` cells refined to `level`.
fn uniform_grid(channel: Channel, n: usize, level: u8) -> Result<CompositeGrid, String> {
    grid(channel, &uniform_forest(channel, n, level)?)
}

/// Cells per block side at successive doublings.
fn block_sizes(size: Size, small: &[usize], full: &[usize]) -> Vec<usize> {
    match size {
        Size::Small => small.to_vec(),
        Size::Full => full.to_vec(),
    }
}

fn join<T: ToString>(v: &[T]) -> String {
    v.iter()
        .map(|x| x.to_string())
        .collect::<Vec<_>>()
        .join(", ")
}

fn poiseuille(options: Options) -> Result<CaseReport, String> {
    let size = options.size;
    let mut report = CaseReport::default();
    let sizes = block_sizes(size, &[4, 8, 16], &[8, 16, 32, 64]);
    let layouts: Vec<&str> = Layout::ADAPTED.iter().map(|l| l.name()).collect();
    for channel in Channel::ALL {
        let label = channel.name();
        let (mut finest, mut worst_order, mut orders_pass) = (0.0f64, 2.0f64, true);
        for layout in Layout::ADAPTED {
            let mut errors = Vec::with_capacity(sizes.len());
            for &n in &sizes {
                let g = layout_grid(channel, layout, n)?;
                let r = poiseuille_flow(channel, &g)?;
                report.details.push(format!(
                    "{label} {} n = {n} ({} cells): relative L2 error {:.3e}, max transverse \
                     {:.1e}, {} MG-PCG iterations",
                    layout.name(),
                    g.cell_count(),
                    r.l2_error,
                    r.max_transverse,
                    r.iterations
                ));
                errors.push(r.l2_error);
            }
            let orders = observed_orders(&errors);
            report.details.push(format!(
                "{label} {} observed orders: {}",
                layout.name(),
                join(&orders.iter().map(|o| format!("{o:.3}")).collect::<Vec<_>>())
            ));
            finest = finest.max(*errors.last().expect("at least two sizes"));
            for o in orders {
                orders_pass &= (o - 2.0).abs() <= 0.2;
                if (o - 2.0).abs() > (worst_order - 2.0).abs() {
                    worst_order = o;
                }
            }
        }
        let n_finest = *sizes.last().expect("at least two sizes");
        report.checks.push(Check {
            name: format!("poiseuille_{label}_l2"),
            figure: finest,
            criterion: format!(
                "relative L2 error at n = {n_finest} ≤ 1e-3 on every layout ({}; figure: the \
                 largest)",
                layouts.join(", ")
            ),
            pass: finest <= 1e-3,
        });
        report.checks.push(Check {
            name: format!("poiseuille_{label}_order"),
            figure: worst_order,
            criterion: format!(
                "observed order between successive n = {} within 2 ± 0.2 on every layout \
                 (figure: the farthest from 2)",
                join(&sizes)
            ),
            pass: orders_pass,
        });
    }
    Ok(report)
}

/// The layer viscosities `(below, above)`: ratio 1e5 either way up.
const LAYERS: [(f64, f64); 2] = [(1.0, 1e5), (1e5, 1.0)];

fn couette(options: Options) -> Result<CaseReport, String> {
    let size = options.size;
    let mut report = CaseReport::default();
    let sizes = block_sizes(size, &[4, 8], &[4, 8, 16, 32]);
    let mut worst = 0.0f64;
    for layout in Layout::ADAPTED {
        for &n in &sizes {
            for (lo, hi) in LAYERS {
                let mut g = layout_grid(Channel::Plane, layout, n)?;
                let r = couette_flow(&mut g, lo, hi)?;
                report.details.push(format!(
                    "{} n = {n} ({} cells), μ below {lo:e}, above {hi:e}: max error {:.3e} of \
                     U, {} MG-PCG iterations",
                    layout.name(),
                    g.cell_count(),
                    r.max_error,
                    r.iterations
                ));
                worst = worst.max(r.max_error);
            }
        }
    }
    let layouts: Vec<&str> = Layout::ADAPTED.iter().map(|l| l.name()).collect();
    report.checks.push(Check {
        name: "couette".to_string(),
        figure: worst,
        criterion: format!(
            "max |u − u_exact| / U ≤ {COUETTE_TOLERANCE:e} (exact in the discrete space up \
             to the solve), viscosity ratio 1e5 either way up, layouts {}, n = {}",
            layouts.join(", "),
            join(&sizes)
        ),
        pass: worst <= COUETTE_TOLERANCE,
    });
    Ok(report)
}

fn adapted_vs_uniform(options: Options) -> Result<CaseReport, String> {
    let size = options.size;
    let mut report = CaseReport::default();
    let n = match size {
        Size::Small => 8,
        // Dev-profile binary here: n = 32 took 437 s (cores shared with a compile),
        // n = 16 takes 10 s; the budget of a case is a minute or two.
        Size::Full => 16,
    };

    let layout = Layout::Strip;
    let mut adapted = layout_grid(Channel::Plane, layout, n)?;
    let mut fine = uniform_grid(Channel::Plane, n, layout.levels())?;
    let mut worst = 0.0f64;
    for (lo, hi) in LAYERS {
        let ua = couette_flow(&mut adapted, lo, hi)?;
        let uf = couette_flow(&mut fine, lo, hi)?;
        let d = max_distance(&adapted, &ua.velocity, &fine, &uf.velocity)? / COUETTE_WALL_SPEED;
        report.details.push(format!(
            "couette strip n = {n}, μ below {lo:e}, above {hi:e}: adapted ({} cells) vs \
             uniform ({} cells) max {d:.3e} of U; errors to the exact profile {:.3e}, {:.3e}",
            adapted.cell_count(),
            fine.cell_count(),
            ua.max_error,
            uf.max_error
        ));
        worst = worst.max(d);
    }
    report.checks.push(Check {
        name: "adapted_vs_uniform_couette".to_string(),
        figure: worst,
        criterion: format!(
            "Couette, viscosity ratio 1e5 either way up, strip layout n = {n}: max |u_adapted \
             − u_uniform| / U ≤ {COUETTE_TOLERANCE:e} (the Couette criterion), uniform forest \
             at the adapted finest depth"
        ),
        pass: worst <= COUETTE_TOLERANCE,
    });

    let layout = Layout::Patch;
    for channel in Channel::ALL {
        let label = channel.name();
        let adapted = layout_grid(channel, layout, n)?;
        let fine = uniform_grid(channel, n, layout.levels())?;
        let coarse = uniform_grid(channel, n, 0)?;
        let ua = poiseuille_flow(channel, &adapted)?;
        let uf = poiseuille_flow(channel, &fine)?;
        let uc = poiseuille_flow(channel, &coarse)?;
        let d = relative_l2_distance(&adapted, &ua.velocity, &fine, &uf.velocity)?;
        report.details.push(format!(
            "poiseuille {label} patch n = {n}: adapted ({} cells) vs uniform finest ({} cells) \
             relative L2 {d:.3e}; uniform coarsest ({} cells) error {:.3e}; adapted error \
             {:.3e}",
            adapted.cell_count(),
            fine.cell_count(),
            coarse.cell_count(),
            uc.l2_error,
            ua.l2_error
        ));
        let ratio = d / uc.l2_error;
        report.checks.push(Check {
            name: format!("adapted_vs_uniform_{label}"),
            figure: ratio,
            criterion: format!(
                "Poiseuille {label}, patch layout n = {n}: \
                 ‖u_adapted − u_uniform finest‖ / ‖u_uniform finest‖ ÷ (L2 error of the \
                 uniform coarsest) ≤ 1"
            ),
            pass: ratio <= 1.0,
        });
    }
    super::two_phase::adapted_vs_uniform_drop(options, &mut report)?;
    Ok(report)
}
