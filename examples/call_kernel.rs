//! Call a generated kernel from Rust: `shoal::generated::<model>` has one function per kernel
//! of `model/<model>.toml`, with typed parameter, input and output structs.
//!
//! `cargo run --release --example call_kernel`
use shoal::generated::two_link as tl;

fn main() {
    // the paper's robot: m_t = lambda_t = 1, m_h = lambda_h = 2, J = m lambda^2 / 4, spring k = 1
    let p = tl::Params {
        m_h: 2.0,
        m_t: 1.0,
        lambda_h: 2.0,
        lambda_t: 1.0,
        J_h: 2.0,
        J_t: 0.25,
        k: 1.0,
        c: 0.0,
    };
    // the passive robot released from rest with its joint bent to 0.5 rad
    let out = tl::regular_spring(
        &p,
        &tl::RegularSpringIn {
            x: 0.0,
            y: 0.0,
            theta: 0.0,
            alpha: 0.5,
            alphadot: 0.0,
            v: 0.0,
            Xdot: 0.0,
            Ydot: 0.0,
            Xddot: 0.0,
            Yddot: 0.0,
        },
    );
    println!(
        "alphaddot = {:.6} rad/s^2 (the spring pulls the joint back), thetadot = {}",
        out.alphaddot, out.thetadot
    );
    println!(
        "regular_spring: {} operations per call",
        tl::REGULAR_SPRING_OPS.total()
    );
    // the same kernel by name, over the descriptor (what Python and the runtime use)
    let d = &tl::DESCRIPTOR;
    let k = d
        .kernels
        .iter()
        .find(|k| k.name == "regular_spring")
        .unwrap();
    println!("inputs: {:?}", k.inputs);
    println!("outputs: {:?}", k.outputs);
}
