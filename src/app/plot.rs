//! SVG line plots of the figures' data.
//!
//! plotters is used without its font backend (no font-kit, no system font libraries, so CI on a
//! fresh machine builds it). Its SVG backend writes text as `<text>` elements that the browser
//! lays out, so titles, axis labels and legends render; plotters only estimates their size for
//! the layout. Plots are drawn into a string and written with [`crate::output::write_atomic`].
//!
//! The legend is drawn in a band of its own below the chart, never inside the plot area, so
//! it cannot cover a curve whatever the data (a legend in a corner covered Figure 6's mode-1
//! peak).

use std::path::Path;

use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use super::{AppError, PlotError};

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
/// Height of the chart (title, axes, plot area); the legend band is added below it.
const HEIGHT: u32 = 520;
/// Left edge of the plot area (the chart's margin plus its y-label area): the legend starts
/// there, under the data it explains.
const LEGEND_LEFT: i32 = 16 + 84;
/// Height of one legend row, px.
const LEGEND_ROW: u32 = 24;
/// Legend text size, px.
const LEGEND_FONT: u32 = 14;
/// Width of a legend entry's mark sample, and the gaps after the sample and after the text.
const LEGEND_SAMPLE: i32 = 22;
const LEGEND_GAP: i32 = 8;
const LEGEND_SPACING: i32 = 24;

/// A generous estimate of the width of `text` at [`LEGEND_FONT`] in a sans-serif face (the
/// browser lays the text out; plotters has no fonts to measure it with).
fn text_width(text: &str) -> i32 {
    (text.chars().count() as f64 * 0.55 * LEGEND_FONT as f64).ceil() as i32
}

/// The legend entries laid out as a grid of equal columns, as many as fit the width: per row,
/// indices into `series`, each with its x offset from [`LEGEND_LEFT`].
fn legend_rows(series: &[Series]) -> Vec<Vec<(usize, i32)>> {
    let room = WIDTH as i32 - LEGEND_LEFT - 16;
    let widest = series
        .iter()
        .map(|s| LEGEND_SAMPLE + LEGEND_GAP + text_width(&s.label))
        .max()
        .unwrap_or(0);
    let column = widest + LEGEND_SPACING;
    let columns = ((room + LEGEND_SPACING) / column).clamp(1, series.len().max(1) as i32) as usize;
    (0..series.len())
        .collect::<Vec<_>>()
        .chunks(columns)
        .map(|row| {
            row.iter()
                .enumerate()
                .map(|(c, &i)| (i, c as i32 * column))
                .collect()
        })
        .collect()
}

/// Height of the legend band for `rows` rows (a little air above and below).
fn legend_height(rows: u32) -> u32 {
    if rows == 0 { 0 } else { rows * LEGEND_ROW + 12 }
}

/// Draws the legend into its band: per series a sample of its own mark (a line, two dashes,
/// or a dot) in its colour, then its label.
fn draw_legend<DB: DrawingBackend>(
    area: &DrawingArea<DB, plotters::coord::Shift>,
    series: &[Series],
) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
    let font = ("sans-serif", LEGEND_FONT).into_font().color(&BLACK);
    let style = font.pos(Pos::new(HPos::Left, VPos::Center));
    for (r, row) in legend_rows(series).iter().enumerate() {
        let y = 6 + (r as u32 * LEGEND_ROW + LEGEND_ROW / 2) as i32;
        for &(i, dx) in row {
            let (s, c) = (&series[i], color(i));
            let x = LEGEND_LEFT + dx;
            let line = |a: i32, b: i32| PathElement::new(vec![(a, y), (b, y)], c.stroke_width(2));
            match s.mark {
                Mark::Line => area.draw(&line(x, x + LEGEND_SAMPLE))?,
                Mark::Dashed => {
                    area.draw(&line(x, x + 8))?;
                    area.draw(&line(x + 13, x + LEGEND_SAMPLE))?;
                }
                Mark::Points => area.draw(&Circle::new(
                    (x + LEGEND_SAMPLE / 2, y),
                    3,
                    c.stroke_width(1),
                ))?,
            }
            area.draw(&Text::new(
                s.label.clone(),
                (x + LEGEND_SAMPLE + LEGEND_GAP, y),
                style.clone(),
            ))?;
        }
    }
    Ok(())
}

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
        let perr = |e: PlotError| AppError::Plot {
            name: name.to_string(),
            error: e,
        };
        for s in &self.series {
            if s.x.len() != s.y.len() {
                return Err(perr(PlotError::Lengths {
                    label: s.label.clone(),
                    x: s.x.len(),
                    y: s.y.len(),
                }));
            }
        }
        let (x0, x1) = bounds(self.series.iter().flat_map(|s| s.x.iter().copied()))
            .ok_or_else(|| perr(PlotError::NoData))?;
        let (y0, y1) = bounds(self.series.iter().flat_map(|s| s.y.iter().copied()))
            .ok_or_else(|| perr(PlotError::NoData))?;
        let pad = 0.05 * (y1 - y0);
        let (y0, y1) = (y0 - pad, y1 + pad);

        let mut svg = String::new();
        {
            let rows = legend_rows(&self.series).len() as u32;
            let root = SVGBackend::with_string(&mut svg, (WIDTH, HEIGHT + legend_height(rows)))
                .into_drawing_area();
            root.fill(&WHITE).map_err(|e| perr(e.into()))?;
            // The legend gets a band of its own under the chart, so it never covers data.
            let (chart_area, legend_area) = root.split_vertically(HEIGHT);
            let mut chart = ChartBuilder::on(&chart_area)
                .caption(&self.title, ("sans-serif", 22))
                .margin(16)
                .x_label_area_size(48)
                .y_label_area_size(84)
                .build_cartesian_2d(x0..x1, y0..y1)
                .map_err(|e| perr(e.into()))?;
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
                .map_err(|e| perr(e.into()))?;
            for (i, s) in self.series.iter().enumerate() {
                let c = color(i);
                let pts: Vec<(f64, f64)> =
                    s.x.iter()
                        .zip(&s.y)
                        .map(|(&a, &b)| (a, b))
                        .filter(|(a, b)| a.is_finite() && b.is_finite())
                        .collect();
                // Only the curves go inside the plot area; the legend is drawn below it.
                match s.mark {
                    Mark::Line => {
                        chart
                            .draw_series(LineSeries::new(pts, c.stroke_width(2)))
                            .map_err(|e| perr(e.into()))?;
                    }
                    Mark::Dashed => {
                        chart
                            .draw_series(DashedLineSeries::new(pts, 8, 5, c.stroke_width(2)))
                            .map_err(|e| perr(e.into()))?;
                    }
                    Mark::Points => {
                        let step = (pts.len() / 60).max(1);
                        chart
                            .draw_series(
                                pts.into_iter()
                                    .step_by(step)
                                    .map(|p| Circle::new(p, 3, c.stroke_width(1))),
                            )
                            .map_err(|e| perr(e.into()))?;
                    }
                }
            }
            draw_legend(&legend_area, &self.series).map_err(|e| perr(e.into()))?;
            root.present().map_err(|e| perr(e.into()))?;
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

    /// The `y` of the `<text>` element whose content is `label`.
    fn text_y(svg: &str, label: &str) -> f64 {
        // plotters writes the text on a line of its own inside the element.
        let end = svg
            .find(&format!(">\n{label}\n</text>"))
            .unwrap_or_else(|| panic!("no text `{label}`"));
        let tag = &svg[svg[..end].rfind("<text").unwrap()..end];
        let y = tag
            .split(" y=\"")
            .nth(1)
            .unwrap()
            .split('"')
            .next()
            .unwrap();
        y.parse().unwrap()
    }

    #[test]
    fn the_legend_is_below_the_plot_area_and_covers_no_data() {
        // Curves that fill the whole plot area, corners included, and enough long labels to
        // need more than one legend row.
        let x: Vec<f64> = (0..200).map(|k| k as f64).collect();
        let series: Vec<Series> = (0..5)
            .map(|j| {
                let y = x
                    .iter()
                    .map(|v| ((v + 40.0 * j as f64) * 0.05).sin())
                    .collect();
                Series::line(format!("a long legend label for curve {j}"), x.clone(), y)
            })
            .collect();
        let rows = legend_rows(&series).len();
        assert!(rows >= 2, "{rows} rows");
        let plot = Plot {
            title: "t".into(),
            x_label: "x".into(),
            y_label: "y".into(),
            series,
        };
        let svg = plot.to_svg("t.svg").unwrap();
        let height = (HEIGHT + legend_height(rows as u32)) as f64;
        assert!(
            svg.contains(&format!("height=\"{height}\"")),
            "{}",
            &svg[..200]
        );
        // Every curve point lies above the chart's bottom edge ...
        let (mut lowest, mut curves) = (0.0_f64, 0);
        for poly in svg.split("<polyline").skip(1) {
            let pts = poly
                .split("points=\"")
                .nth(1)
                .unwrap()
                .split('"')
                .next()
                .unwrap();
            let pts: Vec<&str> = pts.split_whitespace().collect();
            // The curves have 200 points; two-point lines are the legend's mark samples.
            if pts.len() <= 2 {
                continue;
            }
            curves += 1;
            for p in pts {
                let y: f64 = p.split(',').nth(1).unwrap().parse().unwrap();
                lowest = lowest.max(y);
            }
        }
        assert_eq!(curves, 5);
        assert!(
            lowest > 0.0 && lowest < HEIGHT as f64,
            "lowest curve point {lowest}"
        );
        // ... and every legend entry below it, inside the picture.
        for j in 0..5 {
            let y = text_y(&svg, &format!("a long legend label for curve {j}"));
            assert!(y > HEIGHT as f64 && y < height, "label {j} at y = {y}");
        }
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
