//! Lowering of the `evolve` items: Allen–Cahn `∂ψ/∂t = −M δF/δψ`, diffusion and
//! Cahn–Hilliard `∂c/∂t = ∇·(M ∇μ)`, and the Onsager group
//! `∂x_i/∂t = −∇·(s J_i)`, `J_i = −Σ_j L_ij ∇μ_j`, with `L` an explicit matrix or
//! the substitutional construction; each target declared, independent, of the
//! law's kind and evolved once.

use super::*;

/// The fields a law evolves, checked against their kinds.
struct EvolveTarget {
    names: Vec<String>,
    ok: bool,
}

/// Check the targets of an `evolve` item: declared, independent, evolved once, of `kind`.
fn evolve_targets(
    lw: &mut Lowerer,
    targets: &[Ident],
    law: &str,
    want: FieldItemKind,
    evolved: &mut HashMap<String, Span>,
) -> EvolveTarget {
    let mut ok = true;
    let mut names = Vec::new();
    for t in targets {
        let n = t.to_string();
        match lw.globals.get(&n).cloned() {
            Some(Global::Field(kind)) => {
                if kind != want {
                    // The field has a (wrong) law: do not also report it as missing one.
                    evolved.insert(n.clone(), t.span());
                    let msg = match kind {
                        FieldItemKind::Species => format!(
                            "`{n}` is a conserved species: `{law}` is for phase fields; use \
                             diffusion, cahn_hilliard or onsager"
                        ),
                        FieldItemKind::Phase => format!(
                            "`{n}` is a non-conserved phase field: `{law}` is for species; use \
                             allen_cahn"
                        ),
                    };
                    lw.error(err(t.span(), msg));
                    ok = false;
                } else if evolved.contains_key(&n) {
                    lw.error(err(t.span(), format!("`{n}` already has an evolution law")));
                    ok = false;
                } else {
                    evolved.insert(n.clone(), t.span());
                }
            }
            Some(Global::Dependent) => {
                let c = lw.describe_constraint(&n);
                lw.error(err(
                    t.span(),
                    format!(
                        "`{n}` is a dependent field ({c}): it has no evolution law of its own; \
                         evolve the independent fields"
                    ),
                ));
                ok = false;
            }
            Some(Global::Param) => {
                lw.error(err(t.span(), format!("`{n}` is a parameter, not a field")));
                ok = false;
            }
            None => {
                lw.error(err(
                    t.span(),
                    format!("unknown field `{n}`: declare it with `phase` or `species`"),
                ));
                ok = false;
            }
        }
        if names.contains(&n) {
            lw.error(err(t.span(), format!("`{n}` is listed twice")));
            ok = false;
        }
        names.push(n);
    }
    EvolveTarget { names, ok }
}

pub(super) fn lower_evolve(
    lw: &mut Lowerer,
    keyword: &Ident,
    targets: &[Ident],
    law: &SynExpr,
    scope: Scope,
    evolved: &mut HashMap<String, Span>,
    evolution: &mut Vec<Evolution>,
) {
    const LAW_HELP: &str = "expected an evolution law: allen_cahn(M), diffusion(M), \
                            cahn_hilliard(M) or onsager(MOBILITY, SCALE)";
    let call = match strip(law) {
        SynExpr::Call(c) => c,
        other => {
            lw.error(err(other.span(), LAW_HELP));
            return;
        }
    };
    let Some(func) = path_ident(&call.func) else {
        lw.error(err(call.func.span(), LAW_HELP));
        return;
    };
    let args: Vec<&SynExpr> = call.args.iter().collect();
    let fname = func.to_string();
    let arity_ok = |lw: &mut Lowerer, lo: usize, hi: usize| {
        if args.len() < lo || args.len() > hi {
            let want = if lo == hi {
                format!("{lo}")
            } else {
                format!("{lo} or {hi}")
            };
            lw.error(err(
                func.span(),
                format!(
                    "`{fname}` takes {want} argument(s) but {} were given",
                    args.len()
                ),
            ));
            false
        } else {
            true
        }
    };
    match fname.as_str() {
        "allen_cahn" => {
            let t = evolve_targets(lw, targets, &fname, FieldItemKind::Phase, evolved);
            if !arity_ok(lw, 1, 1) {
                return;
            }
            let m = lw.anchored_scalar(args[0], scope, "an Allen–Cahn mobility");
            if let (true, Some(m)) = (t.ok, m) {
                for f in t.names {
                    evolution.push(Evolution::AllenCahn {
                        field: name(&f),
                        mobility: m.clone(),
                    });
                }
            }
        }
        "diffusion" | "cahn_hilliard" => {
            let t = evolve_targets(lw, targets, &fname, FieldItemKind::Species, evolved);
            if targets.len() != 1 {
                lw.error(err(
                    keyword.span(),
                    format!(
                        "`{fname}` evolves one field; for a coupled group use \
                         onsager([[…]], SCALE)"
                    ),
                ));
                return;
            }
            if !arity_ok(lw, 1, 2) {
                return;
            }
            let m = lw.anchored_scalar(args[0], scope, "a mobility");
            let s = match args.get(1) {
                Some(s) => lw.anchored_scalar(s, scope, "the rate factor"),
                None => Some(Expr::num(1.0)),
            };
            if let (true, Some(m), Some(s)) = (t.ok, m, s) {
                evolution.push(Evolution::Conserved {
                    fields: t.names.iter().map(|f| name(f)).collect(),
                    mobility: Mobility::Scalar(m),
                    scale: s,
                });
            }
        }
        "onsager" => {
            let t = evolve_targets(lw, targets, &fname, FieldItemKind::Species, evolved);
            if !arity_ok(lw, 1, 2) {
                return;
            }
            let n = targets.len();
            let mobility = onsager_mobility(lw, args[0], &t.names, scope);
            let s = match args.get(1) {
                Some(s) => lw.anchored_scalar(s, scope, "the rate factor"),
                None => Some(Expr::num(1.0)),
            };
            if let (true, Some(mobility), Some(s)) = (t.ok && n > 0, mobility, s) {
                evolution.push(Evolution::Conserved {
                    fields: t.names.iter().map(|f| name(f)).collect(),
                    mobility,
                    scale: s,
                });
            }
        }
        _ => lw.error(err(
            func.span(),
            format!("unknown evolution law `{fname}`: {LAW_HELP}"),
        )),
    }
}

/// The mobility of an `onsager` law: an explicit matrix or `substitutional(x, M)`.
fn onsager_mobility(
    lw: &mut Lowerer,
    e: &SynExpr,
    group: &[String],
    scope: Scope,
) -> Option<Mobility> {
    let n = group.len();
    match strip(e) {
        SynExpr::Array(rows) => {
            if rows.elems.len() != n {
                lw.error(err(
                    e.span(),
                    format!(
                        "the Onsager matrix of {n} field(s) needs {n} rows, got {}",
                        rows.elems.len()
                    ),
                ));
                return None;
            }
            let mut m = Vec::new();
            let mut ok = true;
            for row in &rows.elems {
                let SynExpr::Array(cols) = strip(row) else {
                    lw.error(err(row.span(), "expected a row `[L_i1, …, L_in]`"));
                    ok = false;
                    continue;
                };
                if cols.elems.len() != n {
                    lw.error(err(
                        row.span(),
                        format!("this row needs {n} entries, got {}", cols.elems.len()),
                    ));
                    ok = false;
                    continue;
                }
                let mut r = Vec::new();
                for c in &cols.elems {
                    match lw.anchored_scalar(c, scope, "an Onsager coefficient") {
                        Some(v) => r.push(v),
                        None => ok = false,
                    }
                }
                m.push(r);
            }
            ok.then_some(Mobility::Matrix(m))
        }
        SynExpr::Call(c) if path_ident(&c.func).is_some_and(|f| f == "substitutional") => {
            let func = path_ident(&c.func).expect("checked");
            if c.args.len() != 2 {
                lw.error(err(
                    func.span(),
                    format!(
                        "`substitutional` takes 2 arguments ([fractions], [mobilities]) but {} \
                         were given",
                        c.args.len()
                    ),
                ));
                return None;
            }
            let fracs = &c.args[0];
            let mobs = &c.args[1];
            let want = format!(
                "[{}, DEPENDENT]",
                group
                    .iter()
                    .map(String::as_str)
                    .collect::<Vec<_>>()
                    .join(", ")
            );
            let SynExpr::Array(fa) = strip(fracs) else {
                lw.error(err(
                    fracs.span(),
                    format!("expected the mole fractions as a list {want}"),
                ));
                return None;
            };
            let names: Vec<Option<&Ident>> = fa.elems.iter().map(path_ident).collect();
            let mut ok = fa.elems.len() == n + 1 && names.iter().all(Option::is_some);
            if ok {
                for (i, g) in group.iter().enumerate() {
                    if names[i].expect("checked") != g {
                        ok = false;
                    }
                }
            }
            if !ok {
                lw.error(err(
                    fracs.span(),
                    format!(
                        "the fractions of a substitutional mobility are the group's fields in \
                         order, then the dependent one: {want}"
                    ),
                ));
                return None;
            }
            let last = names[n].expect("checked");
            let last_name = last.to_string();
            let closes = match lw.constraints.get(&last_name) {
                Some(cst) => {
                    cst.constant == 1.0
                        && cst.terms.len() == n
                        && cst
                            .terms
                            .iter()
                            .all(|(k, f)| *k == -1.0 && group.iter().any(|g| **g == **f))
                }
                None => false,
            };
            if !closes {
                let detail = if lw.constraints.contains_key(&last_name) {
                    lw.describe_constraint(&last_name)
                } else {
                    format!("`{last_name}` is not a dependent field")
                };
                lw.error(err(
                    last.span(),
                    format!(
                        "the last fraction must be `1 - {}` ({detail})",
                        group.join(" - ")
                    ),
                ));
                return None;
            }
            let SynExpr::Array(ma) = strip(mobs) else {
                lw.error(err(
                    mobs.span(),
                    format!("expected {} species mobilities as a list [M_1, …]", n + 1),
                ));
                return None;
            };
            if ma.elems.len() != n + 1 {
                lw.error(err(
                    mobs.span(),
                    format!(
                        "{} fractions need {} mobilities, got {}",
                        n + 1,
                        n + 1,
                        ma.elems.len()
                    ),
                ));
                return None;
            }
            let mut mobilities = Vec::new();
            let mut good = true;
            for m in &ma.elems {
                match lw.anchored_scalar(m, scope, "a species mobility") {
                    Some(v) => mobilities.push(v),
                    None => good = false,
                }
            }
            let fractions = names
                .iter()
                .map(|i| Expr::field(&i.expect("checked").to_string()))
                .collect();
            good.then_some(Mobility::Substitutional {
                fractions,
                mobilities,
            })
        }
        other => {
            if n == 1 {
                // A single conserved field with a scalar mobility.
                return lw
                    .anchored_scalar(other, scope, "a mobility")
                    .map(Mobility::Scalar);
            }
            lw.error(err(
                other.span(),
                format!(
                    "expected an Onsager mobility for {n} fields: a matrix [[…], …] or \
                     substitutional([fractions], [mobilities])"
                ),
            ));
            None
        }
    }
}
