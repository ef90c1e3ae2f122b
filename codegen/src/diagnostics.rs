//! Diagnostics: every error in a model is a [`Diagnostic`] with a span, a label and, where
//! possible, a help sentence that says what to do.
//!
//! Passes collect their errors in a [`Diagnostics`] accumulator so that the user sees all of a
//! phase's errors at once. [`render`] turns them into deterministic, colourless, rustc-style
//! text (what tests snapshot and what build scripts print); [`Diagnostic`] is also a
//! [`miette::Diagnostic`], so a caller with miette's `fancy` feature (the CLI) can print it
//! graphically with the source attached (the generator itself does not need `fancy`).
//!
//! ```text
//! error[unknown-name]: unknown name `dleta`
//!  --> models/m.lag:7:15
//!   |
//! 7 | kinetic = 1/2*dleta^2
//!   |               ^^^^^ not declared
//!   |
//!   = help: did you mean `delta`?
//! ```
//!
//! Columns count characters (1-based), not bytes; in the echoed source line a tab is shown as
//! four spaces and the caret line follows suit, so tabs and non-ASCII text do not misplace it.

use std::fmt;

pub mod messages;

/// A byte range `start..end` in the model source.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Default)]
pub struct Span {
    /// Offset of the first byte.
    pub start: usize,
    /// Offset one past the last byte.
    pub end: usize,
}

impl Span {
    /// The span `start..end`.
    pub fn new(start: usize, end: usize) -> Self {
        Self { start, end }
    }

    /// The smallest span covering both.
    pub fn to(self, other: Span) -> Span {
        Span::new(self.start.min(other.start), self.end.max(other.end))
    }
}

/// One error, positioned in the model source.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Diagnostic {
    /// A short, stable, kebab-case identifier of the kind of error, e.g. `"unknown-name"`;
    /// tests and tools match on it instead of on the wording.
    pub code: &'static str,
    /// The one-line message.
    pub message: String,
    /// Where the offending text is (byte offsets into the source).
    pub span: Span,
    /// A few words printed beside the caret.
    pub label: String,
    /// A sentence that says what to do, if there is one.
    pub help: Option<String>,
    /// Secondary positions with an explanation, e.g. where a name was first declared.
    pub notes: Vec<(Span, String)>,
}

impl Diagnostic {
    /// An error of kind `code` at `span`.
    pub fn error(
        code: &'static str,
        message: impl Into<String>,
        span: Span,
        label: impl Into<String>,
    ) -> Self {
        Self {
            code,
            message: message.into(),
            span,
            label: label.into(),
            help: None,
            notes: Vec::new(),
        }
    }

    /// The same error with a help sentence (replacing any earlier one).
    pub fn with_help(mut self, help: impl Into<String>) -> Self {
        self.help = Some(help.into());
        self
    }

    /// The same error with one more secondary note at `span`.
    pub fn with_note(mut self, span: Span, text: impl Into<String>) -> Self {
        self.notes.push((span, text.into()));
        self
    }
}

impl fmt::Display for Diagnostic {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.message)
    }
}

impl std::error::Error for Diagnostic {}

impl miette::Diagnostic for Diagnostic {
    fn code<'a>(&'a self) -> Option<Box<dyn fmt::Display + 'a>> {
        Some(Box::new(self.code))
    }

    fn help<'a>(&'a self) -> Option<Box<dyn fmt::Display + 'a>> {
        self.help
            .as_ref()
            .map(|h| Box::new(h) as Box<dyn fmt::Display + 'a>)
    }

    fn labels(&self) -> Option<Box<dyn Iterator<Item = miette::LabeledSpan> + '_>> {
        let primary = miette::LabeledSpan::new_primary_with_span(
            Some(self.label.clone()),
            (
                self.span.start,
                self.span.end.saturating_sub(self.span.start),
            ),
        );
        let notes = self.notes.iter().map(|(span, text)| {
            miette::LabeledSpan::new_with_span(
                Some(text.clone()),
                (span.start, span.end.saturating_sub(span.start)),
            )
        });
        Some(Box::new(std::iter::once(primary).chain(notes)))
    }
}

/// An accumulator of diagnostics, so that a pass reports all of its errors, not the first.
#[derive(Clone, Debug, Default)]
pub struct Diagnostics {
    list: Vec<Diagnostic>,
}

impl Diagnostics {
    /// An empty accumulator.
    pub fn new() -> Self {
        Self::default()
    }

    /// Records one error.
    pub fn push(&mut self, diag: Diagnostic) {
        self.list.push(diag);
    }

    /// Whether no error has been recorded (the phase succeeded).
    pub fn is_empty(&self) -> bool {
        self.list.is_empty()
    }

    /// How many errors have been recorded.
    pub fn len(&self) -> usize {
        self.list.len()
    }

    /// The recorded errors, in source order (stable for errors at the same position), so the
    /// output reads top to bottom whatever order the pass found them in.
    pub fn into_vec(mut self) -> Vec<Diagnostic> {
        self.list.sort_by_key(|d| (d.span.start, d.span.end));
        self.list
    }

    /// `Ok(value)` if no error was recorded, otherwise every error: the error barrier
    /// between phases.
    pub fn finish<T>(self, value: T) -> Result<T, Vec<Diagnostic>> {
        if self.is_empty() {
            Ok(value)
        } else {
            Err(self.into_vec())
        }
    }
}

impl Extend<Diagnostic> for Diagnostics {
    fn extend<I: IntoIterator<Item = Diagnostic>>(&mut self, iter: I) {
        self.list.extend(iter);
    }
}

/// A resolved position: 1-based line and character column, and the text of that line.
struct Position<'s> {
    line: usize,
    column: usize,
    /// Byte offset of the start of the line.
    line_start: usize,
    text: &'s str,
}

/// Largest char boundary not after `offset` (offsets beyond the end clamp to the end).
fn floor_boundary(source: &str, offset: usize) -> usize {
    let mut o = offset.min(source.len());
    while !source.is_char_boundary(o) {
        o -= 1;
    }
    o
}

fn locate(source: &str, offset: usize) -> Position<'_> {
    let offset = floor_boundary(source, offset);
    let line_start = source[..offset].rfind('\n').map_or(0, |i| i + 1);
    let line_end = source[offset..]
        .find('\n')
        .map_or(source.len(), |i| offset + i);
    let line = source[..line_start].matches('\n').count() + 1;
    let column = source[line_start..offset].chars().count() + 1;
    let text = source[line_start..line_end].trim_end_matches('\r');
    Position {
        line,
        column,
        line_start,
        text,
    }
}

/// Terminal cells a char takes: 0 for combining marks, 2 for East Asian wide and emoji
/// blocks, 1 otherwise (a compact approximation of Unicode's East Asian Width).
fn cell_width(c: char) -> usize {
    let u = u32::from(c);
    let combining = matches!(u, 0x0300..=0x036F | 0x1AB0..=0x1AFF | 0x1DC0..=0x1DFF
        | 0x20D0..=0x20FF | 0xFE20..=0xFE2F | 0x200B..=0x200F);
    let wide = matches!(u, 0x1100..=0x115F | 0x2E80..=0x303E | 0x3041..=0x33FF
        | 0x3400..=0x4DBF | 0x4E00..=0x9FFF | 0xA000..=0xA4CF | 0xAC00..=0xD7A3
        | 0xF900..=0xFAFF | 0xFE30..=0xFE4F | 0xFF00..=0xFF60 | 0xFFE0..=0xFFE6
        | 0x1F300..=0x1F64F | 0x1F900..=0x1F9FF | 0x20000..=0x3FFFD);
    if combining {
        0
    } else if wide {
        2
    } else {
        1
    }
}

/// The echoed units of one char, each with its cell width: a tab becomes four spaces and a
/// control character `?`.
fn units(c: char, out: &mut Vec<(char, usize)>) {
    match c {
        '\t' => out.extend([(' ', 1); 4]),
        c if c.is_control() => out.push(('?', 1)),
        c => out.push((c, cell_width(c))),
    }
}

fn echo(text: &str) -> Vec<(char, usize)> {
    let mut out = Vec::with_capacity(text.len());
    for c in text.chars() {
        units(c, &mut out);
    }
    out
}

/// The widest source excerpt echoed, in chars; longer lines show a window around the span.
const MAX_ECHO: usize = 120;

/// Writes the `--> path:line:col`, the source line and the caret line for `span`. The caret
/// line is aligned in terminal cells, so tabs, combining marks and wide characters before
/// the span do not shift it.
fn snippet(out: &mut String, source: &str, path: &str, span: Span, label: &str, mark: char) {
    let pos = locate(source, span.start);
    let gutter = pos.line.to_string().len();
    let pad = " ".repeat(gutter);
    out.push_str(&format!("{pad}--> {path}:{}:{}\n", pos.line, pos.column));
    out.push_str(&format!("{pad} |\n"));
    let start = floor_boundary(source, span.start);
    let end = floor_boundary(source, span.end.max(span.start));
    let line_end = pos.line_start + pos.text.len();
    let start_in_line = start.min(line_end);
    // Underline to the end of the span or of the line, whichever comes first.
    let under_end = end.min(line_end).max(start_in_line);
    let line = echo(pos.text);
    let before = echo(&source[pos.line_start..start_in_line]).len();
    let inside = echo(&source[start_in_line..under_end]).len();
    // Window: the whole line if it fits, otherwise MAX_ECHO units from a little before the
    // span, with `…` marking what is cut.
    let first = if line.len() <= MAX_ECHO || before < MAX_ECHO / 2 {
        0
    } else {
        before - MAX_ECHO / 4
    };
    let last = (first + MAX_ECHO).min(line.len());
    let mut shown = String::new();
    let mut offset: usize = line[first..before.min(last)].iter().map(|u| u.1).sum();
    if first > 0 {
        shown.push('…');
        offset += 1;
    }
    shown.extend(line[first..last].iter().map(|u| u.0));
    if last < line.len() {
        shown.push('…');
    }
    let under_to = (before + inside).min(last).max(before.min(last));
    let under: usize = line[before.min(last)..under_to]
        .iter()
        .map(|u| u.1)
        .sum::<usize>()
        .max(1);
    out.push_str(format!("{} | {}", pos.line, shown).trim_end());
    out.push('\n');
    let label = if label.is_empty() {
        String::new()
    } else {
        format!(" {label}")
    };
    out.push_str(&format!(
        "{pad} | {}{}{label}\n",
        " ".repeat(offset),
        mark.to_string().repeat(under)
    ));
}

/// Renders diagnostics as plain rustc-style text: for each, `error[code]: message`, the
/// `path:line:column`, the source line, a `^^^` caret line under the offending text with the
/// label, then `= help: …` and any notes (with their own snippet, underlined with `-`).
/// The output depends only on the arguments, so it can be snapshot-tested.
pub fn render(diags: &[Diagnostic], path: &str, source: &str) -> String {
    let mut out = String::new();
    for (n, d) in diags.iter().enumerate() {
        if n > 0 {
            out.push('\n');
        }
        out.push_str(&format!("error[{}]: {}\n", d.code, d.message));
        snippet(&mut out, source, path, d.span, &d.label, '^');
        let gutter = " ".repeat(locate(source, d.span.start).line.to_string().len());
        if let Some(help) = &d.help {
            out.push_str(&format!("{gutter} |\n{gutter} = help: {help}\n"));
        }
        for (span, text) in &d.notes {
            out.push_str(&format!("note: {text}\n"));
            snippet(&mut out, source, path, *span, "", '-');
        }
    }
    if diags.len() > 1 {
        out.push_str(&format!("\nerror: {} errors in {path}\n", diags.len()));
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn check(source: &str, start: usize, end: usize, expected: &str) {
        let d = Diagnostic::error("test", "msg", Span::new(start, end), "here").with_help("do it");
        assert_eq!(render(&[d], "f.lag", source), expected);
    }

    #[test]
    fn caret_under_ascii() {
        check(
            "model m\nkinetic = dleta^2\n",
            18,
            23,
            "error[test]: msg\n --> f.lag:2:11\n  |\n2 | kinetic = dleta^2\n  |           ^^^^^ here\n  |\n  = help: do it\n",
        );
    }

    #[test]
    fn caret_after_tab_and_non_ascii() {
        // "\tµ = x": the tab shows as four spaces, µ is two bytes but one column.
        let src = "\tµ = bad";
        let start = src.find("bad").unwrap();
        check(
            src,
            start,
            start + 3,
            "error[test]: msg\n --> f.lag:1:6\n  |\n1 |     µ = bad\n  |         ^^^ here\n  |\n  = help: do it\n",
        );
    }

    #[test]
    fn caret_after_combining_and_wide_characters() {
        // θ̇ is θ plus a combining dot (one cell); 角 is wide (two cells). Columns still
        // count characters: `bad` is the 7th character of the line.
        let src = "θ̇ 角 bad";
        let start = src.find("bad").unwrap_or_default();
        check(
            src,
            start,
            start + 3,
            "error[test]: msg\n --> f.lag:1:6\n  |\n1 | θ̇ 角 bad\n  |      ^^^ here\n  |\n  = help: do it\n",
        );
    }

    #[test]
    fn span_at_end_of_file_and_out_of_range() {
        check(
            "ab",
            2,
            2,
            "error[test]: msg\n --> f.lag:1:3\n  |\n1 | ab\n  |   ^ here\n  |\n  = help: do it\n",
        );
        check(
            "ab",
            99,
            120,
            "error[test]: msg\n --> f.lag:1:3\n  |\n1 | ab\n  |   ^ here\n  |\n  = help: do it\n",
        );
    }

    #[test]
    fn span_inside_a_char_and_over_lines() {
        // Start inside the two bytes of µ: clamps to the start of µ.
        check(
            "µx\nyz",
            1,
            6,
            "error[test]: msg\n --> f.lag:1:1\n  |\n1 | µx\n  | ^^ here\n  |\n  = help: do it\n",
        );
    }

    #[test]
    fn long_lines_show_a_window_around_the_span() {
        let src = format!("{}BAD{}", "a ".repeat(200), " b".repeat(200));
        let start = src.find("BAD").unwrap_or_default();
        let d = Diagnostic::error("test", "msg", Span::new(start, start + 3), "here");
        let text = render(&[d], "f.lag", &src);
        let lines: Vec<&str> = text.lines().collect();
        // The echoed line and the caret line: `…` + 30 cells before, the span under `^^^`.
        assert!(lines[3].starts_with("1 | …a a "), "{text}");
        assert!(lines[3].ends_with('…'), "{text}");
        assert!(lines[3].chars().count() <= 4 + 2 + MAX_ECHO, "{text}");
        let caret = lines[4].find('^').unwrap_or_default();
        // Cells, not bytes: `…` is one cell but three bytes.
        let above: String = lines[3].chars().skip(caret).take(3).collect();
        assert_eq!(above, "BAD", "{text}");
        assert!(lines[4].ends_with("^^^ here"), "{text}");
    }

    #[test]
    fn notes_and_counts() {
        let src = "param a\nparam a\n";
        let d = Diagnostic::error(
            "duplicate-name",
            "`a` is declared twice",
            Span::new(14, 15),
            "again",
        )
        .with_note(Span::new(6, 7), "first declared here");
        let text = render(&[d.clone(), d], "f.lag", src);
        assert!(
            text.contains("note: first declared here\n --> f.lag:1:7\n"),
            "{text}"
        );
        assert!(
            text.contains("  |       - \n") || text.contains("  |       -\n"),
            "{text}"
        );
        assert!(text.ends_with("error: 2 errors in f.lag\n"), "{text}");
    }

    #[test]
    fn accumulator_sorts_by_position() {
        let mut ds = Diagnostics::new();
        ds.push(Diagnostic::error("b", "b", Span::new(5, 6), ""));
        ds.extend([Diagnostic::error("a", "a", Span::new(1, 2), "")]);
        assert_eq!(ds.len(), 2);
        let codes: Vec<_> = ds.into_vec().iter().map(|d| d.code).collect();
        assert_eq!(codes, ["a", "b"]);
        assert_eq!(Diagnostics::new().finish(3), Ok(3));
    }

    #[test]
    fn miette_diagnostic_carries_code_help_and_labels() {
        use miette::Diagnostic as _;
        let d = Diagnostic::error("unknown-name", "unknown", Span::new(0, 1), "x").with_help("h");
        assert_eq!(
            d.code().map(|c| c.to_string()).as_deref(),
            Some("unknown-name")
        );
        assert_eq!(d.help().map(|h| h.to_string()).as_deref(), Some("h"));
        assert_eq!(d.labels().map(|l| l.count()), Some(1));
    }
}
