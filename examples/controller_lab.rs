//! Probe the heading controller's directions along a run: |c|, the joint-task authority
//! g.n and the reference alpha_ref. `cargo run --release --example controller_lab -- FILE`
//! Written against the model trait: it runs for any model with a `[runtime.control]`.
use shoal::control::{alpha_reference, Law, Pose};
use shoal::scenario::Scenario;
use std::path::Path;

fn main() {
    let path = std::env::args()
        .nth(1)
        .unwrap_or_else(|| "scenarios/paper/circle.toml".into());
    let sc = Scenario::load(Path::new(&path)).expect("scenario");
    let setup = sc.setup(&path).expect("valid");
    let res = shoal::dynamics::driver::run(
        &setup.system,
        setup.controller.clone(),
        &setup.options,
        |_| {},
    )
    .expect("run");
    let sys = &setup.system;
    let ctrl = setup.controller.as_ref().unwrap().heading();
    let d = sys.descriptor(0);
    let c = d.control.expect("a model with [runtime.control]");
    let h = d.heading.expect("a heading");
    let r = &sys.robots[0];
    for s in res.samples.iter().step_by(20) {
        let st = sys.robot_state(s.t, &s.y, 0);
        let [phi, c_x, c_y] = r.model.heading_affine(&r.params, st.q(), st.u()).unwrap();
        let cp = sys.coupling(&st, 0, [s.y[2], s.y[3]]);
        let g = cp.udot_da[c.joint_velocity];
        let cn = (c_x * c_x + c_y * c_y).sqrt();
        let n = [-c_y / cn, c_x / cn];
        let gn = g[0] * n[0] + g[1] * n[1];
        let gc = (g[0] * c_x + g[1] * c_y) / cn;
        let pose = Pose::of(sys, 0, &st);
        let (_, thd, _) = ctrl.desired(s.t, &pose);
        let aref = match ctrl.law {
            Law::TaskPriority {
                v_ref, alpha_max, ..
            } => alpha_reference(sys, 0, &st, v_ref, thd, alpha_max),
            Law::HeadingBySpeed { alpha_hold, .. } | Law::DriftSteering { alpha_hold, .. } => {
                alpha_hold
            }
            Law::Paper | Law::Pursuit { .. } => f64::NAN,
        };
        println!(
            "t={:6.2} th_err={:+.2e} alpha={:+.3} v={:+.3} |c|={:.3e} g.n={:+.3e} g.c^={:+.3e} alpha_ref={:+.3} Phi={:+.3e}",
            s.t,
            st.q()[h] - s.command.unwrap().theta_des,
            st.q()[c.joint],
            st.u()[c.speed],
            cn,
            gn,
            gc,
            aref,
            phi
        );
    }
}
