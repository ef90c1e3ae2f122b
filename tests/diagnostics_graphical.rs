//! The generator's diagnostics printed by miette's graphical handler (the `fancy` feature,
//! which only the command line enables): code, position, source line, label and help.

use flexdyn_codegen::{Diagnostic, Span};

#[test]
fn miette_graphical_output_shows_the_source() {
    let src = "model m\nkinetic = dleta^2\n";
    let d = Diagnostic::error(
        "unknown-name",
        "unknown name `dleta`",
        Span::new(18, 23),
        "not declared",
    )
    .with_help("did you mean `delta`?")
    .with_note(Span::new(6, 7), "model named here");
    let report =
        miette::Report::new(d).with_source_code(miette::NamedSource::new("m.lag", src.to_string()));
    let mut out = String::new();
    let handler =
        miette::GraphicalReportHandler::new_themed(miette::GraphicalTheme::unicode_nocolor());
    let rendered = handler.render_report(&mut out, report.as_ref());
    assert!(rendered.is_ok());
    for needle in [
        "unknown-name",
        "m.lag:2:11",
        "kinetic = dleta^2",
        "not declared",
        "did you mean `delta`?",
    ] {
        assert!(out.contains(needle), "missing {needle:?} in\n{out}");
    }
}
