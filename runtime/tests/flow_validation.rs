//! Flow validation on uniform forests (4 × 4 root blocks, no refinement; problems
//! and measures in `flow::validation`), all solves multigrid-PCG: Poiseuille flow in
//! a plane channel and a pipe (steady state of the viscous step under a body force
//! against the analytic parabola; L2 error ≤ 1e-3 relative, observed order 2 ± 0.2
//! over 16, 32, 64 cells across, transverse velocity zero to 1e-10), and two-layer
//! Couette flow with a 1e5 viscosity ratio against the piecewise-linear profile (exact
//! in the discrete space: within `COUETTE_TOLERANCE`, the solve's residual).

use onsager_runtime::flow::validation::{
    couette, forest, grid, observed_orders, poiseuille, Channel, Layout, COUETTE_TOLERANCE,
};

/// The unrefined grid of `channel` with blocks of `n × n` cells (`4n` across).
fn uniform_grid(channel: Channel, n: usize) -> onsager_runtime::flow::forest_mac::CompositeGrid {
    grid(channel, &forest(channel, Layout::Uniform, n).unwrap()).unwrap()
}

#[test]
fn poiseuille_plane_and_pipe() {
    for channel in Channel::ALL {
        let mut errors = Vec::new();
        for n in [4, 8, 16] {
            let r = poiseuille(channel, &uniform_grid(channel, n)).unwrap();
            println!(
                "poiseuille {} {} cells across: error {:.3e}, transverse {:.1e}, {} iterations",
                channel.name(),
                4 * n,
                r.l2_error,
                r.max_transverse,
                r.iterations
            );
            assert!(
                r.max_transverse < 1e-10,
                "transverse velocity {:e}",
                r.max_transverse
            );
            errors.push(r.l2_error);
        }
        let orders = observed_orders(&errors);
        println!(
            "poiseuille {}: errors {errors:?}, observed orders {orders:?}",
            channel.name()
        );
        assert!(*errors.last().unwrap() <= 1e-3, "{errors:?}");
        for o in orders {
            assert!((o - 2.0).abs() <= 0.2, "observed order {o}");
        }
    }
}

#[test]
fn two_layer_couette_viscosity_ratio_1e5() {
    for n in [4, 8] {
        for (lo, hi) in [(1.0, 1e5), (1e5, 1.0)] {
            let mut g = uniform_grid(Channel::Plane, n);
            let err = couette(&mut g, lo, hi).unwrap().max_error;
            println!(
                "couette {} cells across, μ = ({lo:e}, {hi:e}): max error {err:.2e} of U",
                4 * n
            );
            assert!(err <= COUETTE_TOLERANCE, "{err:e}");
        }
    }
}
