//! The derived equations of every model, as readable text and as LaTeX, pinned by insta
//! snapshots (`cargo insta review` after a deliberate change). These are what
//! `flexdyn derive` prints.

use std::path::Path;

#[test]
fn derived_equations_snapshots() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("models");
    let mut files: Vec<_> = std::fs::read_dir(&dir)
        .expect("models folder")
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "lag"))
        .collect();
    files.sort();
    assert!(files.len() >= 5);
    for path in files {
        let name = path
            .file_stem()
            .expect("stem")
            .to_string_lossy()
            .into_owned();
        let source = std::fs::read_to_string(&path).expect("model text");
        let d =
            flexdyn_codegen::derive(&format!("models/{name}.lag"), &source, &Default::default())
                .unwrap_or_else(|f| panic!("{f}"));
        insta::assert_snapshot!(
            format!("derived_{name}_text"),
            flexdyn_codegen::render_text(&d)
        );
        insta::assert_snapshot!(
            format!("derived_{name}_latex"),
            flexdyn_codegen::render_latex(&d)
        );
        // the JSON of a closed chain: the constraints' φ, G, ν and γ, and the inputs
        if !d.constraints.is_empty() {
            insta::assert_snapshot!(
                format!("derived_{name}_json"),
                serde_json::to_string_pretty(&flexdyn_codegen::summary(&d)).expect("json")
            );
        }
    }
}
