//! Parameter sweeps: a metric computed at each point of a point set ([`Points`]: one key
//! over a range, a grid over several, or the rows of a file), in parallel (rayon), with a
//! progress bar on a terminal.

use std::io::IsTerminal;

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use rayon::prelude::*;

use super::AppError;
use super::config::{Config, resolve_key};
use super::points::{Axis, Points};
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
    let axis = Axis {
        key: resolve_key(key)?,
        values: values.to_vec(),
    };
    sweep_points(cfg, &Points::grid(&[axis])?, metric, settings, bar)
}

/// Runs a sweep over `points`, in parallel; the table has one column per key, in the points'
/// order, and the metric's.
pub fn sweep_points(
    cfg: &Config,
    points: &Points,
    metric: Metric,
    settings: &Settings,
    bar: &ProgressBar,
) -> Result<Table, AppError> {
    // Validate every point before any work, so a bad range fails at once.
    let configs: Vec<Config> = (0..points.len())
        .map(|k| points.apply(cfg, k))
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
    let mut table = Table::new();
    for (i, key) in points.keys().iter().enumerate() {
        table.push(key.clone(), points.column(i).to_vec())?;
    }
    table.with(metric.column(), out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::app::ModelKind;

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
