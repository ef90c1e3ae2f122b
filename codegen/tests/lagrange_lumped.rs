//! Lumped models derived by hand: the spring pendulum and the cart–pendulum, compared
//! symbolically (canonical forms must be identical) piece by piece.

mod sym_support;

use flexdyn_codegen::Derived;
use sym_support::{derive_src, expr};

const SPRING_PENDULUM: &str = "model spring_pendulum \"mass on a spring, swinging\"
param m [kg], k [N/m], l0 [m], g [m/s^2]
coord r [m], theta [rad]
kinetic = 1/2*m*(der(r)^2 + r^2*der(theta)^2)
potential = 1/2*k*(r - l0)^2 - m*g*r*cos(theta)
";

/// The residual of equation `k` equals `expected` (text over flat names) canonically.
fn check_residual(d: &mut Derived, k: usize, expected: &str) {
    let e = expr(&mut d.ctx, expected);
    let e = d.ctx.expand(e).expect("expand");
    let got = d.equations[k].residual;
    assert_eq!(
        got,
        e,
        "equation {k}: got {}, expected {}",
        d.ctx.text(got),
        d.ctx.text(e)
    );
}

fn check_piece(d: &mut Derived, got: flexdyn_codegen::ExprId, expected: &str, what: &str) {
    let e = expr(&mut d.ctx, expected);
    let e = d.ctx.expand(e).expect("expand");
    assert_eq!(
        got,
        e,
        "{what}: got {}, expected {}",
        d.ctx.text(got),
        d.ctx.text(e)
    );
}

#[test]
fn spring_pendulum_residuals() {
    let mut d = derive_src(SPRING_PENDULUM);
    check_residual(
        &mut d,
        0,
        "m*der(r,2) - m*r*der(theta)^2 + k*(r - l0) - m*g*cos(theta)",
    );
    check_residual(
        &mut d,
        1,
        "m*r^2*der(theta,2) + 2*m*r*der(r)*der(theta) + m*g*r*sin(theta)",
    );
}

#[test]
fn spring_pendulum_pieces() {
    let mut d = derive_src(SPRING_PENDULUM);
    let e0 = d.equations[0].clone();
    check_piece(&mut d, e0.mass[0], "m", "M_rr");
    check_piece(&mut d, e0.mass[1], "0", "M_rθ");
    check_piece(&mut d, e0.k0[0], "k", "K0_rr");
    check_piece(&mut d, e0.coriolis, "-m*r*der(theta)^2", "C_r");
    check_piece(&mut d, e0.forcing, "k*l0 + m*g*cos(theta)", "F_r");
    let e1 = d.equations[1].clone();
    check_piece(&mut d, e1.mass[1], "m*r^2", "M_θθ");
    check_piece(&mut d, e1.coriolis, "2*m*r*der(r)*der(theta)", "C_θ");
    check_piece(&mut d, e1.forcing, "-m*g*r*sin(theta)", "F_θ");
    assert!(!d.mass_constant, "{}", d.form_reason);
    assert!(!d.linear_parametric);
}

const CART_PENDULUM: &str = "model cart_pendulum
param M [kg], m [kg], l [m], g [m/s^2], c [N/m]
coord x [m], theta [rad]
prescribed f [N]
kinetic = 1/2*(M + m)*der(x)^2 + m*l*der(x)*der(theta)*cos(theta) + 1/2*m*l^2*der(theta)^2
potential = -m*g*l*cos(theta) + 1/2*c*x^2
force x = f
";

#[test]
fn cart_pendulum_residuals() {
    let mut d = derive_src(CART_PENDULUM);
    check_residual(
        &mut d,
        0,
        "(M + m)*der(x,2) + m*l*cos(theta)*der(theta,2) - m*l*sin(theta)*der(theta)^2 + c*x - f",
    );
    check_residual(
        &mut d,
        1,
        "m*l^2*der(theta,2) + m*l*cos(theta)*der(x,2) + m*g*l*sin(theta)",
    );
    let e0 = d.equations[0].clone();
    check_piece(&mut d, e0.mass[1], "m*l*cos(theta)", "M_xθ");
    check_piece(&mut d, e0.k0[0], "c", "K0_xx");
    check_piece(&mut d, e0.forcing, "f", "F_x");
    check_piece(&mut d, e0.coriolis, "-m*l*sin(theta)*der(theta)^2", "C_x");
}

/// A linear rheonomic model: a mass on a spring whose support moves as u(t), and whose
/// stiffness is modulated by a prescribed rate: K(t), N and constant M and K0 all appear.
const DRIVEN: &str = "model driven
param m [kg], k [N/m], a [kg]
coord q [m]
prescribed u [m], w [rad]
kinetic = 1/2*m*(der(q) + der(u))^2 + 1/2*a*q^2*der(w)^2
potential = 1/2*k*q^2
";

#[test]
fn driven_oscillator_is_linear_parametric() {
    let mut d = derive_src(DRIVEN);
    check_residual(&mut d, 0, "m*der(q,2) + m*der(u,2) - a*q*der(w)^2 + k*q");
    let e = d.equations[0].clone();
    check_piece(&mut d, e.mass[0], "m", "M");
    check_piece(&mut d, e.k0[0], "k", "K0");
    check_piece(&mut d, e.kt[0], "-a*der(w)^2", "K(t)");
    check_piece(&mut d, e.coupling[0], "m", "N_u");
    check_piece(&mut d, e.coupling[1], "0", "N_w");
    assert!(d.mass_constant);
    assert!(d.linear_parametric, "{}", d.form_reason);
}
