//! Shared test helpers: the paper's closed forms (as corrected in docs/physics.md), random
//! parameter sets, and a deterministic RNG.
#![allow(dead_code)]

use rand::rngs::SmallRng;
use rand::{Rng, SeedableRng};
use shoal::generated::two_link as tl;

pub fn rng(seed: u64) -> SmallRng {
    SmallRng::seed_from_u64(seed)
}

/// A random physical parameter set (head longer than tail, as in the paper).
pub fn random_params(r: &mut SmallRng) -> tl::Params {
    let lambda_t = r.gen_range(0.4..2.0);
    let lambda_h = lambda_t * r.gen_range(1.05..2.5);
    let m_h = r.gen_range(0.3..4.0);
    let m_t = r.gen_range(0.3..4.0);
    tl::Params {
        m_h,
        m_t,
        lambda_h,
        lambda_t,
        J_h: m_h * lambda_h * lambda_h * r.gen_range(0.05..0.5),
        J_t: m_t * lambda_t * lambda_t * r.gen_range(0.05..0.5),
        k: r.gen_range(0.1..3.0),
        c: 0.0,
    }
}

/// The paper's parameters: `m_t = lambda_t = 1`, `m_h = lambda_h = 2`, `J = m lambda^2/4`.
pub fn paper_params() -> tl::Params {
    tl::Params {
        m_h: 2.0,
        m_t: 1.0,
        lambda_h: 2.0,
        lambda_t: 1.0,
        J_h: 2.0,
        J_t: 0.25,
        k: 1.0,
        c: 0.0,
    }
}

pub fn earth(p: &tl::Params, a: f64) -> f64 {
    let (mh, mt, lh, lt, jh, jt) = (p.m_h, p.m_t, p.lambda_h, p.lambda_t, p.J_h, p.J_t);
    4.0 * jh
        + 4.0 * jt
        + (mh + 2.0 * mt) * lh * lh
        + (2.0 * mh + mt) * lt * lt
        + 4.0 * (mh + mt) * lh * lt * a.cos()
        + (mh * lh * lh + mt * lt * lt - 4.0 * jh - 4.0 * jt) * (2.0 * a).cos()
}

pub fn mars(p: &tl::Params, a: f64) -> f64 {
    let (mh, mt, lh, lt) = (p.m_h, p.m_t, p.lambda_h, p.lambda_t);
    -4.0 * (mh + mt) * (2.0 * (lh * lh + lt * lt) * a.cos() + lh * lt * (3.0 + (2.0 * a).cos()))
}

pub fn venus(p: &tl::Params, a: f64) -> f64 {
    let (mh, mt, lh, lt, jh, jt) = (p.m_h, p.m_t, p.lambda_h, p.lambda_t, p.J_h, p.J_t);
    -8.0 * (mh + mt) * (jt * lh * lh - jh * lt * lt) * a.cos()
        + lh * lt
            * (4.0 * jh * (2.0 * mh + mt) - 4.0 * jt * (mh + 2.0 * mt)
                + mh * mt * (lh - lt) * (lh + lt)
                + (4.0 * jh * mt - 4.0 * jt * mh + mh * mt * (lt * lt - lh * lh)) * (2.0 * a).cos())
}

/// Corrected closed form: `pdot = (Mars p + Venus alphadot) alphadot / (4 Earth sin alpha)`.
pub fn pdot_corrected(p: &tl::Params, a: f64, ad: f64, mom: f64) -> f64 {
    (mars(p, a) * mom + venus(p, a) * ad) * ad / (4.0 * earth(p, a) * a.sin())
}

/// As printed: `pdot = sin(alpha)/(4 Earth) (Mars p + Venus alphadot) alphadot`.
pub fn pdot_printed(p: &tl::Params, a: f64, ad: f64, mom: f64) -> f64 {
    a.sin() / (4.0 * earth(p, a)) * (mars(p, a) * mom + venus(p, a) * ad) * ad
}

/// Reconstruction as printed, with `cos alpha` restored: `(xdot, ydot, thetadot)`.
pub fn reconstruction(p: &tl::Params, th: f64, a: f64, ad: f64, mom: f64) -> [f64; 3] {
    let (mh, mt, lh, lt, jh, jt) = (p.m_h, p.m_t, p.lambda_h, p.lambda_t, p.J_h, p.J_t);
    let e = earth(p, a);
    let common = 4.0 * (lh + lt * a.cos()) * mom
        + (lh * (4.0 * jt + mh * lt * lt) + (mh * lh * lh - 4.0 * jh) * lt * a.cos()) * ad;
    let xd = th.cos() * a.sin() / e * common;
    let yd = th.sin() * a.sin() / e * common;
    let thd = (8.0 * mom * a.sin().powi(2)
        - (4.0 * jh
            + (mh + 2.0 * mt) * lh * lh
            + 2.0 * (mh + mt) * lh * lt * a.cos()
            + (mh * lh * lh - 4.0 * jh) * (2.0 * a).cos())
            * ad)
        / e;
    [xd, yd, thd]
}

/// The paper's momentum formula `p = J_h alphadot + (rho . qdot)/4`.
pub fn momentum_printed(p: &tl::Params, th: f64, a: f64, qd: [f64; 4]) -> f64 {
    let (mh, mt, lh, lt, jh, jt) = (p.m_h, p.m_t, p.lambda_h, p.lambda_t, p.J_h, p.J_t);
    let big = 2.0 * (mh + mt) * lt * a.cos() + lh * (mh + 2.0 * mt + mh * (2.0 * a).cos());
    let rx = (big * th.cos() - 2.0 * mh * (lt + lh * a.cos()) * a.sin() * th.sin()) / a.sin();
    let ry = 2.0 * mh * (lt + lh * a.cos()) * th.cos() + big * th.sin() / a.sin();
    let rth = 4.0 * (jh + jt) + mh * lt * lt + mh * lh * lt * a.cos();
    jh * qd[3] + (rx * qd[0] + ry * qd[1] + rth * qd[2]) / 4.0
}

/// `Delta` as printed.
pub fn delta(p: &tl::Params, a: f64) -> f64 {
    let (lh, lt) = (p.lambda_h, p.lambda_t);
    4.0 + 2.0 * lh * lh + lt * lt + 4.0 * lh * lt * a.cos() + (lt * lt - 4.0) * (2.0 * a).cos()
}

/// The paper's fields as printed: `(circlearrowleft, curlyvee)` in `(x, y, theta, alpha)` order.
pub fn paper_fields(p: &tl::Params, th: f64, a: f64) -> ([f64; 4], [f64; 4]) {
    let (lh, lt) = (p.lambda_h, p.lambda_t);
    let s = lh + lt * a.cos();
    let circ = [
        s * th.cos() / (2.0 * a.sin()),
        s * th.sin() / (2.0 * a.sin()),
        1.0,
        0.0,
    ];
    let d = delta(p, a);
    let vee = [
        4.0 * lh * a.sin() * th.cos() / d,
        4.0 * lh * a.sin() * th.sin() / d,
        -2.0 * lh * s / d,
        1.0,
    ];
    (circ, vee)
}

/// Relative difference with a floor on the scale.
pub fn rel(a: f64, b: f64, scale: f64) -> f64 {
    (a - b).abs() / scale.max(1e-300)
}

/// The error a scenario's source gives when it is parsed and set up as `path` (it must give one).
pub fn setup_error(path: &str, src: &str) -> String {
    shoal::scenario::Scenario::parse(path, src)
        .and_then(|sc| sc.setup_planned(path, |_, _| {}).map(|_| ()))
        .unwrap_err()
        .to_string()
}

/// Every one of `points` is reported reached, in order (increasing times), and at the sample
/// nearest each reported time robot 0's reference point is within `tolerance` of it, up to the
/// distance it rolls in half an output interval (`|v| dt / 2`: that sample is at most `dt / 2`
/// from the reported time).
pub fn assert_points_reached(
    setup: &shoal::scenario::Setup,
    res: &shoal::dynamics::driver::RunResult,
    points: &[[f64; 2]],
    tolerance: f64,
) {
    let sys = &setup.system;
    let [ix, iy] = res.positions[0];
    let d = sys.descriptor(0);
    let speed = sys.offset(0) + d.coordinates.len() + d.control.unwrap().speed;
    let dt = setup.options.output_interval;
    let reached = res
        .diagnostics
        .waypoints_reached
        .as_ref()
        .expect("reported");
    assert_eq!(reached.len(), points.len());
    let mut last = 0.0;
    for (k, p) in points.iter().enumerate() {
        let tr = reached[k].unwrap_or_else(|| panic!("point {k} {p:?} not reached"));
        assert!(
            tr > last,
            "point {k} reached at {tr} s, not after the one before ({last} s)"
        );
        let s = res
            .samples
            .iter()
            .min_by(|a, b| (a.t - tr).abs().total_cmp(&(b.t - tr).abs()))
            .unwrap();
        assert!((s.t - tr).abs() <= dt / 2.0 + 1e-9);
        let dist = (s.y[ix] - p[0]).hypot(s.y[iy] - p[1]);
        let slack = s.y[speed].abs() * dt / 2.0;
        assert!(
            dist <= tolerance + slack,
            "point {k} {p:?}: the reference point at {} s is {dist} m from it (tolerance {tolerance} + {slack})",
            s.t
        );
        last = tr;
    }
}

/// A `two_link` robot from the scenario shorthand.
pub fn two_link(
    position: [f64; 2],
    heading: f64,
    head: shoal::scenario::shorthand::Link,
    tail: shoal::scenario::shorthand::Link,
    joint: shoal::scenario::shorthand::Joint,
) -> Result<shoal::dynamics::system::Robot, shoal::dynamics::system::SystemError> {
    shoal::scenario::shorthand::robot(&tl::MODEL, position, heading, head, tail, joint)
}

/// A small deterministic generator (64-bit LCG), for tests that want the same points on every
/// machine without a dependency's version deciding them.
pub struct Lcg(pub u64);

impl Lcg {
    /// Uniform in `[0, 1)`.
    pub fn next(&mut self) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((self.0 >> 11) as f64) / ((1u64 << 53) as f64)
    }

    /// Uniform in `[lo, hi)`.
    pub fn in_range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.next()
    }
}
