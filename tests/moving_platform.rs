//! A free platform given an initial velocity (`[platform] velocity = [vx, vy]`) carries the
//! whole school with it, and the physics is the same as from rest up to a Galilean boost:
//!
//! - the total linear momentum at t = 0 exceeds that of the school at rest by exactly
//!   `(M + sum of the robots' masses) v` (each robot's velocity is relative to the platform,
//!   so a boost adds `m v` to every body);
//! - the motion relative to the platform is that of the school at rest, and the platform's
//!   position is the rest run's plus `v t`.
//!
//! Bounds: the momentum identity holds to roundoff (1e-12 relative to the momenta). The two
//! runs take different steps (the boosted state has other magnitudes, so the error control
//! scales differently); each is within the integrator's global error of the exact motion,
//! which for the school of two at rtol 1e-12 was measured against the multiplier oracle at
//! 4.2e-10 m over 8 cycles (`tests/oracle_match.rs`, bound 1e-7 there). Their difference is
//! held to the same 1e-7.
use shoal::scenario::Scenario;

const SCHOOL: &str = "scenarios/paper/school_of_two.toml";
const V: [f64; 2] = [0.3, -0.2];

fn setups() -> (shoal::Setup, shoal::Setup) {
    let src = std::fs::read_to_string(SCHOOL).unwrap();
    let rest = Scenario::parse(SCHOOL, &src)
        .unwrap()
        .setup(SCHOOL)
        .unwrap();
    let moving_src = src.replace(
        "kind = \"free\"\nmass = 1.0",
        &format!(
            "kind = \"free\"\nmass = 1.0\nvelocity = [{}, {}]",
            V[0], V[1]
        ),
    );
    assert_ne!(moving_src, src, "the platform table was found");
    let moving = Scenario::parse(SCHOOL, &moving_src)
        .unwrap()
        .setup(SCHOOL)
        .unwrap();
    (rest, moving)
}

#[test]
fn the_boost_adds_the_whole_mass_times_v_to_the_momentum() {
    let (rest, moving) = setups();
    let (y_rest, y_moving) = (rest.system.initial_state(), moving.system.initial_state());
    assert_eq!(&y_moving[2..4], &V, "the platform starts at v");
    let p_rest = rest.system.momentum(0.0, &y_rest);
    let p_moving = moving.system.momentum(0.0, &y_moving);
    // the paper's robots: head 2 kg and tail 1 kg each, two robots, platform 1 kg
    let total_mass = 1.0 + 2.0 * (2.0 + 1.0);
    for k in 0..2 {
        let expected = p_rest[k] + total_mass * V[k];
        assert!(
            (p_moving[k] - expected).abs() <= 1e-12 * expected.abs().max(1.0),
            "momentum {k}: {} against {expected}",
            p_moving[k]
        );
    }
}

#[test]
fn the_relative_motion_is_that_of_the_school_at_rest() {
    let (rest, moving) = setups();
    let run = |s: &shoal::Setup| shoal::run(&s.system, None, &s.options, |_| {}).unwrap();
    let (a, b) = (run(&rest), run(&moving));
    assert_eq!(a.samples.len(), b.samples.len());
    let mut worst: f64 = 0.0;
    for (sa, sb) in a.samples.iter().zip(&b.samples) {
        assert_eq!(sa.t, sb.t);
        // platform position: the rest run's plus v t; velocity: plus v
        worst = worst.max((sb.y[0] - (sa.y[0] + V[0] * sa.t)).abs());
        worst = worst.max((sb.y[1] - (sa.y[1] + V[1] * sa.t)).abs());
        worst = worst.max((sb.y[2] - (sa.y[2] + V[0])).abs());
        worst = worst.max((sb.y[3] - (sa.y[3] + V[1])).abs());
        // every robot entry is relative to the platform: the same
        for (ya, yb) in sa.y[4..].iter().zip(&sb.y[4..]) {
            worst = worst.max((ya - yb).abs());
        }
    }
    assert!(
        worst <= 1e-7,
        "largest deviation from the boosted rest run: {worst:e}"
    );
    let m = b.diagnostics.max_momentum_error.unwrap();
    assert!(
        m <= 1e-8,
        "momentum conserved on the moving platform too: {m:e}"
    );
}

#[test]
fn a_velocity_of_the_wrong_length_names_its_key() {
    let src = std::fs::read_to_string(SCHOOL).unwrap().replace(
        "kind = \"free\"\nmass = 1.0",
        "kind = \"free\"\nmass = 1.0\nvelocity = [0.3, -0.2, 9.0]",
    );
    let e = Scenario::parse(SCHOOL, &src).unwrap_err().to_string();
    // `[platform]` is a tagged table, read whole: the error names the table and its line
    assert!(e.contains("in `platform`"), "{e}");
    assert!(e.contains("expected exactly 2 numbers"), "{e}");
}
