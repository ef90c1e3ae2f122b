//! The points of a sweep: a grid over one or more configuration keys (linear or logarithmic
//! spacing per key) or the rows of a CSV file; the deterministic shards of a point set for
//! batch schedulers, and their merge into the table a single run writes.

use num_bigint::BigInt;
use num_rational::BigRational;
use num_traits::ToPrimitive;

use super::AppError;
use super::config::{Config, check_range, resolve_key, spec};
use super::table::Table;
use crate::input;

/// The most points one sweep holds (a grid's product of steps, or a file's rows).
pub const MAX_POINTS: usize = 1_000_000;

/// The most values one axis of a grid takes.
pub const MAX_STEPS: usize = 100_000;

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

/// `steps` values in geometric progression from `from` to `to` (same sign, neither zero):
/// `from·(to/from)^(k/(steps − 1))`, with both ends exactly the numbers typed.
pub fn logspace(from: f64, to: f64, steps: usize) -> Vec<f64> {
    match steps {
        0 => Vec::new(),
        1 => vec![from],
        n => (0..n)
            .map(|k| match k {
                0 => from,
                k if k == n - 1 => to,
                k => from * (to / from).powf(k as f64 / (n - 1) as f64),
            })
            .collect(),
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

/// How an axis spaces its values.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Spacing {
    /// Evenly ([`linspace`]).
    Linear,
    /// In geometric progression ([`logspace`]).
    Log,
}

/// One axis of a grid: a key and its values.
///
/// `what` in [`Axis::new`] prefixes the names of the pieces in errors: empty for the
/// positional `NAME FROM TO STEPS`, `--param h: ` for `--param h=…`.
#[derive(Clone, Debug, PartialEq)]
pub struct Axis {
    /// The dotted key.
    pub key: String,
    /// Its values, in order.
    pub values: Vec<f64>,
}

impl Axis {
    /// The axis of `name` from `from` to `to` in `steps` values, as typed.
    pub fn new(
        name: &str,
        (from, to, steps): (&str, &str, &str),
        spacing: Spacing,
        what: &str,
    ) -> Result<Self, AppError> {
        let key = resolve_key(name)?;
        numeric_key(&key)?;
        let number = |piece: &str, text: &str| input::parse_number(&format!("{what}{piece}"), text);
        let (lo, hi) = (number("FROM", from)?, number("TO", to)?);
        let steps_v = number("STEPS", steps)?;
        if !(1.0..=MAX_STEPS as f64).contains(&steps_v) || steps_v.fract() != 0.0 {
            return Err(AppError::OutOfRange {
                key: format!("{what}STEPS"),
                value: steps_v,
                range: format!("[1, {MAX_STEPS}], a whole number"),
                unit: "1",
            });
        }
        let n = steps_v as usize;
        if n == 1 && lo != hi {
            return Err(AppError::Usage(format!(
                "{what}STEPS = 1 evaluates FROM alone, so TO ({}) would be ignored: give TO \
                 equal to FROM ({}), or STEPS of 2 or more",
                input::shown(to),
                input::shown(from)
            )));
        }
        let values = match spacing {
            Spacing::Linear => linspace(lo, hi, n),
            Spacing::Log => {
                if lo == 0.0 || hi == 0.0 || (lo < 0.0) != (hi < 0.0) {
                    return Err(AppError::BadValue {
                        key: format!("{what}FROM:TO"),
                        value: format!("{}:{}", input::shown(from), input::shown(to)),
                        expected: "two numbers of the same sign, neither zero, for log \
                                   spacing"
                            .into(),
                    });
                }
                logspace(lo, hi, n)
            }
        };
        Ok(Self { key, values })
    }

    /// Parses `--param NAME=FROM:TO:STEPS` (linear) or `NAME=FROM:TO:STEPS:log`.
    pub fn parse(spec: &str) -> Result<Self, AppError> {
        const FORM: &str = "h=0.001:0.005:9";
        let (name, range) = input::split_assignment(spec, FORM)?;
        let pieces: Vec<&str> = range.split(':').map(str::trim).collect();
        let spacing = match pieces.as_slice() {
            [_, _, _] | [_, _, _, "lin"] => Spacing::Linear,
            [_, _, _, "log"] => Spacing::Log,
            _ => {
                return Err(AppError::BadValue {
                    key: format!("--param {name}"),
                    value: input::shown(range),
                    expected: format!(
                        "FROM:TO:STEPS, or FROM:TO:STEPS:log for log spacing (for example \
                         `--param {FORM}`)"
                    ),
                });
            }
        };
        Self::new(
            name,
            (pieces[0], pieces[1], pieces[2]),
            spacing,
            &format!("--param {name}: "),
        )
    }
}

/// Where a point set came from, to name a point in an error.
#[derive(Clone, Debug, PartialEq)]
enum Origin {
    /// A grid: a point is named by its values.
    Grid,
    /// A file: a point is named by its line.
    File {
        /// The file.
        name: String,
        /// The line of each point.
        lines: Vec<u64>,
    },
}

/// The points of a sweep: the keys varied (dotted) and their values at every point, from a
/// grid ([`Points::grid`]) or a CSV file ([`Points::from_csv`]).
#[derive(Clone, Debug, PartialEq)]
pub struct Points {
    keys: Vec<String>,
    /// One column per key, one entry per point.
    columns: Vec<Vec<f64>>,
    origin: Origin,
}

impl Points {
    /// The outer product of the axes, the first one outermost: the last key varies fastest,
    /// as in nested loops written in the order given.
    pub fn grid(axes: &[Axis]) -> Result<Self, AppError> {
        if axes.is_empty() {
            return Err(AppError::Usage(
                "a sweep needs a key to vary: NAME FROM TO STEPS, --param or --points".into(),
            ));
        }
        let keys: Vec<String> = axes.iter().map(|a| a.key.clone()).collect();
        check_keys(&keys)?;
        // Each value against its key's range first, so that the error is about the value.
        for a in axes {
            if let Some(s) = spec(&a.key) {
                a.values.iter().try_for_each(|&v| check_range(s, v))?;
            }
        }
        let total = axes.iter().try_fold(1usize, |n, a| {
            n.checked_mul(a.values.len()).filter(|&n| n <= MAX_POINTS)
        });
        let Some(total) = total else {
            return Err(AppError::OutOfRange {
                key: "the number of points".into(),
                value: axes.iter().map(|a| a.values.len() as f64).product(),
                range: format!(
                    "[1, {MAX_POINTS}]: the product of the axes' steps; split the sweep into \
                     several"
                ),
                unit: "1",
            });
        };
        let mut columns = Vec::with_capacity(axes.len());
        let mut inner = total;
        for a in axes {
            let n = a.values.len();
            inner /= n.max(1);
            columns.push((0..total).map(|k| a.values[(k / inner) % n]).collect());
        }
        Ok(Self {
            keys,
            columns,
            origin: Origin::Grid,
        })
    }

    /// The points of a CSV file: a header of configuration keys (dotted or bare names, as
    /// `--set` takes them), then one row of numbers per point. `origin` names the file in
    /// errors, which give the line (and for a value, the column).
    pub fn from_csv(text: &str, origin: &str) -> Result<Self, AppError> {
        let at = |line: u64, error: AppError| AppError::At {
            at: format!("{origin}, line {line}"),
            error: Box::new(error),
        };
        let mut r = csv::ReaderBuilder::new()
            .trim(csv::Trim::All)
            .comment(Some(b'#'))
            .from_reader(text.as_bytes());
        let header = r
            .headers()
            .map_err(|error| at(1, AppError::Csv { error }))?
            .clone();
        // The header is the first line that is neither empty nor a comment.
        let header_line = text
            .lines()
            .position(|l| !l.trim().is_empty() && !l.starts_with('#'))
            .map_or(1, |i| i as u64 + 1);
        if header.iter().all(str::is_empty) {
            return Err(at(
                header_line,
                AppError::BadValue {
                    key: "header".into(),
                    value: String::new(),
                    expected: "the names of the keys varied, e.g. `link.h,G`".into(),
                },
            ));
        }
        let mut keys = Vec::with_capacity(header.len());
        for name in header.iter() {
            let key = resolve_key(name).map_err(|e| at(header_line, e))?;
            numeric_key(&key).map_err(|e| at(header_line, e))?;
            keys.push(key);
        }
        check_keys(&keys).map_err(|e| at(header_line, e))?;
        let mut columns = vec![Vec::new(); keys.len()];
        let mut lines = Vec::new();
        for record in r.records() {
            let record = record.map_err(|error| {
                let line = error.position().map_or(0, csv::Position::line);
                at(line, AppError::Csv { error })
            })?;
            let line = record.position().map_or(0, csv::Position::line);
            if lines.len() == MAX_POINTS {
                return Err(at(
                    line,
                    AppError::OutOfRange {
                        key: "the number of points".into(),
                        value: (MAX_POINTS + 1) as f64,
                        range: format!("[1, {MAX_POINTS}]: split the file into several"),
                        unit: "1",
                    },
                ));
            }
            let cells = columns
                .iter_mut()
                .zip(record.iter())
                .zip(&keys)
                .zip(header.iter());
            for (c, (((column, field), key), name)) in cells.enumerate() {
                let at = |error: AppError| AppError::At {
                    at: format!("{origin}, line {line}, column {} (`{name}`)", c + 1),
                    error: Box::new(error),
                };
                let v = input::parse_number(&format!("the value of `{key}`"), field)
                    .map_err(|e| at(e.into()))?;
                if let Some(s) = spec(key) {
                    check_range(s, v).map_err(at)?;
                }
                column.push(v);
            }
            lines.push(line);
        }
        if lines.is_empty() {
            return Err(AppError::BadValue {
                key: origin.to_string(),
                value: "a header and no rows".into(),
                expected: "one row of values per point after the header".into(),
            });
        }
        Ok(Self {
            keys,
            columns,
            origin: Origin::File {
                name: origin.to_string(),
                lines,
            },
        })
    }

    /// The dotted keys, in column order.
    pub fn keys(&self) -> &[String] {
        &self.keys
    }

    /// The number of points.
    pub fn len(&self) -> usize {
        self.columns.first().map_or(0, Vec::len)
    }

    /// Whether there are none.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The values of key `i` at every point.
    pub fn column(&self, i: usize) -> &[f64] {
        &self.columns[i]
    }

    /// The points at `indices`, in that order.
    pub fn select(&self, indices: &[usize]) -> Self {
        Self {
            keys: self.keys.clone(),
            columns: self
                .columns
                .iter()
                .map(|c| indices.iter().map(|&k| c[k]).collect())
                .collect(),
            origin: match &self.origin {
                Origin::Grid => Origin::Grid,
                Origin::File { name, lines } => Origin::File {
                    name: name.clone(),
                    lines: indices.iter().map(|&k| lines[k]).collect(),
                },
            },
        }
    }

    /// Point `k` in words: its line in the file, or its values.
    pub fn describe(&self, k: usize) -> String {
        match &self.origin {
            Origin::File { name, lines } => format!("{name}, line {}", lines[k]),
            Origin::Grid => self
                .keys
                .iter()
                .zip(&self.columns)
                .map(|(key, c)| format!("{key} = {}", c[k]))
                .collect::<Vec<_>>()
                .join(", "),
        }
    }

    /// `cfg` with the values of point `k`; an error names the point.
    pub fn apply(&self, cfg: &Config, k: usize) -> Result<Config, AppError> {
        let mut c = cfg.clone();
        for (key, column) in self.keys.iter().zip(&self.columns) {
            c = super::sweep::with_value(&c, key, column[k]).map_err(|e| AppError::At {
                at: format!("at {}", self.describe(k)),
                error: Box::new(e),
            })?;
        }
        Ok(c)
    }
}

/// A key a sweep can vary: numeric and not computed from others.
fn numeric_key(key: &str) -> Result<(), AppError> {
    match spec(key) {
        Some(s) if !s.derived => Ok(()),
        Some(_) => Err(AppError::BadValue {
            key: key.to_string(),
            value: "swept".into(),
            expected: "a key the configuration does not compute from others".into(),
        }),
        None => Err(AppError::BadValue {
            key: key.to_string(),
            value: "swept".into(),
            expected: "a numeric key (words such as a model or a solver are set with --set)".into(),
        }),
    }
}

/// Each key once; the base radius not beside a length it follows.
fn check_keys(keys: &[String]) -> Result<(), AppError> {
    for (i, k) in keys.iter().enumerate() {
        numeric_key(k)?;
        if keys[..i].contains(k) {
            return Err(AppError::BadValue {
                key: k.clone(),
                value: "varied twice".into(),
                expected: "each key once in a sweep".into(),
            });
        }
    }
    let has = |k: &str| keys.iter().any(|x| x == k);
    if has("geometry.Rb") && (has("link.L") || has("hinge.Lf")) {
        return Err(AppError::BadValue {
            key: "geometry.Rb".into(),
            value: "varied with link.L or hinge.Lf".into(),
            expected: "one or the other: a sweep of the lengths holds the platform radius and \
                       moves geometry.Rb with them, so the two cannot be set independently"
                .into(),
        });
    }
    Ok(())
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
    fn log_spacing_is_geometric_with_exact_ends() {
        let v = logspace(1e-3, 1e1, 5);
        assert_eq!((v[0], v[4]), (1e-3, 1e1));
        for w in v.windows(2) {
            assert!((w[1] / w[0] - 10.0).abs() < 1e-12, "{v:?}");
        }
        let a = Axis::parse("E=1e9:1e11:3:log").unwrap();
        assert_eq!(a.key, "link.E");
        assert!((a.values[1] - 1e10).abs() < 1e-3, "{:?}", a.values);
        let e = Axis::parse("thp=-0.1:0.1:3:log").unwrap_err().to_string();
        assert!(e.contains("same sign"), "{e}");
    }

    #[test]
    fn a_grid_varies_the_last_key_fastest() {
        let p = Points::grid(&[
            Axis::parse("h=0.002:0.003:2").unwrap(),
            Axis::parse("G=1e10:3e10:3").unwrap(),
        ])
        .unwrap();
        assert_eq!(p.keys(), ["link.h", "link.G"]);
        assert_eq!(p.column(0), [0.002, 0.002, 0.002, 0.003, 0.003, 0.003]);
        assert_eq!(p.column(1), [1e10, 2e10, 3e10, 1e10, 2e10, 3e10]);
        assert_eq!(p.describe(4), "link.h = 0.003, link.G = 20000000000");
        let s = p.select(&[1, 4]);
        assert_eq!(
            (s.column(0), s.column(1)),
            (&[0.002, 0.003][..], &[2e10, 2e10][..])
        );
    }

    #[test]
    fn bad_axes_and_grids_say_what_is_wrong() {
        let e = |spec: &str| Axis::parse(spec).unwrap_err().to_string();
        assert!(
            e("hh=1:2:3").contains("did you mean `h`"),
            "{}",
            e("hh=1:2:3")
        );
        assert!(
            e("h=0.001:0.002").contains("FROM:TO:STEPS"),
            "{}",
            e("h=0.001:0.002")
        );
        assert!(
            e("h=0.001:x:3").contains("--param h: TO is `x`"),
            "{}",
            e("h=0.001:x:3")
        );
        assert!(
            e("h=0.001:0.002:0").contains("[1, 100000]"),
            "{}",
            e("h=0.001:0.002:0")
        );
        assert!(e("h=0.001:0.002:1").contains("TO (0.002) would be ignored"));
        assert!(
            e("model=1:2:3").contains("a numeric key"),
            "{}",
            e("model=1:2:3")
        );
        let h = Axis::parse("h=0.002:0.003:2").unwrap();
        let twice = Points::grid(&[h.clone(), Axis::parse("link.h=0.002:0.003:2").unwrap()]);
        assert!(twice.unwrap_err().to_string().contains("each key once"));
        let (g, e) = (
            Axis::parse("G=1e10:2e10:1000"),
            Axis::parse("E=1e10:2e10:1001"),
        );
        let e = Points::grid(&[g.unwrap(), e.unwrap()])
            .unwrap_err()
            .to_string();
        assert!(e.contains("[1, 1000000]"), "{e}");
        let rb = Points::grid(&[Axis::parse("Rb=0.2:0.3:2").unwrap(), h]);
        assert!(rb.is_ok(), "Rb with h");
        let rb = Points::grid(&[
            Axis::parse("Rb=0.2:0.3:2").unwrap(),
            Axis::parse("L=0.05:0.06:2").unwrap(),
        ]);
        assert!(rb.unwrap_err().to_string().contains("one or the other"));
    }

    #[test]
    fn points_from_csv_name_the_line_and_the_column() {
        let p = Points::from_csv("h, G\n# a comment\n0.002,1e10\n0.003, 2e10\n", "p.csv").unwrap();
        assert_eq!(p.keys(), ["link.h", "link.G"]);
        assert_eq!(
            (p.column(0), p.column(1)),
            (&[0.002, 0.003][..], &[1e10, 2e10][..])
        );
        assert_eq!(p.describe(1), "p.csv, line 4");
        assert_eq!(p.select(&[1]).describe(0), "p.csv, line 4");
        let e = |text: &str| Points::from_csv(text, "p.csv").unwrap_err().to_string();
        let hh = e("link.hh,G\n0.002,1e10\n");
        assert!(
            hh.starts_with("p.csv, line 1: unknown configuration key `link.hh`"),
            "{hh}"
        );
        assert!(hh.contains("did you mean `link.h`"), "{hh}");
        let bad = e("h,G\n0.002,1e10\n0.003,abc\n");
        assert!(
            bad.starts_with("p.csv, line 3, column 2 (`G`): the value of `link.G` is `abc`"),
            "{bad}"
        );
        let range = e("\n# points\nh,G\n0.002,1e10\n-0.003,1e10\n");
        assert!(
            range.starts_with("p.csv, line 5, column 1 (`h`): `link.h` = -0.003 m is out of range"),
            "{range}"
        );
        let hh = e("# points\nh,GG\n0.002,1e10\n");
        assert!(
            hh.starts_with("p.csv, line 2: unknown configuration key `GG`"),
            "{hh}"
        );
        let ragged = e("h,G\n0.002,1e10\n0.003\n");
        assert!(
            ragged.starts_with("p.csv, line 3: not a CSV table"),
            "{ragged}"
        );
        assert!(e("h,G\n").contains("no rows"), "{}", e("h,G\n"));
        assert!(e("h,h\n0.002,0.002\n").contains("each key once"));
    }

    #[test]
    fn a_point_that_breaks_the_geometry_is_named() {
        let c = Config::defaults(ModelKind::TIMOSHENKO).unwrap();
        let p = Points::from_csv("Rb\n0.3\n0.001\n", "p.csv").unwrap();
        assert!(p.apply(&c, 0).is_ok());
        let e = p.apply(&c, 1).unwrap_err().to_string();
        assert!(e.starts_with("at p.csv, line 3: `geometry.Rb`"), "{e}");
    }
}
