//! SVG line plots of the figures' data.
//!
//! plotters is used without its font backend (no font-kit, no system font libraries, so CI on a
//! fresh machine builds it). Its SVG backend writes text as `<text>` elements that the browser
//! lays out, so titles, axis labels and legends render; plotters only estimates their size for
//! the layout. Plots are drawn into a string and written with [`crate::output::write_atomic`].

use std::path::Path;

use plotters::prelude::*;

use super::AppError;

/// How a series is drawn.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Mark {
    /// A solid line.
    Line,
    /// Markers only (for a second method drawn over a first).
    Points,
    /// A dashed line.
    Dashed,
}

/// One curve of a plot.
#[derive(Clone, Debug, PartialEq)]
pub struct Series {
    /// Legend text.
    pub label: String,
    /// Abscissae.
    pub x: Vec<f64>,
    /// Ordinates (same length as `x`).
    pub y: Vec<f64>,
    /// How it is drawn.
    pub mark: Mark,
}

impl Series {
    /// A series drawn as a line.
    pub fn line(label: impl Into<String>, x: Vec<f64>, y: Vec<f64>) -> Self {
        Self {
            label: label.into(),
            x,
            y,
            mark: Mark::Line,
        }
    }

    /// The same series with another mark.
    pub fn with_mark(mut self, mark: Mark) -> Self {
        self.mark = mark;
        self
    }
}

/// A plot: title, labelled axes (with units) and curves.
#[derive(Clone, Debug, PartialEq)]
pub struct Plot {
    /// Title above the plot.
    pub title: String,
    /// x-axis label, with its unit.
    pub x_label: String,
    /// y-axis label, with its unit.
    pub y_label: String,
    /// The curves, drawn in order; each gets a legend entry.
    pub series: Vec<Series>,
}

const WIDTH: u32 = 800;
const HEIGHT: u32 = 520;

fn color(i: usize) -> RGBColor {
    const C: [RGBColor; 6] = [
        RGBColor(31, 119, 180),
        RGBColor(214, 39, 40),
        RGBColor(44, 160, 44),
        RGBColor(148, 103, 189),
        RGBColor(255, 127, 14),
        RGBColor(23, 190, 207),
    ];
    C[i % C.len()]
}

/// Tick label text: plain for moderate magnitudes, scientific otherwise.
pub fn tick(v: f64) -> String {
    let a = v.abs();
    if a == 0.0 {
        "0".into()
    } else if (1e-2..1e4).contains(&a) {
        let s = format!("{v:.4}");
        let s = s.trim_end_matches('0').trim_end_matches('.');
        s.to_string()
    } else {
        format!("{v:.2e}")
    }
}

/// A tick value that is zero up to rounding (relative to the axis span) is shown as 0.
fn snap(v: f64, span: f64) -> f64 {
    if v.abs() < 1e-9 * span.abs() { 0.0 } else { v }
}

fn bounds(values: impl Iterator<Item = f64>) -> Option<(f64, f64)> {
    let mut lo = f64::INFINITY;
    let mut hi = f64::NEG_INFINITY;
    for v in values.filter(|v| v.is_finite()) {
        lo = lo.min(v);
        hi = hi.max(v);
    }
    if lo > hi {
        return None;
    }
    if hi - lo <= f64::EPSILON * hi.abs().max(lo.abs()).max(1e-300) {
        let pad = if hi == 0.0 { 1.0 } else { hi.abs() * 0.05 };
        return Some((lo - pad, hi + pad));
    }
    Some((lo, hi))
}

impl Plot {
    /// Renders the plot as SVG text.
    pub fn to_svg(&self, name: &str) -> Result<String, AppError> {
        let perr = |e: String| AppError::Plot {
            name: name.to_string(),
            message: e,
        };
        for s in &self.series {
            if s.x.len() != s.y.len() {
                return Err(perr(format!(
                    "series `{}` has {} x and {} y values",
                    s.label,
                    s.x.len(),
                    s.y.len()
                )));
            }
        }
        let (x0, x1) = bounds(self.series.iter().flat_map(|s| s.x.iter().copied()))
            .ok_or_else(|| perr("no finite data to plot".into()))?;
        let (y0, y1) = bounds(self.series.iter().flat_map(|s| s.y.iter().copied()))
            .ok_or_else(|| perr("no finite data to plot".into()))?;
        let pad = 0.05 * (y1 - y0);
        let (y0, y1) = (y0 - pad, y1 + pad);

        let mut svg = String::new();
        {
            let root = SVGBackend::with_string(&mut svg, (WIDTH, HEIGHT)).into_drawing_area();
            root.fill(&WHITE).map_err(|e| perr(e.to_string()))?;
            let mut chart = ChartBuilder::on(&root)
                .caption(&self.title, ("sans-serif", 22))
                .margin(16)
                .x_label_area_size(48)
                .y_label_area_size(84)
                .build_cartesian_2d(x0..x1, y0..y1)
                .map_err(|e| perr(e.to_string()))?;
            chart
                .configure_mesh()
                .x_desc(&self.x_label)
                .y_desc(&self.y_label)
                .x_label_formatter(&|v| tick(snap(*v, x1 - x0)))
                .y_label_formatter(&|v| tick(snap(*v, y1 - y0)))
                .label_style(("sans-serif", 14))
                .axis_desc_style(("sans-serif", 16))
                .light_line_style(RGBColor(235, 235, 235))
                .draw()
                .map_err(|e| perr(e.to_string()))?;
            for (i, s) in self.series.iter().enumerate() {
                let c = color(i);
                let pts: Vec<(f64, f64)> =
                    s.x.iter()
                        .zip(&s.y)
                        .map(|(&a, &b)| (a, b))
                        .filter(|(a, b)| a.is_finite() && b.is_finite())
                        .collect();
                let anno = match s.mark {
                    Mark::Line => chart
                        .draw_series(LineSeries::new(pts, c.stroke_width(2)))
                        .map_err(|e| perr(e.to_string()))?,
                    Mark::Dashed => chart
                        .draw_series(DashedLineSeries::new(pts, 8, 5, c.stroke_width(2)))
                        .map_err(|e| perr(e.to_string()))?,
                    Mark::Points => {
                        let step = (pts.len() / 60).max(1);
                        chart
                            .draw_series(
                                pts.into_iter()
                                    .step_by(step)
                                    .map(|p| Circle::new(p, 3, c.stroke_width(1))),
                            )
                            .map_err(|e| perr(e.to_string()))?
                    }
                };
                let mark = s.mark;
                anno.label(s.label.clone()).legend(move |(x, y)| {
                    // A legend sample of the series' own mark: a line, two dashes, or a dot.
                    let (r, a, b) = match mark {
                        Mark::Line => (0, (x, x + 10), (x + 10, x + 20)),
                        Mark::Dashed => (0, (x, x + 8), (x + 12, x + 20)),
                        Mark::Points => (3, (x + 10, x + 10), (x + 10, x + 10)),
                    };
                    EmptyElement::at((0, 0))
                        + Circle::new((x + 10, y), r, c.stroke_width(1))
                        + PathElement::new(vec![(a.0, y), (a.1, y)], c.stroke_width(2))
                        + PathElement::new(vec![(b.0, y), (b.1, y)], c.stroke_width(2))
                });
            }
            chart
                .configure_series_labels()
                .background_style(WHITE.mix(0.85))
                .border_style(BLACK)
                .label_font(("sans-serif", 14))
                .position(SeriesLabelPosition::UpperRight)
                .draw()
                .map_err(|e| perr(e.to_string()))?;
            root.present().map_err(|e| perr(e.to_string()))?;
        }
        Ok(svg)
    }

    /// Renders the plot and writes it to `path`, atomically.
    pub fn write_svg(&self, path: &Path) -> Result<(), AppError> {
        let name = path.display().to_string();
        Ok(crate::output::write_atomic(
            path,
            self.to_svg(&name)?.as_bytes(),
        )?)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample() -> Plot {
        let x: Vec<f64> = (0..50).map(|k| k as f64 * 2e-5).collect();
        let y: Vec<f64> = x.iter().map(|t| 1e-7 * (t * 1e4).sin()).collect();
        Plot {
            title: "Midpoint deflection of link 1".into(),
            x_label: "time t [s]".into(),
            y_label: "W1(L/2) [m]".into(),
            series: vec![
                Series::line("RKF45", x.clone(), y.clone()),
                Series::line("perturbation", x, y).with_mark(Mark::Points),
            ],
        }
    }

    #[test]
    fn svg_has_title_axis_labels_legend_and_curves() {
        let svg = sample().to_svg("t.svg").unwrap();
        assert!(svg.starts_with("<svg"), "{}", &svg[..80]);
        for text in [
            "Midpoint deflection of link 1",
            "time t [s]",
            "W1(L/2) [m]",
            "RKF45",
            "perturbation",
        ] {
            assert!(svg.contains(text), "missing `{text}`");
        }
        assert!(
            svg.contains("<text"),
            "text is written as SVG text elements"
        );
        assert!(svg.contains("<polyline"), "the line series is drawn");
        assert!(svg.contains("<circle"), "the point series is drawn");
    }

    #[test]
    fn bad_data_is_an_error() {
        let mut p = sample();
        p.series[0].y.pop();
        assert!(matches!(p.to_svg("x"), Err(AppError::Plot { .. })));
        let empty = Plot {
            series: vec![Series::line("nan", vec![f64::NAN], vec![1.0])],
            ..sample()
        };
        assert!(matches!(empty.to_svg("x"), Err(AppError::Plot { .. })));
    }

    #[test]
    fn ticks() {
        for (v, s) in [
            (0.0, "0"),
            (0.5, "0.5"),
            (12.25, "12.25"),
            (1e-7, "1.00e-7"),
            (2.5e5, "2.50e5"),
        ] {
            assert_eq!(tick(v), s);
        }
    }
}
