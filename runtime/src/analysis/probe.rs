//! Circle probes about a triple junction `T`: on the circle `x(ω) = T + ρ(cos ω,
//! sin ω)` the crossings `φ_i = φ_j` of each interface of three phases, and from
//! their directions the interface angles of the wetting problem (spec §8,
//! Appendix A), measured from the horizontal (axis 0):
//!
//! - `θ₁`: liquid–vapour against the horizontal, inside the liquid;
//! - `θ₂`: liquid–solid below the horizontal (positive where the substrate is
//!   dissolved under the drop);
//! - `θ₃`: solid–vapour against the horizontal on the vapour side, positive where it
//!   descends away from the junction;
//! - `θ_L = θ₁ + θ₂`, the liquid's angle.
//!
//! "Inside the liquid" is the side of the horizontal towards the liquid: the sign
//! of the horizontal component of the midpoint of the circle's liquid arc (the arc
//! between the LV and LS crossings whose midpoint has the larger `φ_L`). Directions
//! are `x(ω_ij) − T` on one circle, or `x₂(ω_ij) − x₁(ω_ij)` between an inner
//! circle `ρ₁` and an outer one `ρ₂`.
//!
//! Which `φ_i = φ_j` crossing is interface `ij`: one where the third phase is the
//! minority (`φ_k < φ_i = φ_j`), and of several such the one with the least `φ_k`.
//! A crossing with a majority third phase is not on the `ij` interface: the
//! solid–vapour interface carries a ~30 % liquid layer, so `φ_L = φ_V` holds inside
//! it at `φ_S > φ_L`, where it is rejected.

use std::f64::consts::PI;

use super::fields::CellFields;
use super::AnalysisError;

/// The three phase fields of a wetting problem (indices into [`CellFields`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Phases {
    /// The spreading liquid.
    pub liquid: usize,
    /// The substrate.
    pub solid: usize,
    /// The surrounding vapour.
    pub vapour: usize,
}

/// The interfaces, in the order of [`CircleCrossings::crossings`].
pub const INTERFACES: [&str; 3] = ["LV", "LS", "SV"];

impl Phases {
    /// `(i, j, k)` of interface `m` of [`INTERFACES`]: the two phases and the third.
    fn pair(&self, m: usize) -> (usize, usize, usize) {
        match m {
            0 => (self.liquid, self.vapour, self.solid),
            1 => (self.liquid, self.solid, self.vapour),
            _ => (self.solid, self.vapour, self.liquid),
        }
    }
}

/// One interface crossing on a circle.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct Crossing {
    /// Polar angle ω on the circle (radians, `[0, 2π)`).
    pub omega: f64,
    /// The point.
    pub point: [f64; 2],
    /// `φ_i = φ_j` there.
    pub value: f64,
    /// The third phase `φ_k` there.
    pub third: f64,
}

/// The interface crossings of one circle.
#[derive(Clone, Debug, PartialEq)]
pub struct CircleCrossings {
    /// Centre.
    pub centre: [f64; 2],
    /// Radius.
    pub radius: f64,
    /// LV, LS, SV ([`INTERFACES`]); `None` where the circle crosses no such interface.
    pub crossings: [Option<Crossing>; 3],
}

/// Samples per circle: at least 1440, and four per finest cell of arc.
fn samples(fields: &CellFields, radius: f64) -> usize {
    let h = fields.finest_spacing();
    let per_arc = (2.0 * PI * radius / (0.25 * h[0].min(h[1]))).ceil() as usize;
    per_arc.max(1440)
}

/// The point at angle ω.
fn on_circle(centre: [f64; 2], radius: f64, omega: f64) -> [f64; 2] {
    [
        centre[0] + radius * omega.cos(),
        centre[1] + radius * omega.sin(),
    ]
}

/// The crossings of the three interfaces on the circle of `radius` about `centre`;
/// an error if the circle leaves the domain (across a symmetry axis included: the
/// mirror image is not a second junction's neighbourhood).
pub fn circle_crossings(
    fields: &CellFields,
    phases: Phases,
    centre: [f64; 2],
    radius: f64,
) -> Result<CircleCrossings, AnalysisError> {
    let (lo, hi) = fields.bounds();
    let inside = (0..2).all(|a| centre[a] - radius >= lo[a] && centre[a] + radius <= hi[a]);
    if radius.is_nan() || radius <= 0.0 || !inside {
        return Err(AnalysisError::RadiusLeavesDomain {
            radius,
            centre,
            lo,
            hi,
        });
    }
    let m = samples(fields, radius);
    let omega = |s: usize| 2.0 * PI * s as f64 / m as f64;
    let mut crossings = [None; 3];
    for (slot, out) in crossings.iter_mut().enumerate() {
        let (i, j, k) = phases.pair(slot);
        let diff = |w: f64| {
            let x = on_circle(centre, radius, w);
            fields.value(i, x) - fields.value(j, x)
        };
        let mut best: Option<Crossing> = None;
        let mut prev = diff(omega(0));
        for s in 1..=m {
            let (w0, w1) = (omega(s - 1), omega(s));
            let cur = diff(w1);
            if prev == 0.0 || prev.signum() != cur.signum() {
                // Bisection on the continuous interpolant.
                let (mut a, mut b, mut fa) = (w0, w1, prev);
                for _ in 0..60 {
                    let mid = 0.5 * (a + b);
                    let fm = diff(mid);
                    if fm == 0.0 {
                        a = mid;
                        b = mid;
                        break;
                    }
                    if fm.signum() == fa.signum() {
                        a = mid;
                        fa = fm;
                    } else {
                        b = mid;
                    }
                }
                let w = (0.5 * (a + b)).rem_euclid(2.0 * PI);
                let x = on_circle(centre, radius, w);
                let value = 0.5 * (fields.value(i, x) + fields.value(j, x));
                let third = fields.value(k, x);
                let minority = third < value;
                if minority && best.is_none_or(|b| third < b.third) {
                    best = Some(Crossing {
                        omega: w,
                        point: x,
                        value,
                        third,
                    });
                }
            }
            prev = cur;
        }
        *out = best;
    }
    Ok(CircleCrossings {
        centre,
        radius,
        crossings,
    })
}

impl CircleCrossings {
    /// The midpoint (angle) of the circle's liquid arc between the LV and LS
    /// crossings: of the two arcs, the one whose midpoint has the larger `φ_L`.
    pub fn liquid_arc_midpoint(&self, fields: &CellFields, phases: Phases) -> Option<f64> {
        let (lv, ls) = (self.crossings[0]?, self.crossings[1]?);
        let a = lv.omega;
        let mut b = ls.omega;
        if b < a {
            b += 2.0 * PI;
        }
        let m1 = 0.5 * (a + b);
        let m2 = m1 + PI;
        let phi = |w: f64| fields.value(phases.liquid, on_circle(self.centre, self.radius, w));
        let w = if phi(m1) >= phi(m2) { m1 } else { m2 };
        Some(w.rem_euclid(2.0 * PI))
    }

    /// The point on the circle at angle ω.
    pub fn point(&self, omega: f64) -> [f64; 2] {
        on_circle(self.centre, self.radius, omega)
    }
}

/// The wetting angles (radians); `None` where an interface is not crossed.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct InterfaceAngles {
    /// LV against the horizontal, inside the liquid.
    pub theta_1: Option<f64>,
    /// LS below the horizontal.
    pub theta_2: Option<f64>,
    /// SV against the horizontal, positive descending away from the junction.
    pub theta_3: Option<f64>,
    /// `θ₁ + θ₂`.
    pub theta_l: Option<f64>,
}

/// The angles from the directions `[LV, LS, SV]` and the horizontal sign `e` of the
/// liquid side (module documentation).
pub fn angles_from_directions(d: [Option<[f64; 2]>; 3], e: f64) -> InterfaceAngles {
    let theta_1 = d[0].map(|v| v[1].atan2(e * v[0]));
    let theta_2 = d[1].map(|v| (-v[1]).atan2(e * v[0]));
    let theta_3 = d[2].map(|v| (-v[1]).atan2(-e * v[0]));
    InterfaceAngles {
        theta_1,
        theta_2,
        theta_3,
        theta_l: theta_1.zip(theta_2).map(|(a, b)| a + b),
    }
}

/// The horizontal sign of the liquid side on `circle`.
fn liquid_side(fields: &CellFields, phases: Phases, circle: &CircleCrossings) -> Option<f64> {
    let w = circle.liquid_arc_midpoint(fields, phases)?;
    Some(if w.cos() >= 0.0 { 1.0 } else { -1.0 })
}

/// The angles on one circle about the junction (directions `x(ω_ij) − T`).
pub fn angles_on_circle(
    fields: &CellFields,
    phases: Phases,
    circle: &CircleCrossings,
) -> InterfaceAngles {
    let Some(e) = liquid_side(fields, phases, circle) else {
        return InterfaceAngles::default();
    };
    let d = circle
        .crossings
        .map(|c| c.map(|c| [c.point[0] - circle.centre[0], c.point[1] - circle.centre[1]]));
    angles_from_directions(d, e)
}

/// The angles between an inner and an outer circle about the junction (directions
/// `x₂(ω_ij) − x₁(ω_ij)`), the liquid side from the outer circle.
pub fn angles_between_circles(
    fields: &CellFields,
    phases: Phases,
    inner: &CircleCrossings,
    outer: &CircleCrossings,
) -> InterfaceAngles {
    let Some(e) = liquid_side(fields, phases, outer) else {
        return InterfaceAngles::default();
    };
    let d: [Option<[f64; 2]>; 3] = std::array::from_fn(|m| {
        let (a, b) = (inner.crossings[m]?, outer.crossings[m]?);
        Some([b.point[0] - a.point[0], b.point[1] - a.point[1]])
    });
    angles_from_directions(d, e)
}
