//! Rendering a [`Derived`] model: readable text, LaTeX, and a serialisable summary for
//! `--format json`. All three list equations in coordinate order and the modal integrals in
//! table order, so the output is deterministic.

use std::fmt::Write as _;

use super::{Derived, TableEntry};
use crate::sym::ExprId;

/// One non-zero entry of a row: the column's name and the coefficient, printed.
#[derive(Clone, Debug, PartialEq, Eq, serde::Serialize)]
pub struct EntrySummary {
    /// The coordinate (for M, K0, K(t)) or prescribed coordinate (for N) of the column.
    pub name: String,
    /// The coefficient, in the text form.
    pub expr: String,
}

/// One classified equation, printed.
#[derive(Clone, Debug, PartialEq, Eq, serde::Serialize)]
pub struct EquationSummary {
    /// The coordinate whose equation this is.
    pub coord: String,
    /// The whole residual.
    pub residual: String,
    /// Non-zero entries of the mass row.
    pub mass: Vec<EntrySummary>,
    /// Non-zero entries of the constant-stiffness row.
    pub k0: Vec<EntrySummary>,
    /// Non-zero entries of the parametric-stiffness row.
    pub kt: Vec<EntrySummary>,
    /// Non-zero entries of the coupling row.
    pub coupling: Vec<EntrySummary>,
    /// The Coriolis term.
    pub coriolis: String,
    /// The forcing.
    pub forcing: String,
}

/// One modal integral, printed.
#[derive(Clone, Debug, PartialEq, Eq, serde::Serialize)]
pub struct IntegralSummary {
    /// Table name.
    pub name: String,
    /// Readable form.
    pub text: String,
    /// Basis factors (family, mode, derivative order), sorted.
    pub factors: Vec<super::Factor>,
    /// Power of the variable.
    pub x_power: u32,
    /// Lower bound, printed.
    pub lo: String,
    /// Upper bound, printed.
    pub hi: String,
}

/// One holonomic constraint, printed.
#[derive(Clone, Debug, PartialEq, Eq, serde::Serialize)]
pub struct ConstraintSummary {
    /// The constraint's name (its multiplier's and residual's).
    pub name: String,
    /// φ, which vanishes.
    pub phi: String,
    /// Non-zero entries of its row of `G = ∂φ/∂q`.
    pub jacobian: Vec<EntrySummary>,
    /// ν with `G q̇ = ν`.
    pub velocity_rhs: String,
    /// γ with `G q̈ = γ`.
    pub gamma: String,
}

/// A serialisable picture of a derived model (the `--format json` output).
#[derive(Clone, Debug, PartialEq, Eq, serde::Serialize)]
pub struct Summary {
    /// Model name.
    pub name: String,
    /// Model description.
    pub description: Option<String>,
    /// Parameters.
    pub params: Vec<TableEntry>,
    /// Coordinates.
    pub coords: Vec<TableEntry>,
    /// Prescribed coordinates.
    pub prescribed: Vec<TableEntry>,
    /// Basis families.
    pub bases: Vec<TableEntry>,
    /// Run-time inputs (absent from the JSON when there are none).
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub inputs: Vec<TableEntry>,
    /// Holonomic constraints (absent from the JSON when there are none).
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub constraints: Vec<ConstraintSummary>,
    /// The modal-integral table.
    pub integrals: Vec<IntegralSummary>,
    /// Kinetic energy (linearised), printed.
    pub kinetic: String,
    /// Potential energy (linearised), printed.
    pub potential: String,
    /// Classified equations.
    pub equations: Vec<EquationSummary>,
    /// Whether M is constant.
    pub mass_constant: bool,
    /// Whether the model has the perturbation solver's form.
    pub linear_parametric: bool,
    /// Why.
    pub form_reason: String,
}

fn entries(d: &Derived, row: &[ExprId], names: &[TableEntry]) -> Vec<EntrySummary> {
    row.iter()
        .zip(names)
        .filter(|(e, _)| !d.ctx.is_zero(**e))
        .map(|(e, n)| EntrySummary {
            name: n.name.clone(),
            expr: d.ctx.text(*e),
        })
        .collect()
}

/// The serialisable summary of `d`.
pub fn summary(d: &Derived) -> Summary {
    let c = &d.ctx;
    Summary {
        name: d.name.clone(),
        description: d.description.clone(),
        params: d.params.clone(),
        coords: d.coords.clone(),
        prescribed: d.prescribed.clone(),
        bases: d.bases.clone(),
        inputs: d.inputs.clone(),
        constraints: d
            .constraints
            .iter()
            .map(|k| ConstraintSummary {
                name: k.entry.name.clone(),
                phi: c.text(k.phi),
                jacobian: entries(d, &k.jacobian, &d.coords),
                velocity_rhs: c.text(k.velocity_rhs),
                gamma: c.text(k.gamma),
            })
            .collect(),
        integrals: d
            .integrals
            .iter()
            .map(|m| IntegralSummary {
                name: m.name.clone(),
                text: m.text.clone(),
                factors: m.factors.clone(),
                x_power: m.x_power,
                lo: c.text(m.lo),
                hi: c.text(m.hi),
            })
            .collect(),
        kinetic: c.text(d.kinetic),
        potential: c.text(d.potential),
        equations: d
            .equations
            .iter()
            .map(|eq| EquationSummary {
                coord: d.coords[eq.coord].name.clone(),
                residual: c.text(eq.residual),
                mass: entries(d, &eq.mass, &d.coords),
                k0: entries(d, &eq.k0, &d.coords),
                kt: entries(d, &eq.kt, &d.coords),
                coupling: entries(d, &eq.coupling, &d.prescribed),
                coriolis: c.text(eq.coriolis),
                forcing: c.text(eq.forcing),
            })
            .collect(),
        mass_constant: d.mass_constant,
        linear_parametric: d.linear_parametric,
        form_reason: d.form_reason.clone(),
    }
}

fn items(out: &mut String, what: &str, list: &[TableEntry]) {
    if list.is_empty() {
        return;
    }
    let parts: Vec<String> = list
        .iter()
        .map(|i| match &i.unit {
            Some(u) => format!("{} [{u}]", i.name),
            None => i.name.clone(),
        })
        .collect();
    let _ = writeln!(out, "{what}: {}", parts.join(", "));
}

/// Readable text: the tables, T and V, each equation with its pieces, the integral table.
pub fn render_text(d: &Derived) -> String {
    let s = summary(d);
    let mut out = String::new();
    match &s.description {
        Some(desc) => {
            let _ = writeln!(out, "model {} \"{desc}\"", s.name);
        }
        None => {
            let _ = writeln!(out, "model {}", s.name);
        }
    }
    items(&mut out, "parameters", &s.params);
    items(&mut out, "coordinates", &s.coords);
    items(&mut out, "prescribed", &s.prescribed);
    items(&mut out, "bases", &s.bases);
    items(&mut out, "inputs", &s.inputs);
    let yes = |b: bool| if b { "yes" } else { "no" };
    let _ = writeln!(
        out,
        "mass constant: {}; linear-parametric: {}\n  {}",
        yes(s.mass_constant),
        yes(s.linear_parametric),
        s.form_reason
    );
    let _ = writeln!(out, "\nT = {}\nV = {}", s.kinetic, s.potential);
    for eq in &s.equations {
        let _ = writeln!(out, "\nequation of {}:\n  0 = {}", eq.coord, eq.residual);
        for (label, row) in [
            ("M", &eq.mass),
            ("K0", &eq.k0),
            ("K(t)", &eq.kt),
            ("N", &eq.coupling),
        ] {
            for e in row {
                let _ = writeln!(out, "  {label}[{}] = {}", e.name, e.expr);
            }
        }
        if eq.coriolis != "0" {
            let _ = writeln!(out, "  C = {}", eq.coriolis);
        }
        if eq.forcing != "0" {
            let _ = writeln!(out, "  F = {}", eq.forcing);
        }
    }
    for k in &s.constraints {
        let _ = writeln!(out, "\nconstraint {}:\n  0 = {}", k.name, k.phi);
        for e in &k.jacobian {
            let _ = writeln!(out, "  G[{}] = {}", e.name, e.expr);
        }
        let _ = writeln!(out, "  nu = {}\n  gamma = {}", k.velocity_rhs, k.gamma);
    }
    if !s.integrals.is_empty() {
        let _ = writeln!(out, "\nmodal integrals:");
        for m in &s.integrals {
            let _ = writeln!(out, "  {} = {}", m.name, m.text);
        }
    }
    out
}

/// A LaTeX fragment (`align*` environments): each equation `0 = residual`, its pieces, and
/// the modal-integral table with `\mathcal{I}_k` defined.
pub fn render_latex(d: &Derived) -> String {
    let c = &d.ctx;
    let mut out = String::new();
    let latex_item = |it: &TableEntry| {
        let b = crate::sym::print::latex_ident(&it.base);
        if it.indices.is_empty() {
            b
        } else {
            let idx: Vec<String> = it.indices.iter().map(|i| i.to_string()).collect();
            format!("{b}_{{{}}}", idx.join(","))
        }
    };
    let coord = |k: usize| latex_item(&d.coords[k]);
    let _ = writeln!(
        out,
        "% {}: equations of motion derived by flexdyn-codegen",
        d.name
    );
    for eq in &d.equations {
        let _ = writeln!(out, "\\begin{{align*}}");
        let _ = writeln!(out, "  0 &= {} \\\\", c.latex(eq.residual));
        for (label, row) in [("M", &eq.mass), ("K^{(0)}", &eq.k0), ("K^{(t)}", &eq.kt)] {
            for (j, e) in row.iter().enumerate() {
                if !c.is_zero(*e) {
                    let _ = writeln!(
                        out,
                        "  {label}_{{{},{}}} &= {} \\\\",
                        coord(eq.coord),
                        coord(j),
                        c.latex(*e)
                    );
                }
            }
        }
        for (m, e) in eq.coupling.iter().enumerate() {
            if !c.is_zero(*e) {
                let pn = latex_item(&d.prescribed[m]);
                let _ = writeln!(
                    out,
                    "  N_{{{},{pn}}} &= {} \\\\",
                    coord(eq.coord),
                    c.latex(*e)
                );
            }
        }
        let _ = writeln!(
            out,
            "  C_{{{}}} &= {} \\\\",
            coord(eq.coord),
            c.latex(eq.coriolis)
        );
        let _ = writeln!(
            out,
            "  F_{{{}}} &= {}",
            coord(eq.coord),
            c.latex(eq.forcing)
        );
        let _ = writeln!(out, "\\end{{align*}}");
    }
    for k in &d.constraints {
        let name = crate::sym::print::latex_ident(&k.entry.name);
        let _ = writeln!(out, "\\begin{{align*}}");
        let _ = writeln!(out, "  0 &= {} \\\\", c.latex(k.phi));
        for (j, e) in k.jacobian.iter().enumerate() {
            if !c.is_zero(*e) {
                let _ = writeln!(out, "  G_{{{name},{}}} &= {} \\\\", coord(j), c.latex(*e));
            }
        }
        let _ = writeln!(out, "  \\nu_{{{name}}} &= {} \\\\", c.latex(k.velocity_rhs));
        let _ = writeln!(out, "  \\gamma_{{{name}}} &= {}", c.latex(k.gamma));
        let _ = writeln!(out, "\\end{{align*}}");
    }
    if !d.integrals.is_empty() {
        let _ = writeln!(out, "\\begin{{align*}}");
        let last = d.integrals.len() - 1;
        for (k, m) in d.integrals.iter().enumerate() {
            let mut body: Vec<String> = m
                .factors
                .iter()
                .map(|f| {
                    let b = d
                        .bases
                        .get(f.family as usize)
                        .map(|b| b.name.as_str())
                        .unwrap_or("b");
                    let primes = "'".repeat(f.deriv.min(3) as usize);
                    format!(
                        "{}_{{{}}}{primes}",
                        crate::sym::print::latex_ident(b),
                        f.mode
                    )
                })
                .collect();
            match m.x_power {
                0 => {}
                1 => body.push("x".into()),
                n => body.push(format!("x^{{{n}}}")),
            }
            let sep = if k == last { "" } else { " \\\\" };
            let _ = writeln!(
                out,
                "  \\mathcal{{I}}_{{{}}} &= \\int_{{{}}}^{{{}}} {} \\, dx{sep}",
                k + 1,
                c.latex(m.lo),
                c.latex(m.hi),
                body.join(" ")
            );
        }
        let _ = writeln!(out, "\\end{{align*}}");
    }
    out
}
