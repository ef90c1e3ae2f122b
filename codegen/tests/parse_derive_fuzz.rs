//! Robustness of the whole front half: random and mutated model text goes through parsing,
//! checking (names, indices, dimensions) and derivation (lowering, Lagrange's equations,
//! classification) — `flexdyn_codegen::derive`, as `build.rs` and `flexdyn check` run it.
//! No input may panic or hang, and every rejection is at least one diagnostic whose span
//! lies inside the input.
//!
//! Work is bounded: inputs are small (seeds of a few hundred bytes, at most 6 edits, or at
//! most 200 random bytes), the derivation runs with `max_terms = 20 000`, and each case has
//! a wall-clock budget of [`BUDGET`] (a hang detector, far above the measured cost: over
//! 9 000 cases in the dev profile on a loaded 2-core machine the slowest took 0.21 s, and
//! the default 600 cases take about 3 s; run with `--test-threads=1 --nocapture` to see the
//! figure).

use std::sync::mpsc;
use std::time::{Duration, Instant};

use flexdyn_codegen::parse_bytes;
use flexdyn_codegen::{GenerateOptions, Options, derive};
use proptest::prelude::*;

mod mutate;

/// Wall-clock budget of one case; exceeding it counts as a hang.
const BUDGET: Duration = Duration::from_secs(10);

/// The 3-RPR model cut down to one chain and one mode, so that a mutant derives quickly.
fn small_3rpr() -> String {
    include_str!("../../models/compliant_3rpr.lag")
        .replace("const modes = 3", "const modes = 1")
        .replace("index i in 1..3", "index i in 1..1")
}

fn seeds() -> Vec<String> {
    vec![
        include_str!("../../models/driven_oscillator.lag").to_string(),
        include_str!("../../models/spring_pendulum.lag").to_string(),
        include_str!("../../models/cart_pendulum.lag").to_string(),
        small_3rpr(),
    ]
}

/// Pieces a mutation inserts: the language's own tokens, so that mutants reach the checker
/// and the derivation rather than stopping in the lexer.
const FRAGMENTS: &[&str] = &[
    "(",
    ")",
    "[",
    "]",
    ",",
    "=",
    "+",
    "-",
    "*",
    "/",
    "^",
    "^2",
    "^-1",
    "^(1/2)",
    "^(1/3)",
    "..",
    "\n",
    " ",
    "0",
    "1",
    "2",
    "0.5",
    "1e-3",
    "x",
    "i",
    "j",
    "t",
    "L",
    "m",
    "q",
    "r",
    "theta",
    "delta[i, j]",
    "phi[j](x)",
    "der(",
    "der(q)",
    "der(theta)",
    "der(q, 2)",
    "dx(",
    "integral(x, 0, L, ",
    "sum(i, ",
    "sin(",
    "cos(",
    "exp(",
    "sqrt(",
    "ln(",
    "/ (q - q)",
    "param",
    "coord",
    "prescribed",
    "field",
    "kinetic = ",
    "potential = ",
    "force q = ",
    "[m]",
    "[kg]",
    "[1]",
    "[rad]",
    "[N m]",
    "[s]",
    "\"doc\"",
];

/// What one input came to.
#[derive(Debug)]
enum Outcome {
    Accepted,
    /// Rejected, with the (start, end) spans of its diagnostics.
    Rejected(Vec<(usize, usize)>),
}

/// The whole front half on raw bytes, as a `read`-like caller runs it.
fn front_half(bytes: &[u8]) -> Outcome {
    let spans =
        |d: &[flexdyn_codegen::Diagnostic]| d.iter().map(|d| (d.span.start, d.span.end)).collect();
    match parse_bytes(bytes) {
        Err(d) => Outcome::Rejected(spans(&d)),
        Ok(_) => {
            let text = std::str::from_utf8(bytes).unwrap_or_default();
            let opts = GenerateOptions {
                limits: Options { max_terms: 20_000 },
                ..Default::default()
            };
            match derive("fuzz.lag", text, &opts) {
                Ok(_) => Outcome::Accepted,
                Err(f) => Outcome::Rejected(spans(&f.diagnostics)),
            }
        }
    }
}

/// Slowest case seen, in microseconds (printed by `budget_report`).
static SLOWEST: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(0);

/// Runs one case on its own thread under the budget; checks the rejection's spans.
fn run(bytes: Vec<u8>) -> Result<(), TestCaseError> {
    let len = bytes.len();
    let (tx, rx) = mpsc::channel();
    let shown = String::from_utf8_lossy(&bytes).into_owned();
    let start = Instant::now();
    std::thread::spawn(move || {
        let out = std::panic::catch_unwind(|| front_half(&bytes));
        let _ = tx.send(out);
    });
    let out = match rx.recv_timeout(BUDGET) {
        Ok(Ok(out)) => out,
        Ok(Err(_)) => return Err(TestCaseError::fail(format!("panicked on {shown:?}"))),
        Err(_) => {
            return Err(TestCaseError::fail(format!(
                "no answer within {BUDGET:?} on {shown:?}"
            )));
        }
    };
    let micros = u64::try_from(start.elapsed().as_micros()).unwrap_or(u64::MAX);
    SLOWEST.fetch_max(micros, std::sync::atomic::Ordering::Relaxed);
    if let Outcome::Rejected(spans) = out {
        prop_assert!(
            !spans.is_empty(),
            "a rejection without a diagnostic: {shown:?}"
        );
        for (a, b) in spans {
            prop_assert!(
                a <= b && b <= len,
                "span {a}..{b} outside 0..{len} in {shown:?}"
            );
        }
    }
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 200, ..ProptestConfig::default() })]

    #[test]
    fn mutated_models_derive_or_are_diagnosed(
        seed in 0..4usize,
        edits in prop::collection::vec(mutate::edit(), 1..6),
    ) {
        let text = mutate::apply(&seeds()[seed], &edits, FRAGMENTS);
        run(text.into_bytes())?;
    }

    #[test]
    fn fragment_soup_derives_or_is_diagnosed(picks in prop::collection::vec(0..FRAGMENTS.len(), 0..80)) {
        let text: String = ["model m\nparam m [kg], L [m]\ncoord q [m]\nkinetic = 1/2 * m * der(q)^2\npotential = "]
            .into_iter()
            .chain(picks.iter().map(|&k| FRAGMENTS[k]))
            .collect();
        run(text.into_bytes())?;
    }

    #[test]
    fn arbitrary_bytes_are_diagnosed(bytes in prop::collection::vec(any::<u8>(), 0..200)) {
        run(bytes)?;
    }
}

/// The seeds themselves go all the way through (so mutants start from a model that
/// derives), and the slowest case so far is printed for the record.
#[test]
fn seeds_derive_and_budget_report() {
    for s in seeds() {
        assert!(matches!(front_half(s.as_bytes()), Outcome::Accepted), "{s}");
    }
    eprintln!(
        "slowest fuzz case so far in this process: {} µs (budget {BUDGET:?})",
        SLOWEST.load(std::sync::atomic::Ordering::Relaxed)
    );
}
