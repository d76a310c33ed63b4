//! Lowering of one `model!` expression to IR in `dim` dimensions: names resolved
//! to parameters, fields, `let` bindings and helper arguments; helper functions
//! inlined at every call; built-in functions and methods mapped to IR operations;
//! vectors expanded into their components (∇ψ, and ∇ψ_dep = Σ c_k ∇ψ_k of a
//! dependent field through its constraint); and the linear constraint
//! `ψ_dep = c_0 + Σ c_k ψ_k` of a `dependent` item.

use super::*;

impl Lowerer {
    pub(super) fn error(&mut self, e: syn::Error) {
        if self.mute == 0 {
            self.errors.push(e);
        }
    }

    pub(super) fn describe_constraint(&self, dep: &str) -> String {
        match self.constraints.get(dep) {
            Some(c) => {
                let mut s = format!("{dep} = {}", c.constant);
                for (k, f) in &c.terms {
                    let sign = if *k < 0.0 { "-" } else { "+" };
                    if k.abs() == 1.0 {
                        s += &format!(" {sign} {f}");
                    } else {
                        s += &format!(" {sign} {}*{f}", k.abs());
                    }
                }
                s
            }
            None => dep.to_string(),
        }
    }

    /// Look up a name used as a value.
    pub(super) fn resolve_value(&mut self, ident: &Ident, scope: Scope) -> Option<Val> {
        let n = ident.to_string();
        if let Some((_, v)) = scope.args.iter().rev().find(|(a, _)| *a == n) {
            return Some(v.clone());
        }
        if let Some(limit) = scope.const_params {
            if n == "PI" {
                return Some(Val::Scalar(Expr::num(std::f64::consts::PI)));
            }
            return match self.globals.get(&n) {
                Some(Global::Param) => {
                    if self.param_order[..limit].contains(&n) {
                        Some(Val::Scalar(Expr::param(&n)))
                    } else {
                        self.error(err(
                            ident.span(),
                            format!(
                                "parameter `{n}` is declared later: a default may only use \
                                 earlier parameters"
                            ),
                        ));
                        None
                    }
                }
                Some(_) | None => {
                    self.error(err(
                        ident.span(),
                        format!(
                            "`{n}` is not an earlier parameter: a parameter default must be a \
                             constant expression of literals, `PI` and earlier parameters"
                        ),
                    ));
                    None
                }
            };
        }
        if let Some(i) = self.local_names[..scope.visible]
            .iter()
            .rposition(|l| *l == n)
        {
            return match &self.locals[i] {
                Local::Let(v) => v.clone(),
                Local::Fn(f) => {
                    let arity = f.args.len();
                    self.error(err(
                        ident.span(),
                        format!("`{n}` is a helper function of {arity} argument(s): call it"),
                    ));
                    None
                }
            };
        }
        match self.globals.get(&n) {
            Some(Global::Param) => return Some(Val::Scalar(Expr::param(&n))),
            Some(Global::Field(_)) | Some(Global::Dependent) => {
                return Some(Val::Scalar(Expr::field(&n)))
            }
            None => {}
        }
        if n == "PI" {
            return Some(Val::Scalar(Expr::num(std::f64::consts::PI)));
        }
        let msg = if self.all_locals.contains(&n) {
            format!("`{n}` is used before its declaration")
        } else if BUILTINS.iter().any(|(b, _)| *b == n) {
            format!("`{n}` is a built-in function: call it")
        } else {
            format!(
                "unknown name `{n}`: not a declared parameter, field, `let` binding or helper \
                 argument"
            )
        };
        self.error(err(ident.span(), msg));
        None
    }

    /// [`Self::scalar`], remembering the user's tokens of the result.
    pub(super) fn anchored_scalar(
        &mut self,
        e: &SynExpr,
        scope: Scope,
        what: &str,
    ) -> Option<Expr> {
        let v = self.scalar(e, scope, what)?;
        self.anchors.push((v.clone(), e.span()));
        Some(v)
    }

    pub(super) fn scalar(&mut self, e: &SynExpr, scope: Scope, what: &str) -> Option<Expr> {
        match self.lower(e, scope)? {
            Val::Scalar(s) => Some(s),
            Val::Vector(v) => {
                self.error(err(
                    e.span(),
                    format!(
                        "{what} must be a scalar, but this is a vector of {} components",
                        v.len()
                    ),
                ));
                None
            }
        }
    }

    pub(super) fn vector(&mut self, e: &SynExpr, scope: Scope, what: &str) -> Option<Vec<Expr>> {
        match self.lower(e, scope)? {
            Val::Vector(v) => Some(v),
            Val::Scalar(_) => {
                self.error(err(
                    e.span(),
                    format!("{what} must be a vector, but this is a scalar"),
                ));
                None
            }
        }
    }

    /// ∇ψ in components: a field's own gradient, or through a dependent's constraint.
    pub(super) fn grad_of(&mut self, arg: &SynExpr) -> Option<Val> {
        let Some(ident) = path_ident(arg) else {
            self.error(err(
                arg.span(),
                "`grad` takes the name of a field (phase, species or dependent)",
            ));
            return None;
        };
        let n = ident.to_string();
        match self.globals.get(&n) {
            Some(Global::Field(_)) => Some(Val::Vector(
                (0..self.dim).map(|a| Expr::grad(&n, a)).collect(),
            )),
            Some(Global::Dependent) => {
                let c = self.constraints.get(&n)?.clone();
                Some(Val::Vector(
                    (0..self.dim)
                        .map(|a| {
                            Expr::sum(c.terms.iter().map(|(k, f)| {
                                if *k == 1.0 {
                                    Expr::grad(f, a)
                                } else if *k == -1.0 {
                                    -Expr::grad(f, a)
                                } else {
                                    Expr::num(*k) * Expr::grad(f, a)
                                }
                            }))
                        })
                        .collect(),
                ))
            }
            Some(Global::Param) => {
                self.error(err(
                    ident.span(),
                    format!("`{n}` is a parameter, not a field: `grad` takes a field"),
                ));
                None
            }
            None => {
                self.error(err(
                    ident.span(),
                    format!("unknown field `{n}`: `grad` takes a declared field"),
                ));
                None
            }
        }
    }

    pub(super) fn powi_exponent(&mut self, e: &SynExpr) -> Option<i32> {
        match literal_int(e).and_then(|n| i32::try_from(n).ok()) {
            Some(n) => Some(n),
            None => {
                self.error(err(
                    e.span(),
                    "the exponent of `powi` must be an integer literal (use `powf`/`pow` for a \
                     real exponent)",
                ));
                None
            }
        }
    }

    /// A built-in or helper call `name(args)`.
    pub(super) fn call(
        &mut self,
        func: &Ident,
        args: &[&SynExpr],
        span: Span,
        scope: Scope,
    ) -> Option<Val> {
        let n = func.to_string();
        // Helpers first: a visible helper shadows nothing (names are unique), so order is moot.
        if scope.const_params.is_none() {
            if let Some(i) = self.local_names[..scope.visible]
                .iter()
                .rposition(|l| *l == n)
            {
                let Local::Fn(f) = self.locals[i].clone() else {
                    self.error(err(
                        func.span(),
                        format!("`{n}` is a `let` binding, not a function"),
                    ));
                    return None;
                };
                if f.args.len() != args.len() {
                    self.error(err(
                        func.span(),
                        format!(
                            "helper `{n}` takes {} argument(s) but {} were given",
                            f.args.len(),
                            args.len()
                        ),
                    ));
                    return None;
                }
                let mut bound = Vec::with_capacity(args.len());
                let mut ok = true;
                for (a, e) in f.args.iter().zip(args) {
                    match self.scalar(e, scope, &format!("argument `{a}` of `{n}`")) {
                        Some(v) => bound.push((a.clone(), Val::Scalar(v))),
                        None => ok = false,
                    }
                }
                if !ok {
                    return None;
                }
                // The body was checked at its declaration with scalar arguments.
                self.mute += 1;
                let inner = Scope {
                    args: &bound,
                    visible: f.visible,
                    const_params: None,
                };
                let out = self.lower(&f.body, inner);
                self.mute -= 1;
                return out;
            }
        }
        let Some(&(_, arity)) = BUILTINS.iter().find(|(b, _)| *b == n) else {
            let msg = if LAWS.contains(&n.as_str()) {
                format!("`{n}` is an evolution law: it belongs in `evolve FIELD = {n}(…);`")
            } else if self.all_locals.contains(&n) {
                format!("helper `{n}` is used before its declaration")
            } else {
                format!(
                    "unknown function `{n}`: built-ins are ln, exp, sqrt, tanh, abs, sin, cos, \
                     min, max, pow, powi, atan2, grad, dot, norm_sq, coord"
                )
            };
            self.error(err(func.span(), msg));
            return None;
        };
        if args.len() != arity {
            self.error(err(
                func.span(),
                format!(
                    "`{n}` takes {arity} argument(s) but {} were given",
                    args.len()
                ),
            ));
            return None;
        }
        if let Some(&(_, op)) = UNARY_BUILTINS.iter().find(|(b, _)| *b == n) {
            let a = self.scalar(args[0], scope, &format!("the argument of `{n}`"))?;
            let v = Expr::new(Node::Unary(op, a));
            self.anchors.push((v.clone(), func.span()));
            return Some(Val::Scalar(v));
        }
        match n.as_str() {
            "grad" => {
                if scope.const_params.is_some() {
                    self.error(err(span, "a parameter default cannot depend on the fields"));
                    return None;
                }
                self.grad_of(args[0])
            }
            "coord" => {
                if scope.const_params.is_some() {
                    self.error(err(span, "a parameter default cannot depend on position"));
                    return None;
                }
                match literal_int(args[0]) {
                    Some(a) if a >= 0 && (a as usize) < self.dim => {
                        Some(Val::Scalar(Expr::coord(a as usize)))
                    }
                    Some(a) => {
                        self.error(err(
                            args[0].span(),
                            format!("coord({a}) does not exist in {} dimension(s)", self.dim),
                        ));
                        None
                    }
                    None => {
                        self.error(err(
                            args[0].span(),
                            "the axis of `coord` must be an integer literal",
                        ));
                        None
                    }
                }
            }
            "dot" => {
                let u = self.vector(args[0], scope, "the first argument of `dot`");
                let v = self.vector(args[1], scope, "the second argument of `dot`");
                let (u, v) = (u?, v?);
                if u.len() != v.len() {
                    self.error(err(
                        span,
                        format!("`dot` of vectors of {} and {} components", u.len(), v.len()),
                    ));
                    return None;
                }
                Some(Val::Scalar(crate::expr::vector::dot(&u, &v)))
            }
            "norm_sq" => {
                let v = self.vector(args[0], scope, "the argument of `norm_sq`")?;
                Some(Val::Scalar(crate::expr::vector::norm_sq(&v)))
            }
            "powi" => {
                let a = self.scalar(args[0], scope, "the base of `powi`");
                let k = self.powi_exponent(args[1]);
                Some(Val::Scalar(a?.powi(k?)))
            }
            "min" | "max" | "pow" | "powf" | "atan2" => {
                let a = self.scalar(args[0], scope, &format!("the arguments of `{n}`"));
                let b = self.scalar(args[1], scope, &format!("the arguments of `{n}`"));
                let (a, b) = (a?, b?);
                let v = match n.as_str() {
                    "min" => a.min(b),
                    "max" => a.max(b),
                    "atan2" => a.atan2(b),
                    _ => a.pow(b),
                };
                self.anchors.push((v.clone(), func.span()));
                Some(Val::Scalar(v))
            }
            _ => unreachable!("every built-in is handled above"),
        }
    }

    pub(super) fn method(&mut self, m: &syn::ExprMethodCall, scope: Scope) -> Option<Val> {
        let n = m.method.to_string();
        if m.turbofish.is_some() {
            self.error(err(
                m.method.span(),
                "type arguments are not supported here",
            ));
            return None;
        }
        let arity = match n.as_str() {
            "ln" | "exp" | "sqrt" | "tanh" | "abs" | "sin" | "cos" => 0,
            "powi" | "powf" | "min" | "max" | "atan2" => 1,
            _ => {
                self.error(err(
                    m.method.span(),
                    format!(
                        "unknown method `{n}`: methods are ln, exp, sqrt, tanh, abs, sin, cos \
                         (no argument) and powi, powf, min, max, atan2 (one argument)"
                    ),
                ));
                return None;
            }
        };
        if m.args.len() != arity {
            self.error(err(
                m.method.span(),
                format!(
                    "`.{n}()` takes {arity} argument(s) but {} were given",
                    m.args.len()
                ),
            ));
            return None;
        }
        let recv = self.scalar(&m.receiver, scope, &format!("the receiver of `.{n}()`"));
        if let Some(&(_, op)) = UNARY_BUILTINS.iter().find(|(b, _)| *b == n) {
            let v = Expr::new(Node::Unary(op, recv?));
            self.anchors.push((v.clone(), m.method.span()));
            return Some(Val::Scalar(v));
        }
        let arg = &m.args[0];
        if n == "powi" {
            let k = self.powi_exponent(arg);
            return Some(Val::Scalar(recv?.powi(k?)));
        }
        let b = self.scalar(arg, scope, &format!("the argument of `.{n}()`"));
        let (a, b) = (recv?, b?);
        let v = match n.as_str() {
            "powf" => a.pow(b),
            "min" => a.min(b),
            "max" => a.max(b),
            _ => a.atan2(b),
        };
        self.anchors.push((v.clone(), m.method.span()));
        Some(Val::Scalar(v))
    }

    pub(super) fn binary(&mut self, b: &syn::ExprBinary, scope: Scope) -> Option<Val> {
        let op = match b.op {
            BinOp::Add(_) => Ok(BinaryOp::Add),
            BinOp::Sub(_) => Ok(BinaryOp::Sub),
            BinOp::Mul(_) => Ok(BinaryOp::Mul),
            BinOp::Div(_) => Ok(BinaryOp::Div),
            BinOp::BitXor(_) => Err(syn::Error::new_spanned(
                b.op,
                "`^` is Rust's bitwise xor, not a power: use .powi(n) or pow(a, b)",
            )),
            BinOp::Lt(_) | BinOp::Le(_) | BinOp::Gt(_) | BinOp::Ge(_) => {
                Err(syn::Error::new_spanned(
                    b.op,
                    "a comparison is only allowed as the condition of an `if … { … } else { … }`",
                ))
            }
            _ => Err(syn::Error::new_spanned(
                b.op,
                "unsupported operator: expressions use + - * /",
            )),
        };
        let op = match op {
            Ok(op) => op,
            Err(e) => {
                // Still report what is wrong inside the operands, in source order.
                self.lower(&b.left, scope);
                self.error(e);
                self.lower(&b.right, scope);
                return None;
            }
        };
        if op == BinaryOp::Div && literal_number(&b.right) == Some(0.0) {
            self.error(err(b.right.span(), "division by a literal zero"));
        }
        let l = self.lower(&b.left, scope);
        let r = self.lower(&b.right, scope);
        let (l, r) = (l?, r?);
        let bin = |x: Expr, y: Expr| Expr::new(Node::Binary(op, x, y));
        let divisor = b.right.span();
        let mut anchor = |v: Expr| {
            if op == BinaryOp::Div {
                self.anchors.push((v.clone(), divisor));
            }
            v
        };
        match (op, l, r) {
            (_, Val::Scalar(x), Val::Scalar(y)) => Some(Val::Scalar(anchor(bin(x, y)))),
            (BinaryOp::Add | BinaryOp::Sub, Val::Vector(x), Val::Vector(y)) => {
                if x.len() != y.len() {
                    self.error(err(
                        b.span(),
                        format!("vectors of {} and {} components", x.len(), y.len()),
                    ));
                    return None;
                }
                Some(Val::Vector(
                    x.into_iter().zip(y).map(|(x, y)| bin(x, y)).collect(),
                ))
            }
            (BinaryOp::Mul, Val::Scalar(s), Val::Vector(v)) => Some(Val::Vector(
                v.into_iter().map(|x| bin(s.clone(), x)).collect(),
            )),
            (BinaryOp::Mul | BinaryOp::Div, Val::Vector(v), Val::Scalar(s)) => Some(Val::Vector(
                v.into_iter().map(|x| anchor(bin(x, s.clone()))).collect(),
            )),
            (BinaryOp::Mul, Val::Vector(_), Val::Vector(_)) => {
                self.error(syn::Error::new_spanned(
                    b.op,
                    "cannot multiply two vectors: use dot(u, v)",
                ));
                None
            }
            (_, l, r) => {
                let kind = |v: &Val| match v {
                    Val::Scalar(_) => "a scalar",
                    Val::Vector(_) => "a vector",
                };
                let msg = format!(
                    "cannot apply `{}` to {} and {}",
                    quote::ToTokens::to_token_stream(&b.op),
                    kind(&l),
                    kind(&r)
                );
                self.error(syn::Error::new_spanned(b.op, msg));
                None
            }
        }
    }

    pub(super) fn if_expr(&mut self, e: &syn::ExprIf, scope: Scope) -> Option<Val> {
        let cond = strip(&e.cond);
        let parts = match cond {
            SynExpr::Binary(b) => match b.op {
                BinOp::Lt(_) => Some((Cmp::Lt, b)),
                BinOp::Le(_) => Some((Cmp::Le, b)),
                BinOp::Gt(_) => Some((Cmp::Gt, b)),
                BinOp::Ge(_) => Some((Cmp::Ge, b)),
                _ => None,
            },
            _ => None,
        };
        let Some((cmp, b)) = parts else {
            self.error(err(
                e.cond.span(),
                "an `if` condition must compare two scalars with <, <=, > or >=",
            ));
            return None;
        };
        let lhs = self.scalar(&b.left, scope, "each side of a comparison");
        let rhs = self.scalar(&b.right, scope, "each side of a comparison");
        let then = self.block(&e.then_branch, scope);
        let otherwise = match &e.else_branch {
            Some((_, other)) => self.lower(other, scope),
            None => {
                self.error(err(
                    e.if_token.span,
                    "an `if` needs an `else`: the expression must have a value everywhere",
                ));
                None
            }
        };
        let (lhs, rhs, then, otherwise) = (lhs?, rhs?, then?, otherwise?);
        match (then, otherwise) {
            (Val::Scalar(t), Val::Scalar(o)) => {
                Some(Val::Scalar(Expr::select(cmp, lhs, rhs, t, o)))
            }
            (Val::Vector(t), Val::Vector(o)) if t.len() == o.len() => Some(Val::Vector(
                t.into_iter()
                    .zip(o)
                    .map(|(t, o)| Expr::select(cmp, lhs.clone(), rhs.clone(), t, o))
                    .collect(),
            )),
            _ => {
                self.error(err(
                    e.if_token.span,
                    "the branches of this `if` have different shapes",
                ));
                None
            }
        }
    }

    pub(super) fn block(&mut self, b: &syn::Block, scope: Scope) -> Option<Val> {
        match b.stmts.as_slice() {
            [syn::Stmt::Expr(e, None)] => self.lower(e, scope),
            _ => {
                self.error(err(
                    b.brace_token.span.join(),
                    "a branch must be a single expression, without `;`",
                ));
                None
            }
        }
    }

    /// Lower an expression to a scalar or a vector.
    pub(super) fn lower(&mut self, e: &SynExpr, scope: Scope) -> Option<Val> {
        match e {
            SynExpr::Lit(l) => match lit_value(&l.lit) {
                Ok(v) => Some(Val::Scalar(Expr::num(v))),
                Err(x) => {
                    self.error(x);
                    None
                }
            },
            SynExpr::Paren(p) => self.lower(&p.expr, scope),
            SynExpr::Group(g) => self.lower(&g.expr, scope),
            SynExpr::Path(_) => match path_ident(e) {
                Some(ident) => self.resolve_value(ident, scope),
                None => {
                    self.error(err(e.span(), "expected a plain name"));
                    None
                }
            },
            SynExpr::Unary(u) => match u.op {
                UnOp::Neg(_) => match self.lower(&u.expr, scope)? {
                    Val::Scalar(s) => Some(Val::Scalar(-s)),
                    Val::Vector(v) => Some(Val::Vector(v.into_iter().map(|x| -x).collect())),
                },
                _ => {
                    self.error(syn::Error::new_spanned(
                        u.op,
                        "unsupported operator: only unary `-` is allowed",
                    ));
                    None
                }
            },
            SynExpr::Binary(b) => self.binary(b, scope),
            SynExpr::Call(c) => {
                let Some(func) = path_ident(&c.func) else {
                    self.error(err(c.func.span(), "expected a function name"));
                    return None;
                };
                let args: Vec<&SynExpr> = c.args.iter().collect();
                self.call(func, &args, c.span(), scope)
            }
            SynExpr::MethodCall(m) => self.method(m, scope),
            SynExpr::If(i) => self.if_expr(i, scope),
            SynExpr::Block(b) if b.label.is_none() => self.block(&b.block, scope),
            SynExpr::Index(ix) => {
                let v = self.vector(&ix.expr, scope, "an indexed value");
                let Some(i) = literal_int(&ix.index) else {
                    self.error(err(ix.index.span(), "an index must be an integer literal"));
                    return None;
                };
                let v = v?;
                if i < 0 || i as usize >= v.len() {
                    self.error(err(
                        ix.index.span(),
                        format!(
                            "index {i} is out of range for a vector of {} components",
                            v.len()
                        ),
                    ));
                    return None;
                }
                Some(Val::Scalar(v[i as usize].clone()))
            }
            SynExpr::Array(a) => {
                let mut out = Vec::new();
                let mut ok = true;
                for el in &a.elems {
                    match self.scalar(el, scope, "a vector component") {
                        Some(s) => out.push(s),
                        None => ok = false,
                    }
                }
                ok.then_some(Val::Vector(out))
            }
            other => {
                self.error(err(
                    other.span(),
                    "unsupported expression: use numbers, names, + - * /, calls, methods, \
                     `if … else …`, vectors and indexing",
                ));
                None
            }
        }
    }

    /// `ψ = c + Σ k_i ψ_i` from `1 - a - 2 * b`, or the sub-expression that is not a sum.
    pub(super) fn linear(
        &self,
        e: &SynExpr,
        sign: f64,
        acc: &mut LinearConstraint,
    ) -> Result<(), syn::Error> {
        let not_sum = |s: Span| {
            err(
                s,
                "a dependent field must be a constant plus a sum of independent fields with \
                 literal coefficients, e.g. `1 - a - 2 * b`",
            )
        };
        let e = strip(e);
        if let Some(v) = literal_number(e) {
            acc.constant += sign * v;
            return Ok(());
        }
        match e {
            SynExpr::Path(_) => {
                let ident = path_ident(e).ok_or_else(|| not_sum(e.span()))?;
                let n = ident.to_string();
                match self.globals.get(&n) {
                    Some(Global::Field(_)) => {
                        acc.terms.push((sign, name(&n)));
                        Ok(())
                    }
                    Some(Global::Dependent) => Err(err(
                        ident.span(),
                        format!("`{n}` is itself dependent: a constraint sums independent fields"),
                    )),
                    Some(Global::Param) => Err(err(
                        ident.span(),
                        format!(
                            "`{n}` is a parameter: a constraint's constant and coefficients \
                             must be literals"
                        ),
                    )),
                    None => Err(err(ident.span(), format!("unknown field `{n}`"))),
                }
            }
            SynExpr::Unary(u) if matches!(u.op, UnOp::Neg(_)) => self.linear(&u.expr, -sign, acc),
            SynExpr::Binary(b) => match b.op {
                BinOp::Add(_) => {
                    self.linear(&b.left, sign, acc)?;
                    self.linear(&b.right, sign, acc)
                }
                BinOp::Sub(_) => {
                    self.linear(&b.left, sign, acc)?;
                    self.linear(&b.right, -sign, acc)
                }
                BinOp::Mul(_) => {
                    if let Some(k) = literal_number(&b.left) {
                        self.linear(&b.right, sign * k, acc)
                    } else if let Some(k) = literal_number(&b.right) {
                        self.linear(&b.left, sign * k, acc)
                    } else {
                        Err(not_sum(e.span()))
                    }
                }
                BinOp::Div(_) => match literal_number(&b.right) {
                    Some(k) if k != 0.0 => self.linear(&b.left, sign / k, acc),
                    Some(_) => Err(err(b.right.span(), "division by a literal zero")),
                    None => Err(not_sum(e.span())),
                },
                _ => Err(not_sum(e.span())),
            },
            _ => Err(not_sum(e.span())),
        }
    }

    pub(super) fn constraint(
        &self,
        dep: &Ident,
        e: &SynExpr,
    ) -> syn::Result<(LinearConstraint, FieldKind)> {
        let mut acc = LinearConstraint {
            constant: 0.0,
            terms: Vec::new(),
        };
        self.linear(e, 1.0, &mut acc)?;
        // Merge repeated fields, keeping first-appearance order, and drop zero terms.
        let mut merged: Vec<(f64, crate::expr::Name)> = Vec::new();
        for (k, f) in acc.terms {
            match merged.iter_mut().find(|(_, g)| *g == f) {
                Some(t) => t.0 += k,
                None => merged.push((k, f)),
            }
        }
        merged.retain(|(k, _)| *k != 0.0);
        if merged.is_empty() {
            return Err(err(
                e.span(),
                format!("`{dep}` does not depend on any field: declare it as a parameter"),
            ));
        }
        let kinds: Vec<FieldItemKind> = merged
            .iter()
            .map(|(_, f)| match self.globals.get(&**f) {
                Some(Global::Field(k)) => *k,
                _ => unreachable!("linear() only accepts independent fields"),
            })
            .collect();
        if kinds.iter().any(|k| *k != kinds[0]) {
            return Err(err(
                e.span(),
                format!("`{dep}` mixes phase fields and species: a constraint relates one kind"),
            ));
        }
        let kind = match kinds[0] {
            FieldItemKind::Phase => FieldKind::Phase,
            FieldItemKind::Species => FieldKind::Species,
        };
        Ok((
            LinearConstraint {
                constant: acc.constant,
                terms: merged,
            },
            kind,
        ))
    }
}
