//! Parameter sweeps: one configuration key varied over a range, a metric computed at each
//! value, in parallel (rayon), with a progress bar on a terminal.

use std::io::IsTerminal;

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use num_bigint::BigInt;
use num_rational::BigRational;
use num_traits::ToPrimitive;
use rayon::prelude::*;

use super::AppError;
use super::config::{Config, resolve_key};
use super::sim::{self, Settings};
use super::table::Table;

/// What a sweep measures at each value.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Metric {
    /// max over links and time of |W_i(L/2, t)|, m.
    MaxWMid,
    /// max over time of |W_1(L/2, t)|, m.
    MaxW1Mid,
    /// max over links and time of |W_i(L/5, t)|, m.
    MaxWL5,
    /// Natural frequency of mode `j` of the link, Hz (no simulation needed).
    Freq(usize),
}

impl Metric {
    /// Every metric name.
    pub const NAMES: [&'static str; 6] = [
        "max_w_mid",
        "max_w1_mid",
        "max_w_l5",
        "freq1",
        "freq2",
        "freq3",
    ];

    /// Parses a metric name, suggesting the nearest one when it is unknown.
    pub fn parse(s: &str) -> Result<Self, AppError> {
        match s {
            "max_w_mid" => Ok(Self::MaxWMid),
            "max_w1_mid" => Ok(Self::MaxW1Mid),
            "max_w_l5" => Ok(Self::MaxWL5),
            "freq1" => Ok(Self::Freq(1)),
            "freq2" => Ok(Self::Freq(2)),
            "freq3" => Ok(Self::Freq(3)),
            _ => Err(AppError::UnknownName {
                what: "metric",
                name: crate::input::shown(s),
                suggestion: crate::input::nearest(s, Self::NAMES).map(str::to_string),
                valid: Self::NAMES.iter().map(|s| s.to_string()).collect(),
            }),
        }
    }

    /// The metric's column name with its unit.
    pub fn column(self) -> String {
        match self {
            Self::MaxWMid => "max_w_mid_m".into(),
            Self::MaxW1Mid => "max_w1_mid_m".into(),
            Self::MaxWL5 => "max_w_l5_m".into(),
            Self::Freq(j) => format!("freq{j}_hz"),
        }
    }

    /// Evaluates the metric for one configuration.
    pub fn eval(self, cfg: &Config, settings: &Settings) -> Result<f64, AppError> {
        match self {
            Self::Freq(j) => {
                let w = sim::frequencies(cfg, cfg.model, j)?;
                Ok(w[j - 1] / (2.0 * std::f64::consts::PI))
            }
            _ => {
                let run = sim::simulate(cfg, settings)?;
                Ok(match self {
                    Self::MaxWMid => run.max_w_mid().into_iter().fold(0.0, f64::max),
                    Self::MaxW1Mid => run.max_w_mid()[0],
                    _ => run.max_w_l5().into_iter().fold(0.0, f64::max),
                })
            }
        }
    }
}

/// `steps` values evenly spaced from `from` to `to` (both included; one step gives `from`).
///
/// Each value is `from + k·(to − from)/(steps − 1)` computed exactly, from the decimals that
/// `from` and `to` print as, and rounded once to the nearest `f64`: so a grid from 0.001 to
/// 0.005 holds 0.0045, which prints as `0.0045`, not the `0.0045000000000000005` that the same
/// formula gives in floating point.
pub fn linspace(from: f64, to: f64, steps: usize) -> Vec<f64> {
    match steps {
        0 => Vec::new(),
        1 => vec![from],
        n => {
            let (lo, hi) = (exact_decimal(from), exact_decimal(to));
            let step = (hi.clone() - lo.clone()) / BigRational::from_integer((n - 1).into());
            (0..n)
                .map(|k| {
                    let v = lo.clone() + step.clone() * BigRational::from_integer(k.into());
                    v.to_f64().unwrap_or(f64::NAN)
                })
                .collect()
        }
    }
}

/// The exact value of the shortest decimal that prints as `v` (`0.1` is 1/10, not the binary
/// fraction nearest to it). `v` must be finite.
fn exact_decimal(v: f64) -> BigRational {
    // `{:e}` is Rust's shortest round-trip form: `4.5e-3`, `-1e0`, `0e0`.
    let text = format!("{v:e}");
    let (mantissa, exp) = text.split_once('e').unwrap_or((&text, "0"));
    let exp: i32 = exp.parse().unwrap_or(0);
    let fraction_digits = mantissa.split_once('.').map_or(0, |(_, f)| f.len()) as i32;
    let digits: BigInt = mantissa.replace('.', "").parse().unwrap_or_default();
    let e = exp - fraction_digits;
    let ten = BigInt::from(10);
    if e >= 0 {
        BigRational::from_integer(digits * num_traits::pow(ten, e as usize))
    } else {
        BigRational::new(digits, num_traits::pow(ten, (-e) as usize))
    }
}

/// A deterministic slice of a sweep's points, for batch schedulers (a SLURM job array, a
/// Kubernetes Indexed Job): shard `K` of `N` holds the points `k` with `k mod N = K − 1`, so
/// every shard gets cheap and expensive parts of the range alike.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Shard {
    /// `K`, from 1.
    pub index: usize,
    /// `N`.
    pub count: usize,
}

impl Shard {
    /// Parses `K/N` with 1 ≤ K ≤ N ≤ 100000.
    pub fn parse(s: &str) -> Result<Self, AppError> {
        let bad = || AppError::BadValue {
            key: "--shard".into(),
            value: crate::input::shown(s),
            expected: "K/N with 1 ≤ K ≤ N ≤ 100000, e.g. 3/8 (shard 3 of 8)".into(),
        };
        let (k, n) = s.split_once('/').ok_or_else(bad)?;
        let (k, n): (usize, usize) = (
            k.trim().parse().map_err(|_| bad())?,
            n.trim().parse().map_err(|_| bad())?,
        );
        if k == 0 || k > n || n > 100_000 {
            return Err(bad());
        }
        Ok(Self { index: k, count: n })
    }

    /// The indices of this shard's points among `points`.
    pub fn points(self, points: usize) -> Vec<usize> {
        (self.index - 1..points).step_by(self.count).collect()
    }
}

/// The columns a shard's CSV has before the sweep's own: the point's index in the whole grid
/// and the number of points, so that [`merge`] can order the rows and see a missing shard.
pub const SHARD_COLUMNS: [&str; 2] = ["point", "points"];

/// Joins shard tables into the table a single run gives: rows ordered by point, the two shard
/// columns dropped. Every point must be there exactly once.
pub fn merge(shards: &[(String, Table)]) -> Result<Table, AppError> {
    let mut names: Option<&[String]> = None;
    let mut rows: Vec<(usize, Vec<f64>)> = Vec::new();
    let mut total = None;
    for (origin, t) in shards {
        let bad = |expected: String| AppError::BadValue {
            key: origin.clone(),
            value: t.names().join(","),
            expected,
        };
        if t.names().len() < 3 || t.names()[..2] != SHARD_COLUMNS {
            return Err(bad(
                "a shard of `flexdyn sweep --shard`: columns point, points, …".into(),
            ));
        }
        match names {
            None => names = Some(t.names()),
            Some(n) if n != t.names() => {
                return Err(bad(format!(
                    "the columns of the other shards, {}",
                    n.join(",")
                )));
            }
            Some(_) => {}
        }
        let col = |i: usize| t.column(&t.names()[i]).unwrap_or_default();
        for r in 0..t.rows() {
            let n = col(1)[r] as usize;
            if *total.get_or_insert(n) != n {
                return Err(bad(format!(
                    "{} points, as the other shards",
                    total.unwrap_or(0)
                )));
            }
            let row = (2..t.names().len()).map(|i| col(i)[r]).collect();
            rows.push((col(0)[r] as usize, row));
        }
    }
    rows.sort_by_key(|r| r.0);
    let total = total.unwrap_or(0);
    let in_order = rows.len() == total && rows.iter().enumerate().all(|(k, r)| r.0 == k);
    if !in_order {
        let mut seen = vec![false; total];
        for r in &rows {
            if let Some(s) = seen.get_mut(r.0) {
                *s = true;
            }
        }
        let missing: Vec<String> = (0..total)
            .filter(|&k| !seen[k])
            .take(10)
            .map(|k| k.to_string())
            .collect();
        return Err(AppError::BadValue {
            key: "sweep merge".into(),
            value: format!("{} rows for {total} points", rows.len()),
            expected: if missing.is_empty() {
                "each point once (a shard was given twice)".into()
            } else {
                format!("every point; missing: {}", missing.join(", "))
            },
        });
    }
    let names = names.unwrap_or_default();
    let mut out = Table::new();
    for (i, name) in names.iter().enumerate().skip(2) {
        out.push(name.clone(), rows.iter().map(|r| r.1[i - 2]).collect())?;
    }
    Ok(out)
}

/// A progress bar on standard error, hidden when it is not a terminal.
pub fn progress(len: u64, what: &str) -> ProgressBar {
    let target = if std::io::stderr().is_terminal() {
        ProgressDrawTarget::stderr()
    } else {
        ProgressDrawTarget::hidden()
    };
    let bar = ProgressBar::with_draw_target(Some(len), target);
    if let Ok(style) = ProgressStyle::with_template("{msg} [{bar:40}] {pos}/{len} ({elapsed})") {
        bar.set_style(style.progress_chars("=> "));
    }
    bar.set_message(what.to_string());
    bar
}

/// Sets `key` to `value` in a copy of `cfg`. For the link and hinge lengths the platform
/// radius is held (the base radius grows with the legs), so the stage stays assembled.
pub fn with_value(cfg: &Config, key: &str, value: f64) -> Result<Config, AppError> {
    let key = resolve_key(key)?;
    let mut c = cfg.clone();
    let rp = cfg.get("geometry.Rb") - 2.0 * cfg.get("hinge.Lf") - cfg.get("link.L");
    if key == "link.L" || key == "hinge.Lf" {
        // Grow the base first so that the intermediate state is valid too.
        let (l, lf) = if key == "link.L" {
            (value, cfg.get("hinge.Lf"))
        } else {
            (cfg.get("link.L"), value)
        };
        let rb = rp + 2.0 * lf + l;
        if rb > c.get("geometry.Rb") {
            c.set_value("geometry.Rb", rb)?;
            c.set_value(&key, value)?;
        } else {
            c.set_value(&key, value)?;
            c.set_value("geometry.Rb", rb)?;
        }
    } else {
        c.set_value(&key, value)?;
    }
    Ok(c)
}

/// Runs a sweep of `key` over `values`, in parallel; the table has the key's column and the
/// metric's.
pub fn sweep(
    cfg: &Config,
    key: &str,
    values: &[f64],
    metric: Metric,
    settings: &Settings,
    bar: &ProgressBar,
) -> Result<Table, AppError> {
    let dotted = resolve_key(key)?;
    // Validate every value before any work, so a bad range fails at once.
    let configs: Vec<Config> = values
        .iter()
        .map(|&v| with_value(cfg, &dotted, v))
        .collect::<Result<_, _>>()?;
    let out: Vec<f64> = configs
        .par_iter()
        .map(|c| {
            let s = Settings {
                t_end: c.t_end(),
                ..*settings
            };
            let r = metric.eval(c, &s);
            bar.inc(1);
            r
        })
        .collect::<Result<_, _>>()?;
    Table::new()
        .with(dotted, values.to_vec())?
        .with(metric.column(), out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::app::ModelKind;

    #[test]
    fn linspace_includes_both_ends() {
        assert_eq!(linspace(1.0, 2.0, 3), vec![1.0, 1.5, 2.0]);
        assert_eq!(linspace(1.0, 2.0, 1), vec![1.0]);
        assert!(linspace(1.0, 2.0, 0).is_empty());
    }

    #[test]
    fn grid_values_print_as_the_decimals_they_are() {
        // In floating point, 0.001 + 7·(0.005 − 0.001)/8 is 0.0045000000000000005.
        let shown: Vec<String> = linspace(0.001, 0.005, 9)
            .iter()
            .map(|v| v.to_string())
            .collect();
        assert_eq!(
            shown,
            [
                "0.001", "0.0015", "0.002", "0.0025", "0.003", "0.0035", "0.004", "0.0045", "0.005"
            ]
        );
        let thirds = linspace(0.0, 1.0, 4);
        assert_eq!(thirds, vec![0.0, 1.0 / 3.0, 2.0 / 3.0, 1.0]);
        assert_eq!(linspace(-0.1, 0.1, 3), vec![-0.1, 0.0, 0.1]);
        assert_eq!(linspace(2.6e9, 2.67e10, 2), vec![2.6e9, 2.67e10]);
        assert_eq!(
            exact_decimal(-4.5e-3),
            BigRational::new((-45).into(), 10_000.into())
        );
    }

    #[test]
    fn metric_names_round_trip_and_suggest() {
        for n in Metric::NAMES {
            assert!(Metric::parse(n).is_ok(), "{n}");
        }
        let e = Metric::parse("max_w_mdi").unwrap_err().to_string();
        assert!(e.contains("did you mean `max_w_mid`"), "{e}");
    }

    #[test]
    fn lengths_keep_the_platform_radius() {
        let c = Config::defaults(ModelKind::TIMOSHENKO).unwrap();
        let rp = |c: &Config| c.get("geometry.Rb") - 2.0 * c.get("hinge.Lf") - c.get("link.L");
        for (key, v) in [("L", 0.09), ("L", 0.02), ("Lf", 0.012), ("hinge.Lf", 0.001)] {
            let d = with_value(&c, key, v).unwrap();
            assert!((rp(&d) - rp(&c)).abs() < 1e-15, "{key}={v}");
        }
        let d = with_value(&c, "h", 0.002).unwrap();
        assert_eq!(d.get("geometry.Rb"), c.get("geometry.Rb"));
        assert!(with_value(&c, "h", -1.0).is_err());
    }
}
