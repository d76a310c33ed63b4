//! The expansion of `model!`: the model type, its parameter set and, for every
//! dimension the model lowers in, an implementation of the runtime's
//! `Model<D>` whose point kernels are the compiled programs of the derived
//! bundle (δF/δψ split as ∂f/∂ψ − ∇·∂f/∂∇ψ, Onsager fluxes, forcing), the
//! unsimplified reference twin, and the domain check of [`super::domain`].

use std::collections::HashMap;
use std::time::Instant;

use proc_macro2::{Span, TokenStream};
use quote::{format_ident, quote};

use super::domain::{domain_assumptions, domain_check};
use super::lower::{lower, Lowered, Sites};
use super::syntax::ModelAst;
use crate::bundle::{derive, Bundle, DeriveError, Site};
use crate::cse::{Leaf, Operand, Program};
use crate::emit::{emit_program, f64_literal};
use crate::expr::{BinaryOp, Cmp, Expr, Name, Node, UnaryOp};
use crate::model::{potential_name, Evolution, FieldKind, LinearConstraint, ModelSpec};
use crate::pipeline::{compile_bundle_assuming, Compiled};
use crate::simplify::Limits;
use crate::soundness::Soundness;

/// Expand the body of a `model!` invocation into the generated items; the
/// model's `SOURCE` is the tokens' own rendering (see [`expand_with_source`]).
pub fn expand(ts: TokenStream) -> syn::Result<TokenStream> {
    expand_with_source(ts, None)
}

/// Expand the body of a `model!` invocation, with `source` the body's text as the
/// user wrote it (emitted as `Name::SOURCE`; when `None`, the tokens' rendering
/// `ts.to_string()` stands in).
pub fn expand_with_source(ts: TokenStream, source: Option<&str>) -> syn::Result<TokenStream> {
    let start = Instant::now();
    let source = source.map_or_else(|| ts.to_string(), str::to_string);
    let ast: ModelAst = syn::parse2(ts)?;
    // Errors are those of the 2D lowering; 1D and 3D are generated where they lower.
    let main = lower(&ast, 2)?;
    let limits = Limits::from_env()
        .map_err(|e| syn::Error::new(main.ident.span(), format!("simplifier limits: {e}")))?;
    let mut dims: Vec<(Lowered, Bundle, Compiled)> = Vec::new();
    for dim in 1..=3 {
        let l = if dim == 2 {
            main.clone()
        } else {
            match lower(&ast, dim) {
                Ok(l) => l,
                Err(_) => continue,
            }
        };
        let bundle = match derive(&l.spec) {
            Ok(b) => b,
            Err(e) if dim == 2 => return Err(derive_error(&e, &l)),
            Err(_) => continue,
        };
        let compiled = compile_bundle_assuming(&bundle, &limits, &domain_assumptions(&l.spec))
            .map_err(|e| syn::Error::new(l.ident.span(), format!("compiling the kernels: {e}")))?;
        dims.push((l, bundle, compiled));
    }

    // Thermodynamic soundness over the declared domain, every violation at once.
    let soundness = crate::soundness::check(&main.spec, &main.domain);
    if let Some(e) = soundness_errors(&soundness, &main) {
        return Err(e);
    }

    let ty = &main.ident;
    let vis = &main.vis;
    let params_ty = format_ident!("{}Params", ty);
    let spec = &main.spec;
    let doc = &main.description;
    let name = ty.to_string();
    let params_doc = format!("The parameters of [`{name}`], defaults as declared.");

    let param_fields = spec.params.iter().map(|p| {
        let id = format_ident!("{}", &*p.name);
        let d = &p.doc;
        quote!(#[doc = #d] pub #id: f64,)
    });
    let param_defaults = spec.params.iter().map(|p| {
        let id = format_ident!("{}", &*p.name);
        let v = f64_literal(p.default);
        quote!(#id: #v,)
    });
    let param_get = spec.params.iter().map(|p| {
        let id = format_ident!("{}", &*p.name);
        let n = &*p.name;
        quote!(#n => ::core::option::Option::Some(self.params.#id),)
    });
    let param_set = spec.params.iter().map(|p| {
        let id = format_ident!("{}", &*p.name);
        let n = &*p.name;
        quote!(#n => &mut self.params.#id,)
    });
    let param_get: Vec<TokenStream> = param_get.collect();
    let param_set: Vec<TokenStream> = param_set.collect();

    let check_domain = domain_check(spec);
    let (_, main_bundle, _) = dims
        .iter()
        .find(|(l, _, _)| l.spec.dim == 2)
        .expect("the 2D derivation succeeded above");
    let reference = reference_impl(&main, main_bundle, &soundness)?;
    let seconds = start.elapsed().as_secs_f64();
    let mut impls = TokenStream::new();
    let (main_lowered, _, main_compiled) = dims
        .iter()
        .find(|(l, _, _)| l.spec.dim == 2)
        .expect("the 2D derivation succeeded above");
    impls.extend(description_impl(
        main_lowered,
        main_bundle,
        main_compiled,
        &param_get,
        &param_set,
        seconds,
    ));
    for (l, _, compiled) in &dims {
        impls.extend(model_impl(l, compiled, &check_domain)?);
    }

    let entry = registry_entry(ty, spec, &dims);

    Ok(quote! {
        #[doc = #doc]
        #[derive(::core::clone::Clone, ::core::fmt::Debug, ::core::default::Default, ::core::cmp::PartialEq)]
        #vis struct #ty {
            /// The parameter values the kernels read.
            pub params: #params_ty,
        }

        #[doc = #params_doc]
        #[allow(non_snake_case)]
        #[derive(
            ::core::clone::Clone,
            ::core::marker::Copy,
            ::core::fmt::Debug,
            ::core::cmp::PartialEq,
            ::onsager::__private::serde::Serialize,
            ::onsager::__private::serde::Deserialize,
        )]
        #[serde(crate = "::onsager::__private::serde", deny_unknown_fields, default)]
        #vis struct #params_ty {
            #(#param_fields)*
        }

        #[automatically_derived]
        impl ::core::default::Default for #params_ty {
            fn default() -> Self {
                Self { #(#param_defaults)* }
            }
        }

        #[automatically_derived]
        impl #ty {
            /// The model's name as declared.
            pub const NAME: &'static str = #name;
            /// The one-line description (the `struct` item's doc comment).
            pub const DESCRIPTION: &'static str = #doc;
            /// The `model!` body as written (doc comments included; ordinary `//`
            /// comments between items are not tokens and are not kept).
            /// `onsager_codegen::dsl::lower::lower_str(SOURCE, dim)` lowers it to
            /// the model declaration the kernels were derived from.
            pub const SOURCE: &'static str = #source;
            /// The model with the given parameters.
            pub fn new(params: #params_ty) -> Self {
                Self { params }
            }
        }

        #impls

        #reference

        #entry
    })
}

/// `impl Registered`: the model's registry entry, a constructor for each dimension
/// it lowered in (`None` for the others), its harness, and the role `V_m` of the
/// rate factor of a substitutional law when that is a parameter.
fn registry_entry(
    ty: &syn::Ident,
    spec: &ModelSpec,
    dims: &[(Lowered, Bundle, Compiled)],
) -> TokenStream {
    let molar_volume = spec.evolution.iter().find_map(|e| match e {
        Evolution::Conserved {
            mobility: crate::model::Mobility::Substitutional { .. },
            scale,
            ..
        } => {
            if let Node::Param(n) = scale.node() {
                Some(n.to_string())
            } else {
                None
            }
        }
        Evolution::Conserved { .. } | Evolution::AllenCahn { .. } => None,
    });
    let roles = molar_volume.map(|n| quote!(("V_m", #n)));
    let new = |d: usize| {
        quote!(|| -> ::std::boxed::Box<dyn ::onsager::__private::Model<#d>> {
            ::std::boxed::Box::new(<#ty as ::core::default::Default>::default())
        })
    };
    let lowered = |d: usize| dims.iter().any(|(l, _, _)| l.spec.dim == d);
    let optional = |d: usize| match lowered(d) {
        true => {
            let f = new(d);
            quote!(::core::option::Option::Some(#f))
        }
        false => quote!(::core::option::Option::None),
    };
    let (new_1d, new_2d, new_3d) = (optional(1), new(2), optional(3));
    let name = ty.to_string();
    quote! {
        #[automatically_derived]
        impl ::onsager::__private::Registered for #ty {
            const ENTRY: ::onsager::__private::ModelEntry = ::onsager::__private::ModelEntry {
                name: #name,
                new_1d: #new_1d,
                new_2d: #new_2d,
                new_3d: #new_3d,
                verify: |states, seed, fault| {
                    <#ty as ::core::default::Default>::default().verify_with_fault(states, seed, fault)
                },
                default_config: ::core::option::Option::None,
                roles: &[#roles],
                source: <#ty>::SOURCE,
            };
        }
    }
}

/// Straight-line evaluation of derived expressions with the interpreter's f64
/// operations: one `let` per distinct IR node (a subtree shared through `Rc` is
/// bound once), no simplification, no CSE beyond that sharing, both branches of a
/// selection evaluated and the chosen one returned.
struct Straight<'a> {
    leaves: &'a Leaves,
    memo: HashMap<*const Node, proc_macro2::Ident>,
    stmts: TokenStream,
}

impl Straight<'_> {
    fn value(&mut self, e: &Expr) -> TokenStream {
        let leaf = match e.node() {
            Node::Num(v) => Some(f64_literal(*v)),
            Node::Param(n) => Some(self.leaves.leaf(&Leaf::Param(n.clone()))),
            Node::Field(n) => Some(self.leaves.value(n)),
            Node::Grad(n, a) => Some(self.leaves.grad(n, *a)),
            Node::Coord(a) => Some(quote!(p.coord[#a])),
            Node::Unary(..) | Node::Binary(..) | Node::Powi(..) | Node::Select { .. } => None,
        };
        if let Some(t) = leaf {
            return t;
        }
        let key = e.node() as *const Node;
        if let Some(id) = self.memo.get(&key) {
            return quote!(#id);
        }
        let value = match e.node() {
            Node::Num(_) | Node::Param(_) | Node::Field(_) | Node::Grad(..) | Node::Coord(_) => {
                unreachable!("leaves return above")
            }
            Node::Unary(op, a) => {
                let a = self.value(a);
                match op {
                    UnaryOp::Neg => quote!(-#a),
                    UnaryOp::Sqrt => quote!(::core::primitive::f64::sqrt(#a)),
                    UnaryOp::Ln => quote!(::core::primitive::f64::ln(#a)),
                    UnaryOp::Exp => quote!(::core::primitive::f64::exp(#a)),
                    UnaryOp::Tanh => quote!(::core::primitive::f64::tanh(#a)),
                    UnaryOp::Abs => quote!(::core::primitive::f64::abs(#a)),
                    UnaryOp::Sin => quote!(::core::primitive::f64::sin(#a)),
                    UnaryOp::Cos => quote!(::core::primitive::f64::cos(#a)),
                }
            }
            Node::Binary(op, a, b) => {
                let a = self.value(a);
                let b = self.value(b);
                match op {
                    BinaryOp::Add => quote!(#a + #b),
                    BinaryOp::Sub => quote!(#a - #b),
                    BinaryOp::Mul => quote!(#a * #b),
                    BinaryOp::Div => quote!(#a / #b),
                    BinaryOp::Pow => quote!(::core::primitive::f64::powf(#a, #b)),
                    BinaryOp::Min => quote!(::core::primitive::f64::min(#a, #b)),
                    BinaryOp::Max => quote!(::core::primitive::f64::max(#a, #b)),
                    BinaryOp::Atan2 => quote!(::core::primitive::f64::atan2(#a, #b)),
                }
            }
            Node::Powi(a, n) => {
                let a = self.value(a);
                quote!(::core::primitive::f64::powi(#a, #n))
            }
            Node::Select {
                cmp,
                lhs,
                rhs,
                then,
                otherwise,
            } => {
                let c = cmp_tokens(*cmp, self.value(lhs), self.value(rhs));
                let t = self.value(then);
                let o = self.value(otherwise);
                quote!(if #c { #t } else { #o })
            }
        };
        let id = format_ident!("t{}", self.memo.len());
        self.stmts.extend(quote!(let #id: f64 = #value;));
        self.memo.insert(key, id.clone());
        quote!(#id)
    }
}

/// The body of a reference kernel: every output of `outputs` written by `output`.
fn straight_body(
    outputs: &[Expr],
    leaves: &Leaves,
    output: &dyn Fn(usize, TokenStream) -> TokenStream,
) -> TokenStream {
    let mut s = Straight {
        leaves,
        memo: HashMap::new(),
        stmts: TokenStream::new(),
    };
    let values: Vec<TokenStream> = outputs.iter().map(|e| s.value(e)).collect();
    let writes = values.into_iter().enumerate().map(|(i, v)| output(i, v));
    let stmts = s.stmts;
    quote!(#stmts #(#writes)*)
}

/// The reference twin of the 2D model — its kernels the unsimplified derived
/// expressions, evaluated straight-line — the model's `SOUNDNESS` list and its
/// verification harness `verify`.
fn reference_impl(l: &Lowered, bundle: &Bundle, soundness: &Soundness) -> syn::Result<TokenStream> {
    let spec = &l.spec;
    let d = spec.dim;
    let ty = &l.ident;
    let vis = &l.vis;
    let twin = format_ident!("{}Reference", ty);
    let params_ty = format_ident!("{}Params", ty);
    let leaves = Leaves::new(spec);
    let outputs = |name: &str| -> syn::Result<&[Expr]> {
        bundle
            .kernel(name)
            .map(|k| k.outputs.as_slice())
            .ok_or_else(|| syn::Error::new(l.ident.span(), format!("no derived kernel `{name}`")))
    };
    let scalar = |_: usize, v: TokenStream| quote!(return #v;);
    let slice = |i: usize, v: TokenStream| quote!(out[#i] = #v;);
    let vecs = move |i: usize, v: TokenStream| {
        let (k, a) = (i / d, i % d);
        quote!(out[#k][#a] = #v;)
    };
    let array = |i: usize, v: TokenStream| quote!(r[#i] = #v;);
    let k = |name: &str, out: &dyn Fn(usize, TokenStream) -> TokenStream| {
        Ok::<_, syn::Error>(straight_body(outputs(name)?, &leaves, out))
    };
    let kernels = Kernels {
        bulk: k("bulk_energy", &scalar)?,
        energy: k("energy_density", &scalar)?,
        local: k("local_potential", &slice)?,
        gflux: k("gradient_flux", &vecs)?,
        acm: k("allen_cahn_mobility", &slice)?,
        cflux: k("conserved_flux", &vecs)?,
        onsager: k("onsager_matrix", &slice)?,
        density: k("density", &scalar)?,
        viscosity: k("viscosity", &scalar)?,
        f_phi: k("capillary_forcing_phi_grad_mu", &array)?,
        f_mu: k("capillary_forcing_mu_grad_phi", &array)?,
    };
    let description = quote! {
        #[automatically_derived]
        impl ::onsager::__private::ModelDescription for #twin {
            fn info(&self) -> &'static ::onsager::__private::ModelInfo {
                ::onsager::__private::ModelDescription::info(&#ty { params: self.params })
            }
            fn param(&self, name: &str) -> ::core::option::Option<f64> {
                ::onsager::__private::ModelDescription::param(&#ty { params: self.params }, name)
            }
            fn set_param(
                &mut self,
                name: &str,
                value: f64,
            ) -> ::core::result::Result<(), ::onsager::__private::ParamError> {
                let mut m = #ty { params: self.params };
                ::onsager::__private::ModelDescription::set_param(&mut m, name, value)?;
                self.params = m.params;
                ::core::result::Result::Ok(())
            }
        }
    };
    // The twin checks the domain as the model does.
    let check_domain = quote! {
        ::onsager::__private::Model::<#d>::check_domain(&#ty { params: self.params }, p)
    };
    let model = model_trait_impl(
        &quote!(#twin),
        d,
        &kernels,
        &TokenStream::new(),
        &check_domain,
        &TokenStream::new(),
    );

    // s_k of every conserved field (0 for Allen–Cahn ones), dependents eliminated.
    let fields: Vec<Name> = spec.independent().map(|f| f.name.clone()).collect();
    let mut rate = vec![Expr::num(0.0); fields.len()];
    for law in &spec.evolution {
        if let Evolution::Conserved {
            fields: group,
            scale,
            ..
        } = law
        {
            let s = crate::constraint::eliminate_dependents(scale, spec)
                .map_err(|e| syn::Error::new(l.ident.span(), e.to_string()))?;
            for f in group {
                if let Some(k) = fields.iter().position(|g| g == f) {
                    rate[k] = s.clone();
                }
            }
        }
    }
    let rate = straight_body(&rate, &leaves, &slice);

    let claims = soundness.claims.iter().map(|c| {
        let (claim, how) = (&c.claim, c.how.to_string());
        quote!((#claim, #how))
    });
    let bounds = spec.fields.iter().filter_map(|f| {
        let iv = l.domain.of(&f.name)?;
        let name = &*f.name;
        let (lo, hi) = (f64_literal(iv.lo), f64_literal(iv.hi));
        let (lo_open, hi_open) = (iv.lo_open, iv.hi_open);
        Some(quote!(::onsager::__private::harness::Bound {
            field: #name,
            lo: #lo,
            hi: #hi,
            lo_open: #lo_open,
            hi_open: #hi_open,
        }))
    });
    let twin_doc = format!(
        "The reference twin of [`{ty}`]: the same model, its kernels the unsimplified derived \
         expressions evaluated straight-line (what `verify` compares the emitted kernels with)."
    );
    Ok(quote! {
        #[doc = #twin_doc]
        #[doc(hidden)]
        #[derive(::core::clone::Clone, ::core::fmt::Debug)]
        #vis struct #twin {
            /// The parameter values the kernels read.
            pub params: #params_ty,
        }

        #[automatically_derived]
        impl #ty {
            /// Each thermodynamic claim the macro checked over the declared domain
            /// (`(claim, how it was settled)`).
            pub const SOUNDNESS: &'static [(&'static str, &'static str)] = &[#(#claims),*];
            /// The declared domain of the fields (those declared with `in …`).
            pub const DOMAIN: &'static [::onsager::__private::harness::Bound] = &[#(#bounds),*];

            /// Verify the emitted 2D kernels at `states` seeded states of the
            /// declared domain: against the reference twin, ∂f/∂ψ and ∂f/∂∇ψ against
            /// finite differences of the energy density, δF/δψ by a Taylor test of the
            /// discrete energy, the fluxes against −s L ∇μ, and dF/dt ≤ 0 for one step.
            pub fn verify(&self, states: usize, seed: u64) -> ::onsager::__private::harness::VerifyReport {
                self.verify_with_fault(states, seed, ::core::option::Option::None)
            }

            /// [`Self::verify`] with a fault injected into one emitted kernel output
            /// (the test that the harness fails).
            #[doc(hidden)]
            pub fn verify_with_fault(
                &self,
                states: usize,
                seed: u64,
                fault: ::core::option::Option<::onsager::__private::harness::Fault>,
            ) -> ::onsager::__private::harness::VerifyReport {
                let reference = #twin { params: self.params };
                ::onsager::__private::harness::verify::<#d>(
                    self,
                    &reference,
                    Self::DOMAIN,
                    states,
                    seed,
                    fault,
                )
            }
        }

        #[automatically_derived]
        #[allow(unused_variables, unreachable_code, clippy::all)]
        impl ::onsager::__private::harness::Reference<#d> for #twin {
            fn rate_factor(&self, p: &::onsager::__private::Point<#d>, out: &mut [f64]) { #rate }
        }

        #description

        #model
    })
}

/// Every soundness violation as one error, each on the user's token.
fn soundness_errors(soundness: &Soundness, l: &Lowered) -> Option<syn::Error> {
    let mut errors = soundness.violations.iter().map(|v| {
        let anchored = v
            .anchor
            .as_ref()
            .and_then(|a| l.anchors.iter().find(|(e, _)| e == a).map(|(_, sp)| *sp));
        let span = anchored
            .or_else(|| site_span(&v.site, l))
            .unwrap_or(l.ident.span());
        syn::Error::new(span, &v.message)
    });
    let mut first = errors.next()?;
    for e in errors {
        first.combine(e);
    }
    Some(first)
}

/// The token of a part of the model.
fn site_span(site: &Site, l: &Lowered) -> Option<Span> {
    let s: &Sites = &l.sites;
    let on_field = |n: &Name| {
        s.evolve
            .iter()
            .chain(&s.decls)
            .find(|(f, _)| **f == **n)
            .map(|(_, sp)| *sp)
    };
    match site {
        Site::Bulk => Some(s.bulk),
        Site::Gradient => s.gradient,
        Site::AllenCahnMobility(n) | Site::ConservedMobility(n) | Site::ConservedScale(n) => {
            on_field(n)
        }
        Site::Density => s.density,
        Site::Viscosity => s.viscosity,
    }
}

/// A derivation error on the part of the model it is about.
fn derive_error(e: &DeriveError, l: &Lowered) -> syn::Error {
    let s: &Sites = &l.sites;
    let on_field = |n: &Name| {
        s.evolve
            .iter()
            .chain(&s.decls)
            .find(|(f, _)| **f == **n)
            .map(|(_, sp)| *sp)
    };
    let on_site = |site: &Site| match site {
        Site::Bulk => Some(s.bulk),
        Site::Gradient => s.gradient,
        Site::AllenCahnMobility(n) | Site::ConservedMobility(n) | Site::ConservedScale(n) => {
            on_field(n)
        }
        Site::Density => s.density,
        Site::Viscosity => s.viscosity,
    };
    let span = match e {
        DeriveError::UnknownField { site, .. }
        | DeriveError::UnknownParam { site, .. }
        | DeriveError::AxisOutOfRange { site, .. }
        | DeriveError::GradientInLocalQuantity { site, .. } => on_site(site),
        DeriveError::DuplicateName(n)
        | DeriveError::LawOnUnknownField(n)
        | DeriveError::LawOnDependent(n)
        | DeriveError::MissingLaw(n)
        | DeriveError::DuplicateLaw(n)
        | DeriveError::AllenCahnOnSpecies(n)
        | DeriveError::ConservedPhaseField(n) => on_field(n),
        DeriveError::ScalarMobilityOnGroup { first, .. }
        | DeriveError::MatrixShape { first, .. }
        | DeriveError::SubstitutionalLength { first, .. } => on_field(first),
        DeriveError::SubstitutionalFraction { expected, .. } => on_field(expected),
        DeriveError::DimOutOfRange(_)
        | DeriveError::NoFields
        | DeriveError::EmptyConservedGroup
        | DeriveError::Constraint(_)
        | DeriveError::Variational(_)
        | DeriveError::Onsager(_) => None,
    };
    syn::Error::new(span.unwrap_or(l.ident.span()), e.to_string())
}

/// How the generated code reads each leaf.
pub(super) struct Leaves {
    /// Independent field → index.
    field: HashMap<Name, usize>,
    /// Potential name μ_ψ → index of ψ.
    potential: HashMap<Name, usize>,
    /// Dependent field → its constraint.
    dependent: HashMap<Name, LinearConstraint>,
}

impl Leaves {
    pub(super) fn new(spec: &ModelSpec) -> Self {
        let mut field = HashMap::new();
        let mut potential = HashMap::new();
        for (k, f) in spec.independent().enumerate() {
            field.insert(f.name.clone(), k);
            potential.insert(potential_name(&f.name), k);
        }
        let dependent = spec
            .fields
            .iter()
            .filter_map(|f| match &f.kind {
                FieldKind::Dependent(c) => Some((f.name.clone(), c.clone())),
                FieldKind::Phase | FieldKind::Species => None,
            })
            .collect();
        Leaves {
            field,
            potential,
            dependent,
        }
    }

    fn value(&self, n: &Name) -> TokenStream {
        if let Some(k) = self.field.get(n) {
            quote!(p.value[#k])
        } else if let Some(k) = self.potential.get(n) {
            quote!(p.potential[#k])
        } else if let Some(c) = self.dependent.get(n) {
            let c0 = f64_literal(c.constant);
            let terms = c.terms.iter().map(|(coef, f)| {
                let k = self.field[f];
                let coef = f64_literal(*coef);
                quote!(+ #coef * p.value[#k])
            });
            quote!((#c0 #(#terms)*))
        } else {
            unreachable!("lowering resolves every field name")
        }
    }

    fn grad(&self, n: &Name, a: usize) -> TokenStream {
        if let Some(k) = self.field.get(n) {
            quote!(p.grad[#k][#a])
        } else if let Some(k) = self.potential.get(n) {
            quote!(p.grad_potential[#k][#a])
        } else {
            unreachable!("gradients of dependent fields are lowered through their constraint")
        }
    }

    fn leaf(&self, l: &Leaf) -> TokenStream {
        match l {
            Leaf::Param(n) => {
                let id = format_ident!("{}", &**n);
                quote!(self.params.#id)
            }
            Leaf::Field(n) => self.value(n),
            Leaf::Grad(n, a) => self.grad(n, *a),
            Leaf::Coord(a) => quote!(p.coord[#a]),
        }
    }
}

/// An expression tree as one Rust expression (the domain check's arguments).
pub(super) fn tree_tokens(e: &Expr, leaves: &Leaves) -> TokenStream {
    match e.node() {
        Node::Num(v) => f64_literal(*v),
        Node::Param(n) => leaves.leaf(&Leaf::Param(n.clone())),
        Node::Field(n) => leaves.value(n),
        Node::Grad(n, a) => leaves.grad(n, *a),
        Node::Coord(a) => quote!(p.coord[#a]),
        Node::Unary(op, a) => {
            let a = tree_tokens(a, leaves);
            match op {
                UnaryOp::Neg => quote!((-#a)),
                UnaryOp::Sqrt => quote!(::core::primitive::f64::sqrt(#a)),
                UnaryOp::Ln => quote!(::core::primitive::f64::ln(#a)),
                UnaryOp::Exp => quote!(::core::primitive::f64::exp(#a)),
                UnaryOp::Tanh => quote!(::core::primitive::f64::tanh(#a)),
                UnaryOp::Abs => quote!(::core::primitive::f64::abs(#a)),
                UnaryOp::Sin => quote!(::core::primitive::f64::sin(#a)),
                UnaryOp::Cos => quote!(::core::primitive::f64::cos(#a)),
            }
        }
        Node::Binary(op, a, b) => {
            let a = tree_tokens(a, leaves);
            let b = tree_tokens(b, leaves);
            match op {
                BinaryOp::Add => quote!((#a + #b)),
                BinaryOp::Sub => quote!((#a - #b)),
                BinaryOp::Mul => quote!((#a * #b)),
                BinaryOp::Div => quote!((#a / #b)),
                BinaryOp::Pow => quote!(::core::primitive::f64::powf(#a, #b)),
                BinaryOp::Min => quote!(::core::primitive::f64::min(#a, #b)),
                BinaryOp::Max => quote!(::core::primitive::f64::max(#a, #b)),
                BinaryOp::Atan2 => quote!(::core::primitive::f64::atan2(#a, #b)),
            }
        }
        Node::Powi(a, n) => {
            let a = tree_tokens(a, leaves);
            quote!(::core::primitive::f64::powi(#a, #n))
        }
        Node::Select {
            cmp,
            lhs,
            rhs,
            then,
            otherwise,
        } => {
            let c = cmp_tokens(*cmp, tree_tokens(lhs, leaves), tree_tokens(rhs, leaves));
            let t = tree_tokens(then, leaves);
            let o = tree_tokens(otherwise, leaves);
            quote!((if #c { #t } else { #o }))
        }
    }
}

pub(super) fn cmp_tokens(cmp: Cmp, a: TokenStream, b: TokenStream) -> TokenStream {
    match cmp {
        Cmp::Lt => quote!(#a < #b),
        Cmp::Le => quote!(#a <= #b),
        Cmp::Gt => quote!(#a > #b),
        Cmp::Ge => quote!(#a >= #b),
    }
}

/// How a kernel writes its outputs.
#[derive(Clone, Copy)]
enum Sink {
    /// `return value;` (one output).
    Scalar,
    /// `out[i] = value;` into `out: &mut [f64]`.
    Slice,
    /// `out[i / D][i % D] = value;` into `out: &mut [[f64; D]]`.
    Vectors,
    /// `r[i] = value;` into the local `r: [f64; D]`.
    Array,
}

/// The point slices a program reads, each cut once to the prefix it indexes:
/// `let p = Point { value: &p.value[..m], … }`, and `out` to the outputs it
/// writes. One length check per slice in place of one per access, and the
/// constant-index reads and writes after it need none.
fn slice_prelude(program: &Program, leaves: &Leaves, sink: Sink, d: usize) -> TokenStream {
    // Prefix lengths of value, grad, potential, grad_potential (0: not read).
    let mut len = [0usize; 4];
    let mut need = |slot: usize, k: usize| len[slot] = len[slot].max(k + 1);
    for l in program.leaves() {
        match &l {
            Leaf::Field(n) => {
                if let Some(&k) = leaves.field.get(n) {
                    need(0, k);
                } else if let Some(&k) = leaves.potential.get(n) {
                    need(2, k);
                } else if let Some(c) = leaves.dependent.get(n) {
                    for (_, f) in &c.terms {
                        need(0, leaves.field[f]);
                    }
                }
            }
            Leaf::Grad(n, _) => {
                if let Some(&k) = leaves.field.get(n) {
                    need(1, k);
                } else if let Some(&k) = leaves.potential.get(n) {
                    need(3, k);
                }
            }
            Leaf::Param(_) | Leaf::Coord(_) => {}
        }
    }
    let cut = |slot: usize, field: TokenStream| {
        let m = len[slot];
        if m == 0 {
            quote!(p.#field)
        } else {
            quote!(&p.#field[..#m])
        }
    };
    let mut prelude = TokenStream::new();
    if len.iter().any(|&m| m > 0) {
        let (value, grad, potential, grad_potential) = (
            cut(0, quote!(value)),
            cut(1, quote!(grad)),
            cut(2, quote!(potential)),
            cut(3, quote!(grad_potential)),
        );
        prelude.extend(quote! {
            let p = &::onsager::__private::Point {
                value: #value,
                grad: #grad,
                potential: #potential,
                grad_potential: #grad_potential,
                coord: p.coord,
            };
        });
    }
    let written = match sink {
        Sink::Slice => Some(program.outputs.len()),
        Sink::Vectors => Some(program.outputs.len().div_ceil(d)),
        Sink::Scalar | Sink::Array => None,
    };
    if let Some(m) = written.filter(|&m| m > 0) {
        prelude.extend(quote!(let out = &mut out[..#m];));
    }
    prelude
}

/// The kernel method bodies of one dimension.
fn kernel_body(
    compiled: &Compiled,
    leaves: &Leaves,
    name: &str,
    sink: Sink,
    d: usize,
    output: &dyn Fn(usize, TokenStream) -> TokenStream,
) -> syn::Result<TokenStream> {
    let program: &Program = compiled
        .programs
        .iter()
        .find(|(n, _)| n == name)
        .map(|(_, p)| p)
        .ok_or_else(|| {
            syn::Error::new(Span::call_site(), format!("no compiled kernel `{name}`"))
        })?;
    let prelude = slice_prelude(program, leaves, sink, d);
    let body = emit_program(program, &|l| leaves.leaf(l), output);
    Ok(quote!(#prelude #body))
}

/// `impl Model<D>` of the simplified kernels of one dimension.
fn model_impl(
    l: &Lowered,
    compiled: &Compiled,
    check_domain: &TokenStream,
) -> syn::Result<TokenStream> {
    let spec = &l.spec;
    let d = spec.dim;
    let ty = &l.ident;
    let leaves = Leaves::new(spec);

    let scalar = |_: usize, v: TokenStream| quote!(return #v;);
    let slice = |i: usize, v: TokenStream| quote!(out[#i] = #v;);
    let vecs = move |i: usize, v: TokenStream| {
        let (k, a) = (i / d, i % d);
        quote!(out[#k][#a] = #v;)
    };
    let array = |i: usize, v: TokenStream| quote!(r[#i] = #v;);
    let k = |name: &str, sink: Sink, out: &dyn Fn(usize, TokenStream) -> TokenStream| {
        kernel_body(compiled, &leaves, name, sink, d, out)
    };
    let kernels = Kernels {
        bulk: k("bulk_energy", Sink::Scalar, &scalar)?,
        energy: k("energy_density", Sink::Scalar, &scalar)?,
        local: k("local_potential", Sink::Slice, &slice)?,
        gflux: k("gradient_flux", Sink::Vectors, &vecs)?,
        acm: k("allen_cahn_mobility", Sink::Slice, &slice)?,
        cflux: k("conserved_flux", Sink::Vectors, &vecs)?,
        onsager: k("onsager_matrix", Sink::Slice, &slice)?,
        density: k("density", Sink::Scalar, &scalar)?,
        viscosity: k("viscosity", Sink::Scalar, &scalar)?,
        f_phi: k("capillary_forcing_phi_grad_mu", Sink::Array, &array)?,
        f_mu: k("capillary_forcing_mu_grad_phi", Sink::Array, &array)?,
    };
    let check_domain = quote! {
        #check_domain
        ::core::result::Result::Ok(())
    };
    // Block sweeps where the sweep pass emits them (2D); elsewhere the trait's
    // defaults send the runtime to the point kernels.
    let (inherent, sweeps) = match crate::sweep::sweep_items(spec, compiled) {
        Ok((inherent, methods)) => (
            quote! {
                #[automatically_derived]
                impl #ty { #inherent }
            },
            methods,
        ),
        Err(crate::sweep::SweepError::Dimension(_)) => (TokenStream::new(), TokenStream::new()),
        Err(e @ crate::sweep::SweepError::MissingKernel(_)) => {
            return Err(syn::Error::new(
                l.ident.span(),
                format!("block sweeps: {e}"),
            ))
        }
    };
    let model = model_trait_impl(
        &quote!(#ty),
        d,
        &kernels,
        &quote!(#[inline]),
        &check_domain,
        &sweeps,
    );
    Ok(quote!(#inherent #model))
}

/// `impl ModelDescription`: the metadata of the model's 2D derivation (`l`,
/// `bundle`, `compiled`) and its parameters by name.
fn description_impl(
    l: &Lowered,
    bundle: &Bundle,
    compiled: &Compiled,
    param_get: &[TokenStream],
    param_set: &[TokenStream],
    derive_seconds: f64,
) -> TokenStream {
    let spec = &l.spec;
    let d = spec.dim;
    let ty = &l.ident;
    let leaves = Leaves::new(spec);
    let independent: Vec<_> = spec.independent().collect();

    // A field has gradient energy when its simplified ∂f/∂∇ψ is not identically 0.
    let gprog = &compiled
        .programs
        .iter()
        .find(|(n, _)| n == "gradient_flux")
        .expect("compiled above")
        .1;
    let field_infos = independent.iter().enumerate().map(|(k, f)| {
        let name = &*f.name;
        let kind = match f.kind {
            FieldKind::Phase => quote!(::onsager::__private::FieldKind::Phase),
            FieldKind::Species => quote!(::onsager::__private::FieldKind::Species),
            FieldKind::Dependent(_) => unreachable!("independent fields only"),
        };
        let has_grad = gprog.outputs[k * d..(k + 1) * d]
            .iter()
            .any(|o| !matches!(o, Operand::Num(v) if *v == 0.0));
        quote!(::onsager::__private::FieldInfo {
            name: #name,
            kind: #kind,
            has_gradient_energy: #has_grad,
        })
    });
    let dependent_infos = spec.fields.iter().filter_map(|f| {
        let FieldKind::Dependent(c) = &f.kind else {
            return None;
        };
        let name = &*f.name;
        let first = &c.terms[0].1;
        let kind = match spec.field(first).map(|g| &g.kind) {
            Some(FieldKind::Species) => quote!(::onsager::__private::FieldKind::Species),
            // A constraint over phase fields; lowering has already rejected
            // constraints over dependent or undeclared fields.
            Some(FieldKind::Phase) | Some(FieldKind::Dependent(_)) | None => {
                quote!(::onsager::__private::FieldKind::Phase)
            }
        };
        let c0 = f64_literal(c.constant);
        let terms = c.terms.iter().map(|(coef, g)| {
            let k = leaves.field[g];
            let coef = f64_literal(*coef);
            quote!((#coef, #k))
        });
        Some(quote!(::onsager::__private::DependentInfo {
            name: #name,
            kind: #kind,
            constant: #c0,
            terms: &[#(#terms),*],
        }))
    });
    let param_infos = spec.params.iter().map(|p| {
        let name = &*p.name;
        let v = f64_literal(p.default);
        let doc = &p.doc;
        quote!(::onsager::__private::ParamInfo { name: #name, default: #v, doc: #doc })
    });
    let equations = bundle.equations.iter().map(|e| {
        let (name, text, latex) = (&e.name, e.text(), e.latex());
        quote!(::onsager::__private::DerivedEquation { name: #name, text: #text, latex: #latex })
    });
    let stats = compiled.stats.iter().map(|s| {
        let name = &s.name;
        let (a, b, c) = (
            s.ops_derived.round() as usize,
            s.ops_simplified.round() as usize,
            s.ops_emitted.round() as usize,
        );
        quote!(::onsager::__private::KernelStats {
            name: #name,
            ops_derived: #a,
            ops_simplified: #b,
            ops_emitted: #c,
        })
    });
    let has_flow = spec.flow.is_some();
    let name = ty.to_string();
    let description = &l.description;
    let seconds = f64_literal(derive_seconds);

    quote! {
        #[automatically_derived]
        #[allow(unused_variables, unreachable_code, clippy::all)]
        impl ::onsager::__private::ModelDescription for #ty {
            fn info(&self) -> &'static ::onsager::__private::ModelInfo {
                static INFO: ::onsager::__private::ModelInfo = ::onsager::__private::ModelInfo {
                    name: #name,
                    description: #description,
                    fields: &[#(#field_infos),*],
                    dependent: &[#(#dependent_infos),*],
                    params: &[#(#param_infos),*],
                    has_flow: #has_flow,
                    equations: &[#(#equations),*],
                    stats: &[#(#stats),*],
                    derive_seconds: #seconds,
                };
                &INFO
            }
            fn param(&self, name: &str) -> ::core::option::Option<f64> {
                match name {
                    #(#param_get)*
                    _ => ::core::option::Option::None,
                }
            }
            fn set_param(
                &mut self,
                name: &str,
                value: f64,
            ) -> ::core::result::Result<(), ::onsager::__private::ParamError> {
                let slot: &mut f64 = match name {
                    #(#param_set)*
                    _ => {
                        return ::core::result::Result::Err(
                            ::onsager::__private::ParamError::Unknown(
                                ::std::string::ToString::to_string(name),
                            ),
                        )
                    }
                };
                if !value.is_finite() {
                    return ::core::result::Result::Err(
                        ::onsager::__private::ParamError::NotFinite(
                            ::std::string::ToString::to_string(name),
                        ),
                    );
                }
                *slot = value;
                ::core::result::Result::Ok(())
            }
        }
    }
}

/// The bodies of the eleven point kernels of one `Model<D>` implementation.
struct Kernels {
    bulk: TokenStream,
    energy: TokenStream,
    local: TokenStream,
    gflux: TokenStream,
    acm: TokenStream,
    cflux: TokenStream,
    onsager: TokenStream,
    density: TokenStream,
    viscosity: TokenStream,
    f_phi: TokenStream,
    f_mu: TokenStream,
}

/// `impl Model<d> for ty`: the one template of the simplified model and its
/// reference twin, which differ in the kernels, the attribute on every kernel
/// (`inline`: `#[inline]` for the simplified kernels, nothing for the twin) and
/// the body of `check_domain`.
fn model_trait_impl(
    ty: &TokenStream,
    d: usize,
    kernels: &Kernels,
    inline: &TokenStream,
    check_domain: &TokenStream,
    sweeps: &TokenStream,
) -> TokenStream {
    let Kernels {
        bulk,
        energy,
        local,
        gflux,
        acm,
        cflux,
        onsager,
        density,
        viscosity,
        f_phi,
        f_mu,
    } = kernels;
    quote! {
        #[automatically_derived]
        #[allow(unused_variables, unreachable_code, clippy::all)]
        impl ::onsager::__private::Model<#d> for #ty {
            #inline
            fn bulk_energy(&self, p: &::onsager::__private::Point<#d>) -> f64 { #bulk }
            #inline
            fn energy_density(&self, p: &::onsager::__private::Point<#d>) -> f64 { #energy }
            #inline
            fn local_potential(&self, p: &::onsager::__private::Point<#d>, out: &mut [f64]) { #local }
            #inline
            fn gradient_flux(&self, p: &::onsager::__private::Point<#d>, out: &mut [[f64; #d]]) { #gflux }
            #inline
            fn allen_cahn_mobility(&self, p: &::onsager::__private::Point<#d>, out: &mut [f64]) { #acm }
            #inline
            fn conserved_flux(&self, p: &::onsager::__private::Point<#d>, out: &mut [[f64; #d]]) { #cflux }
            #inline
            fn onsager_matrix(&self, p: &::onsager::__private::Point<#d>, out: &mut [f64]) { #onsager }
            #inline
            fn density(&self, p: &::onsager::__private::Point<#d>) -> f64 { #density }
            #inline
            fn viscosity(&self, p: &::onsager::__private::Point<#d>) -> f64 { #viscosity }
            #inline
            fn capillary_forcing(
                &self,
                p: &::onsager::__private::Point<#d>,
                form: ::onsager::__private::ForcingForm,
            ) -> [f64; #d] {
                let mut r = [0.0f64; #d];
                match form {
                    ::onsager::__private::ForcingForm::PhiGradMu => { #f_phi }
                    ::onsager::__private::ForcingForm::MuGradPhi => { #f_mu }
                }
                r
            }
            fn check_domain(
                &self,
                p: &::onsager::__private::Point<#d>,
            ) -> ::core::result::Result<(), ::onsager::__private::DomainError> {
                #check_domain
            }
            #sweeps
        }
    }
}
