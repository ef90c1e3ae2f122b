//! `flexdyn eval FILE --set NAME=VALUE … [--jacobian] [--json]`: the mass matrix, the
//! right-hand side and the accelerations at one point, and with `--jacobian` their
//! derivatives with respect to the state and the prescribed motion, through the generator's
//! interpreter (no rebuild).
//! For a model with constraints: q̈ and the multipliers λ by constraint name from the KKT
//! system, and the constraint residuals; a state that violates a constraint by more than
//! 1e-9 relative is refused, naming the constraint.

use std::collections::BTreeMap;
use std::path::PathBuf;

use super::{GeneratorArgs, Reported, load_model, parse_assignment};

/// Options of `flexdyn eval`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// The model file (`.lag`).
    pub file: PathBuf,
    #[command(flatten)]
    pub generator: GeneratorArgs,
    /// A value by name: a parameter (`m=1.5`), a coordinate (`theta=0.1`), a velocity
    /// (`theta_dot=0`), a prescribed value or derivative (`u_1`, `u_1_dot`, `u_1_ddot`), a
    /// modal integral by its table name (see `flexdyn derive`), an input (`tau=0.5`), or the
    /// time `t`. Repeat for each value.
    #[arg(long = "set", value_name = "NAME=VALUE")]
    pub set: Vec<String>,
    /// Also print the Jacobians of the accelerations: ∂q̈/∂q, ∂q̈/∂q̇ and ∂q̈ with respect to
    /// each prescribed value, rate and acceleration, from the symbolic derivatives.
    #[arg(long)]
    pub jacobian: bool,
    /// Print JSON instead of text.
    #[arg(long)]
    pub json: bool,
}

/// Every name `--set` accepts for a model, in a stable order.
fn settable(d: &flexdyn_codegen::Derived) -> Vec<String> {
    let mut v: Vec<String> = d.params.iter().map(|p| p.name.clone()).collect();
    for c in &d.coords {
        v.push(c.name.clone());
        v.push(format!("{}_dot", c.name));
    }
    for p in &d.prescribed {
        v.push(p.name.clone());
        v.push(format!("{}_dot", p.name));
        v.push(format!("{}_ddot", p.name));
    }
    v.extend(d.integrals.iter().map(|i| i.name.clone()));
    v.extend(d.inputs.iter().map(|i| i.name.clone()));
    v.push("t".into());
    v
}

/// What can go wrong in `flexdyn eval` once the model is derived and the values are read.
#[derive(Debug, thiserror::Error, miette::Diagnostic)]
pub enum EvalError {
    /// A `--set` name that is none of the model's values.
    #[error("`{}` is not a value of model `{model}`; {hint}", flexdyn::input::shown(.name))]
    UnknownValue {
        /// The name given.
        name: String,
        /// The model's name.
        model: String,
        /// A suggestion, or the list of names.
        hint: String,
    },
    /// `--jacobian` for a model with constraints.
    #[error(
        "`--jacobian` is not available for model `{model}`: it has constraints, and the Jacobians of the constrained accelerations are not derived yet (the unconstrained M⁻¹ ∂R/∂· would be wrong); evaluate without `--jacobian`"
    )]
    JacobianWithConstraints {
        /// The model's name.
        model: String,
    },
    /// The interpreter's error, whole (missing values, a non-finite piece, a singular mass,
    /// a violated constraint).
    #[error(transparent)]
    Interp(#[from] flexdyn_codegen::InterpError),
}

/// The interpreter's evaluation at `values` (every name checked against the model first),
/// with the Jacobians when asked for. Values the equations do not need default to nothing;
/// those they need must be given.
pub fn evaluate(
    d: &flexdyn_codegen::Derived,
    values: &BTreeMap<String, f64>,
    with_jacobian: bool,
) -> Result<
    (
        flexdyn_codegen::Evaluation,
        Option<flexdyn_codegen::JacobianEvaluation>,
    ),
    EvalError,
> {
    let valid = settable(d);
    if let Some(name) = values.keys().find(|n| !valid.contains(n)) {
        let hint = match flexdyn::input::nearest(name, valid.iter().map(String::as_str)) {
            Some(n) => format!("did you mean `{n}`?"),
            None => format!("the names are: {}", valid.join(", ")),
        };
        return Err(EvalError::UnknownValue {
            name: name.clone(),
            model: d.name.clone(),
            hint,
        });
    }
    let ev = flexdyn_codegen::evaluate(d, values)?;
    if with_jacobian && !d.constraints.is_empty() {
        return Err(EvalError::JacobianWithConstraints {
            model: d.name.clone(),
        });
    }
    let jac = if with_jacobian {
        Some(flexdyn_codegen::evaluate_jacobian(d, values, &ev)?)
    } else {
        None
    };
    Ok((ev, jac))
}

/// Evaluates and prints.
pub fn run(args: Args) -> miette::Result<()> {
    let (shown, source) = load_model(&args.file)?;
    let d = match flexdyn_codegen::derive(&shown, &source, &args.generator.options()) {
        Ok(d) => d,
        Err(failure) => {
            eprint!("{}", failure.rendered);
            return Err(Reported.into());
        }
    };
    let mut values = BTreeMap::new();
    for a in &args.set {
        let (name, value) = parse_assignment(a)?;
        values.insert(name, value);
    }
    let (ev, jac) = evaluate(&d, &values, args.jacobian)?;
    if args.json {
        let mut json = ev.to_json();
        if let Some(jac) = &jac {
            json["jacobian"] = jac.to_json();
        }
        json["model"] = serde_json::json!(d.name);
        json["coordinates"] =
            serde_json::json!(d.coords.iter().map(|c| &c.name).collect::<Vec<_>>());
        json["prescribed"] =
            serde_json::json!(d.prescribed.iter().map(|c| &c.name).collect::<Vec<_>>());
        if !d.constraints.is_empty() {
            json["constraints"] = serde_json::json!(
                d.constraints
                    .iter()
                    .map(|c| &c.entry.name)
                    .collect::<Vec<_>>()
            );
        }
        let text = serde_json::to_string_pretty(&json).map_err(|e| miette::miette!("{e}"))?;
        flexdyn::output::print(text + "\n")?;
        return Ok(());
    }
    let names: Vec<&str> = d.coords.iter().map(|c| c.name.as_str()).collect();
    let width = names.iter().map(|n| n.len()).max().unwrap_or(1).max(6);
    let mut out = format!(
        "model `{}` ({})\n\nmass matrix M:\n",
        d.name,
        super::count(names.len(), "coordinate")
    );
    for (i, n) in names.iter().enumerate() {
        let row: Vec<String> = (0..names.len())
            .map(|j| format!("{:>13.6e}", ev.mass[(i, j)]))
            .collect();
        out += &format!("  {n:<width$} [{}]\n", row.join(" "));
    }
    out += &format!(
        "\nright-hand side f (M q̈ = f), and accelerations q̈ ({:?}):\n",
        ev.solver
    );
    for (i, n) in names.iter().enumerate() {
        out += &format!(
            "  {n:<width$} f = {:>14.7e}   q̈ = {:>14.7e}\n",
            ev.rhs[i], ev.qddot[i]
        );
    }
    if let Some(jac) = &jac {
        let pnames: Vec<&str> = d.prescribed.iter().map(|c| c.name.as_str()).collect();
        let qd_names: Vec<String> = names.iter().map(|n| format!("{n}_dot")).collect();
        let qd_names: Vec<&str> = qd_names.iter().map(String::as_str).collect();
        out += &table("∂q̈/∂q", &names, &names, &jac.dqddot_dq);
        out += &table("∂q̈/∂q̇", &names, &qd_names, &jac.dqddot_dqdot);
        if !pnames.is_empty() {
            let [value, rate, accel] = &jac.dqddot_dprescribed;
            let with = |suffix: &str| -> Vec<String> {
                pnames.iter().map(|n| format!("{n}{suffix}")).collect()
            };
            let (r, a) = (with("_dot"), with("_ddot"));
            let r: Vec<&str> = r.iter().map(String::as_str).collect();
            let a: Vec<&str> = a.iter().map(String::as_str).collect();
            out += &table("∂q̈/∂(prescribed values)", &names, &pnames, value);
            out += &table("∂q̈/∂(prescribed rates)", &names, &r, rate);
            out += &table("∂q̈/∂(prescribed accelerations)", &names, &a, accel);
        }
    }
    if let Some(c) = &ev.constraints {
        let cw = d
            .constraints
            .iter()
            .map(|c| c.entry.name.len())
            .max()
            .unwrap_or(1);
        out += "\nconstraints (q̈ above solves M q̈ + Gᵀ λ = f, G q̈ = γ):\n";
        for (i, k) in d.constraints.iter().enumerate() {
            out += &format!(
                "  {:<cw$} λ = {:>14.7e}   φ = {:>10.3e}   G q̇ − ν = {:>10.3e}\n",
                k.entry.name, c.lambda[i], c.phi[i], c.velocity_residual[i]
            );
        }
    }
    flexdyn::output::print(out)?;
    Ok(())
}

/// A matrix as a table: a title, a header of column names, one line per row name. Exact
/// zeros (structural or not) print as `0`, so the pattern is visible.
fn table(title: &str, rows: &[&str], cols: &[&str], m: &nalgebra::DMatrix<f64>) -> String {
    let rw = rows.iter().map(|n| n.chars().count()).max().unwrap_or(1);
    let cw = cols
        .iter()
        .map(|n| n.chars().count())
        .max()
        .unwrap_or(1)
        .max(13);
    let mut out = format!("\n{title} (row: q̈ of; column: with respect to):\n");
    out += &format!("  {:<rw$}", "");
    for c in cols {
        out += &format!(" {c:>cw$}");
    }
    out += "\n";
    for (i, r) in rows.iter().enumerate() {
        out += &format!("  {r:<rw$}");
        for j in 0..cols.len() {
            let v = m[(i, j)];
            if v == 0.0 {
                out += &format!(" {:>cw$}", "0");
            } else {
                out += &format!(" {v:>cw$.6e}");
            }
        }
        out += "\n";
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use flexdyn_codegen::InterpError;

    fn oscillator() -> flexdyn_codegen::Derived {
        let source = std::fs::read_to_string("models/driven_oscillator.lag").expect("model");
        flexdyn_codegen::derive("driven_oscillator.lag", &source, &Default::default())
            .expect("derives")
    }

    fn values(given: &[(&str, f64)]) -> BTreeMap<String, f64> {
        given.iter().map(|(n, v)| (n.to_string(), *v)).collect()
    }

    /// The interpreter's errors reach the command whole, with their fields, not as text.
    #[test]
    fn interpreter_errors_stay_typed() {
        let d = oscillator();
        match evaluate(&d, &values(&[("m", 1.0), ("k", 4.0)]), false) {
            Err(EvalError::Interp(InterpError::Missing { names })) => {
                assert!(names.contains(&"c".to_string()), "{names:?}");
                assert!(names.contains(&"q".to_string()), "{names:?}");
            }
            other => panic!("expected the interpreter's Missing error, got {other:?}"),
        }
        let zero_mass = [
            ("m", 0.0),
            ("k", 4.0),
            ("c", 0.1),
            ("q", 0.0),
            ("q_dot", 0.0),
        ];
        let mut all = values(&zero_mass);
        for z in ["z", "z_dot", "z_ddot"] {
            all.insert(z.to_string(), 0.0);
        }
        match evaluate(&d, &all, false) {
            Err(EvalError::Interp(InterpError::Singular)) => {}
            other => panic!("expected the interpreter's Singular error, got {other:?}"),
        }
    }

    #[test]
    fn unknown_names_are_refused_with_a_suggestion() {
        let d = oscillator();
        match evaluate(&d, &values(&[("k_", 1.0)]), false) {
            Err(EvalError::UnknownValue { name, hint, .. }) => {
                assert_eq!(name, "k_");
                assert!(hint.contains("did you mean"), "{hint}");
            }
            other => panic!("expected UnknownValue, got {other:?}"),
        }
    }
}
