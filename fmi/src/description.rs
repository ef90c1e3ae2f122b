//! `modelDescription.xml` (FMI 2.0) of a [`Layout`], and the FMU's GUID.

use std::collections::BTreeMap;
use std::fmt::Write as _;

use flexdyn_runtime::SiUnit;
use flexdyn_runtime::basis::recipe::chain_mode;

use crate::layout::{Causality, Layout, Role, Variable};

/// A stable GUID from bytes (the model source and the drive): FNV-1a over 128 bits, printed
/// in the `{8-4-4-4-12}` form. Not a cryptographic hash — it only needs to change when the
/// model, and so the FMU's interface, changes.
pub fn guid(bytes: &[u8]) -> String {
    const PRIME: u128 = 0x0000_0000_0100_0000_0000_0000_0000_013B;
    let mut h: u128 = 0x6c62_272e_07bb_0142_62b8_2175_6295_c58d;
    for b in bytes {
        h ^= u128::from(*b);
        h = h.wrapping_mul(PRIME);
    }
    let x = format!("{h:032x}");
    format!(
        "{{{}-{}-{}-{}-{}}}",
        &x[0..8],
        &x[8..12],
        &x[12..16],
        &x[16..20],
        &x[20..32]
    )
}

/// Escapes text for an XML attribute.
fn esc(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&apos;"),
            '\n' | '\r' | '\t' => out.push(' '),
            c => out.push(c),
        }
    }
    out
}

/// The shortest text that reads back as exactly `v` (Rust's `{:?}` of an f64 round-trips).
fn num(v: f64) -> String {
    format!("{v:?}")
}

fn base_unit(si: SiUnit) -> String {
    let mut out = String::from("<BaseUnit");
    for (name, e) in [("kg", si.kg), ("m", si.m), ("s", si.s), ("rad", si.rad)] {
        if e != 0 {
            let _ = write!(out, " {name}=\"{e}\"");
        }
    }
    out.push_str("/>");
    out
}

/// Everything the description needs besides the layout.
#[derive(Clone, Debug, PartialEq)]
pub struct DescriptionOptions<'a> {
    /// The GUID ([`guid`]).
    pub guid: &'a str,
    /// Start values of parameters and settings, by variable name.
    pub starts: &'a BTreeMap<String, f64>,
    /// The generation tool, e.g. `flexdyn 0.1.0`.
    pub tool: &'a str,
    /// The default experiment's stop time, if any.
    pub stop_time: Option<f64>,
}

/// The `modelDescription.xml` text.
///
/// # Errors
/// Parameters or settings without a start value: the message lists all of them.
pub fn model_description(layout: &Layout, opts: &DescriptionOptions<'_>) -> Result<String, String> {
    let missing: Vec<&str> = layout
        .needs_start()
        .filter(|v| !opts.starts.contains_key(&v.name))
        .map(|v| v.name.as_str())
        .collect();
    if !missing.is_empty() {
        return Err(format!(
            "no value for parameter(s) {}: give each with `--set NAME=VALUE` or in a `--config` \
             TOML file",
            missing.join(", ")
        ));
    }
    let name = esc(&layout.info.name);
    let mut x = String::new();
    let _ = writeln!(x, r#"<?xml version="1.0" encoding="UTF-8"?>"#);
    let _ = writeln!(
        x,
        r#"<fmiModelDescription fmiVersion="2.0" modelName="{name}" guid="{}" description="{}" generationTool="{}" variableNamingConvention="flat" numberOfEventIndicators="0">"#,
        esc(opts.guid),
        esc(&layout.info.description),
        esc(opts.tool)
    );
    // A closed chain is Co-Simulation only: Model Exchange would hand the importer's
    // integrator the redundant state [q, q̇], which it would let drift off the constraints.
    if !layout.closed() {
        let _ = writeln!(
            x,
            r#"  <ModelExchange modelIdentifier="{name}" canNotUseMemoryManagementFunctions="true" canGetAndSetFMUstate="false" canSerializeFMUstate="false" providesDirectionalDerivative="false"/>"#
        );
    }
    let _ = writeln!(
        x,
        r#"  <CoSimulation modelIdentifier="{name}" canHandleVariableCommunicationStepSize="true" canInterpolateInputs="false" canNotUseMemoryManagementFunctions="true" canGetAndSetFMUstate="false" canSerializeFMUstate="false" providesDirectionalDerivative="false"/>"#
    );
    // Units, by name (the unit as written), each with its SI base units.
    let mut units: BTreeMap<&str, SiUnit> = BTreeMap::new();
    for v in &layout.vars {
        if !v.unit.is_empty() && v.unit != "1" {
            units.entry(v.unit.as_str()).or_insert(v.si);
        }
    }
    if !units.is_empty() {
        let _ = writeln!(x, "  <UnitDefinitions>");
        for (u, si) in &units {
            let _ = writeln!(
                x,
                r#"    <Unit name="{}">{}</Unit>"#,
                esc(u),
                base_unit(*si)
            );
        }
        let _ = writeln!(x, "  </UnitDefinitions>");
    }
    if let Some(stop) = opts.stop_time {
        let _ = writeln!(
            x,
            r#"  <DefaultExperiment startTime="0.0" stopTime="{}"/>"#,
            num(stop)
        );
    }
    let index = |role: Role| layout.vr(role).map(|vr| vr + 1);
    let _ = writeln!(x, "  <ModelVariables>");
    for (vr, v) in layout.vars.iter().enumerate() {
        let dependent = match v.role {
            Role::Q(k) | Role::Qd(k) => !layout.free[k],
            _ => false,
        };
        let (variability, initial) = match v.causality {
            Causality::Parameter => ("tunable", Some("exact")),
            Causality::Input => ("continuous", None),
            // A dependent coordinate's start is the assembly's first guess.
            _ if dependent => ("continuous", Some("approx")),
            _ if v.has_start() => ("continuous", Some("exact")),
            _ => ("continuous", Some("calculated")),
        };
        let mut attrs = format!(
            r#"name="{}" valueReference="{vr}" description="{}" causality="{}" variability="{variability}""#,
            esc(&v.name),
            esc(&v.doc),
            v.causality.name()
        );
        if let Some(i) = initial {
            let _ = write!(attrs, r#" initial="{i}""#);
        }
        let mut real = String::new();
        if !v.unit.is_empty() && v.unit != "1" {
            let _ = write!(real, r#" unit="{}""#, esc(&v.unit));
        }
        match v.role {
            Role::DerQ(k) => {
                let _ = write!(real, r#" derivative="{}""#, index(Role::Q(k)).unwrap_or(0));
            }
            Role::DerQd(k) => {
                let _ = write!(real, r#" derivative="{}""#, index(Role::Qd(k)).unwrap_or(0));
            }
            _ => {}
        }
        if v.has_start() {
            let start = opts.starts.get(&v.name).copied().unwrap_or(0.0);
            let _ = write!(real, r#" start="{}""#, num(start));
        }
        let _ = writeln!(
            x,
            "    <ScalarVariable {attrs}>\n      <Real{real}/>\n    </ScalarVariable>"
        );
    }
    let _ = writeln!(x, "  </ModelVariables>");

    // Dependencies. At continuous time the knowns are the states and the inputs; at
    // initialization also the parameters and settings.
    let states: Vec<usize> = (0..layout.vars.len())
        .filter(|&i| matches!(layout.vars[i].role, Role::Q(_) | Role::Qd(_)))
        .map(|i| i + 1)
        .collect();
    let inputs: Vec<usize> = (0..layout.vars.len())
        .filter(|&i| {
            matches!(
                layout.vars[i].role,
                Role::Input { .. } | Role::ModelInput(_)
            )
        })
        .map(|i| i + 1)
        .collect();
    let params: Vec<usize> = (0..layout.vars.len())
        .filter(|&i| layout.vars[i].causality == Causality::Parameter)
        .map(|i| i + 1)
        .collect();
    let continuous = |v: &Variable| -> Vec<usize> {
        match v.role {
            Role::Q(k) => vec![index(Role::Q(k)).unwrap_or(0)],
            Role::DerQ(k) => vec![index(Role::Qd(k)).unwrap_or(0)],
            Role::Deflection { chain, .. } => layout
                .info
                .coords
                .iter()
                .enumerate()
                .filter(|(_, c)| chain_mode(&c.name).is_some_and(|(i, _)| i == chain))
                .filter_map(|(k, _)| index(Role::Q(k)))
                .collect(),
            _ => {
                let mut all = states.clone();
                all.extend(&inputs);
                all.sort_unstable();
                all
            }
        }
    };
    let list = |deps: &[usize]| {
        deps.iter()
            .map(usize::to_string)
            .collect::<Vec<_>>()
            .join(" ")
    };
    let _ = writeln!(x, "  <ModelStructure>");
    let outputs: Vec<usize> = (0..layout.vars.len())
        .filter(|&i| layout.vars[i].causality == Causality::Output)
        .collect();
    if !outputs.is_empty() {
        let _ = writeln!(x, "    <Outputs>");
        for &i in &outputs {
            let deps = continuous(&layout.vars[i]);
            let _ = writeln!(
                x,
                r#"      <Unknown index="{}" dependencies="{}"/>"#,
                i + 1,
                list(&deps)
            );
        }
        let _ = writeln!(x, "    </Outputs>");
    }
    let derivatives: Vec<usize> = (0..layout.vars.len())
        .filter(|&i| matches!(layout.vars[i].role, Role::DerQ(_) | Role::DerQd(_)))
        .collect();
    if !derivatives.is_empty() {
        let _ = writeln!(x, "    <Derivatives>");
        for &i in &derivatives {
            let deps = continuous(&layout.vars[i]);
            let _ = writeln!(
                x,
                r#"      <Unknown index="{}" dependencies="{}"/>"#,
                i + 1,
                list(&deps)
            );
        }
        let _ = writeln!(x, "    </Derivatives>");
    }
    // Initial unknowns: the calculated outputs and the derivatives, and a closed chain's
    // dependent coordinates and rates (initial="approx"), in index order.
    let dependent = |i: usize| match layout.vars[i].role {
        Role::Q(k) | Role::Qd(k) => !layout.free[k],
        _ => false,
    };
    let initial: Vec<usize> = (0..layout.vars.len())
        .filter(|&i| {
            let v = &layout.vars[i];
            dependent(i)
                || (!v.has_start()
                    && (v.causality == Causality::Output || derivatives.contains(&i)))
        })
        .collect();
    // After the assembly of a closed chain, everything follows from the independent
    // coordinates and rates (and the inputs and parameters).
    let assembled: Vec<usize> = states
        .iter()
        .copied()
        .filter(|&i| !dependent(i - 1))
        .chain(inputs.iter().copied())
        .collect();
    if !initial.is_empty() {
        let _ = writeln!(x, "    <InitialUnknowns>");
        for &i in &initial {
            let mut deps = if layout.closed() {
                assembled.clone()
            } else {
                continuous(&layout.vars[i])
            };
            deps.extend(&params);
            deps.sort_unstable();
            deps.dedup();
            let _ = writeln!(
                x,
                r#"      <Unknown index="{}" dependencies="{}"/>"#,
                i + 1,
                list(&deps)
            );
        }
        let _ = writeln!(x, "    </InitialUnknowns>");
    }
    let _ = writeln!(x, "  </ModelStructure>");
    let _ = writeln!(x, "</fmiModelDescription>");
    Ok(x)
}

/// The file under `resources/` that holds the start values the binary starts from (so that
/// one binary serves every parameter set: `--set` changes only this file and the
/// description).
pub const START_VALUES: &str = "start_values.txt";

/// The start values of every variable that has one, by value reference: one line
/// `valueReference<TAB>value<TAB>name` each (values printed to round-trip exactly).
pub fn start_values_text(layout: &Layout, starts: &BTreeMap<String, f64>) -> String {
    let mut out = String::from("# valueReference\tstart\tname (written by flexdyn fmu)\n");
    for (vr, v) in layout.vars.iter().enumerate() {
        if v.has_start() {
            let start = starts.get(&v.name).copied().unwrap_or(0.0);
            let _ = writeln!(out, "{vr}\t{}\t{}", num(start), v.name);
        }
    }
    out
}

/// Reads [`start_values_text`] back into one value per variable (0 where none).
///
/// # Errors
/// A malformed line, or a name that does not match the layout (a file from another FMU).
pub fn parse_start_values(text: &str, layout: &Layout) -> Result<Vec<f64>, String> {
    let mut values = vec![0.0; layout.vars.len()];
    for (n, line) in text.lines().enumerate() {
        if line.starts_with('#') || line.trim().is_empty() {
            continue;
        }
        let bad = || format!("line {}: `{line}` is not `vr<TAB>value<TAB>name`", n + 1);
        let mut parts = line.split('\t');
        let (Some(vr), Some(value), Some(name)) = (parts.next(), parts.next(), parts.next()) else {
            return Err(bad());
        };
        let vr: usize = vr.parse().map_err(|_| bad())?;
        let value: f64 = value.parse().map_err(|_| bad())?;
        match layout.vars.get(vr) {
            Some(v) if v.name == name && v.has_start() => values[vr] = value,
            _ => {
                return Err(format!(
                    "line {}: value reference {vr} is not `{name}` in this FMU",
                    n + 1
                ));
            }
        }
    }
    Ok(values)
}

/// The local path of a `file:` URI (`file:///a/b%20c`, `file://localhost/a`, `file:/a`), as
/// importers pass `fmuResourceLocation`.
pub fn path_of_uri(uri: &str) -> Option<std::path::PathBuf> {
    let rest = uri.strip_prefix("file:")?;
    let rest = rest
        .strip_prefix("//localhost")
        .or_else(|| rest.strip_prefix("//"))
        .unwrap_or(rest);
    let bytes = rest.as_bytes();
    let mut out = Vec::with_capacity(bytes.len());
    let mut i = 0;
    while i < bytes.len() {
        if bytes[i] == b'%' && i + 2 < bytes.len() {
            let hex = std::str::from_utf8(&bytes[i + 1..i + 3]).ok()?;
            out.push(u8::from_str_radix(hex, 16).ok()?);
            i += 3;
        } else {
            out.push(bytes[i]);
            i += 1;
        }
    }
    let path = String::from_utf8(out).ok()?;
    // Windows: file:///C:/x → C:/x.
    let path = match path.as_bytes() {
        [b'/', _, b':', ..] => path[1..].to_string(),
        _ => path,
    };
    Some(std::path::PathBuf::from(path))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn file_uris_decode() {
        assert_eq!(
            path_of_uri("file:///tmp/a%20b/resources"),
            Some("/tmp/a b/resources".into())
        );
        assert_eq!(path_of_uri("file://localhost/x"), Some("/x".into()));
        assert_eq!(path_of_uri("file:/x/"), Some("/x/".into()));
        assert_eq!(path_of_uri("http://x"), None);
    }

    #[test]
    fn guid_is_stable_and_distinguishes() {
        assert_eq!(guid(b"model a"), guid(b"model a"));
        assert_ne!(guid(b"model a"), guid(b"model b"));
        assert_eq!(guid(b"").len(), 38);
    }
}
