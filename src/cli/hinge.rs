//! `flexdyn hinge`: the stiffness of a circular flexure hinge by every formula flexdyn has.
//!
//! Defaults are the paper's Table 2 (t = 0.5 mm, R = 3 mm, b = 3 mm, E = 7.1e10 Pa, and
//! H = 3 mm for `--notch truncated`); see `docs/cli/hinge.md`.

use flexdyn::app::config;
use flexdyn::input;
use flexdyn_runtime::hinge::{CircularHinge, HingeError, HingeReport, Notch};
use serde::Serialize;

/// Options of `flexdyn hinge`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Override a parameter, in SI units: t (neck thickness, m), R (notch radius, m),
    /// b (width, m), E (Young's modulus, Pa), H (block height, m; --notch truncated only).
    /// Repeatable; the last value given for a name wins.
    #[arg(long = "set", value_name = "NAME=VALUE")]
    set: Vec<String>,
    /// Notch shape: `full` is the whole semicircle (block height t + 2R, γ = 1 + t/(2R));
    /// `truncated` cuts it where the thickness reaches H (γ = H/(2R)).
    #[arg(long, value_enum, default_value_t = NotchShape::Full)]
    notch: NotchShape,
    /// Print JSON (SI units: k_theta in N·m/rad, k_x in N/m) instead of a table.
    #[arg(long)]
    json: bool,
}

/// The `--notch` choices.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
enum NotchShape {
    /// The full semicircular notch.
    Full,
    /// The notch truncated at the block height H.
    Truncated,
}

/// The parameters `--set` accepts: name, meaning, unit, and the configuration key whose range
/// it shares (the hinge is cut from the link's material, so `E` is `link.E`).
const PARAMETERS: [(&str, &str, &str, &str); 5] = [
    ("t", "neck thickness", "m", "hinge.t"),
    ("R", "notch radius", "m", "hinge.R"),
    ("b", "hinge width", "m", "hinge.b"),
    ("E", "Young's modulus", "Pa", "link.E"),
    ("H", "block height (truncated notch only)", "m", "hinge.H"),
];

/// Words a user might type instead of a parameter's name, for suggestions.
const ALIASES: [(&str, &str); 10] = [
    ("thickness", "t"),
    ("neck", "t"),
    ("radius", "R"),
    ("r", "R"),
    ("width", "b"),
    ("modulus", "E"),
    ("young", "E"),
    ("height", "H"),
    ("block", "H"),
    ("h", "H"),
];

/// What can go wrong on the command line of `flexdyn hinge`.
#[derive(Debug, thiserror::Error, miette::Diagnostic)]
enum CliError {
    /// `--set` that is not NAME=VALUE.
    #[error(transparent)]
    #[diagnostic(help("the names are t, R, b, E and H"))]
    Malformed(#[from] flexdyn::input::AssignmentError),
    /// A name that is not one of t, R, b, E, H.
    #[error("`--set {name}=…`: there is no hinge parameter `{name}`")]
    #[diagnostic(help("{suggestion}"))]
    UnknownName { name: String, suggestion: String },
    /// A value that does not parse as a number.
    #[error("{cause}")]
    #[diagnostic(help("{name} is the {meaning} in {unit}: a finite number, e.g. {name}=3e-3"))]
    NotANumber {
        cause: flexdyn::input::NumberError,
        name: &'static str,
        meaning: &'static str,
        unit: &'static str,
    },
    /// A value outside the range every command shares (`flexdyn::app::config::SPECS`).
    #[error(transparent)]
    Range(#[from] flexdyn::app::AppError),
    /// A result that overflowed (extreme but valid parameters).
    #[error(
        "{quantity} is {value}: the parameters {} it",
        if *value == 0.0 { "underflow" } else { "overflow" }
    )]
    #[diagnostic(help("t, R and b are lengths in metres and E a modulus in Pa"))]
    NotFinite { quantity: &'static str, value: f64 },
    /// H given without `--notch truncated`.
    #[error("`--set H=…` sets the block height, which only the truncated notch uses")]
    #[diagnostic(help("add `--notch truncated`, or drop `--set H`"))]
    HeightWithoutTruncation,
    /// A parameter out of range, as the runtime reports it.
    #[error(transparent)]
    #[diagnostic(help("t, R, b and E must be finite and positive; H must satisfy t < H ≤ t + 2R"))]
    Hinge(#[from] HingeError),
    /// The JSON writer failed (it does not for finite numbers).
    #[error("could not write the JSON output: {0}")]
    Json(#[from] serde_json::Error),
}

/// The JSON document: every formula's stiffness, SI units.
#[derive(Debug, Serialize)]
struct Json {
    k_theta: KTheta,
    k_x: KX,
}

#[derive(Debug, Serialize)]
struct KTheta {
    lobontiu: f64,
    paros_weisbord: f64,
    paros_weisbord_simplified: f64,
    exact: f64,
}

#[derive(Debug, Serialize)]
struct KX {
    lobontiu: f64,
    paros_weisbord: f64,
    exact: f64,
}

/// The hinge and notch a command line describes.
fn configure(args: &Args) -> Result<(CircularHinge, Notch), CliError> {
    let mut hinge = CircularHinge::TABLE_2;
    let mut height = None;
    for given in &args.set {
        let (name, value) = input::split_assignment(given, "t=0.4e-3")?;
        let &(name, meaning, unit, key) =
            PARAMETERS
                .iter()
                .find(|p| p.0 == name)
                .ok_or_else(|| CliError::UnknownName {
                    name: input::shown(name),
                    suggestion: suggest(name),
                })?;
        let value =
            input::parse_number(&format!("the value of {name}"), value).map_err(|cause| {
                CliError::NotANumber {
                    cause,
                    name,
                    meaning,
                    unit,
                }
            })?;
        if let Some(spec) = config::spec(key) {
            config::check_range(spec, value)?;
        }
        match name {
            "t" => hinge.t = value,
            "R" => hinge.radius = value,
            "b" => hinge.width = value,
            "E" => hinge.modulus = value,
            _ => height = Some(value),
        }
    }
    hinge.validate()?;
    let notch = match args.notch {
        NotchShape::Full if height.is_some() => return Err(CliError::HeightWithoutTruncation),
        NotchShape::Full => Notch::Full,
        NotchShape::Truncated => Notch::Truncated {
            block_height: height.unwrap_or(CircularHinge::TABLE_2_BLOCK_HEIGHT),
        },
    };
    hinge.gamma(notch)?;
    Ok((hinge, notch))
}

/// "did you mean …" for an unknown `--set` name: the closest name or alias.
fn suggest(name: &str) -> String {
    let words = PARAMETERS
        .iter()
        .map(|p| p.0)
        .chain(ALIASES.iter().map(|a| a.0));
    let target =
        input::nearest(name, words).map(|w| ALIASES.iter().find(|a| a.0 == w).map_or(w, |a| a.1));
    match PARAMETERS.iter().find(|p| Some(p.0) == target) {
        Some((target, meaning, unit, _)) => format!(
            "did you mean `{target}` ({meaning}, {unit})? Names are case-sensitive: t, R, b, E, H"
        ),
        None => "the names are t (neck thickness), R (notch radius), b (width), E (Young's \
                 modulus) and H (block height), case-sensitive"
            .to_string(),
    }
}

/// The text `flexdyn hinge` prints for a command line.
fn render(args: &Args) -> Result<String, CliError> {
    let (hinge, notch) = configure(args)?;
    let report = hinge.report(notch)?;
    for (quantity, value) in [
        ("γ", report.gamma),
        ("the notch length", report.notch_length),
        ("k_θ by Lobontiu's formula", report.lobontiu.k_theta),
        ("k_x by Lobontiu's formula", report.lobontiu.k_x),
        ("k_θ by Paros–Weisbord", report.paros_weisbord.k_theta),
        ("k_x by Paros–Weisbord", report.paros_weisbord.k_x),
        (
            "k_θ by simplified Paros–Weisbord",
            report.paros_weisbord_simplified_k_theta,
        ),
        ("k_θ by the exact integrals", report.exact.k_theta),
        ("k_x by the exact integrals", report.exact.k_x),
    ] {
        // A stiffness of exactly 0 is an underflow: every term of the formulas is positive.
        if !value.is_finite() || value == 0.0 {
            return Err(CliError::NotFinite { quantity, value });
        }
    }
    if args.json {
        let json = Json {
            k_theta: KTheta {
                lobontiu: report.lobontiu.k_theta,
                paros_weisbord: report.paros_weisbord.k_theta,
                paros_weisbord_simplified: report.paros_weisbord_simplified_k_theta,
                exact: report.exact.k_theta,
            },
            k_x: KX {
                lobontiu: report.lobontiu.k_x,
                paros_weisbord: report.paros_weisbord.k_x,
                exact: report.exact.k_x,
            },
        };
        return Ok(serde_json::to_string_pretty(&json)? + "\n");
    }
    Ok(table(&hinge, notch, &report))
}

fn table(hinge: &CircularHinge, notch: Notch, r: &HingeReport) -> String {
    let notch_text = match notch {
        Notch::Full => format!(
            "full notch (block height t + 2R = {:.4e} m, γ = 1 + β = {:.6})",
            hinge.t + 2.0 * hinge.radius,
            r.gamma
        ),
        Notch::Truncated { block_height } => format!(
            "notch truncated at block height H = {block_height:.4e} m (γ = H/(2R) = {:.6})",
            r.gamma
        ),
    };
    let mut out = String::new();
    out += &format!(
        "Circular flexure hinge: t = {:.4e} m, R = {:.4e} m, b = {:.4e} m, E = {:.4e} Pa\n",
        hinge.t, hinge.radius, hinge.width, hinge.modulus
    );
    out += &format!(
        "{notch_text}, notch length {:.6e} m, β = t/(2R) = {:.6}\n\n",
        r.notch_length,
        hinge.beta()
    );
    out += &format!(
        "{:<44}{:>18}{:>18}\n",
        "formula", "k_θ [N·m/rad]", "k_x [N/m]"
    );
    let row = |name: &str, k_theta: f64, k_x: Option<f64>| {
        let kx = k_x.map_or_else(|| "—".to_string(), |v| format!("{v:.9e}"));
        format!("{name:<44}{:>18}{kx:>18}\n", format!("{k_theta:.9e}"))
    };
    out += &row(
        "Lobontiu (A.1, A.2 corrected; full notch)",
        r.lobontiu.k_theta,
        Some(r.lobontiu.k_x),
    );
    out += &row(
        "Paros–Weisbord (A.3, β = t/(2R))",
        r.paros_weisbord.k_theta,
        Some(r.paros_weisbord.k_x),
    );
    out += &row(
        "Paros–Weisbord simplified (full notch)",
        r.paros_weisbord_simplified_k_theta,
        None,
    );
    out += &row(
        "exact integrals (adaptive Gauss–Kronrod)",
        r.exact.k_theta,
        Some(r.exact.k_x),
    );
    out
}

/// Runs `flexdyn hinge`.
pub fn run(args: Args) -> miette::Result<()> {
    let text = render(&args)?;
    flexdyn::output::print(text)?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::Parser;

    #[derive(Debug, Parser)]
    struct Cli {
        #[command(flatten)]
        args: Args,
    }

    fn args(line: &[&str]) -> Args {
        let argv = std::iter::once("hinge").chain(line.iter().copied());
        Cli::try_parse_from(argv).expect("valid command line").args
    }

    fn json(line: &[&str]) -> serde_json::Value {
        let mut line = line.to_vec();
        line.push("--json");
        let text = render(&args(&line)).expect("renders");
        serde_json::from_str(&text).expect("valid JSON")
    }

    fn rel(a: f64, b: f64) -> f64 {
        ((a - b) / b).abs()
    }

    /// The JSON has exactly the documented keys, and its numbers are the runtime's.
    #[test]
    fn json_shape_and_values() {
        let v = json(&[]);
        let keys = |v: &serde_json::Value| {
            let mut k: Vec<String> = v.as_object().unwrap().keys().cloned().collect();
            k.sort();
            k
        };
        assert_eq!(keys(&v), ["k_theta", "k_x"]);
        assert_eq!(
            keys(&v["k_theta"]),
            [
                "exact",
                "lobontiu",
                "paros_weisbord",
                "paros_weisbord_simplified"
            ]
        );
        assert_eq!(keys(&v["k_x"]), ["exact", "lobontiu", "paros_weisbord"]);
        let r = CircularHinge::TABLE_2.report(Notch::Full).unwrap();
        // serde_json's default float parser may be one ulp off; the writer is exact.
        assert!(rel(v["k_theta"]["exact"].as_f64().unwrap(), r.exact.k_theta) < 1e-15);
        assert!(rel(v["k_x"]["lobontiu"].as_f64().unwrap(), r.lobontiu.k_x) < 1e-15);
        // The formulas agree with each other (the independent check is in the runtime tests).
        let kt = v["k_theta"]["lobontiu"].as_f64().unwrap();
        assert!(rel(kt, v["k_theta"]["exact"].as_f64().unwrap()) < 1e-10);
        assert!(rel(kt, 1.5712945756) < 1e-9, "Table 2 k_θ = {kt}");
    }

    /// `--set` overrides reach the computation; the truncated notch uses H.
    #[test]
    fn set_and_notch() {
        let v = json(&["--set", "t=1e-3", "--set", "E = 2e11", "--set", "t=0.6e-3"]);
        let h = CircularHinge::new(0.6e-3, 3e-3, 3e-3, 2e11).unwrap();
        assert_eq!(
            v["k_x"]["exact"].as_f64().unwrap(),
            h.exact(Notch::Full).unwrap().k_x
        );
        let v = json(&["--notch", "truncated", "--set", "H=4e-3"]);
        let notch = Notch::Truncated { block_height: 4e-3 };
        let expected = CircularHinge::TABLE_2.exact(notch).unwrap();
        assert!(rel(v["k_theta"]["exact"].as_f64().unwrap(), expected.k_theta) < 1e-15);
        // Truncated default H = 3 mm: k_x about 5 % above the full notch's.
        let full = json(&[])["k_x"]["exact"].as_f64().unwrap();
        let cut = json(&["--notch", "truncated"])["k_x"]["exact"]
            .as_f64()
            .unwrap();
        assert!((0.04..0.06).contains(&(cut / full - 1.0)));
    }

    #[test]
    fn table_lists_every_formula() {
        let text = render(&args(&[])).unwrap();
        for needle in [
            "Lobontiu",
            "Paros–Weisbord (A.3",
            "simplified",
            "exact",
            "γ = 1 + β",
        ] {
            assert!(text.contains(needle), "missing {needle}:\n{text}");
        }
        assert!(text.contains(&format!(
            "{:.9e}",
            CircularHinge::TABLE_2.lobontiu().unwrap().k_x
        )));
    }

    /// Each bad command line gives its own error, naming what to fix.
    #[test]
    fn errors() {
        let check = |line: &[&str], message: &str, help: &str| {
            let err = render(&args(line)).unwrap_err();
            let text = err.to_string();
            assert!(
                text.contains(message),
                "{line:?}: `{text}` lacks `{message}`"
            );
            let h = miette::Diagnostic::help(&err)
                .map(|h| h.to_string())
                .unwrap_or_default();
            assert!(h.contains(help), "{line:?}: help `{h}` lacks `{help}`");
        };
        check(
            &["--set", "t"],
            "not of the form NAME=VALUE",
            "the names are",
        );
        check(
            &["--set", "r=1e-3"],
            "no hinge parameter `r`",
            "did you mean `R`",
        );
        check(
            &["--set", "radius=1"],
            "no hinge parameter",
            "`R` (notch radius",
        );
        check(
            &["--set", "width=1"],
            "no hinge parameter",
            "`b` (hinge width",
        );
        check(&["--set", "e=7e10"], "no hinge parameter", "`E`");
        check(
            &["--set", "thick=1"],
            "no hinge parameter",
            "`t` (neck thickness",
        );
        check(
            &["--set", "b=abc"],
            "the value of b is `abc`",
            "hinge width in m",
        );
        // The ranges are the configuration's, for every command.
        check(
            &["--set", "t=0"],
            "`hinge.t` = 0 m is out of range (0, 0.1]",
            "",
        );
        check(
            &["--set", "R=-1e-3"],
            "`hinge.R` = -0.001 m is out of range",
            "",
        );
        check(
            &["--set", "R=1"],
            "`hinge.R` = 1 m is out of range (0, 0.1]",
            "",
        );
        check(&["--set", "E=inf"], "the value of E is `inf`", "");
        check(&["--set", "b=NaN"], "not a finite number", "");
        // Valid ranges, but the stiffness overflows: an error, not `inf` with exit 0.
        check(
            &["--set", "R=1e-310"],
            "formula is inf: the parameters overflow",
            "",
        );
        check(
            &["--set", "E=1e-300"],
            "formula is 0: the parameters underflow",
            "",
        );
        check(
            &["--set", "H=1e-3"],
            "only the truncated notch",
            "--notch truncated",
        );
        check(
            &["--notch", "truncated", "--set", "H=1e-4"],
            "H = 0.0001 is invalid",
            "t < H",
        );
        check(
            &["--notch", "truncated", "--set", "H=7e-3"],
            "t < H ≤ t + 2R",
            "",
        );
    }

    #[test]
    fn unknown_notch_is_rejected_by_clap() {
        let argv = ["hinge", "--notch", "half"];
        assert!(Cli::try_parse_from(argv).is_err());
    }
}
