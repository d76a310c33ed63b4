//! Cox's (1986) leading-order relation between the dynamic and the static contact
//! angle, `g(θ_d, λ) − g(θ_e, λ) = Ca ln(1/ξ)`, with
//! `g(ψ, λ) = ∫₀^ψ f(θ, λ) dθ`,
//! `f = [λ(θ² − sin²θ)((π − θ) + sin θ cos θ) + ((π − θ)² − sin²θ)(θ − sin θ cos θ)]
//!      / (2 sin θ [λ²(θ² − sin²θ) + 2λ(θ(π − θ) + sin²θ) + ((π − θ)² − sin²θ)])`
//! (λ = μ₂/μ₁, the outer over the spreading fluid's viscosity), its inverse
//! `θ_d(Ca; θ_e, λ, ξ)`, and the small-angle Hoffman–Voinov–Tanner law
//! `θ_d³ − θ_e³ = 9 Ca ln(1/ξ)` (Cox's relation with `g ≈ θ³/9`).
//!
//! The integrand is `0/0` at `θ = 0` (every factor of the numerator and `sin θ`
//! vanish; `f = θ²/3 (1 − 3λθ/(2π)) + O(θ⁴)`) and, for λ > 0, at `θ = π`
//! (`f → (π − θ)²/(3λ)`); for λ = 0 it diverges like `π/(2(π − θ))` at π, so
//! `g(π, 0)` is infinite. The differences `θ² − sin²θ`, `θ − sin θ cos θ` and their
//! mirror images about π lose every digit to cancellation near the ends when written
//! as printed; they are evaluated as `(x − sin x)(x + sin x)` and `(2x − sin 2x)/2`
//! with `x − sin x` from its Taylor series below 0.5, so `f` keeps full relative
//! precision down to `θ = 0` and the quadrature starts at 0, not at a clipped lower
//! limit.

use std::f64::consts::PI;

/// `x − sin x`, without cancellation for small `|x|`.
pub fn x_minus_sin(x: f64) -> f64 {
    if x.abs() < 0.5 {
        // x³/3! − x⁵/5! + x⁷/7! − …; at |x| < 0.5 the 10th term is below 1e-17 relative.
        let x2 = x * x;
        let mut term = x * x2 / 6.0;
        let mut sum = 0.0;
        let mut k = 3.0;
        for _ in 0..10 {
            sum += term;
            term *= -x2 / ((k + 1.0) * (k + 2.0));
            k += 2.0;
        }
        sum
    } else {
        x - x.sin()
    }
}

/// `x² − sin²x = (x − sin x)(x + sin x)`.
fn sq_minus_sin_sq(x: f64) -> f64 {
    x_minus_sin(x) * (x + x.sin())
}

/// `x − sin x cos x = (2x − sin 2x)/2`.
fn x_minus_sin_cos(x: f64) -> f64 {
    0.5 * x_minus_sin(2.0 * x)
}

/// The integrand `f(θ, λ)` of Cox's `g` (module documentation), `0 < θ < π`, λ ≥ 0;
/// its limits at the ends: `f(0) = 0`, `f(π) = 0` for λ > 0, `+∞` for λ = 0.
pub fn cox_integrand(theta: f64, lambda: f64) -> f64 {
    if theta <= 0.0 {
        return 0.0;
    }
    // ε = π − θ; sin θ = sin ε, so both ends are evaluated from their own small variable.
    let eps = PI - theta;
    if eps <= 0.0 {
        return if lambda > 0.0 { 0.0 } else { f64::INFINITY };
    }
    let sin = if theta < 0.5 * PI {
        theta.sin()
    } else {
        eps.sin()
    };
    // θ² − sin²θ, θ − sin θ cos θ, (π − θ)² − sin²θ, (π − θ) + sin θ cos θ.
    let a = sq_minus_sin_sq(theta);
    let b = x_minus_sin_cos(theta);
    let c = sq_minus_sin_sq(eps);
    let d = x_minus_sin_cos(eps);
    let numerator = lambda * a * d + c * b;
    let denominator =
        2.0 * sin * (lambda * lambda * a + 2.0 * lambda * (theta * eps + sin * sin) + c);
    numerator / denominator
}

/// Why Cox's relation has no dynamic angle.
#[derive(Clone, Debug, PartialEq)]
pub enum CoxError {
    /// An angle outside `[0, π]` (radians), or λ < 0, or ξ outside `(0, 1)`.
    OutOfRange(String),
    /// `g(θ_e) + Ca ln(1/ξ)` is below `g(0) = 0`: the receding angle reaches zero.
    BelowZero {
        /// The target value of `g`.
        target: f64,
    },
    /// `g(θ_e) + Ca ln(1/ξ)` is at or above `g(π, λ)`: no angle below π.
    AbovePi {
        /// The target value of `g`.
        target: f64,
        /// `g(π, λ)` (infinite for λ = 0, where this cannot happen).
        g_pi: f64,
    },
}

impl std::fmt::Display for CoxError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            CoxError::OutOfRange(what) => write!(f, "{what}"),
            CoxError::BelowZero { target } => write!(
                f,
                "g(θ_d) = g(θ_e) + Ca ln(1/ξ) = {target:e} < 0: no receding angle (it reaches 0)"
            ),
            CoxError::AbovePi { target, g_pi } => write!(
                f,
                "g(θ_d) = g(θ_e) + Ca ln(1/ξ) = {target:e} ≥ g(π) = {g_pi:e}: no advancing angle below 180°"
            ),
        }
    }
}

impl std::error::Error for CoxError {}

/// Five-point Gauss–Legendre nodes and weights on `[−1, 1]`.
const GAUSS5: [(f64, f64); 5] = [
    (0.0, 0.568_888_888_888_888_9),
    (-0.538_469_310_105_683_1, 0.478_628_670_499_366_5),
    (0.538_469_310_105_683_1, 0.478_628_670_499_366_5),
    (-0.906_179_845_938_664, 0.236_926_885_056_189_1),
    (0.906_179_845_938_664, 0.236_926_885_056_189_1),
];

fn gauss5(f: &impl Fn(f64) -> f64, a: f64, b: f64) -> f64 {
    let (m, h) = (0.5 * (a + b), 0.5 * (b - a));
    h * GAUSS5.iter().map(|&(x, w)| w * f(m + h * x)).sum::<f64>()
}

/// `∫_a^b f` by adaptive bisection: a panel is accepted when its 5-point Gauss value
/// and the sum over its two halves agree to `tol` (absolute, split between halves),
/// the halves' sum being kept; `depth` bounds the bisection.
pub fn adaptive_gauss(f: &impl Fn(f64) -> f64, a: f64, b: f64, tol: f64) -> f64 {
    fn step(f: &impl Fn(f64) -> f64, a: f64, b: f64, whole: f64, tol: f64, depth: u32) -> f64 {
        let m = 0.5 * (a + b);
        let (left, right) = (gauss5(f, a, m), gauss5(f, m, b));
        let halves = left + right;
        if depth == 0 || (halves - whole).abs() <= tol {
            return halves;
        }
        step(f, a, m, left, 0.5 * tol, depth - 1) + step(f, m, b, right, 0.5 * tol, depth - 1)
    }
    step(f, a, b, gauss5(f, a, b), tol, 48)
}

/// Absolute tolerance of [`cox_g`]'s quadrature relative to the scale `ψ³/9 + ψ`.
const G_TOLERANCE: f64 = 1e-14;

fn check_lambda(lambda: f64) -> Result<(), CoxError> {
    if lambda.is_finite() && lambda >= 0.0 {
        Ok(())
    } else {
        Err(CoxError::OutOfRange(format!(
            "viscosity ratio λ = {lambda} must be finite and ≥ 0"
        )))
    }
}

/// Cox's `g(ψ, λ) = ∫₀^ψ f(θ, λ) dθ`, `0 ≤ ψ ≤ π` in radians (infinite at ψ = π for
/// λ = 0).
pub fn cox_g(psi: f64, lambda: f64) -> Result<f64, CoxError> {
    check_lambda(lambda)?;
    if !(0.0..=PI).contains(&psi) {
        return Err(CoxError::OutOfRange(format!(
            "angle ψ = {psi} rad is outside [0, π]"
        )));
    }
    if psi == PI && lambda == 0.0 {
        return Ok(f64::INFINITY);
    }
    let f = |t: f64| cox_integrand(t, lambda);
    let tol = G_TOLERANCE * (psi.powi(3) / 9.0 + psi);
    Ok(adaptive_gauss(&f, 0.0, psi, tol))
}

/// The dynamic angle θ_d (radians) of Cox's relation `g(θ_d) = g(θ_e) + Ca ln(1/ξ)`:
/// `g` increases strictly (`f > 0` on `(0, π)`), so the root is bracketed in
/// `[0, π]` and found by Newton steps on `g` (slope `f`) kept inside a bisection
/// bracket, to `1e-14` rad.
pub fn cox_theta_d(ca: f64, theta_e: f64, lambda: f64, xi: f64) -> Result<f64, CoxError> {
    check_lambda(lambda)?;
    if !(xi > 0.0 && xi < 1.0) {
        return Err(CoxError::OutOfRange(format!(
            "ξ = {xi} must lie in (0, 1) (ln(1/ξ) > 0)"
        )));
    }
    if !ca.is_finite() {
        return Err(CoxError::OutOfRange(format!("Ca = {ca} is not finite")));
    }
    let target = cox_g(theta_e, lambda)? + ca * (1.0 / xi).ln();
    if target < 0.0 {
        return Err(CoxError::BelowZero { target });
    }
    let g_pi = cox_g(PI, lambda)?;
    if target >= g_pi {
        return Err(CoxError::AbovePi { target, g_pi });
    }
    let (mut lo, mut hi) = (0.0, PI);
    let mut theta = theta_e.clamp(lo, hi);
    for _ in 0..200 {
        let r = cox_g(theta, lambda)? - target;
        if r > 0.0 {
            hi = theta;
        } else {
            lo = theta;
        }
        let slope = cox_integrand(theta, lambda);
        let newton = theta - r / slope;
        let next = if slope > 0.0 && newton > lo && newton < hi {
            newton
        } else {
            0.5 * (lo + hi)
        };
        if (next - theta).abs() <= 1e-14 || hi - lo <= 1e-14 {
            return Ok(next);
        }
        theta = next;
    }
    Ok(theta)
}

/// The Hoffman–Voinov–Tanner law `θ_d = (θ_e³ + 9 Ca ln(1/ξ))^{1/3}` (radians);
/// `None` when the cube is negative (no receding angle).
pub fn hvt_theta_d(ca: f64, theta_e: f64, xi: f64) -> Option<f64> {
    let cube = theta_e.powi(3) + 9.0 * ca * (1.0 / xi).ln();
    (cube >= 0.0).then(|| cube.cbrt())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The integrand as printed, in plain floating point (cancellation and all).
    fn printed_integrand(t: f64, l: f64) -> f64 {
        let (s, c) = (t.sin(), t.cos());
        let num =
            l * (t * t - s * s) * ((PI - t) + s * c) + ((PI - t).powi(2) - s * s) * (t - s * c);
        let den = 2.0
            * s
            * (l * l * (t * t - s * s)
                + 2.0 * l * (t * (PI - t) + s * s)
                + ((PI - t).powi(2) - s * s));
        num / den
    }

    /// Composite Simpson of the printed integrand on `[a, ψ]` with `n` panels, plus
    /// the series `a³/9` for `[0, a]`.
    fn simpson_g(psi: f64, l: f64, a: f64, n: usize) -> f64 {
        let h = (psi - a) / n as f64;
        let mut s = printed_integrand(a, l) + printed_integrand(psi, l);
        for k in 1..n {
            let w = if k % 2 == 1 { 4.0 } else { 2.0 };
            s += w * printed_integrand(a + k as f64 * h, l);
        }
        s * h / 3.0 + a.powi(3) / 9.0
    }

    #[test]
    fn g_matches_composite_simpson_of_the_printed_integrand() {
        // (λ, ψ in degrees): relative tolerance 1e-9 (Simpson with 2^17 panels,
        // h ≈ 2.4e-5, error ~ h⁴ f⁗; the skipped [0, 1e-6] contributes 1e-19).
        let cases: [(f64, f64); 9] = [
            (0.001, 10.0),
            (0.001, 90.0),
            (0.001, 170.0),
            (1.0, 10.0),
            (1.0, 90.0),
            (1.0, 170.0),
            (1000.0, 10.0),
            (1000.0, 90.0),
            (1000.0, 170.0),
        ];
        for (l, deg) in cases {
            let psi = deg.to_radians();
            let got = cox_g(psi, l).unwrap();
            let want = simpson_g(psi, l, 1e-6, 1 << 17);
            assert!(
                (got - want).abs() <= 1e-9 * want.abs(),
                "λ = {l}, ψ = {deg}°: adaptive {got:e}, Simpson {want:e}"
            );
        }
    }

    #[test]
    fn g_follows_its_small_angle_series() {
        // g = ψ³/9 − λψ⁴/(8π) + O(ψ⁵ (1 + λ²)): relative 1e-5 at λψ ≤ 1e-3.
        for (l, psi) in [(0.0, 1e-3), (1.0, 1e-3), (0.001, 1e-3), (1.0, 1e-4)] {
            let got = cox_g(psi, l).unwrap();
            let want = psi.powi(3) / 9.0 - l * psi.powi(4) / (8.0 * PI);
            assert!(
                (got - want).abs() <= 1e-5 * want,
                "λ = {l}, ψ = {psi}: {got:e} against {want:e}"
            );
        }
    }

    #[test]
    fn theta_d_inverts_g_and_approaches_hvt_at_small_angles() {
        let xi = 1e-2;
        // (Ca, θ_e degrees, λ).
        let cases: [(f64, f64, f64); 4] = [
            (0.01, 47.0, 1.0),
            (0.1, 30.0, 0.001),
            (-0.005, 60.0, 1.0),
            (1e-5, 60.0, 1000.0),
        ];
        for (ca, te, l) in cases {
            let td = cox_theta_d(ca, te.to_radians(), l, xi).unwrap();
            let lhs = cox_g(td, l).unwrap() - cox_g(te.to_radians(), l).unwrap();
            let rhs = ca * (1.0 / xi).ln();
            assert!(
                (lhs - rhs).abs() <= 1e-12 * rhs.abs().max(1e-3),
                "{lhs} {rhs}"
            );
        }
        // λ = 0, θ ≤ 3°: g = θ³/9 (1 + O(θ²)), so Cox and HVT agree to ~θ².
        let (ca, te) = (1e-6, 2f64.to_radians());
        let cox = cox_theta_d(ca, te, 0.0, xi).unwrap();
        let hvt = hvt_theta_d(ca, te, xi).unwrap();
        assert!((cox - hvt).abs() <= 1e-3 * hvt, "{cox} {hvt}");
    }

    #[test]
    fn theta_d_refuses_what_has_no_angle() {
        assert!(matches!(
            cox_theta_d(-10.0, 0.5, 1.0, 0.01),
            Err(CoxError::BelowZero { .. })
        ));
        assert!(matches!(
            cox_theta_d(100.0, 0.5, 1.0, 0.01),
            Err(CoxError::AbovePi { .. })
        ));
        assert!(matches!(
            cox_theta_d(0.1, 0.5, 1.0, 2.0),
            Err(CoxError::OutOfRange(_))
        ));
    }
}
