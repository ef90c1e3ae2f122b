//! Column tables: the data behind every CSV file and every plot.
//!
//! A [`Table`] is a list of named columns of equal length. The CSV text it writes has one
//! header line and numbers in Rust's shortest round-trip form, so a CSV re-read gives back the
//! exact values that were plotted and reported.

use std::fmt::Write as _;
use std::io::Write;
use std::path::Path;

use super::AppError;

/// Named columns of equal length.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Table {
    names: Vec<String>,
    columns: Vec<Vec<f64>>,
}

impl Table {
    /// An empty table.
    pub fn new() -> Self {
        Self::default()
    }

    /// Appends a column. Every column must have the length of the first.
    pub fn push(&mut self, name: impl Into<String>, values: Vec<f64>) -> Result<(), AppError> {
        let name = name.into();
        if let Some(first) = self.columns.first()
            && first.len() != values.len()
        {
            return Err(AppError::BadValue {
                key: name,
                value: format!("{} rows", values.len()),
                expected: format!("{} rows, as the other columns", first.len()),
            });
        }
        self.names.push(name);
        self.columns.push(values);
        Ok(())
    }

    /// Builder form of [`Table::push`].
    pub fn with(mut self, name: impl Into<String>, values: Vec<f64>) -> Result<Self, AppError> {
        self.push(name, values)?;
        Ok(self)
    }

    /// The column called `name`.
    pub fn column(&self, name: &str) -> Option<&[f64]> {
        self.names
            .iter()
            .position(|n| n == name)
            .map(|i| self.columns[i].as_slice())
    }

    /// Column names, in order.
    pub fn names(&self) -> &[String] {
        &self.names
    }

    /// The first value that is infinite or NaN, as (column name, row), scanning row by row.
    pub fn first_non_finite(&self) -> Option<(&str, usize)> {
        (0..self.rows()).find_map(|r| {
            self.columns
                .iter()
                .position(|c| !c[r].is_finite())
                .map(|i| (self.names[i].as_str(), r))
        })
    }

    /// Number of rows.
    pub fn rows(&self) -> usize {
        self.columns.first().map_or(0, Vec::len)
    }

    /// The table as CSV text.
    pub fn to_csv(&self) -> String {
        let mut bytes = Vec::new();
        // Writing into memory cannot fail.
        let _ = self.write_csv_to(&mut bytes);
        String::from_utf8_lossy(&bytes).into_owned()
    }

    /// Streams the table as CSV into `out`, row by row (a million-row series is never held
    /// as text); the only errors are `out`'s.
    pub fn write_csv_to(&self, out: &mut dyn Write) -> std::io::Result<()> {
        let mut w = csv::Writer::from_writer(out);
        let io = |e: csv::Error| match e.into_kind() {
            csv::ErrorKind::Io(e) => e,
            other => std::io::Error::other(format!("{other:?}")),
        };
        w.write_record(&self.names).map_err(io)?;
        let mut field = String::new();
        for r in 0..self.rows() {
            for c in &self.columns {
                field.clear();
                // Shortest round-trip form; formatting into a String cannot fail.
                let _ = write!(field, "{}", crate::output::readable(c[r]));
                w.write_field(&field).map_err(io)?;
            }
            w.write_record(None::<&[u8]>).map_err(io)?;
        }
        w.flush()
    }

    /// Writes the table as CSV to `path`, atomically.
    pub fn write_csv(&self, path: &Path) -> Result<(), AppError> {
        Ok(crate::output::write_atomic_with(path, |w| {
            self.write_csv_to(w)
        })?)
    }

    /// Reads a CSV written by [`Table::write_csv`] (used by tests and by re-plotting).
    pub fn from_csv(text: &str) -> Result<Self, AppError> {
        let mut r = csv::Reader::from_reader(text.as_bytes());
        let names: Vec<String> = r
            .headers()
            .map_err(|error| AppError::Csv { error })?
            .iter()
            .map(str::to_string)
            .collect();
        let mut columns = vec![Vec::new(); names.len()];
        for rec in r.records() {
            let rec = rec.map_err(|error| AppError::Csv { error })?;
            for ((c, field), name) in columns.iter_mut().zip(rec.iter()).zip(&names) {
                c.push(field.parse::<f64>().map_err(|_| AppError::BadValue {
                    key: name.clone(),
                    value: field.to_string(),
                    expected: "a number".into(),
                })?);
            }
        }
        Ok(Self { names, columns })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn csv_round_trips_exactly() {
        let t = Table::new()
            .with("t", vec![0.0, 1e-4, 2.5e-4])
            .unwrap()
            .with(
                "w1_mid",
                vec![0.1 + 0.2, -1.234_567_890_123e-7, f64::MIN_POSITIVE],
            )
            .unwrap();
        let text = t.to_csv();
        assert!(text.starts_with("t,w1_mid\n"), "{text}");
        assert_eq!(Table::from_csv(&text).unwrap(), t);
    }

    #[test]
    fn ragged_columns_are_rejected() {
        let mut t = Table::new().with("a", vec![1.0, 2.0]).unwrap();
        let e = t.push("b", vec![1.0]).unwrap_err();
        assert!(e.to_string().contains("`b`"), "{e}");
        assert_eq!(t.names().len(), 1);
    }

    #[test]
    fn unreadable_csv_is_a_typed_error_that_names_the_column() {
        let e = Table::from_csv("t,w\n0,1\n1,abc\n").unwrap_err();
        assert!(
            matches!(&e, AppError::BadValue { key, value, .. } if key == "w" && value == "abc"),
            "{e}"
        );
        let e = Table::from_csv("t,w\n0,1\n1\n").unwrap_err();
        assert!(matches!(e, AppError::Csv { .. }), "{e}");
    }
}
