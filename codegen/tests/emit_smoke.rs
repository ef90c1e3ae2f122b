//! Emission of a hand-built derived model (an oscillator with a prescribed base).
use flexdyn_codegen::classify::{Derived, Equation, Item};
use flexdyn_codegen::sym::{Atom, Ctx};

fn item(name: &str) -> Item {
    Item {
        name: name.into(),
        base: name.into(),
        indices: vec![],
        unit: Some("m".into()),
        doc: None,
    }
}

#[test]
fn oscillator_emits() {
    let mut ctx = Ctx::new();
    let m = ctx.atom(Atom::Param(0));
    let k = ctx.atom(Atom::Param(1));
    let x = ctx.atom(Atom::Coord { index: 0, order: 0 });
    let xd = ctx.atom(Atom::Coord { index: 0, order: 1 });
    let ub = ctx.atom(Atom::Prescribed { index: 0, order: 0 });
    let ubd = ctx.atom(Atom::Prescribed { index: 0, order: 1 });
    let zero = ctx.zero();
    let neg_m = ctx.neg(m);
    let forcing = ctx.mul(vec![k, ub]);
    let half = ctx.rational(1, 2);
    let xd2 = ctx.pow(xd, 2);
    let ke = ctx.mul(vec![half, m, xd2]);
    let s = ctx.sub(x, ub);
    let s2 = ctx.pow(s, 2);
    let pe = ctx.mul(vec![half, k, s2]);
    let _ = ubd;
    let d = Derived {
        ctx,
        name: "osc".into(),
        description: Some("base-excited oscillator".into()),
        params: vec![item("m"), item("k")],
        coords: vec![item("x")],
        prescribed: vec![item("ub")],
        bases: vec![],
        integrals: vec![],
        kinetic: ke,
        potential: pe,
        forces: vec![zero],
        equations: vec![Equation {
            coord: 0,
            residual: zero,
            mass: vec![m],
            k0: vec![k],
            kt: vec![zero],
            coupling: vec![neg_m],
            coriolis: zero,
            forcing,
        }],
        mass_constant: true,
        linear_parametric: true,
        form_reason: String::new(),
    };
    let code = flexdyn_codegen::emit::emit(&d, "models/osc.lag").expect("emits");
    println!("{code}");
    assert!(code.contains("pub struct Model"));
}
