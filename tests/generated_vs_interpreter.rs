//! The generated code and the generator's interpreter agree, for every model in `models/`, at
//! random points: the mass matrix, the right-hand side, the accelerations and the energies, to
//! 1e-12 relative (in the max norm of each quantity).
//!
//! The two are independent evaluations of the same classified equations: the interpreter walks
//! the symbolic DAG with exact-rational coefficients rounded once; the generated code is the
//! emitted Rust, with hoisted constants and shared temporaries.

use std::collections::BTreeMap;

use flexdyn::runtime::basis::{Basis, LinkProperties, Normalisation, Theory};
use flexdyn::runtime::nalgebra::{SMatrix, SVector};
use flexdyn::runtime::{Dynamics, Prescribed};
use flexdyn_codegen::Derived;

const POINTS: usize = 25;
const TOL: f64 = 1e-12;

/// A small deterministic generator (SplitMix64), so failures reproduce.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^= z >> 31;
        (z >> 11) as f64 / (1u64 << 53) as f64
    }
    fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.next()
    }
}

fn derived(name: &str) -> Derived {
    let path = format!("{}/models/{name}.lag", env!("CARGO_MANIFEST_DIR"));
    let source = std::fs::read_to_string(&path).expect("model file");
    flexdyn_codegen::derive(&format!("models/{name}.lag"), &source, &Default::default())
        .unwrap_or_else(|f| panic!("{f}"))
}

/// Random values for everything the interpreter may ask for, except modal integrals.
fn random_point(d: &Derived, rng: &mut Rng) -> BTreeMap<String, f64> {
    let mut v = BTreeMap::new();
    for p in &d.params {
        // Physical parameters are positive; the link length must match the basis below.
        let value = if p.name == "L" {
            LinkProperties::table1().length
        } else {
            rng.range(0.5, 2.0)
        };
        v.insert(p.name.clone(), value);
    }
    for c in &d.coords {
        v.insert(c.name.clone(), rng.range(-1.0, 1.0));
        v.insert(format!("{}_dot", c.name), rng.range(-1.0, 1.0));
    }
    for p in &d.prescribed {
        v.insert(p.name.clone(), rng.range(-0.5, 0.5));
        v.insert(format!("{}_dot", p.name), rng.range(-1.0, 1.0));
        v.insert(format!("{}_ddot", p.name), rng.range(-1.0, 1.0));
    }
    v.insert("t".into(), rng.range(0.0, 1.0));
    v
}

fn close_vec(what: &str, model: &str, a: &[f64], b: &[f64]) {
    assert_eq!(a.len(), b.len());
    let scale = b.iter().fold(0.0_f64, |m, x| m.max(x.abs()));
    let err = a
        .iter()
        .zip(b)
        .fold(0.0_f64, |m, (x, y)| m.max((x - y).abs()));
    assert!(
        err <= TOL * scale.max(f64::MIN_POSITIVE),
        "{model}: {what} differs by {err:e} (scale {scale:e})\n generated   {a:?}\n interpreter {b:?}"
    );
}

macro_rules! compare {
    ($name:ident) => {{
        use flexdyn::models::$name as m;
        let name = stringify!($name);
        let d = derived(name);
        let mut rng = Rng(0x5EED ^ name.len() as u64);
        let mut solved = 0;
        for _ in 0..POINTS {
            let mut values = random_point(&d, &mut rng);
            let params = m::Params::from_lookup(|n| values.get(n).copied()).expect("all params");
            let integrals = if d.bases.is_empty() {
                m::Integrals::from_lookup(|_| None).expect("no integrals")
            } else {
                let modes = d
                    .integrals
                    .iter()
                    .flat_map(|i| i.factors.iter())
                    .map(|f| f.mode)
                    .max()
                    .unwrap_or(1) as usize;
                let theory = if d.bases.len() >= 2 {
                    Theory::Timoshenko
                } else {
                    Theory::EulerBernoulli
                };
                let basis = Basis::new(
                    &LinkProperties::table1(),
                    theory,
                    modes,
                    Normalisation::MaxPhi,
                )
                .expect("basis");
                m::Integrals::compute(&params, &basis).expect("integrals")
            };
            for n in m::Integrals::NAMES {
                values.insert(n.to_string(), integrals.get(n).expect("integral by name"));
            }
            let model = m::Model::new(params, integrals).expect("model");
            let q = SVector::<f64, { m::N }>::from_fn(|k, _| values[m::COORDINATES[k]]);
            let qd = SVector::<f64, { m::N }>::from_fn(|k, _| {
                values[&format!("{}_dot", m::COORDINATES[k])]
            });
            let p = Prescribed::<{ m::P }> {
                value: SVector::from_fn(|k, _| values[m::PRESCRIBED[k]]),
                rate: SVector::from_fn(|k, _| values[&format!("{}_dot", m::PRESCRIBED[k])]),
                accel: SVector::from_fn(|k, _| values[&format!("{}_ddot", m::PRESCRIBED[k])]),
            };
            let t = values["t"];
            let ev = flexdyn_codegen::interp::evaluate(&d, &values).expect("interpreter");
            let mass: SMatrix<f64, { m::N }, { m::N }> = model.mass(t, &q, &p);
            close_vec("mass", name, mass.as_slice(), ev.mass.as_slice());
            let rhs = Dynamics::rhs(&model, t, &q, &qd, &p);
            close_vec("rhs", name, rhs.as_slice(), ev.rhs.as_slice());
            if let Ok(a) = Dynamics::accelerations(&model, t, &q, &qd, &p) {
                close_vec("accelerations", name, a.as_slice(), ev.qddot.as_slice());
                solved += 1;
            }
            let lookup = |a| {
                values
                    .get(&flexdyn_codegen::interp::value_name(&d, a))
                    .copied()
                    .unwrap_or(f64::NAN)
            };
            let (kin, pot) = Dynamics::energy(&model, t, &q, &qd, &p);
            close_vec(
                "energy",
                name,
                &[kin, pot],
                &[
                    d.ctx.eval(d.kinetic, &lookup),
                    d.ctx.eval(d.potential, &lookup),
                ],
            );
        }
        assert!(
            solved > POINTS / 2,
            "{name}: the mass matrix was singular at most random points"
        );
    }};
}

#[test]
fn generated_code_matches_the_interpreter_for_every_model() {
    flexdyn::for_each_model!(compare);
}
