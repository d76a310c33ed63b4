//! Lowering of a model's items in order to a [`ModelSpec`]: the `struct` item,
//! parameters (defaults evaluated from literals and earlier parameters), fields
//! with their constraints and declared domains, helpers and `let` bindings, the
//! energy parts, the `evolve` laws and the flow closure; every error of the model
//! collected and reported at once.

use super::laws::lower_evolve;
use super::*;

/// Lower a parsed model in `dim` dimensions, collecting every error.
pub fn lower(ast: &ModelAst, dim: usize) -> syn::Result<Lowered> {
    let mut lw = Lowerer {
        dim,
        errors: Vec::new(),
        mute: 0,
        globals: HashMap::new(),
        param_order: Vec::new(),
        param_values: HashMap::new(),
        constraints: HashMap::new(),
        local_names: Vec::new(),
        locals: Vec::new(),
        all_locals: Vec::new(),
        anchors: Vec::new(),
    };

    // Pass 1: declared names (parameters and fields are visible everywhere).
    let mut declared: HashMap<String, Span> = HashMap::new();
    let mut head: Option<(Visibility, Ident, String)> = None;
    let mut field_decls: Vec<(Ident, FieldItemKind, String)> = Vec::new();
    for item in &ast.items {
        let ident = match &item.kind {
            ItemKind::Struct { vis, ident } => {
                if head.is_some() {
                    lw.error(err(
                        ident.span(),
                        "a model declares exactly one `struct`: this is a second one",
                    ));
                } else {
                    head = Some((vis.clone(), ident.clone(), item.doc.clone()));
                }
                continue;
            }
            ItemKind::Param { ident, .. }
            | ItemKind::Field { ident, .. }
            | ItemKind::Dependent { ident, .. }
            | ItemKind::Fn { ident, .. }
            | ItemKind::Let { ident, .. } => ident,
            ItemKind::Energy { .. } | ItemKind::Evolve { .. } | ItemKind::Flow { .. } => continue,
        };
        let n = ident.to_string();
        if n.starts_with(RESERVED_PREFIX) {
            lw.error(err(
                ident.span(),
                format!(
                    "names starting with `{RESERVED_PREFIX}` are reserved for the derived \
                     potentials μ_ψ"
                ),
            ));
        } else if BUILTINS.iter().any(|(b, _)| *b == n) || LAWS.contains(&n.as_str()) {
            lw.error(err(
                ident.span(),
                format!("`{n}` is a built-in name of the model language"),
            ));
        } else if n == "PI" {
            lw.error(err(ident.span(), "`PI` is the built-in constant π"));
        } else if declared.contains_key(&n) {
            lw.error(err(ident.span(), format!("`{n}` is declared twice")));
            continue;
        }
        declared.insert(n.clone(), ident.span());
        match &item.kind {
            ItemKind::Param { .. } => {
                lw.globals.insert(n.clone(), Global::Param);
                lw.param_order.push(n);
            }
            ItemKind::Field { kind, .. } => {
                lw.globals.insert(n, Global::Field(*kind));
                field_decls.push((ident.clone(), *kind, item.doc.clone()));
            }
            ItemKind::Dependent { .. } => {
                lw.globals.insert(n, Global::Dependent);
            }
            ItemKind::Fn { .. } | ItemKind::Let { .. } => lw.all_locals.push(n),
            _ => {}
        }
    }

    // Constraints of dependent fields, before any expression uses ∇ of them.
    let mut fields: Vec<FieldDecl> = Vec::new();
    let mut domain = Domain::default();
    for item in &ast.items {
        let declared_interval = match &item.kind {
            ItemKind::Field {
                ident,
                interval: Some(i),
                ..
            }
            | ItemKind::Dependent {
                ident,
                interval: Some(i),
                ..
            } => Some((ident, i)),
            _ => None,
        };
        if let Some((ident, i)) = declared_interval {
            match interval(i) {
                Ok(interval) => domain.fields.push(FieldDomain {
                    field: name(&ident.to_string()),
                    interval,
                }),
                Err(e) => lw.error(e),
            }
        }
        match &item.kind {
            ItemKind::Field { kind, ident, .. } => fields.push(FieldDecl {
                name: name(&ident.to_string()),
                kind: match kind {
                    FieldItemKind::Phase => FieldKind::Phase,
                    FieldItemKind::Species => FieldKind::Species,
                },
                doc: item.doc.clone(),
            }),
            ItemKind::Dependent {
                ident, constraint, ..
            } => match lw.constraint(ident, constraint) {
                Ok((c, _kind)) => {
                    lw.constraints.insert(ident.to_string(), c.clone());
                    fields.push(FieldDecl {
                        name: name(&ident.to_string()),
                        kind: FieldKind::Dependent(c),
                        doc: item.doc.clone(),
                    });
                }
                Err(e) => lw.error(e),
            },
            _ => {}
        }
    }

    // Pass 2: values in source order.
    let mut params: Vec<ParamDecl> = Vec::new();
    let mut bulk: Option<Expr> = None;
    let mut gradient: Option<Expr> = None;
    let mut density: Option<(Expr, Span)> = None;
    let mut viscosity: Option<(Expr, Span)> = None;
    let mut evolution: Vec<Evolution> = Vec::new();
    let mut evolved: HashMap<String, Span> = HashMap::new();
    let mut energy_seen: [Option<Span>; 2] = [None, None];
    let mut flow_seen: [Option<Span>; 2] = [None, None];
    let mut evolve_sites: Vec<(String, Span)> = Vec::new();
    for item in &ast.items {
        let top = Scope {
            args: &[],
            visible: lw.locals.len(),
            const_params: None,
        };
        match &item.kind {
            ItemKind::Struct { .. } | ItemKind::Field { .. } | ItemKind::Dependent { .. } => {}
            ItemKind::Param { ident, default } => {
                let n = ident.to_string();
                let index = lw.param_order.iter().position(|p| *p == n);
                let Some(index) = index else { continue };
                if params.iter().any(|p| *p.name == *n) {
                    continue;
                }
                let scope = Scope {
                    const_params: Some(index),
                    ..top
                };
                let Some(e) = lw.scalar(default, scope, "a parameter default") else {
                    continue;
                };
                match const_eval(&e, &lw.param_values) {
                    Some(v) if v.is_finite() => {
                        lw.param_values.insert(n.clone(), v);
                        params.push(ParamDecl {
                            name: name(&n),
                            default: v,
                            doc: item.doc.clone(),
                        });
                    }
                    Some(v) => lw.error(err(
                        default.span(),
                        format!("the default of `{n}` evaluates to {v}, which is not finite"),
                    )),
                    // An earlier parameter's default failed; that error is reported.
                    None => {}
                }
            }
            ItemKind::Fn { ident, args, body } => {
                let mut seen: Vec<String> = Vec::new();
                for a in args {
                    let s = a.to_string();
                    if seen.contains(&s) {
                        lw.error(err(a.span(), format!("argument `{s}` is declared twice")));
                    }
                    seen.push(s);
                }
                // Check the body once with symbolic scalar arguments.
                let dummy: Vec<(String, Val)> = seen
                    .iter()
                    .map(|a| (a.clone(), Val::Scalar(Expr::field(a))))
                    .collect();
                let scope = Scope {
                    args: &dummy,
                    ..top
                };
                lw.lower(body, scope);
                lw.local_names.push(ident.to_string());
                lw.locals.push(Local::Fn(Box::new(HelperFn {
                    args: seen,
                    body: body.clone(),
                    visible: top.visible,
                })));
            }
            ItemKind::Let { ident, value } => {
                let v = lw.lower(value, top);
                lw.local_names.push(ident.to_string());
                lw.locals.push(Local::Let(v));
            }
            ItemKind::Energy {
                part,
                part_ident,
                value,
            } => {
                let slot = match part {
                    EnergyPart::Bulk => 0,
                    EnergyPart::Gradient => 1,
                };
                if energy_seen[slot].is_some() {
                    lw.error(err(
                        part_ident.span(),
                        format!("`energy {part_ident}` is declared twice"),
                    ));
                    continue;
                }
                energy_seen[slot] = Some(part_ident.span());
                let what = format!("the {part_ident} energy density");
                let e = lw.scalar(value, top, &what);
                match part {
                    EnergyPart::Bulk => bulk = e,
                    EnergyPart::Gradient => gradient = e,
                }
            }
            ItemKind::Flow {
                part,
                part_ident,
                value,
            } => {
                let slot = match part {
                    FlowPart::Density => 0,
                    FlowPart::Viscosity => 1,
                };
                if flow_seen[slot].is_some() {
                    lw.error(err(
                        part_ident.span(),
                        format!("`{part_ident}` is declared twice"),
                    ));
                    continue;
                }
                flow_seen[slot] = Some(part_ident.span());
                let e = lw
                    .scalar(value, top, &format!("the {part_ident}"))
                    .map(|e| (e, part_ident.span()));
                match part {
                    FlowPart::Density => density = e,
                    FlowPart::Viscosity => viscosity = e,
                }
            }
            ItemKind::Evolve {
                keyword,
                fields: targets,
                law,
            } => {
                for t in targets {
                    evolve_sites.push((t.to_string(), keyword.span()));
                }
                lower_evolve(
                    &mut lw,
                    keyword,
                    targets,
                    law,
                    top,
                    &mut evolved,
                    &mut evolution,
                );
            }
        }
    }

    let Some((vis, ident, description)) = head else {
        lw.error(err(
            Span::call_site(),
            "a model needs a `pub struct Name;` item naming the generated type",
        ));
        return Err(combine(lw.errors));
    };
    if energy_seen[0].is_none() {
        lw.error(err(
            ident.span(),
            "the model has no bulk free energy: add `energy bulk = …;`",
        ));
    }
    for (f, _, _) in &field_decls {
        if !evolved.contains_key(&f.to_string()) {
            lw.error(err(
                f.span(),
                format!("field `{f}` has no evolution law: add `evolve {f} = …;`"),
            ));
        }
    }
    match (flow_seen[0], flow_seen[1]) {
        (Some(s), None) => lw.error(err(
            s,
            "`density` without `viscosity`: flow coupling declares both or neither",
        )),
        (None, Some(s)) => lw.error(err(
            s,
            "`viscosity` without `density`: flow coupling declares both or neither",
        )),
        _ => {}
    }
    if !lw.errors.is_empty() {
        return Err(combine(lw.errors));
    }
    let flow = match (density, viscosity) {
        (Some((density, _)), Some((viscosity, _))) => Some(Flow { density, viscosity }),
        _ => None,
    };
    // Laws in the order of the independent fields they evolve.
    let order = |ev: &Evolution| -> usize {
        let first = match ev {
            Evolution::AllenCahn { field, .. } => field.clone(),
            Evolution::Conserved { fields, .. } => fields[0].clone(),
        };
        fields
            .iter()
            .position(|f| f.name == first)
            .unwrap_or(usize::MAX)
    };
    evolution.sort_by_key(order);
    Ok(Lowered {
        spec: ModelSpec {
            name: ident.to_string(),
            dim,
            fields,
            params,
            bulk: bulk.expect("checked above"),
            gradient: gradient.unwrap_or_else(|| Expr::num(0.0)),
            evolution,
            flow,
        },
        vis,
        ident,
        description,
        sites: Sites {
            bulk: energy_seen[0].expect("checked above"),
            gradient: energy_seen[1],
            density: flow_seen[0],
            viscosity: flow_seen[1],
            evolve: evolve_sites,
            decls: declared.into_iter().collect(),
        },
        domain,
        anchors: lw.anchors,
    })
}

/// A declared domain `(lo, hi)` (open) or `[lo, hi]` (closed) of literal numbers.
fn interval(e: &SynExpr) -> syn::Result<Interval> {
    const HELP: &str = "expected the field's domain as `(lo, hi)` (open) or `[lo, hi]` (closed) \
                        of literal numbers";
    let (bounds, open): (Vec<&SynExpr>, bool) = match strip(e) {
        SynExpr::Tuple(t) => (t.elems.iter().collect(), true),
        SynExpr::Array(a) => (a.elems.iter().collect(), false),
        _ => return Err(err(e.span(), HELP)),
    };
    if bounds.len() != 2 {
        return Err(err(e.span(), HELP));
    }
    let (Some(lo), Some(hi)) = (literal_number(bounds[0]), literal_number(bounds[1])) else {
        return Err(err(e.span(), HELP));
    };
    if lo >= hi {
        return Err(err(
            e.span(),
            format!("an empty domain: the lower bound {lo} is not below the upper bound {hi}"),
        ));
    }
    Ok(Interval {
        lo,
        hi,
        lo_open: open,
        hi_open: open,
    })
}

fn combine(errors: Vec<syn::Error>) -> syn::Error {
    let mut it = errors.into_iter();
    let mut first = it.next().expect("at least one error");
    for e in it {
        first.combine(e);
    }
    first
}
