//! The HTML report of `flexdyn reproduce`: one section per figure with the plot, a caption,
//! the paper's claim and what flexdyn measured.
//!
//! Every measured sentence is built by the figure's code from the data that figure writes, so
//! the report never states a canned number.

use std::fmt::Write as _;
use std::path::Path;

use super::AppError;

/// Whether the data support the paper's claim.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Verdict {
    /// The data agree with the claim.
    Confirmed,
    /// The data contradict the claim, or the claim does not follow from the equations.
    NotConfirmed,
    /// The claim is qualitative or only partly borne out; see the text.
    Qualified,
}

impl Verdict {
    /// The verdict as a person writes it: "confirmed", "not confirmed", "qualified".
    pub fn word(self) -> &'static str {
        match self {
            Self::Confirmed => "confirmed",
            Self::NotConfirmed => "not confirmed",
            Self::Qualified => "qualified",
        }
    }
}

/// One figure of the report.
#[derive(Clone, Debug, PartialEq)]
pub struct FigureReport {
    /// Short id, e.g. `fig4`; the SVG and CSV are `<id>.svg`, `<id>.csv`.
    pub id: String,
    /// The figure's title.
    pub title: String,
    /// What is plotted and how it was computed.
    pub caption: String,
    /// What the paper says about it.
    pub claim: String,
    /// What flexdyn measured, sentence by sentence, computed from the data.
    pub measured: Vec<String>,
    /// Verdict on the claim.
    pub verdict: Verdict,
}

fn esc(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

/// The report page for `figures`, with a preamble paragraph `intro`.
pub fn render(intro: &[String], figures: &[FigureReport]) -> String {
    let mut h = String::new();
    h.push_str(
        "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n\
         <title>flexdyn — reproduction of Figures 4–10</title>\n<style>\n\
         body{font-family:sans-serif;max-width:60em;margin:2em auto;line-height:1.45;color:#222}\n\
         figure{margin:1em 0}img{max-width:100%;border:1px solid #ddd}\n\
         .claim{background:#f4f4f4;padding:.5em 1em}.verdict{font-weight:bold}\n\
         .confirmed{color:#2a7a2a}.not-confirmed{color:#b02020}.qualified{color:#a06000}\n\
         </style>\n</head>\n<body>\n<h1>flexdyn — reproduction of Figures 4–10</h1>\n",
    );
    for p in intro {
        let _ = writeln!(h, "<p>{}</p>", esc(p));
    }
    h.push_str("<ul>\n");
    for f in figures {
        let _ = writeln!(
            h,
            "<li><a href=\"#{0}\">{0}: {1}</a></li>",
            esc(&f.id),
            esc(&f.title)
        );
    }
    h.push_str("</ul>\n");
    for f in figures {
        let id = esc(&f.id);
        let _ = writeln!(h, "<section id=\"{id}\">\n<h2>{id}: {}</h2>", esc(&f.title));
        let _ = writeln!(
            h,
            "<figure><img src=\"{id}.svg\" alt=\"{}\"><figcaption>{} (data: <a href=\"{id}.csv\">{id}.csv</a>)</figcaption></figure>",
            esc(&f.title),
            esc(&f.caption)
        );
        let _ = writeln!(
            h,
            "<p class=\"claim\"><b>The paper:</b> {}</p>",
            esc(&f.claim)
        );
        h.push_str("<p><b>flexdyn measured:</b></p>\n<ul>\n");
        for m in &f.measured {
            let _ = writeln!(h, "<li>{}</li>", esc(m));
        }
        h.push_str("</ul>\n");
        let cls = f.verdict.word().replace(' ', "-");
        let _ = writeln!(
            h,
            "<p class=\"verdict {cls}\">Verdict: {}</p>\n</section>",
            f.verdict.word()
        );
    }
    h.push_str("</body>\n</html>\n");
    h
}

/// Writes the report to `dir/index.html`, atomically.
pub fn write(dir: &Path, intro: &[String], figures: &[FigureReport]) -> Result<(), AppError> {
    Ok(crate::output::write_atomic(
        &dir.join("index.html"),
        render(intro, figures).as_bytes(),
    )?)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn report_links_every_figure_and_escapes_text() {
        let f = FigureReport {
            id: "fig6".into(),
            title: "Perturbation vs RKF45".into(),
            caption: "mode 1 & 2".into(),
            claim: "excellent agreement".into(),
            measured: vec!["max |Δ| < 1e-9 m".into()],
            verdict: Verdict::Confirmed,
        };
        let html = render(&["intro".into()], std::slice::from_ref(&f));
        assert!(html.contains("<img src=\"fig6.svg\""));
        assert!(html.contains("href=\"fig6.csv\""));
        assert!(html.contains("mode 1 &amp; 2"));
        assert!(html.contains("max |Δ| &lt; 1e-9 m"));
        assert!(html.contains("Verdict: confirmed"));
    }
}
