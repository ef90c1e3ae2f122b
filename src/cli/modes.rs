//! `flexdyn modes`: natural frequencies of a clamped–clamped link.
//!
//! Prints, for the paper's Table 1 link unless overridden with `--set`, each mode's frequency
//! parameter `p_j` (`p² = ρAω²L⁴/(EI)`, docs/errata.md §3.14; `p = (β_jL)²` for Euler–Bernoulli),
//! `ω_j` in rad/s and `f_j = ω_j/2π` in Hz. See `docs/cli/modes.md`.

use flexdyn::app::config;
use flexdyn::input;
use flexdyn::output::readable;
use flexdyn_runtime::basis::{
    BasisError, FrequencyEquation, LinkProperties, PARAMETER_NAMES, Theory, euler_bernoulli_beta_l,
    timoshenko_p_roots,
};
use miette::{Diagnostic, Result};
use serde::Serialize;

/// The help of a bad value.
const PARAMETER_RANGE_HELP: &str = "a number in SI units (e.g. G=2.6e10); the ranges are \
     those of `flexdyn simulate --set link.NAME`";

/// Largest `--count` accepted: far beyond any model's needs, small enough to answer at once.
const MAX_COUNT: usize = 1000;

/// The beam theory to solve.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum TheoryArg {
    /// Timoshenko beam: shear deformation and rotary inertia (full frequency equation).
    Timoshenko,
    /// Euler–Bernoulli beam: β_jL roots of cos βL cosh βL = 1.
    EulerBernoulli,
}

impl From<TheoryArg> for Theory {
    fn from(t: TheoryArg) -> Self {
        match t {
            TheoryArg::Timoshenko => Theory::Timoshenko,
            TheoryArg::EulerBernoulli => Theory::EulerBernoulli,
        }
    }
}

/// Options of `flexdyn modes`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Beam theory.
    #[arg(long, value_enum, default_value_t = TheoryArg::Timoshenko)]
    pub theory: TheoryArg,
    /// Solve the paper's printed frequency equation (3.15), i.e. the truncated model (B.3)
    /// without the ω⁴ term, instead of the full Timoshenko equation (Timoshenko only).
    #[arg(long)]
    pub truncated: bool,
    /// Number of modes to print.
    #[arg(long, default_value_t = 5)]
    pub count: usize,
    /// Override a link parameter of Table 1, in SI units: L, E, G, K, A, I or rho
    /// (for example `--set G=2.6e10`). May be repeated.
    #[arg(long = "set", value_name = "NAME=VALUE")]
    pub set: Vec<String>,
    /// Print JSON instead of a table.
    #[arg(long)]
    pub json: bool,
}

/// What can go wrong in `flexdyn modes`.
#[derive(Debug, thiserror::Error, Diagnostic)]
pub enum ModesError {
    /// `--set` that is not NAME=VALUE.
    #[error(transparent)]
    #[diagnostic(help("the names are L, E, G, K, A, I, rho"))]
    Malformed(#[from] flexdyn::input::AssignmentError),
    /// `--set` with a name that is not a link parameter.
    #[error("unknown link parameter `{name}` in `--set`")]
    #[diagnostic(help("{help}"))]
    UnknownName {
        /// The name given.
        name: String,
        /// A suggestion, or the list of names.
        help: String,
    },
    /// `--set` with a value that is not a number.
    #[error(transparent)]
    #[diagnostic(help("{PARAMETER_RANGE_HELP}"))]
    NotANumber(#[from] flexdyn::input::NumberError),
    /// A value outside the range every command shares (`flexdyn::app::config::SPECS`).
    #[error(transparent)]
    Range(#[from] flexdyn::app::AppError),
    /// A frequency that overflowed to infinity or underflowed to zero (an extreme parameter
    /// value).
    #[error(
        "{} is {value}: the parameters {} it (check L, E, I, A, rho)",
        if *mode == 0 { "the second-spectrum cut-off ω_c".to_string() } else { format!("ω of mode {mode}") },
        if *value == 0.0 { "underflow" } else { "overflow" }
    )]
    NotFinite {
        /// The mode, from 1.
        mode: usize,
        /// The value computed.
        value: f64,
    },
    /// `--count` out of range.
    #[error("--count {count} is out of range: it must be in 1..={MAX_COUNT}")]
    Count {
        /// The count given.
        count: usize,
    },
    /// `--truncated` with the Euler–Bernoulli theory.
    #[error("--truncated applies to --theory timoshenko only")]
    TruncatedEulerBernoulli,
    /// A basis error (out-of-range parameter, failed root scan).
    #[error(transparent)]
    Basis(#[from] BasisError),
}

/// One line of the output.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ModeRow {
    /// Mode number, from 1.
    pub j: usize,
    /// Frequency parameter `p_j`.
    pub p: f64,
    /// Natural frequency, rad/s.
    pub omega_rad_s: f64,
    /// Natural frequency, Hz.
    pub freq_hz: f64,
}

/// The whole output; serialises to the documented JSON shape.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ModesReport {
    /// `"timoshenko"` or `"euler-bernoulli"`.
    pub theory: &'static str,
    /// One entry per mode.
    pub modes: Vec<ModeRow>,
}

/// Table 1's link with every `--set NAME=VALUE` applied, in order.
pub fn link_from_sets(sets: &[String]) -> Result<LinkProperties, ModesError> {
    let mut link = LinkProperties::table1();
    for s in sets {
        let (name, value) = input::split_assignment(s, "G=2.6e10")?;
        if !PARAMETER_NAMES.contains(&name) {
            return Err(ModesError::UnknownName {
                name: input::shown(name),
                help: suggestion(name),
            });
        }
        let v = input::parse_number(&format!("the value of {name}"), value)?;
        // The same range as `simulate --set link.<name>`.
        if let Some(spec) = config::spec(&format!("link.{name}")) {
            config::check_range(spec, v)?;
        }
        link.set(name, v)?;
    }
    Ok(link)
}

/// "did you mean …?", else the list of names.
fn suggestion(name: &str) -> String {
    match input::nearest(name, PARAMETER_NAMES) {
        Some(n) => format!("did you mean `{n}`? The names are L, E, G, K, A, I, rho"),
        None => "the names are L, E, G, K, A, I, rho".to_string(),
    }
}

/// Computes the report for parsed arguments.
pub fn compute(args: &Args) -> Result<ModesReport, ModesError> {
    if args.count == 0 || args.count > MAX_COUNT {
        return Err(ModesError::Count { count: args.count });
    }
    let link = link_from_sets(&args.set)?;
    let theory: Theory = args.theory.into();
    let p = match theory {
        Theory::Timoshenko => {
            let eq = if args.truncated {
                FrequencyEquation::Truncated
            } else {
                FrequencyEquation::Full
            };
            timoshenko_p_roots(&link, args.count, eq)?
        }
        Theory::EulerBernoulli => {
            if args.truncated {
                return Err(ModesError::TruncatedEulerBernoulli);
            }
            link.validate()?;
            euler_bernoulli_beta_l(args.count)
                .into_iter()
                .map(|l| l * l)
                .collect()
        }
    };
    if theory == Theory::Timoshenko && !link.cutoff_omega().is_finite() {
        return Err(ModesError::NotFinite {
            mode: 0,
            value: link.cutoff_omega(),
        });
    }
    let mut modes = Vec::new();
    for (i, &p) in p.iter().enumerate() {
        let omega = link.omega_from_p(p);
        if !omega.is_finite() || omega == 0.0 {
            return Err(ModesError::NotFinite {
                mode: i + 1,
                value: omega,
            });
        }
        modes.push(ModeRow {
            j: i + 1,
            p,
            omega_rad_s: omega,
            freq_hz: omega / (2.0 * std::f64::consts::PI),
        });
    }
    Ok(ModesReport {
        theory: theory.name(),
        modes,
    })
}

/// `v` with `digits` decimals when moderate, else in scientific form with as many.
fn fixed(v: f64, digits: usize) -> String {
    if v == 0.0 || (1e-3..1e9).contains(&v.abs()) {
        format!("{v:.digits$}")
    } else {
        format!("{v:.digits$e}")
    }
}

/// The human-readable table.
pub fn render_text(args: &Args, report: &ModesReport) -> Result<String, ModesError> {
    let link = link_from_sets(&args.set)?;
    let equation = match (args.theory, args.truncated) {
        (TheoryArg::EulerBernoulli, _) => "Euler–Bernoulli",
        (TheoryArg::Timoshenko, false) => "Timoshenko, full frequency equation",
        (TheoryArg::Timoshenko, true) => "Timoshenko, truncated equation (3.15)",
    };
    // Euler–Bernoulli uses neither shear (G, K) nor the second spectrum.
    let mut out = match args.theory {
        TheoryArg::EulerBernoulli => format!(
            "clamped–clamped link ({equation})\n\
             L = {} m, E = {:e} Pa, A = {:e} m², I = {:e} m⁴, rho = {} kg/m³\n\
             p = (βL)² with cos βL cosh βL = 1; p² = ρAω²L⁴/(EI)\n\n",
            readable(link.length),
            link.youngs_modulus,
            link.area,
            link.second_moment,
            readable(link.density),
        ),
        TheoryArg::Timoshenko => format!(
            "clamped–clamped link ({equation})\n\
             L = {} m, E = {:e} Pa, G = {:e} Pa, K = {}, A = {:e} m², I = {:e} m⁴, rho = {} kg/m³\n\
             p² = ρAω²L⁴/(EI); second-spectrum cut-off ω_c = {:.6e} rad/s\n\n",
            readable(link.length),
            link.youngs_modulus,
            link.shear_modulus,
            readable(link.shear_coefficient),
            link.area,
            link.second_moment,
            readable(link.density),
            link.cutoff_omega(),
        ),
    };
    out.push_str(&format!(
        "{:>4}  {:>16}  {:>18}  {:>16}\n",
        "j", "p", "omega (rad/s)", "f (Hz)"
    ));
    for m in &report.modes {
        out.push_str(&format!(
            "{:>4}  {:>16}  {:>18}  {:>16}\n",
            m.j,
            fixed(m.p, 10),
            fixed(m.omega_rad_s, 6),
            fixed(m.freq_hz, 6)
        ));
    }
    Ok(out)
}

/// Runs `flexdyn modes`.
pub fn run(args: Args) -> Result<()> {
    let report = compute(&args)?;
    let text = if args.json {
        serde_json::to_string_pretty(&report)
            .map_err(|e| miette::miette!("could not write JSON: {e}"))?
            + "\n"
    } else {
        render_text(&args, &report)?
    };
    flexdyn::output::print(text)?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn args(line: &[&str]) -> Args {
        use clap::Parser;
        #[derive(clap::Parser)]
        struct Wrap {
            #[command(flatten)]
            a: Args,
        }
        let mut v = vec!["modes"];
        v.extend_from_slice(line);
        Wrap::parse_from(v).a
    }

    fn err(line: &[&str]) -> String {
        compute(&args(line)).unwrap_err().to_string()
    }

    fn help(line: &[&str]) -> String {
        compute(&args(line))
            .unwrap_err()
            .help()
            .map(|h| h.to_string())
            .unwrap_or_default()
    }

    #[test]
    fn default_is_timoshenko_table1_full() {
        let r = compute(&args(&[])).unwrap();
        assert_eq!(r.theory, "timoshenko");
        assert_eq!(r.modes.len(), 5);
        let p = timoshenko_p_roots(&LinkProperties::table1(), 5, FrequencyEquation::Full).unwrap();
        for (m, p) in r.modes.iter().zip(&p) {
            assert_eq!(m.p, *p);
            let link = LinkProperties::table1();
            let omega = p * (link.ei() / link.rho_a()).sqrt() / link.length.powi(2);
            assert!((m.omega_rad_s - omega).abs() < 1e-12 * omega);
            assert!((m.freq_hz * 2.0 * std::f64::consts::PI - omega).abs() < 1e-9 * omega);
        }
        assert_eq!(r.modes[0].j, 1);
    }

    #[test]
    fn euler_bernoulli_p_is_beta_l_squared() {
        let r = compute(&args(&["--theory", "euler-bernoulli", "--count", "3"])).unwrap();
        assert_eq!(r.theory, "euler-bernoulli");
        for (m, bl) in r.modes.iter().zip([4.730040745, 7.853204624, 10.99560784]) {
            assert!((m.p.sqrt() - bl).abs() < 1e-8);
        }
    }

    #[test]
    fn set_and_truncated_change_the_answer() {
        let full = compute(&args(&["--set", "G=2.6e10"])).unwrap();
        let trunc = compute(&args(&["--set", "G=2.6e10", "--truncated"])).unwrap();
        let mut link = LinkProperties::table1();
        link.shear_modulus = 2.6e10;
        let p = timoshenko_p_roots(&link, 5, FrequencyEquation::Truncated).unwrap();
        assert_eq!(trunc.modes[4].p, p[4]);
        assert!(trunc.modes[0].p < full.modes[0].p);
    }

    #[test]
    fn json_has_the_documented_shape() {
        let r = compute(&args(&["--count", "2", "--json"])).unwrap();
        let v: serde_json::Value = serde_json::to_value(&r).unwrap();
        let obj = v.as_object().unwrap();
        assert_eq!(
            obj.keys().collect::<Vec<_>>(),
            ["modes", "theory"].iter().collect::<Vec<_>>()
        );
        assert_eq!(v["theory"], "timoshenko");
        let m = v["modes"][1].as_object().unwrap();
        let mut keys: Vec<_> = m.keys().cloned().collect();
        keys.sort();
        assert_eq!(keys, ["freq_hz", "j", "omega_rad_s", "p"]);
        assert_eq!(v["modes"][1]["j"], 2);
        // Field order in the text is theory, then modes.
        let text = serde_json::to_string(&r).unwrap();
        assert!(text.starts_with("{\"theory\":\"timoshenko\",\"modes\":[{\"j\":1,\"p\":"));
    }

    #[test]
    fn bad_input_is_explained() {
        assert!(err(&["--set", "Gx=1"]).contains("unknown link parameter `Gx`"));
        assert!(help(&["--set", "Gx=1"]).contains("did you mean `G`?"));
        assert!(help(&["--set", "roh=1"]).contains("did you mean `rho`?"));
        assert!(help(&["--set", "zzzzzz=1"]).starts_with("the names are"));
        assert!(err(&["--set", "G"]).contains("NAME=VALUE"));
        assert!(err(&["--set", "G=abc"]).contains("the value of G is `abc`"));
        let e = err(&["--set", "G=-1"]);
        assert!(
            e.contains("`link.G` = -1 Pa is out of range (0, 1e12]"),
            "{e}"
        );
        assert!(err(&["--set", "L=inf"]).contains("not a finite number"));
        // The ranges are those of `simulate`: K ≤ 1.
        let e = err(&["--set", "K=2"]);
        assert!(e.contains("`link.K` = 2 is out of range (0, 1]"), "{e}");
        assert!(err(&["--count", "0"]).contains("1..=1000"));
        assert!(err(&["--theory", "euler-bernoulli", "--truncated"]).contains("timoshenko only"));
    }

    #[test]
    fn text_lists_every_mode() {
        let a = args(&["--count", "3"]);
        let r = compute(&a).unwrap();
        let t = render_text(&a, &r).unwrap();
        assert!(t.contains("Timoshenko, full frequency equation"));
        assert!(t.contains("G = ") && t.contains("cut-off"), "{t}");
        let a = args(&["--theory", "euler-bernoulli"]);
        let eb = render_text(&a, &compute(&a).unwrap()).unwrap();
        for unused in ["G = ", "K = ", "cut-off"] {
            assert!(
                !eb.contains(unused),
                "{unused} in the Euler–Bernoulli header:\n{eb}"
            );
        }
        assert_eq!(
            t.lines()
                .filter(|l| l.trim_start().starts_with(['1', '2', '3']))
                .count(),
            3
        );
    }
}
