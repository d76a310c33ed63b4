//! The creeping flow near a moving contact line (Huh and Scriven 1971) extended to a
//! substrate depressed by β under fluid 1: in each wedge the Stokes stream function
//! `Ψ_i = U r F_i(θ)`, `F_i = a_i sin θ + b_i cos θ + c_i θ sin θ + d_i θ cos θ`
//! (biharmonic for any coefficients), with the eight coefficients from the eight
//! conditions of spec §9 solved as one dense 8 × 8 system; velocities
//! `u_r = (1/r) ∂Ψ/∂θ = U F′`, `u_θ = −∂Ψ/∂r = −U F` in the frame of the contact line
//! and the lab (solid) frame; the `(β, α₁)` curve where the interface's radial speed
//! changes sign.
//!
//! Geometry (all velocities per unit U, lengths arbitrary: the solution is
//! self-similar): the contact line at the origin, the undisturbed substrate under
//! fluid 2 along `+x`, the interface at polar angle `α₂`, the depressed substrate
//! under fluid 1 at polar angle `π + β` (β below the horizontal; `α₁ + α₂ = π` for a
//! flat substrate ahead). One polar angle `θ = φ − α₂` from the interface serves
//! both wedges: fluid 1 in `0 ≤ θ ≤ α₁ + β`, fluid 2 in `−α₂ ≤ θ ≤ 0`. The spec
//! writes fluid 2 in its mirrored angle `θ′ = −θ ∈ [0, α₂]`; there its coefficients
//! are `(−a₂, b₂, c₂, −d₂)`, and the continuity of `∂Ψ/∂θ` and `μ ∂²Ψ/∂θ²` the spec
//! states is that of the tangential velocity and the shear traction only in the one
//! coordinate θ, where they are imposed. The conditions: `F₁(0) = F₂(0) = 0`
//! (the interface is a streamline), `F₂(−α₂) = 0`, `F₁(α₁ + β) = sin β` (the
//! depressed substrate, moving at `−U x̂` like the flat one, passes `U sin β` per unit
//! length through itself: the dissolving substrate), `F₁′(0) = F₂′(0)`,
//! `μ₁ F₁″(0) = μ₂ F₂″(0)`, `F₁′(α₁ + β) = cos β`, `F₂′(−α₂) = −1` (no slip: both
//! substrates move at `−U x̂` past the contact line). The lab frame is the solid's:
//! `u_lab = u + U x̂`, `Ψ_lab = Ψ + U y`.

use nalgebra::{SMatrix, SVector};
use std::f64::consts::PI;

/// `[sin θ, cos θ, θ sin θ, θ cos θ]` and its first two derivatives in θ.
fn basis(theta: f64, derivative: u8) -> [f64; 4] {
    let (s, c) = theta.sin_cos();
    match derivative {
        0 => [s, c, theta * s, theta * c],
        1 => [c, -s, s + theta * c, c - theta * s],
        _ => [-s, -c, 2.0 * c - theta * s, -2.0 * s - theta * c],
    }
}

/// The fluid of a wedge.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Fluid {
    /// Fluid 1 (viscosity μ₁, over the depressed substrate), `0 ≤ θ ≤ α₁ + β`.
    One,
    /// Fluid 2 (viscosity μ₂ = λ μ₁, over the flat substrate), `−α₂ ≤ θ ≤ 0`.
    Two,
}

/// The frame a velocity is measured in.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Frame {
    /// Moving with the contact line (the solid moves at `−U x̂`).
    Moving,
    /// The solid's (lab) frame (the contact line advances at `+U x̂`).
    Lab,
}

/// Why the wedge problem has no solution.
#[derive(Clone, Debug, PartialEq)]
pub enum HuhScrivenError {
    /// An angle or the viscosity ratio out of range.
    OutOfRange(String),
    /// The 8 × 8 system is singular at these angles.
    Singular,
}

impl std::fmt::Display for HuhScrivenError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            HuhScrivenError::OutOfRange(what) => write!(f, "{what}"),
            HuhScrivenError::Singular => {
                write!(f, "the eight wedge conditions are singular at these angles")
            }
        }
    }
}

impl std::error::Error for HuhScrivenError {}

/// The solved two-wedge flow (module documentation), angles in radians.
#[derive(Clone, Debug, PartialEq)]
pub struct HuhScriven {
    /// Angle of fluid 1 from the interface to the horizontal.
    pub alpha1: f64,
    /// Angle of fluid 2 from the interface to the flat substrate.
    pub alpha2: f64,
    /// Depression of the substrate under fluid 1 below the horizontal.
    pub beta: f64,
    /// Viscosity ratio `λ = μ₂/μ₁`.
    pub lambda: f64,
    /// `[a₁, b₁, c₁, d₁]` and `[a₂, b₂, c₂, d₂]` in the one angle θ.
    pub coefficients: [[f64; 4]; 2],
}

impl HuhScriven {
    /// Solve the eight conditions for `α₁, α₂ ∈ (0, π)`, `β ∈ [0, π)` with
    /// `α₁ + β < 2π − α₂` (the wedges do not overlap), `λ ≥ 0`.
    pub fn solve(
        alpha1: f64,
        alpha2: f64,
        beta: f64,
        lambda: f64,
    ) -> Result<Self, HuhScrivenError> {
        let bad = |what: String| Err(HuhScrivenError::OutOfRange(what));
        if !(alpha1 > 0.0 && alpha1 < PI) {
            return bad(format!("α₁ = {alpha1} rad must lie in (0, π)"));
        }
        if !(alpha2 > 0.0 && alpha2 < PI) {
            return bad(format!("α₂ = {alpha2} rad must lie in (0, π)"));
        }
        if !(0.0..PI).contains(&beta) {
            return bad(format!("β = {beta} rad must lie in [0, π)"));
        }
        if alpha1 + beta + alpha2 >= 2.0 * PI {
            return bad("the two wedges overlap (α₁ + β + α₂ ≥ 2π)".to_string());
        }
        if !(lambda.is_finite() && lambda >= 0.0) {
            return bad(format!("λ = {lambda} must be finite and ≥ 0"));
        }
        let wall1 = alpha1 + beta;
        let mut m = SMatrix::<f64, 8, 8>::zeros();
        let mut rhs = SVector::<f64, 8>::zeros();
        let mut row = |r: usize, one: [f64; 4], two: [f64; 4], value: f64| {
            for k in 0..4 {
                m[(r, k)] = one[k];
                m[(r, 4 + k)] = two[k];
            }
            rhs[r] = value;
        };
        let zero = [0.0; 4];
        let neg = |v: [f64; 4], w: f64| v.map(|x| -w * x);
        row(0, basis(0.0, 0), zero, 0.0);
        row(1, zero, basis(0.0, 0), 0.0);
        row(2, zero, basis(-alpha2, 0), 0.0);
        row(3, basis(wall1, 0), zero, beta.sin());
        row(4, basis(0.0, 1), neg(basis(0.0, 1), 1.0), 0.0);
        row(5, basis(0.0, 2), neg(basis(0.0, 2), lambda), 0.0);
        row(6, basis(wall1, 1), zero, beta.cos());
        row(7, zero, basis(-alpha2, 1), -1.0);
        let x = m.lu().solve(&rhs).ok_or(HuhScrivenError::Singular)?;
        if x.iter().any(|v| !v.is_finite()) {
            return Err(HuhScrivenError::Singular);
        }
        Ok(HuhScriven {
            alpha1,
            alpha2,
            beta,
            lambda,
            coefficients: [[x[0], x[1], x[2], x[3]], [x[4], x[5], x[6], x[7]]],
        })
    }

    /// The `derivative`-th θ-derivative (0, 1 or 2) of `F` of `fluid` at θ.
    pub fn angular(&self, fluid: Fluid, theta: f64, derivative: u8) -> f64 {
        let k = match fluid {
            Fluid::One => 0,
            Fluid::Two => 1,
        };
        let b = basis(theta, derivative);
        (0..4).map(|i| self.coefficients[k][i] * b[i]).sum()
    }

    /// The fluid at the point `x` (module geometry) and its angle θ, `None` in the
    /// solid or at the origin.
    pub fn locate(&self, x: [f64; 2]) -> Option<(Fluid, f64, f64)> {
        let r = x[0].hypot(x[1]);
        if r == 0.0 {
            return None;
        }
        let phi = x[1].atan2(x[0]).rem_euclid(2.0 * PI);
        let theta = phi - self.alpha2;
        if (-self.alpha2..=0.0).contains(&theta) {
            Some((Fluid::Two, theta, r))
        } else if (0.0..=self.alpha1 + self.beta).contains(&theta) {
            Some((Fluid::One, theta, r))
        } else {
            None
        }
    }

    /// `Ψ/U` at `x` in `frame` (`None` in the solid).
    pub fn stream_function(&self, x: [f64; 2], frame: Frame) -> Option<f64> {
        let (fluid, theta, r) = self.locate(x)?;
        let psi = r * self.angular(fluid, theta, 0);
        Some(match frame {
            Frame::Moving => psi,
            Frame::Lab => psi + x[1],
        })
    }

    /// The Cartesian velocity `u/U` at `x` in `frame` (`None` in the solid):
    /// `u = F′ r̂ − F θ̂`, plus `x̂` in the lab frame.
    pub fn velocity(&self, x: [f64; 2], frame: Frame) -> Option<[f64; 2]> {
        let (fluid, theta, _) = self.locate(x)?;
        let phi = theta + self.alpha2;
        let (s, c) = phi.sin_cos();
        let (ur, ut) = (
            self.angular(fluid, theta, 1),
            -self.angular(fluid, theta, 0),
        );
        let u = [ur * c - ut * s, ur * s + ut * c];
        Some(match frame {
            Frame::Moving => u,
            Frame::Lab => [u[0] + 1.0, u[1]],
        })
    }

    /// The interface's radial speed `u · r̂` along the interface (positive away from
    /// the contact line), per unit U: `F′(0)` in the moving frame, `F′(0) + cos α₂`
    /// in the lab frame.
    pub fn interface_speed(&self, frame: Frame) -> f64 {
        let s = self.angular(Fluid::One, 0.0, 1);
        match frame {
            Frame::Moving => s,
            Frame::Lab => s + self.alpha2.cos(),
        }
    }
}

/// The angles α₁ (radians) at which the interface's radial speed in `frame` changes
/// sign for the depression β and ratio λ, with the substrate ahead flat
/// (`α₂ = π − α₁`): sign changes of the speed on 720 steps of α₁ over (0, π),
/// refined by bisection to 1e-13 rad and kept where the speed there is below 1e-8
/// (a sign change across a pole of the solution is not a root).
pub fn sign_change_alpha1(beta: f64, lambda: f64, frame: Frame) -> Vec<f64> {
    let speed = |a1: f64| {
        HuhScriven::solve(a1, PI - a1, beta, lambda)
            .map(|h| h.interface_speed(frame))
            .ok()
    };
    let n = 720;
    let grid: Vec<f64> = (1..n).map(|k| PI * k as f64 / n as f64).collect();
    let mut roots = Vec::new();
    for w in grid.windows(2) {
        let (Some(mut fa), Some(fb)) = (speed(w[0]), speed(w[1])) else {
            continue;
        };
        if fa == 0.0 {
            roots.push(w[0]);
            continue;
        }
        if fa.signum() == fb.signum() {
            continue;
        }
        let (mut a, mut b) = (w[0], w[1]);
        while b - a > 1e-13 {
            let m = 0.5 * (a + b);
            let Some(fm) = speed(m) else { break };
            if fm.signum() == fa.signum() {
                a = m;
                fa = fm;
            } else {
                b = m;
            }
        }
        let root = 0.5 * (a + b);
        if speed(root).is_some_and(|v| v.abs() < 1e-8) {
            roots.push(root);
        }
    }
    roots
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    /// Huh and Scriven (1971), derived here by hand wedge by wedge: in a wedge
    /// `0 ≤ θ ≤ α` with `F(0) = F(α) = 0`, `F′(α) = w` and interface speed
    /// `F′(0) = s`, eliminating `a = s − d` from the three conditions gives
    /// `c = [s(α − sin α cos α) + (sin α − α cos α) w] / (sin²α − α²)`. Fluid 2 in its
    /// mirrored angle has `s′ = −s`, `w′ = +1` and the same `c` (θ sin θ is even);
    /// `μ₁ c₁ = μ₂ c₂` (`F″(0) = 2c`) is linear in s.
    fn huh_scriven_1971_interface_speed(alpha1: f64, lambda: f64) -> f64 {
        let pq = |a: f64| {
            let (s, c) = a.sin_cos();
            let det = s * s - a * a;
            ((a - s * c) / det, (s - a * c) / det)
        };
        let (p1, q1) = pq(alpha1);
        let (p2, q2) = pq(PI - alpha1);
        // c₁ = p₁ s + q₁, c₂ = −p₂ s + q₂, c₁ = λ c₂.
        (lambda * q2 - q1) / (p1 + lambda * p2)
    }

    #[test]
    fn flat_substrate_reproduces_huh_and_scriven() {
        // (α₁ degrees, λ): the dense solve at β = 0 against the hand derivation,
        // relative 1e-10.
        for (deg, l) in [
            (30.0, 1.0),
            (90.0, 0.01),
            (120.0, 1.0),
            (150.0, 1e3),
            (60.0, 0.0),
        ] {
            let a1 = f64::to_radians(deg);
            let h = HuhScriven::solve(a1, PI - a1, 0.0, l).unwrap();
            let got = h.interface_speed(Frame::Moving);
            let want = huh_scriven_1971_interface_speed(a1, l);
            assert!(
                (got - want).abs() <= 1e-10 * want.abs().max(1.0),
                "α₁ = {deg}°, λ = {l}: dense {got}, hand {want}"
            );
        }
        // Equal viscosities at 90°: the reflection across the interface maps the flow
        // to minus itself, so the interface does not move.
        let h = HuhScriven::solve(PI / 2.0, PI / 2.0, 0.0, 1.0).unwrap();
        assert!(h.interface_speed(Frame::Moving).abs() < 1e-14);
    }

    #[test]
    fn every_condition_holds_at_random_angles() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
        for _ in 0..200 {
            let a1 = rng.gen_range(0.05..3.0);
            let a2 = rng.gen_range(0.05..3.0);
            let beta = rng.gen_range(0.0..1.2);
            let l = 10f64.powf(rng.gen_range(-3.0..3.0));
            let Ok(h) = HuhScriven::solve(a1, a2, beta, l) else {
                continue;
            };
            let scale = h
                .coefficients
                .iter()
                .flatten()
                .fold(1.0, |m: f64, v| m.max(v.abs()));
            let tol = 1e-12 * scale;
            let w = a1 + beta;
            let residuals = [
                h.angular(Fluid::One, 0.0, 0),
                h.angular(Fluid::Two, 0.0, 0),
                h.angular(Fluid::Two, -a2, 0),
                h.angular(Fluid::One, w, 0) - beta.sin(),
                h.angular(Fluid::One, 0.0, 1) - h.angular(Fluid::Two, 0.0, 1),
                h.angular(Fluid::One, 0.0, 2) - l * h.angular(Fluid::Two, 0.0, 2),
                h.angular(Fluid::One, w, 1) - beta.cos(),
                h.angular(Fluid::Two, -a2, 1) + 1.0,
            ];
            for (k, r) in residuals.iter().enumerate() {
                assert!(
                    r.abs() <= tol,
                    "condition {k} at {a1} {a2} {beta} {l}: {r:e}"
                );
            }
            // Both substrates move at −x̂ in the moving frame (velocity at a wall
            // point from the Cartesian field).
            let (s1, c1) = (PI + beta).sin_cos();
            let u1 = h.velocity([c1 * (1.0 - 1e-15), s1 * (1.0 - 1e-15)], Frame::Moving);
            let u2 = h.velocity([1.0, 0.0], Frame::Moving).unwrap();
            assert!((u2[0] + 1.0).abs() <= tol && u2[1].abs() <= tol, "{u2:?}");
            if let Some(u1) = u1.filter(|_| a1 + beta + a2 - (PI + beta) < 1e-9) {
                assert!((u1[0] + 1.0).abs() <= 1e-9 * scale && u1[1].abs() <= 1e-9 * scale);
            }
        }
    }

    #[test]
    fn the_sign_change_curve_is_continuous() {
        // Follow the root in 0.25° steps of β: a root within 2° of the previous one
        // at every step (slope |dα₁/dβ| ≤ 8; a jump would be a missed or a spurious
        // branch), each a true zero of the interface speed. In the moving frame at
        // λ = 1 the branch from α₁ = 90° meets the one from α₁ = 0 in a fold near
        // β = 10.5° (beyond it the speed keeps its sign), where the slope diverges:
        // that branch is followed to β = 9°.
        for (l, frame, top) in [(1.0, Frame::Moving, 36), (1e-3, Frame::Lab, 160)] {
            let start = sign_change_alpha1(0.0, l, frame);
            assert!(!start.is_empty(), "no sign change at β = 0, λ = {l}");
            let mut prev = start[0];
            for k in 1..=top {
                let beta = (0.25 * k as f64).to_radians();
                let roots = sign_change_alpha1(beta, l, frame);
                let next = roots
                    .iter()
                    .copied()
                    .min_by(|a, b| (a - prev).abs().total_cmp(&(b - prev).abs()))
                    .unwrap_or(f64::NAN);
                assert!(
                    (next - prev).abs() <= 2f64.to_radians(),
                    "λ = {l}, β = {}°: root {}° after {}°",
                    0.25 * k as f64,
                    next.to_degrees(),
                    prev.to_degrees()
                );
                let h = HuhScriven::solve(next, PI - next, beta, l).unwrap();
                assert!(h.interface_speed(frame).abs() < 1e-8);
                prev = next;
            }
        }
    }
}
