//! Test support: the derivative of a vector function by Ridders' method, shared by the
//! generator's Jacobian tests (`jacobian_random.rs`) and the root crate's generated-code tests
//! (`tests/generated_vs_interpreter.rs`, which includes this file by path).

/// The derivative of `f` at 0 by Ridders' method: central differences at steps `h0 / 1.4^k`,
/// extrapolated to zero step in a Neville tableau (Richardson's extrapolation repeated, the
/// error of each order estimated from the previous one); the estimate with the smallest
/// estimated error, with that estimate (elementwise in the max norm). `None` where `f` cannot
/// be evaluated.
pub fn ridders(f: impl Fn(f64) -> Option<Vec<f64>>, h0: f64) -> Option<(Vec<f64>, f64)> {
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
