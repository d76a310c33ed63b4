//! The reference model's kernels (spec §2–§4) derived on paper and written by hand
//! as straight-line IR: every shared value bound once (a Rust `let` is one node,
//! so CSE counts it once), the energy's derivatives factored as a careful
//! programmer would. The yardstick for the generated kernels' operation counts.
//!
//! With p_V = 1 − p_L − p_S, x_C = 1 − x_A − x_B, P(p) = p³(10 − 15p + 6p²),
//! P′(p) = 30p²(1 − p)², and G^i = Σ_j x_j °G_j^i + RT Σ_j x_j ln x_j:
//!
//! ```text
//! G_m = G^V + P_L (G^L − G^V) + P_S (G^S − G^V) + W_LS p_L²p_S² + W_LV p_L²p_V²
//!       + W_SV p_S²p_V² + W_LSV p_L²p_S²p_V²
//! ∂G_m/∂p_L = P′_L (G^L − G^V) + 2W_LS p_L p_S² + 2W_LV p_L p_V (p_V − p_L)
//!             − 2W_SV p_S² p_V + 2W_LSV p_L p_S² p_V (p_V − p_L)
//! ∂G_m/∂x_A = (1 − P_L − P_S)(°G_A^V − °G_C^V) + P_L(°G_A^L − °G_C^L)
//!             + P_S(°G_A^S − °G_C^S) + RT (ln x_A − ln x_C)
//! ```
//!
//! and symmetrically for p_S and x_B; the gradient flux of p_L is
//! ε_L²∇p_L + ε_V²(∇p_L + ∇p_S); L is spec §4's.

use onsager_codegen::expr::{Cmp, Expr};

/// The bundle's kernels, in `bundle::KERNEL_NAMES` order, for `dim` dimensions.
pub fn kernels(dim: usize) -> Vec<(String, Vec<Expr>)> {
    let p = Expr::param;
    let f = Expr::field;
    let (pl, ps, xa, xb) = (f("phi_L"), f("phi_S"), f("x_A"), f("x_B"));
    let pv = 1.0 - pl.clone() - ps.clone();
    let xc = 1.0 - xa.clone() - xb.clone();
    let inv_vm = 1.0 / p("V_m");
    let rt = p("R") * p("T");

    // Ideal solutions.
    let (la, lb, lc) = (xa.clone().ln(), xb.clone().ln(), xc.clone().ln());
    let mixing =
        rt.clone() * (xa.clone() * la.clone() + xb.clone() * lb.clone() + xc.clone() * lc.clone());
    let gibbs = |i: &str| {
        xa.clone() * p(&format!("G_A_{i}"))
            + xb.clone() * p(&format!("G_B_{i}"))
            + xc.clone() * p(&format!("G_C_{i}"))
    };
    let (g_l, g_s, g_v) = (gibbs("L"), gibbs("S"), gibbs("V"));
    let d_l = g_l - g_v.clone();
    let d_s = g_s - g_v.clone();

    // Interpolations.
    let interp = |q: &Expr| q.clone().powi(3) * (10.0 + q.clone() * (6.0 * q.clone() - 15.0));
    let interp_prime = |q: &Expr| 30.0 * (q.clone() * (1.0 - q.clone())).powi(2);
    let (big_pl, big_ps) = (interp(&pl), interp(&ps));
    let (dp_l, dp_s) = (interp_prime(&pl), interp_prime(&ps));

    // Double wells.
    let (pl2, ps2, pv2) = (pl.clone().powi(2), ps.clone().powi(2), pv.clone().powi(2));
    let (w_ls, w_lv, w_sv, w_lsv) = (p("W_LS"), p("W_LV"), p("W_SV"), p("W_LSV"));
    let pl2ps2 = pl2.clone() * ps2.clone();
    let wells = w_ls.clone() * pl2ps2.clone()
        + pv2.clone()
            * (w_lv.clone() * pl2.clone() + w_sv.clone() * ps2.clone() + w_lsv.clone() * pl2ps2);

    let g_m = g_v + mixing + big_pl.clone() * d_l.clone() + big_ps.clone() * d_s.clone() + wells;
    let bulk = g_m * inv_vm.clone();

    // Gradient energy.
    let (el2, es2, ev2) = (p("eps_L2"), p("eps_S2"), p("eps_V2"));
    let gl: Vec<Expr> = (0..dim).map(|a| Expr::grad("phi_L", a)).collect();
    let gs: Vec<Expr> = (0..dim).map(|a| Expr::grad("phi_S", a)).collect();
    let gsum: Vec<Expr> = gl.iter().zip(&gs).map(|(a, b)| a + b).collect();
    let sq = |v: &[Expr]| Expr::sum(v.iter().map(|c| c.clone().powi(2)));
    let grad_energy =
        0.5 * (el2.clone() * sq(&gl) + es2.clone() * sq(&gs) + ev2.clone() * sq(&gsum));
    let energy = bulk.clone() + grad_energy;

    // ∂f/∂ψ.
    let two_pl_pv = 2.0 * pl.clone() * pv.clone();
    let two_ps_pv = 2.0 * ps.clone() * pv.clone();
    let dg_dpl = dp_l * d_l
        + 2.0
            * pl.clone()
            * (ps2.clone()
                * (w_ls.clone() + w_lsv.clone() * pv.clone() * (pv.clone() - pl.clone())))
        + two_pl_pv.clone() * (pv.clone() - pl.clone()) * w_lv.clone()
        - two_ps_pv.clone() * ps.clone() * w_sv.clone();
    let dg_dps = dp_s * d_s
        + 2.0
            * ps.clone()
            * (pl2.clone() * (w_ls + w_lsv * pv.clone() * (pv.clone() - ps.clone())))
        + two_ps_pv * (pv.clone() - ps.clone()) * w_sv
        - two_pl_pv * pl.clone() * w_lv;
    let p_v_weight = 1.0 - big_pl.clone() - big_ps.clone();
    let dg_dx = |j: &str, lj: &Expr| {
        let diff = |i: &str| p(&format!("G_{j}_{i}")) - p(&format!("G_C_{i}"));
        p_v_weight.clone() * diff("V")
            + big_pl.clone() * diff("L")
            + big_ps.clone() * diff("S")
            + rt.clone() * (lj.clone() - lc.clone())
    };
    let local = vec![
        dg_dpl * inv_vm.clone(),
        dg_dps * inv_vm.clone(),
        dg_dx("A", &la) * inv_vm.clone(),
        dg_dx("B", &lb) * inv_vm.clone(),
    ];

    // ∂f/∂∇ψ.
    let zero = || Expr::num(0.0);
    let mut gradient_flux = Vec::new();
    for a in 0..dim {
        gradient_flux.push(el2.clone() * gl[a].clone() + ev2.clone() * gsum[a].clone());
    }
    for a in 0..dim {
        gradient_flux.push(es2.clone() * gs[a].clone() + ev2.clone() * gsum[a].clone());
    }
    gradient_flux.extend((0..2 * dim).map(|_| zero()));

    let ac_mobility = vec![p("M_phiL"), p("M_phiS"), zero(), zero()];

    // Onsager matrix (spec §4).
    let mobility = |j: &str| {
        p(&format!("M_{j}_L")) * pl.clone()
            + p(&format!("M_{j}_S")) * ps.clone()
            + p(&format!("M_{j}_V")) * pv.clone()
    };
    let (ma, mb, mc) = (mobility("A"), mobility("B"), mobility("C"));
    let (one_xa, one_xb) = (1.0 - xa.clone(), 1.0 - xb.clone());
    let xc_mc = xc * mc;
    let l_aa = xa.clone()
        * (one_xa.clone().powi(2) * ma.clone()
            + xa.clone() * (xb.clone() * mb.clone() + xc_mc.clone()));
    let l_bb = xb.clone()
        * (xb.clone() * (xa.clone() * ma.clone() + xc_mc.clone())
            + one_xb.clone().powi(2) * mb.clone());
    let l_ab = xa * xb * (xc_mc - one_xa * ma - one_xb * mb);
    let mut onsager = vec![zero(); 16];
    onsager[2 * 4 + 2] = l_aa.clone();
    onsager[2 * 4 + 3] = l_ab.clone();
    onsager[3 * 4 + 2] = l_ab.clone();
    onsager[3 * 4 + 3] = l_bb.clone();

    let neg_vm = -p("V_m");
    let mut conserved = vec![zero(); 4 * dim];
    for a in 0..dim {
        let (ga, gb) = (Expr::grad("mu_x_A", a), Expr::grad("mu_x_B", a));
        conserved[2 * dim + a] =
            neg_vm.clone() * (l_aa.clone() * ga.clone() + l_ab.clone() * gb.clone());
        conserved[3 * dim + a] = neg_vm.clone() * (l_ab.clone() * ga + l_bb.clone() * gb);
    }

    let density = p("rho_V")
        + (p("rho_L") - p("rho_V")) * pl.clone()
        + (p("rho_S") - p("rho_V")) * ps.clone();
    let eta_v = p("eta_V");
    let viscosity = Expr::select(
        Cmp::Le,
        ps.clone(),
        Expr::num(0.8),
        p("eta_L") * pl.clone() + eta_v.clone() * pv,
        eta_v.clone()
            + 0.5
                * (p("eta_S") - eta_v)
                * (1.0 + ((ps - 0.8) * (2.0 * std::f64::consts::PI / 0.6)).tanh()),
    );

    let names = ["phi_L", "phi_S", "x_A", "x_B"];
    let forcing_phi_grad_mu: Vec<Expr> = (0..dim)
        .map(|a| {
            -Expr::sum(
                names
                    .iter()
                    .map(|n| f(n) * Expr::grad(&format!("mu_{n}"), a)),
            )
        })
        .collect();
    let forcing_mu_grad_phi: Vec<Expr> = (0..dim)
        .map(|a| {
            Expr::sum(
                names
                    .iter()
                    .map(|n| f(&format!("mu_{n}")) * Expr::grad(n, a)),
            )
        })
        .collect();

    vec![
        ("bulk_energy".into(), vec![bulk]),
        ("energy_density".into(), vec![energy]),
        ("local_potential".into(), local),
        ("gradient_flux".into(), gradient_flux),
        ("allen_cahn_mobility".into(), ac_mobility),
        ("conserved_flux".into(), conserved),
        ("onsager_matrix".into(), onsager),
        ("density".into(), vec![density]),
        ("viscosity".into(), vec![viscosity]),
        ("capillary_forcing_phi_grad_mu".into(), forcing_phi_grad_mu),
        ("capillary_forcing_mu_grad_phi".into(), forcing_mu_grad_phi),
    ]
}
