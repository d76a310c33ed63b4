//! The variational derivative of a local free-energy density f(ψ, ∇ψ) in flux
//! form, `δF/δψ = ∂f/∂ψ − ∇·(∂f/∂∇ψ)`: the local part and the flux a
//! finite-volume runtime evaluates on faces and takes the divergence of. For
//! manufactured solutions ψ = g(x) it also gives the strong form as an explicit
//! function of the coordinates, with the divergence of the geometry
//! (Cartesian, or axisymmetric `∇·F = ∂F_r/∂r + F_r/r + ∂F_z/∂z`).

use std::fmt;

use crate::diff::{derivative, smart, substitute, visit_nodes, DiffError};
use crate::expr::{Axis, Expr, Name, Node, Var};

/// `δF/δψ = local − ∇·flux` for one field.
#[derive(Clone, Debug, PartialEq)]
pub struct FluxForm {
    /// The field ψ.
    pub field: Name,
    /// ∂f/∂ψ.
    pub local: Expr,
    /// ∂f/∂(∂_a ψ) for a < dim.
    pub flux: Vec<Expr>,
}

/// The coordinate system of the divergence.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Geometry {
    /// Cartesian coordinates x_0 … x_{dim−1}.
    Cartesian {
        /// Number of axes.
        dim: usize,
    },
    /// Axisymmetric (r, z): axis 0 is r, axis 1 is z.
    Axisymmetric,
}

impl Geometry {
    /// Number of axes.
    pub fn dim(self) -> usize {
        match self {
            Geometry::Cartesian { dim } => dim,
            Geometry::Axisymmetric => 2,
        }
    }
}

/// Why a variational derivative, divergence or strong form could not be formed.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum VariationalError {
    /// A derivative failed.
    Diff(DiffError),
    /// A dimension outside 1..=3.
    DimOutOfRange(usize),
    /// A flux with a number of components other than the geometry's axes.
    FluxLength {
        /// Axes of the geometry.
        expected: usize,
        /// Components given.
        found: usize,
    },
    /// The density reads a gradient component beyond the dimension.
    AxisOutOfRange {
        /// The field.
        field: Name,
        /// The axis read.
        axis: Axis,
        /// The dimension.
        dim: usize,
    },
}

impl fmt::Display for VariationalError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            VariationalError::Diff(e) => write!(f, "{e}"),
            VariationalError::DimOutOfRange(d) => write!(f, "dimension {d} is not in 1..=3"),
            VariationalError::FluxLength { expected, found } => write!(
                f,
                "a flux in this geometry has {expected} components, {found} were given"
            ),
            VariationalError::AxisOutOfRange { field, axis, dim } => write!(
                f,
                "gradient component {axis} of `{field}` read in {dim} dimensions"
            ),
        }
    }
}

impl std::error::Error for VariationalError {}

impl From<DiffError> for VariationalError {
    fn from(e: DiffError) -> Self {
        VariationalError::Diff(e)
    }
}

/// The axes of the gradient components of `field` that `e` reads.
fn grad_axes(e: &Expr, field: &str, out: &mut Vec<Axis>) {
    visit_nodes(e, &mut |x| {
        if let Node::Grad(n, a) = x.node() {
            if &**n == field && !out.contains(a) {
                out.push(*a);
            }
        }
    });
}

/// `δF/δψ` of the density `f` (dependents already eliminated) in flux form:
/// local = ∂f/∂ψ, flux[a] = ∂f/∂(∂_a ψ) for a < dim.
pub fn variational_derivative(
    f: &Expr,
    field: &str,
    dim: usize,
) -> Result<FluxForm, VariationalError> {
    if !(1..=3).contains(&dim) {
        return Err(VariationalError::DimOutOfRange(dim));
    }
    let mut axes = Vec::new();
    grad_axes(f, field, &mut axes);
    if let Some(&axis) = axes.iter().find(|&&a| a >= dim) {
        return Err(VariationalError::AxisOutOfRange {
            field: crate::expr::name(field),
            axis,
            dim,
        });
    }
    let name = crate::expr::name(field);
    let local = derivative(f, &Var::Field(name.clone()))?;
    let flux = (0..dim)
        .map(|a| derivative(f, &Var::Grad(name.clone(), a)))
        .collect::<Result<Vec<_>, _>>()?;
    Ok(FluxForm {
        field: name,
        local,
        flux,
    })
}

/// ∇·F of a flux given as explicit functions of the coordinates: Σ_a ∂F_a/∂x_a
/// (Cartesian) or ∂F_r/∂r + F_r/r + ∂F_z/∂z (axisymmetric).
pub fn divergence(geom: Geometry, flux: &[Expr]) -> Result<Expr, VariationalError> {
    let dim = geom.dim();
    if !(1..=3).contains(&dim) {
        return Err(VariationalError::DimOutOfRange(dim));
    }
    if flux.len() != dim {
        return Err(VariationalError::FluxLength {
            expected: dim,
            found: flux.len(),
        });
    }
    let mut terms = Vec::with_capacity(dim + 1);
    for (a, fa) in flux.iter().enumerate() {
        terms.push(derivative(fa, &Var::Coord(a))?);
    }
    let div = smart::sum(terms);
    Ok(match geom {
        Geometry::Cartesian { .. } => div,
        Geometry::Axisymmetric => smart::add(div, smart::div(flux[0].clone(), Expr::coord(0))),
    })
}

/// `e` with `Field(n)` replaced by g_n(x) and `Grad(n, a)` by ∂g_n/∂x_a for every
/// `(n, g_n)` of `fields`; other leaves are kept.
pub fn substitute_fields(e: &Expr, fields: &[(Name, Expr)]) -> Result<Expr, VariationalError> {
    // The gradient components are formed up front so the substitution cannot fail.
    let mut axes = Vec::new();
    for (n, _) in fields {
        grad_axes(e, n, &mut axes);
    }
    let mut grads: Vec<((Name, Axis), Expr)> = Vec::new();
    for (n, g) in fields {
        for &a in &axes {
            grads.push(((n.clone(), a), derivative(g, &Var::Coord(a))?));
        }
    }
    Ok(substitute(e, &mut |node| match node {
        Node::Field(n) => fields.iter().find(|(m, _)| m == n).map(|(_, g)| g.clone()),
        Node::Grad(n, a) => grads
            .iter()
            .find(|((m, b), _)| m == n && b == a)
            .map(|(_, d)| d.clone()),
        Node::Num(_) | Node::Param(_) | Node::Coord(_) => None,
        Node::Unary(..) | Node::Binary(..) | Node::Powi(..) | Node::Select { .. } => None,
    }))
}

/// δF/δψ = local − ∇·flux as an explicit function of the coordinates, for the
/// manufactured fields `manufactured` (every field the flux form reads should be
/// among them).
pub fn strong_form(
    ff: &FluxForm,
    geom: Geometry,
    manufactured: &[(Name, Expr)],
) -> Result<Expr, VariationalError> {
    if ff.flux.len() != geom.dim() {
        return Err(VariationalError::FluxLength {
            expected: geom.dim(),
            found: ff.flux.len(),
        });
    }
    let local = substitute_fields(&ff.local, manufactured)?;
    let flux = ff
        .flux
        .iter()
        .map(|fa| substitute_fields(fa, manufactured))
        .collect::<Result<Vec<_>, _>>()?;
    Ok(smart::sub(local, divergence(geom, &flux)?))
}
