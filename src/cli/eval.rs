//! `onsager eval <model> --state NAME=VALUE,...`: the pointwise kernels of a
//! model at one state with zero gradients and zero potentials.
//!
//! With `∇ψ = 0` the gradient energy and its ψ-derivatives vanish (every
//! gradient term is at least quadratic in the gradients), so `local_potential`
//! there is `∂f_bulk/∂ψ`, reported as `d_bulk`.

use std::collections::BTreeMap;
use std::fmt::Write;

use clap::Args;
use onsager_runtime::model::{FieldKind, Model, Point};

use super::{cli_error, find_model, CliError};
use crate::runtime::registry::ModelEntry;

/// Arguments of `onsager eval`.
#[derive(Args, Debug)]
pub struct EvalArgs {
    /// Model name (see `onsager models`).
    pub model: String,
    /// Every independent field exactly once: `NAME=VALUE,NAME=VALUE,...`.
    #[arg(long)]
    pub state: String,
    /// A parameter override `NAME=VALUE` (repeatable).
    #[arg(long = "param", value_name = "NAME=VALUE")]
    pub params: Vec<String>,
    /// Print one JSON object instead of a table.
    #[arg(long)]
    pub json: bool,
}

/// `NAME=VALUE` with a finite value.
pub(crate) fn parse_assignment(text: &str, what: &str) -> Result<(String, f64), CliError> {
    let (name, value) = text
        .split_once('=')
        .ok_or_else(|| cli_error!("{what} `{text}` is not of the form NAME=VALUE"))?;
    let (name, value) = (name.trim(), value.trim());
    if name.is_empty() {
        return Err(cli_error!("{what} `{text}` has no name"));
    }
    let v: f64 = value
        .parse()
        .map_err(|_| cli_error!("{what} `{name}`: `{value}` is not a number"))?;
    if !v.is_finite() {
        return Err(cli_error!("{what} `{name}`: `{value}` is not finite"));
    }
    Ok((name.to_string(), v))
}

/// The independent field values in kernel order from `--state`.
fn parse_state(model: &dyn Model<2>, state: &str) -> Result<Vec<f64>, CliError> {
    let info = model.info();
    let names: Vec<&str> = info.fields.iter().map(|f| f.name).collect();
    let mut values: Vec<Option<f64>> = vec![None; names.len()];
    for item in state.split(',').filter(|s| !s.trim().is_empty()) {
        let (name, v) = parse_assignment(item, "state entry")?;
        match names.iter().position(|&n| n == name) {
            Some(k) if values[k].is_some() => {
                return Err(cli_error!("state field `{name}` is given twice"));
            }
            Some(k) => values[k] = Some(v),
            None if info.dependent.iter().any(|d| d.name == name) => {
                return Err(cli_error!(
                    "`{name}` is a dependent field (fixed by its constraint); give the independent fields {}",
                    names.join(", ")
                ));
            }
            None => {
                return Err(cli_error!(
                    "unknown field `{name}`; the independent fields of `{}` are {}",
                    info.name,
                    names.join(", ")
                ));
            }
        }
    }
    let missing: Vec<&str> = names
        .iter()
        .zip(&values)
        .filter(|(_, v)| v.is_none())
        .map(|(n, _)| *n)
        .collect();
    if !missing.is_empty() {
        return Err(cli_error!("missing state field(s): {}", missing.join(", ")));
    }
    Ok(values.into_iter().map(|v| v.expect("checked")).collect())
}

/// Everything `eval` reports, in kernel order.
struct Evaluation {
    fields: Vec<&'static str>,
    values: Vec<f64>,
    dependent: Vec<(&'static str, f64)>,
    bulk: f64,
    d_bulk: Vec<f64>,
    species: Vec<usize>,
    onsager: Vec<f64>,
    flow: Option<(f64, f64)>,
}

fn evaluate(model: &dyn Model<2>, values: Vec<f64>) -> Result<Evaluation, CliError> {
    let info = model.info();
    let n = info.fields.len();
    let zero_grad = vec![[0.0; 2]; n];
    let zero = vec![0.0; n];
    let p = Point {
        value: &values,
        grad: &zero_grad,
        potential: &zero,
        grad_potential: &zero_grad,
        coord: [0.0; 2],
    };
    model
        .check_domain(&p)
        .map_err(|e| cli_error!("state outside the domain of `{}`: {e}", info.name))?;
    let mut d_bulk = vec![0.0; n];
    model.local_potential(&p, &mut d_bulk);
    let mut onsager = vec![0.0; n * n];
    model.onsager_matrix(&p, &mut onsager);
    let eval = Evaluation {
        fields: info.fields.iter().map(|f| f.name).collect(),
        dependent: info
            .dependent
            .iter()
            .map(|d| (d.name, d.value(&values)))
            .collect(),
        bulk: model.bulk_energy(&p),
        d_bulk,
        species: (0..n)
            .filter(|&k| info.fields[k].kind == FieldKind::Species)
            .collect(),
        onsager,
        flow: info
            .has_flow
            .then(|| (model.density(&p), model.viscosity(&p))),
        values,
    };
    eval.check_finite()?;
    Ok(eval)
}

impl Evaluation {
    /// Refuse a NaN or infinity in any reported number, naming it.
    fn check_finite(&self) -> Result<(), CliError> {
        let mut named: Vec<(String, f64)> = vec![("bulk".into(), self.bulk)];
        for (k, v) in self.d_bulk.iter().enumerate() {
            named.push((format!("d_bulk[{}]", self.fields[k]), *v));
        }
        for &i in &self.species {
            for &j in &self.species {
                let l = self.onsager[i * self.fields.len() + j];
                named.push((
                    format!("onsager[{}][{}]", self.fields[i], self.fields[j]),
                    l,
                ));
            }
        }
        if let Some((rho, eta)) = self.flow {
            named.push(("density".into(), rho));
            named.push(("viscosity".into(), eta));
        }
        match named.into_iter().find(|(_, v)| !v.is_finite()) {
            Some((name, v)) => Err(cli_error!("{name} is not finite ({v}) at this state")),
            None => Ok(()),
        }
    }

    fn json(&self, model: &str) -> serde_json::Value {
        let n = self.fields.len();
        let state: BTreeMap<&str, f64> = self
            .fields
            .iter()
            .copied()
            .zip(self.values.iter().copied())
            .chain(self.dependent.iter().copied())
            .collect();
        let d_bulk: BTreeMap<&str, f64> = self
            .fields
            .iter()
            .copied()
            .zip(self.d_bulk.iter().copied())
            .collect();
        let onsager: BTreeMap<&str, BTreeMap<&str, f64>> = self
            .species
            .iter()
            .map(|&i| {
                let row = self
                    .species
                    .iter()
                    .map(|&j| (self.fields[j], self.onsager[i * n + j]))
                    .collect();
                (self.fields[i], row)
            })
            .collect();
        serde_json::json!({
            "model": model,
            "evaluated_at": "zero gradients and potentials",
            "state": state,
            "bulk": self.bulk,
            "d_bulk": d_bulk,
            "onsager": onsager,
            "density": self.flow.map(|f| f.0),
            "viscosity": self.flow.map(|f| f.1),
        })
    }

    fn table(&self, model: &str) -> String {
        let n = self.fields.len();
        let mut rows: Vec<(String, f64)> = Vec::new();
        for (name, v) in self.fields.iter().zip(&self.values) {
            rows.push((name.to_string(), *v));
        }
        for (name, v) in &self.dependent {
            rows.push((format!("{name} (dependent)"), *v));
        }
        rows.push(("bulk energy density".into(), self.bulk));
        for (name, v) in self.fields.iter().zip(&self.d_bulk) {
            rows.push((format!("d bulk / d {name}"), *v));
        }
        for &i in &self.species {
            for &j in &self.species {
                rows.push((
                    format!("L[{}][{}]", self.fields[i], self.fields[j]),
                    self.onsager[i * n + j],
                ));
            }
        }
        if let Some((rho, eta)) = self.flow {
            rows.push(("density".into(), rho));
            rows.push(("viscosity".into(), eta));
        }
        let width = rows.iter().map(|r| r.0.chars().count()).max().unwrap_or(0);
        let mut out = format!("{model} at zero gradients\n");
        for (name, v) in rows {
            let pad = width - name.chars().count();
            writeln!(out, "  {name}{}  {v:>24.15e}", " ".repeat(pad)).unwrap();
        }
        out
    }
}

/// The evaluation, as JSON or a table.
pub fn run(models: &[ModelEntry], args: &EvalArgs) -> Result<String, CliError> {
    let entry = find_model(models, Some(&args.model))?;
    let mut model = (entry.new_2d)();
    for text in &args.params {
        let (name, v) = parse_assignment(text, "parameter")?;
        model
            .set_param(&name, v)
            .map_err(|e| cli_error!("--param {text}: {e}"))?;
    }
    let values = parse_state(model.as_ref(), &args.state)?;
    let eval = evaluate(model.as_ref(), values)?;
    if args.json {
        let mut s = serde_json::to_string_pretty(&eval.json(entry.name))
            .map_err(|e| cli_error!("serialising the result: {e}"))?;
        s.push('\n');
        Ok(s)
    } else {
        Ok(eval.table(entry.name))
    }
}
