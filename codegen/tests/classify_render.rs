//! Rendering: text, LaTeX and the JSON summary of a derived model.

mod sym_support;

use flexdyn_codegen::{render_latex, render_text, summary};
use sym_support::derive_src;

fn model(name: &str) -> String {
    let path = format!("{}/../models/{name}.lag", env!("CARGO_MANIFEST_DIR"));
    std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{path}: {e}"))
}

#[test]
fn text_of_the_spring_pendulum() {
    let d = derive_src(&model("spring_pendulum"));
    let text = render_text(&d);
    println!("{text}");
    let expected = include_str!("classify_render_spring_pendulum.txt");
    assert_eq!(text, expected);
}

#[test]
fn latex_of_the_spring_pendulum() {
    let d = derive_src(&model("spring_pendulum"));
    let tex = render_latex(&d);
    println!("{tex}");
    for want in [
        "0 &= -m g \\cos\\left(\\theta\\right) - m r \\dot{\\theta}^{2} + m \\ddot{r} - k l_{0} + k r",
        "K^{(0)}_{r,r} &= k",
        "M_{\\theta,\\theta} &= m r^{2}",
        "C_{r} &= -m r \\dot{\\theta}^{2}",
    ] {
        assert!(tex.contains(want), "missing {want:?} in\n{tex}");
    }
}

#[test]
fn latex_integral_table_of_the_3rpr() {
    let d = derive_src(&model("compliant_3rpr"));
    let tex = render_latex(&d);
    assert!(tex.contains("\\mathcal{I}_{1} &= \\int_{0}^{L}"), "{tex}");
    assert!(tex.contains("\\dot{\\delta}_{1,1}") || tex.contains("\\ddot{\\delta}_{1,1}"));
}

#[test]
fn json_summary_shape() {
    let d = derive_src(&model("compliant_3rpr"));
    let s = summary(&d);
    let v = serde_json::to_value(&s).expect("serialise");
    assert_eq!(v["name"], "compliant_3rpr");
    assert_eq!(v["coords"].as_array().map(Vec::len), Some(9));
    assert_eq!(v["coords"][1]["name"], "delta_1_2");
    assert_eq!(v["coords"][1]["indices"], serde_json::json!([1, 2]));
    assert_eq!(v["linear_parametric"], true);
    let eq = &v["equations"][0];
    assert_eq!(eq["coord"], "delta_1_1");
    assert_eq!(eq["mass"][0]["name"], "delta_1_1");
    assert_eq!(
        eq["mass"][0]["expr"],
        "rho1*i_phi_1_phi_1 + rhoI*i_psi_1_psi_1"
    );
    assert_eq!(eq["forcing"], "0");
    assert_eq!(v["integrals"][0]["lo"], "0");
    assert_eq!(v["integrals"][0]["hi"], "L");
    // deterministic: two derivations serialise identically
    let again =
        serde_json::to_string(&summary(&derive_src(&model("compliant_3rpr")))).expect("json");
    assert_eq!(serde_json::to_string(&s).expect("json"), again);
}
