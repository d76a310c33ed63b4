//! The declaration of a phase-field model as the symbolic passes see it: fields
//! with their kinds and constraints, parameters, the free-energy density
//! f(ψ, ∇ψ) split into bulk and gradient parts, an evolution law for every
//! independent field, and the optional flow coupling.

use crate::expr::{Expr, Name};

/// What kind of unknown a field is.
#[derive(Clone, Debug, PartialEq)]
pub enum FieldKind {
    /// A non-conserved order parameter (evolves by Allen–Cahn).
    Phase,
    /// A conserved quantity (a mole fraction or concentration).
    Species,
    /// A field eliminated by a linear constraint `ψ = constant + Σ coeff·other`.
    Dependent(LinearConstraint),
}

/// `ψ = constant + Σ_k coeff_k · field_k`.
#[derive(Clone, Debug, PartialEq)]
pub struct LinearConstraint {
    /// The constant term.
    pub constant: f64,
    /// The coefficients and independent fields.
    pub terms: Vec<(f64, Name)>,
}

/// A declared field.
#[derive(Clone, Debug, PartialEq)]
pub struct FieldDecl {
    /// Its name.
    pub name: Name,
    /// Its kind.
    pub kind: FieldKind,
    /// Documentation (meaning, units).
    pub doc: String,
}

/// A declared parameter with its default value.
#[derive(Clone, Debug, PartialEq)]
pub struct ParamDecl {
    /// Its name.
    pub name: Name,
    /// The default value.
    pub default: f64,
    /// Documentation (meaning, units).
    pub doc: String,
}

/// The Onsager mobility of a group of conserved fields.
#[derive(Clone, Debug, PartialEq)]
pub enum Mobility {
    /// `J = −M ∇μ` for a single conserved field.
    Scalar(Expr),
    /// A full matrix `L_ij` over the group, written out by the user.
    Matrix(Vec<Vec<Expr>>),
    /// The substitutional (lattice-fixed, vacancy-free) construction from N mole
    /// fractions (the group's N − 1 independent ones in order, then the dependent
    /// one) and N per-species mobilities:
    /// `L_ij = Σ_k (δ_ik − x_i)(δ_jk − x_j) x_k M_k`.
    Substitutional {
        /// The N mole fractions x_k (the last one is the dependent field).
        fractions: Vec<Expr>,
        /// The N species mobilities M_k.
        mobilities: Vec<Expr>,
    },
}

/// The evolution law of one or more independent fields.
#[derive(Clone, Debug, PartialEq)]
pub enum Evolution {
    /// `∂ψ/∂t = −M δF/δψ`.
    AllenCahn {
        /// The phase field.
        field: Name,
        /// Its mobility M (may depend on the state).
        mobility: Expr,
    },
    /// `∂ψ_i/∂t = −∇·(s J_i)`, `J_i = −Σ_j L_ij ∇(δF/δψ_j)`; Cahn–Hilliard is the
    /// case of one field with gradient energy.
    Conserved {
        /// The conserved fields of the group, in order.
        fields: Vec<Name>,
        /// The Onsager mobility of the group.
        mobility: Mobility,
        /// The factor `s` between the flux and the rate (V_m for mole fractions).
        scale: Expr,
    },
}

/// Density and viscosity for the momentum equation.
#[derive(Clone, Debug, PartialEq)]
pub struct Flow {
    /// ρ(ψ)
    pub density: Expr,
    /// μ(ψ)
    pub viscosity: Expr,
}

/// A complete model declaration.
#[derive(Clone, Debug, PartialEq)]
pub struct ModelSpec {
    /// The model's name.
    pub name: String,
    /// Spatial dimension of the gradient vectors (2 or 3).
    pub dim: usize,
    /// Every field, independent and dependent.
    pub fields: Vec<FieldDecl>,
    /// Every parameter.
    pub params: Vec<ParamDecl>,
    /// The bulk free-energy density f_bulk(ψ) (energy per volume).
    pub bulk: Expr,
    /// The gradient free-energy density f_grad(ψ, ∇ψ).
    pub gradient: Expr,
    /// One law for every independent field.
    pub evolution: Vec<Evolution>,
    /// Flow coupling, if the model has one.
    pub flow: Option<Flow>,
}

impl ModelSpec {
    /// The independent fields, in declaration order.
    pub fn independent(&self) -> impl Iterator<Item = &FieldDecl> {
        self.fields
            .iter()
            .filter(|f| !matches!(f.kind, FieldKind::Dependent(_)))
    }
    /// The field declaration of a name.
    pub fn field(&self, name: &str) -> Option<&FieldDecl> {
        self.fields.iter().find(|f| &*f.name == name)
    }
    /// The default value of a parameter.
    pub fn param_default(&self, name: &str) -> Option<f64> {
        self.params
            .iter()
            .find(|p| &*p.name == name)
            .map(|p| p.default)
    }
}

/// The name of the auxiliary cell quantity that holds δF/δψ of field `ψ`.
///
/// Potentials are read by the Onsager fluxes and the capillary forcing through
/// `Field(potential_name(ψ))` and `Grad(potential_name(ψ), axis)`. The prefix
/// `mu_` is reserved: the DSL rejects user names that start with it.
pub fn potential_name(field: &str) -> Name {
    crate::expr::name(&format!("mu_{field}"))
}
