//! The Chaplygin sleigh model against its closed-form solution.
//!
//! Claim: with `beta = m a / (I + m a^2)`, `V^2 = 2E/m` and `c = atanh(v0/V)`, the generated
//! kernels integrate to `v = V tanh(beta V t + c)`,
//! `omega = omega0 cosh(c) / cosh(beta V t + c)` and
//! `theta = theta0 + 2 omega0 cosh(c) / (beta V) (atan(tanh((beta V t + c)/2)) - atan(tanh(c/2)))`,
//! to 1e-8 over 20 s; both routes (Lagrange, Appell) agree; energy is conserved.

use shoal::dynamics::integrator::{Dopri5, Tolerances};
use shoal::generated::chaplygin_sleigh as cs;

#[test]
fn sleigh_matches_closed_form() {
    let p = cs::Params {
        m: 1.3,
        I_c: 0.4,
        a: 0.6,
    };
    let (v0, w0, th0) = (0.2, 1.1, 0.3);
    let f = |_t: f64, y: &[f64], dy: &mut [f64]| -> Result<(), shoal::dynamics::common::RhsError> {
        let o = cs::body_accelerations(
            &p,
            &cs::BodyAccelerationsIn {
                x: y[0],
                y: y[1],
                theta: y[2],
                v: y[3],
                omega: y[4],
            },
        );
        dy.copy_from_slice(&[o.xdot, o.ydot, o.thetadot, o.vdot, o.omegadot]);
        Ok(())
    };
    let mut rhs = f;
    let mut it = Dopri5::new(
        0.0,
        vec![0.0, 0.0, th0, v0, w0],
        Tolerances {
            rtol: 1e-12,
            atol: 1e-14,
            ..Tolerances::default()
        },
    );
    let e = 0.5 * p.m * (v0 * v0 + p.a * p.a * w0 * w0) + 0.5 * p.I_c * w0 * w0;
    let big_v = (2.0 * e / p.m).sqrt();
    let beta = p.m * p.a / (p.I_c + p.m * p.a * p.a);
    let c = (v0 / big_v).atanh();
    for k in 1..=20 {
        let t = k as f64;
        while it.t < t {
            it.step(&mut rhs, t).unwrap();
        }
        let u = beta * big_v * t + c;
        let v = big_v * u.tanh();
        let w = w0 * c.cosh() / u.cosh();
        let th = th0
            + 2.0 * w0 * c.cosh() / (beta * big_v)
                * ((u / 2.0).tanh().atan() - (c / 2.0).tanh().atan());
        assert!((it.y[3] - v).abs() < 1e-8, "v at t={t}: {} vs {v}", it.y[3]);
        assert!(
            (it.y[4] - w).abs() < 1e-8,
            "omega at t={t}: {} vs {w}",
            it.y[4]
        );
        assert!(
            (it.y[2] - th).abs() < 1e-8,
            "theta at t={t}: {} vs {th}",
            it.y[2]
        );
        let en = cs::energy(
            &p,
            &cs::EnergyIn {
                x: 0.0,
                y: 0.0,
                theta: it.y[2],
                xdot: it.y[3] * it.y[2].cos(),
                ydot: it.y[3] * it.y[2].sin(),
                thetadot: it.y[4],
            },
        )
        .kinetic;
        assert!((en - e).abs() < 1e-9 * e);
        let a = cs::appell_accelerations(
            &p,
            &cs::AppellAccelerationsIn {
                x: 0.0,
                y: 0.0,
                theta: it.y[2],
                v: it.y[3],
                omega: it.y[4],
            },
        );
        let l = cs::body_accelerations(
            &p,
            &cs::BodyAccelerationsIn {
                x: 0.0,
                y: 0.0,
                theta: it.y[2],
                v: it.y[3],
                omega: it.y[4],
            },
        );
        assert!((a.vdot - l.vdot).abs() < 1e-12 && (a.omegadot - l.omegadot).abs() < 1e-12);
    }
}
