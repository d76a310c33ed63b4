//! The derived kernel bundle of a model: from the declared free energy
//! `f = f_bulk + f_grad` (dependents eliminated) the potentials in flux form
//! `δF/δψ = ∂f/∂ψ − ∇·(∂f/∂∇ψ)`, the Allen–Cahn mobilities, the Onsager fluxes
//! `s J_i = −s Σ_j L_ij ∇μ_j` of the conserved groups, density, viscosity and the
//! capillary forcing, as the point kernels of the runtime's `Model` trait need
//! them, plus every derived equation in readable form.
//!
//! Kernel outputs read only the leaves `Param(p)`, `Field(ψ)`, `Grad(ψ, a)`,
//! `Field(mu_ψ)`, `Grad(mu_ψ, a)` and `Coord(a)` over independent fields ψ.

use std::collections::BTreeSet;
use std::fmt;

use crate::constraint::{constraints, eliminate_dependents, ConstraintError};
use crate::diff::{smart, visit_nodes};
use crate::expr::{Axis, Expr, Name, Node};
use crate::forcing::{capillary_forcing, ForcingForm};
use crate::model::{potential_name, Evolution, FieldKind, Mobility, ModelSpec};
use crate::onsager::{onsager_fluxes, substitutional_matrix, OnsagerError};
use crate::print;
use crate::variational::{variational_derivative, FluxForm, VariationalError};

/// The kernel names, in bundle order.
pub const KERNEL_NAMES: [&str; 11] = [
    "bulk_energy",
    "energy_density",
    "local_potential",
    "gradient_flux",
    "allen_cahn_mobility",
    "conserved_flux",
    "onsager_matrix",
    "density",
    "viscosity",
    "capillary_forcing_phi_grad_mu",
    "capillary_forcing_mu_grad_phi",
];

/// One point kernel: the expressions of its outputs, in output order.
#[derive(Clone, Debug, PartialEq)]
pub struct Kernel {
    /// The kernel's name (one of [`KERNEL_NAMES`]).
    pub name: &'static str,
    /// Its outputs.
    pub outputs: Vec<Expr>,
}

/// The right-hand side of a derived equation.
#[derive(Clone, Debug, PartialEq)]
pub enum EquationRhs {
    /// A scalar expression.
    Scalar(Expr),
    /// A vector by components.
    Vector(Vec<Expr>),
    /// `local − ∇·(flux)`.
    FluxForm {
        /// ∂f/∂ψ
        local: Expr,
        /// ∂f/∂∇ψ by component.
        flux: Vec<Expr>,
    },
}

/// A derived equation `name = rhs`.
#[derive(Clone, Debug, PartialEq)]
pub struct Equation {
    /// What it is, in plain text (e.g. `δF/δphi_L`, `L[x_A, x_B]`).
    pub name: String,
    /// The same in LaTeX.
    pub latex_name: String,
    /// The right-hand side.
    pub rhs: EquationRhs,
}

impl Equation {
    /// `name = rhs` in plain text.
    pub fn text(&self) -> String {
        format!("{} = {}", self.name, self.rhs_text())
    }
    /// The right-hand side in plain text.
    pub fn rhs_text(&self) -> String {
        match &self.rhs {
            EquationRhs::Scalar(e) => print::text(e),
            EquationRhs::Vector(v) => vector_text(v),
            EquationRhs::FluxForm { local, flux } if flux.iter().all(smart::is_zero) => {
                print::text(local)
            }
            EquationRhs::FluxForm { local, flux } => {
                format!("{} - ∇·{}", print::text(local), vector_text(flux))
            }
        }
    }
    /// `name = rhs` in LaTeX.
    pub fn latex(&self) -> String {
        format!("{} = {}", self.latex_name, self.rhs_latex())
    }
    /// The right-hand side in LaTeX.
    pub fn rhs_latex(&self) -> String {
        match &self.rhs {
            EquationRhs::Scalar(e) => print::latex(e),
            EquationRhs::Vector(v) => vector_latex(v),
            EquationRhs::FluxForm { local, flux } if flux.iter().all(smart::is_zero) => {
                print::latex(local)
            }
            EquationRhs::FluxForm { local, flux } => format!(
                "{} - \\nabla \\cdot {}",
                print::latex(local),
                vector_latex(flux)
            ),
        }
    }
}

fn vector_text(v: &[Expr]) -> String {
    let parts: Vec<String> = v.iter().map(print::text).collect();
    format!("({})", parts.join(", "))
}

fn vector_latex(v: &[Expr]) -> String {
    let parts: Vec<String> = v.iter().map(print::latex).collect();
    format!(
        "\\begin{{pmatrix}} {} \\end{{pmatrix}}",
        parts.join(" \\\\ ")
    )
}

/// Everything derived from one model.
#[derive(Clone, Debug, PartialEq)]
pub struct Bundle {
    /// The kernels, in the order of [`KERNEL_NAMES`].
    pub kernels: Vec<Kernel>,
    /// δF/δψ in flux form for every independent field, in declaration order.
    pub flux_forms: Vec<FluxForm>,
    /// Every derived equation, readable.
    pub equations: Vec<Equation>,
}

impl Bundle {
    /// For every independent field, whether its energy has a gradient term (some
    /// component of ∂f/∂∇ψ is not the literal zero), so that μ needs a divergence.
    pub fn has_gradient_energy(&self) -> Vec<bool> {
        self.flux_forms
            .iter()
            .map(|ff| !ff.flux.iter().all(smart::is_zero))
            .collect()
    }
    /// The kernel of a name.
    pub fn kernel(&self, name: &str) -> Option<&Kernel> {
        self.kernels.iter().find(|k| k.name == name)
    }
}

/// Where in the model an expression sits (for error messages).
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Site {
    /// The bulk energy density.
    Bulk,
    /// The gradient energy density.
    Gradient,
    /// The Allen–Cahn mobility of a field.
    AllenCahnMobility(Name),
    /// The mobility of the conserved group starting with a field.
    ConservedMobility(Name),
    /// The rate factor of the conserved group starting with a field.
    ConservedScale(Name),
    /// The density.
    Density,
    /// The viscosity.
    Viscosity,
}

impl fmt::Display for Site {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Site::Bulk => write!(f, "the bulk energy"),
            Site::Gradient => write!(f, "the gradient energy"),
            Site::AllenCahnMobility(n) => write!(f, "the Allen–Cahn mobility of `{n}`"),
            Site::ConservedMobility(n) => write!(f, "the mobility of the group of `{n}`"),
            Site::ConservedScale(n) => write!(f, "the rate factor of the group of `{n}`"),
            Site::Density => write!(f, "the density"),
            Site::Viscosity => write!(f, "the viscosity"),
        }
    }
}

/// Why a model could not be derived.
#[derive(Clone, Debug, PartialEq)]
pub enum DeriveError {
    /// `dim` outside 1..=3.
    DimOutOfRange(usize),
    /// A model without independent fields.
    NoFields,
    /// Two fields or two parameters with one name.
    DuplicateName(Name),
    /// A bad linear constraint.
    Constraint(ConstraintError),
    /// An evolution law naming an undeclared field.
    LawOnUnknownField(Name),
    /// An evolution law on a dependent field.
    LawOnDependent(Name),
    /// An independent field with no evolution law.
    MissingLaw(Name),
    /// An independent field with more than one evolution law.
    DuplicateLaw(Name),
    /// An Allen–Cahn law on a species (conserved) field.
    AllenCahnOnSpecies(Name),
    /// A conserved group containing a phase field.
    ConservedPhaseField(Name),
    /// A conserved group with no fields.
    EmptyConservedGroup,
    /// A scalar mobility on a group of more than one field.
    ScalarMobilityOnGroup {
        /// The first field of the group.
        first: Name,
        /// The group's size.
        size: usize,
    },
    /// A mobility matrix that is not n×n for a group of n fields.
    MatrixShape {
        /// The first field of the group.
        first: Name,
        /// The group's size.
        size: usize,
    },
    /// A substitutional mobility whose lengths are not the group's size + 1.
    SubstitutionalLength {
        /// The first field of the group.
        first: Name,
        /// Number of fractions given.
        fractions: usize,
        /// Number of mobilities given.
        mobilities: usize,
        /// The group's size (fractions and mobilities need size + 1).
        size: usize,
    },
    /// A substitutional fraction that is not the group's field at its position.
    SubstitutionalFraction {
        /// The group field expected at this position.
        expected: Name,
        /// The position.
        index: usize,
    },
    /// An expression reading a field the model does not declare.
    UnknownField {
        /// The name read.
        field: Name,
        /// Where.
        site: Site,
    },
    /// An expression reading a parameter the model does not declare.
    UnknownParam {
        /// The name read.
        param: Name,
        /// Where.
        site: Site,
    },
    /// An expression reading an axis beyond the model's dimension.
    AxisOutOfRange {
        /// The axis.
        axis: Axis,
        /// Where.
        site: Site,
    },
    /// A bulk energy, mobility, density or viscosity reading a gradient.
    GradientInLocalQuantity {
        /// The field whose gradient is read.
        field: Name,
        /// Where.
        site: Site,
    },
    /// A failed variational derivative.
    Variational(VariationalError),
    /// A failed Onsager matrix.
    Onsager(OnsagerError),
}

impl fmt::Display for DeriveError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            DeriveError::DimOutOfRange(d) => write!(f, "dimension {d} is not in 1..=3"),
            DeriveError::NoFields => write!(f, "the model has no independent field"),
            DeriveError::DuplicateName(n) => write!(f, "`{n}` is declared twice"),
            DeriveError::Constraint(e) => write!(f, "{e}"),
            DeriveError::LawOnUnknownField(n) => {
                write!(
                    f,
                    "an evolution law names `{n}`, which is not a declared field"
                )
            }
            DeriveError::LawOnDependent(n) => write!(
                f,
                "`{n}` is a dependent field and cannot have an evolution law"
            ),
            DeriveError::MissingLaw(n) => write!(f, "field `{n}` has no evolution law"),
            DeriveError::DuplicateLaw(n) => {
                write!(f, "field `{n}` has more than one evolution law")
            }
            DeriveError::AllenCahnOnSpecies(n) => write!(
                f,
                "`{n}` is a conserved species and cannot evolve by Allen–Cahn"
            ),
            DeriveError::ConservedPhaseField(n) => write!(
                f,
                "`{n}` is a phase field and cannot be in a conserved group"
            ),
            DeriveError::EmptyConservedGroup => write!(f, "a conserved group has no fields"),
            DeriveError::ScalarMobilityOnGroup { first, size } => write!(
                f,
                "the group of `{first}` has {size} fields; a scalar mobility needs exactly one"
            ),
            DeriveError::MatrixShape { first, size } => write!(
                f,
                "the mobility matrix of the group of `{first}` must be {size}×{size}"
            ),
            DeriveError::SubstitutionalLength {
                first,
                fractions,
                mobilities,
                size,
            } => write!(
                f,
                "the substitutional mobility of the group of `{first}` ({size} fields) needs {} \
                 fractions and mobilities, got {fractions} and {mobilities}",
                size + 1
            ),
            DeriveError::SubstitutionalFraction { expected, index } => write!(
                f,
                "substitutional fraction {index} must be the group's field `{expected}`"
            ),
            DeriveError::UnknownField { field, site } => {
                write!(f, "{site} reads `{field}`, which is not a declared field")
            }
            DeriveError::UnknownParam { param, site } => {
                write!(
                    f,
                    "{site} reads `{param}`, which is not a declared parameter"
                )
            }
            DeriveError::AxisOutOfRange { axis, site } => {
                write!(f, "{site} reads axis {axis}, beyond the model's dimension")
            }
            DeriveError::GradientInLocalQuantity { field, site } => {
                write!(
                    f,
                    "{site} reads the gradient of `{field}`; it must be local"
                )
            }
            DeriveError::Variational(e) => write!(f, "{e}"),
            DeriveError::Onsager(e) => write!(f, "{e}"),
        }
    }
}

impl std::error::Error for DeriveError {}

impl From<ConstraintError> for DeriveError {
    fn from(e: ConstraintError) -> Self {
        DeriveError::Constraint(e)
    }
}
impl From<VariationalError> for DeriveError {
    fn from(e: VariationalError) -> Self {
        DeriveError::Variational(e)
    }
}
impl From<OnsagerError> for DeriveError {
    fn from(e: OnsagerError) -> Self {
        DeriveError::Onsager(e)
    }
}

/// Check that `e` reads only declared fields and parameters and axes below `dim`,
/// and no gradient where `local` is required.
fn check_leaves(e: &Expr, spec: &ModelSpec, site: Site, local: bool) -> Result<(), DeriveError> {
    let mut err = None;
    visit_nodes(e, &mut |x| {
        if err.is_some() {
            return;
        }
        err = match x.node() {
            Node::Num(_) => None,
            Node::Param(p) => spec
                .param_default(p)
                .is_none()
                .then(|| DeriveError::UnknownParam {
                    param: p.clone(),
                    site: site.clone(),
                }),
            Node::Field(n) => spec.field(n).is_none().then(|| DeriveError::UnknownField {
                field: n.clone(),
                site: site.clone(),
            }),
            Node::Grad(n, a) => {
                if spec.field(n).is_none() {
                    Some(DeriveError::UnknownField {
                        field: n.clone(),
                        site: site.clone(),
                    })
                } else if *a >= spec.dim {
                    Some(DeriveError::AxisOutOfRange {
                        axis: *a,
                        site: site.clone(),
                    })
                } else if local {
                    Some(DeriveError::GradientInLocalQuantity {
                        field: n.clone(),
                        site: site.clone(),
                    })
                } else {
                    None
                }
            }
            Node::Coord(a) => (*a >= spec.dim).then(|| DeriveError::AxisOutOfRange {
                axis: *a,
                site: site.clone(),
            }),
            Node::Unary(..) | Node::Binary(..) | Node::Powi(..) | Node::Select { .. } => None,
        };
    });
    err.map_or(Ok(()), Err)
}

/// The law of each independent field, validated.
enum Law<'a> {
    AllenCahn(&'a Expr),
    Conserved,
}

fn validate(spec: &ModelSpec) -> Result<Vec<Law<'_>>, DeriveError> {
    if !(1..=3).contains(&spec.dim) {
        return Err(DeriveError::DimOutOfRange(spec.dim));
    }
    let mut names = BTreeSet::new();
    for n in spec
        .fields
        .iter()
        .map(|f| &f.name)
        .chain(spec.params.iter().map(|p| &p.name))
    {
        if !names.insert(n.clone()) {
            return Err(DeriveError::DuplicateName(n.clone()));
        }
    }
    constraints(spec)?;
    let independent: Vec<&Name> = spec.independent().map(|f| &f.name).collect();
    if independent.is_empty() {
        return Err(DeriveError::NoFields);
    }
    let mut laws: Vec<Option<Law>> = independent.iter().map(|_| None).collect();
    fn assign<'a>(
        independent: &[&Name],
        laws: &mut [Option<Law<'a>>],
        field: &Name,
        law: Law<'a>,
    ) -> Result<(), DeriveError> {
        let i = independent
            .iter()
            .position(|n| *n == field)
            .expect("a law's field is independent once validated");
        if laws[i].is_some() {
            return Err(DeriveError::DuplicateLaw(field.clone()));
        }
        laws[i] = Some(law);
        Ok(())
    }
    for law in &spec.evolution {
        let group: Vec<&Name> = match law {
            Evolution::AllenCahn { field, .. } => vec![field],
            Evolution::Conserved { fields, .. } => fields.iter().collect(),
        };
        for field in &group {
            match spec.field(field).map(|d| &d.kind) {
                None => return Err(DeriveError::LawOnUnknownField((*field).clone())),
                Some(FieldKind::Dependent(_)) => {
                    return Err(DeriveError::LawOnDependent((*field).clone()))
                }
                Some(FieldKind::Species) => {
                    if matches!(law, Evolution::AllenCahn { .. }) {
                        return Err(DeriveError::AllenCahnOnSpecies((*field).clone()));
                    }
                }
                Some(FieldKind::Phase) => {
                    if matches!(law, Evolution::Conserved { .. }) {
                        return Err(DeriveError::ConservedPhaseField((*field).clone()));
                    }
                }
            }
        }
        match law {
            Evolution::AllenCahn { field, mobility } => {
                check_leaves(mobility, spec, Site::AllenCahnMobility(field.clone()), true)?;
                assign(&independent, &mut laws, field, Law::AllenCahn(mobility))?;
            }
            Evolution::Conserved {
                fields,
                mobility,
                scale,
            } => {
                let first = fields.first().ok_or(DeriveError::EmptyConservedGroup)?;
                let size = fields.len();
                let site = Site::ConservedMobility(first.clone());
                match mobility {
                    Mobility::Scalar(m) => {
                        if size != 1 {
                            return Err(DeriveError::ScalarMobilityOnGroup {
                                first: first.clone(),
                                size,
                            });
                        }
                        check_leaves(m, spec, site, true)?;
                    }
                    Mobility::Matrix(rows) => {
                        if rows.len() != size || rows.iter().any(|r| r.len() != size) {
                            return Err(DeriveError::MatrixShape {
                                first: first.clone(),
                                size,
                            });
                        }
                        for e in rows.iter().flatten() {
                            check_leaves(e, spec, site.clone(), true)?;
                        }
                    }
                    Mobility::Substitutional {
                        fractions,
                        mobilities,
                    } => {
                        if fractions.len() != size + 1 || mobilities.len() != size + 1 {
                            return Err(DeriveError::SubstitutionalLength {
                                first: first.clone(),
                                fractions: fractions.len(),
                                mobilities: mobilities.len(),
                                size,
                            });
                        }
                        for (index, (x, field)) in fractions.iter().zip(fields).enumerate() {
                            if !matches!(x.node(), Node::Field(n) if n == field) {
                                return Err(DeriveError::SubstitutionalFraction {
                                    expected: field.clone(),
                                    index,
                                });
                            }
                        }
                        for e in fractions.iter().chain(mobilities) {
                            check_leaves(e, spec, site.clone(), true)?;
                        }
                    }
                }
                check_leaves(scale, spec, Site::ConservedScale(first.clone()), true)?;
                for field in fields {
                    assign(&independent, &mut laws, field, Law::Conserved)?;
                }
            }
        }
    }
    check_leaves(&spec.bulk, spec, Site::Bulk, true)?;
    check_leaves(&spec.gradient, spec, Site::Gradient, false)?;
    if let Some(flow) = &spec.flow {
        check_leaves(&flow.density, spec, Site::Density, true)?;
        check_leaves(&flow.viscosity, spec, Site::Viscosity, true)?;
    }
    laws.into_iter()
        .zip(&independent)
        .map(|(l, n)| l.ok_or_else(|| DeriveError::MissingLaw((*n).clone())))
        .collect()
}

/// The unscaled Onsager matrix of a conserved group, dependents eliminated.
fn group_matrix(mobility: &Mobility, spec: &ModelSpec) -> Result<Vec<Vec<Expr>>, DeriveError> {
    let l = match mobility {
        Mobility::Scalar(m) => vec![vec![m.clone()]],
        Mobility::Matrix(rows) => rows.clone(),
        Mobility::Substitutional {
            fractions,
            mobilities,
        } => substitutional_matrix(fractions, mobilities)?,
    };
    l.iter()
        .map(|row| {
            row.iter()
                .map(|e| eliminate_dependents(e, spec).map_err(DeriveError::from))
                .collect()
        })
        .collect()
}

/// Derive every kernel and equation of `spec`.
pub fn derive(spec: &ModelSpec) -> Result<Bundle, DeriveError> {
    let laws = validate(spec)?;
    let dim = spec.dim;
    let fields: Vec<Name> = spec.independent().map(|f| f.name.clone()).collect();
    let n = fields.len();
    let zero = || Expr::num(0.0);

    let bulk = eliminate_dependents(&spec.bulk, spec)?;
    let gradient = eliminate_dependents(&spec.gradient, spec)?;
    let energy = smart::add(bulk.clone(), gradient.clone());
    let flux_forms = fields
        .iter()
        .map(|f| variational_derivative(&energy, f, dim))
        .collect::<Result<Vec<_>, _>>()?;

    let mut equations = vec![
        scalar_equation("f_bulk", "f_{\\mathrm{bulk}}", bulk.clone()),
        scalar_equation("f_grad", "f_{\\mathrm{grad}}", gradient.clone()),
    ];
    for ff in &flux_forms {
        equations.push(Equation {
            name: format!("δF/δ{}", ff.field),
            latex_name: format!(
                "\\frac{{\\delta F}}{{\\delta {}}}",
                print::name_latex(&ff.field)
            ),
            rhs: EquationRhs::FluxForm {
                local: ff.local.clone(),
                flux: ff.flux.clone(),
            },
        });
    }

    let mut ac_mobility = vec![zero(); n];
    let mut conserved_flux = vec![zero(); n * dim];
    let mut onsager = vec![zero(); n * n];
    let index = |name: &Name| fields.iter().position(|f| f == name).expect("validated");
    for (k, law) in laws.iter().enumerate() {
        if let Law::AllenCahn(m) = law {
            let m = eliminate_dependents(m, spec)?;
            equations.push(scalar_equation(
                &format!("M[{}]", fields[k]),
                &format!("M_{{{}}}", print::name_latex(&fields[k])),
                m.clone(),
            ));
            ac_mobility[k] = m;
        }
    }
    for law in &spec.evolution {
        let Evolution::Conserved {
            fields: group,
            mobility,
            scale,
        } = law
        else {
            continue;
        };
        let l = group_matrix(mobility, spec)?;
        let s = eliminate_dependents(scale, spec)?;
        let grad_mu: Vec<Vec<Expr>> = group
            .iter()
            .map(|f| {
                (0..dim)
                    .map(|a| Expr::new(Node::Grad(potential_name(f), a)))
                    .collect()
            })
            .collect();
        let j = onsager_fluxes(&l, &grad_mu);
        for (gi, fi) in group.iter().enumerate() {
            let k = index(fi);
            for (gj, fj) in group.iter().enumerate() {
                onsager[k * n + index(fj)] = l[gi][gj].clone();
                if gj >= gi {
                    equations.push(scalar_equation(
                        &format!("L[{fi}, {fj}]"),
                        &format!("L_{{{}, {}}}", print::name_latex(fi), print::name_latex(fj)),
                        l[gi][gj].clone(),
                    ));
                }
            }
            for a in 0..dim {
                conserved_flux[k * dim + a] = smart::mul(s.clone(), j[gi][a].clone());
            }
            equations.push(Equation {
                name: format!("J[{fi}]"),
                latex_name: format!("J_{{{}}}", print::name_latex(fi)),
                rhs: EquationRhs::Vector(j[gi].clone()),
            });
        }
        equations.push(scalar_equation(
            &format!("s[{}]", group[0]),
            &format!("s_{{{}}}", print::name_latex(&group[0])),
            s,
        ));
    }

    let (density, viscosity) = match &spec.flow {
        Some(flow) => (
            eliminate_dependents(&flow.density, spec)?,
            eliminate_dependents(&flow.viscosity, spec)?,
        ),
        None => (zero(), zero()),
    };
    if spec.flow.is_some() {
        equations.push(scalar_equation("ρ", "\\rho", density.clone()));
        // The viscosity is μ in the spec; μ_ψ (potentials) always carry a subscript.
        equations.push(scalar_equation("μ", "\\mu", viscosity.clone()));
    }
    let forcing_phi_grad_mu = capillary_forcing(&fields, ForcingForm::PhiGradMu, dim);
    let forcing_mu_grad_phi = capillary_forcing(&fields, ForcingForm::MuGradPhi, dim);
    equations.push(Equation {
        name: "F_capillary (−Σ ψ ∇μ_ψ)".to_string(),
        latex_name: "F_{\\mathrm{cap}}^{\\psi \\nabla \\mu}".to_string(),
        rhs: EquationRhs::Vector(forcing_phi_grad_mu.clone()),
    });
    equations.push(Equation {
        name: "F_capillary (Σ μ_ψ ∇ψ)".to_string(),
        latex_name: "F_{\\mathrm{cap}}^{\\mu \\nabla \\psi}".to_string(),
        rhs: EquationRhs::Vector(forcing_mu_grad_phi.clone()),
    });

    let outputs: [Vec<Expr>; 11] = [
        vec![bulk],
        vec![energy],
        flux_forms.iter().map(|ff| ff.local.clone()).collect(),
        flux_forms.iter().flat_map(|ff| ff.flux.clone()).collect(),
        ac_mobility,
        conserved_flux,
        onsager,
        vec![density],
        vec![viscosity],
        forcing_phi_grad_mu,
        forcing_mu_grad_phi,
    ];
    let kernels = KERNEL_NAMES
        .iter()
        .zip(outputs)
        .map(|(name, outputs)| Kernel { name, outputs })
        .collect();
    Ok(Bundle {
        kernels,
        flux_forms,
        equations,
    })
}

fn scalar_equation(name: &str, latex_name: &str, e: Expr) -> Equation {
    Equation {
        name: name.to_string(),
        latex_name: latex_name.to_string(),
        rhs: EquationRhs::Scalar(e),
    }
}
