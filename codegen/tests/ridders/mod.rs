//! Test support: the derivative of a vector function by Ridders' method, shared by the
//! generator's Jacobian tests (`jacobian_random.rs`) and the root crate's generated-code tests
//! (`tests/generated_vs_interpreter.rs`, which includes this file by path).

/// The derivative of `f` at 0 by Ridders' method (see [`tableau`]), run twice from starting
/// steps `h0` and `h0 / 3.7` (tableaux that share no step); the result with the smaller
/// estimated error, and as its error the larger of the two estimates and the distance between
/// the two results. One tableau's own estimate is a heuristic that can undershoot (once, on a
/// random model, 7e-7 estimated for a quotient 7e-6 off); two independent extrapolations that
/// agree are much harder to fool. `None` where `f` cannot be evaluated.
pub fn ridders(f: impl Fn(f64) -> Option<Vec<f64>>, h0: f64) -> Option<(Vec<f64>, f64)> {
    let (a, ea) = tableau(&f, h0)?;
    let (b, eb) = tableau(&f, h0 / 3.7)?;
    let apart = a
        .iter()
        .zip(&b)
        .fold(0.0_f64, |m, (x, y)| m.max((x - y).abs()));
    let err = ea.max(eb).max(apart);
    Some((if ea <= eb { a } else { b }, err))
}

/// One Ridders tableau: central differences at steps `h0 / 1.4^k`, extrapolated to zero step
/// in a Neville tableau (Richardson's extrapolation repeated, the error of each order
/// estimated from the previous one); the estimate with the smallest estimated error, with that
/// estimate (elementwise in the max norm).
fn tableau(f: &impl Fn(f64) -> Option<Vec<f64>>, h0: f64) -> Option<(Vec<f64>, f64)> {
    const SHRINK: f64 = 1.4;
    const STEPS: usize = 10;
    let dist = |a: &[f64], b: &[f64]| {
        a.iter()
            .zip(b)
            .fold(0.0_f64, |m, (x, y)| m.max((x - y).abs()))
    };
    let central = |h: f64| -> Option<Vec<f64>> {
        let (p, m) = (f(h)?, f(-h)?);
        Some(p.iter().zip(&m).map(|(a, b)| (a - b) / (2.0 * h)).collect())
    };
    let mut h = h0;
    let mut table: Vec<Vec<Vec<f64>>> = vec![vec![central(h)?]];
    let (mut best, mut best_err) = (table[0][0].clone(), f64::INFINITY);
    for i in 1..STEPS {
        h /= SHRINK;
        let mut row = vec![central(h)?];
        let mut fac = SHRINK * SHRINK;
        for j in 1..=i {
            let (prev, cur) = (&table[i - 1][j - 1], &row[j - 1]);
            let next: Vec<f64> = cur
                .iter()
                .zip(prev)
                .map(|(c, p)| (c * fac - p) / (fac - 1.0))
                .collect();
            fac *= SHRINK * SHRINK;
            let err = dist(&next, cur).max(dist(&next, prev));
            if err <= best_err {
                best_err = err;
                best = next.clone();
            }
            row.push(next);
        }
        // Stop when the higher order has become clearly worse (rounding took over).
        let stalled = dist(&row[i], &table[i - 1][i - 1]) >= 2.0 * best_err;
        table.push(row);
        if stalled {
            break;
        }
    }
    Some((best, best_err))
}
