//! Probe the heading controller's directions along a run: |c|, the joint-task authority
//! g.n and the reference alpha_ref. `cargo run --release --example controller_lab -- FILE`
use shoal::control::{alpha_reference, Law};
use shoal::generated::two_link as tl;
use shoal::scenario::Scenario;
use std::path::Path;

fn main() {
    let path = std::env::args()
        .nth(1)
        .unwrap_or_else(|| "scenarios/paper/circle.toml".into());
    let sc = Scenario::load(Path::new(&path)).expect("scenario");
    let setup = sc.setup(&path).expect("valid");
    let res = shoal::sim::run(
        &setup.system,
        setup.controller.clone(),
        &setup.options,
        |_| {},
    )
    .expect("run");
    let sys = &setup.system;
    let ctrl = setup.controller.as_ref().unwrap();
    for s in res.samples.iter().step_by(20) {
        let st = sys.robot_state(s.t, &s.y, 0);
        let h = tl::heading(
            sys.params(0),
            &tl::HeadingIn {
                x: st.x,
                y: st.y,
                theta: st.theta,
                alpha: st.alpha,
                alphadot: st.alphadot,
                v: st.v,
            },
        );
        let cp = sys.coupling(s.t, &st, 0, [s.y[2], s.y[3]]);
        let cn = (h.c_x * h.c_x + h.c_y * h.c_y).sqrt();
        let n = [-h.c_y / cn, h.c_x / cn];
        let gn = cp.alphaddot[1] * n[0] + cp.alphaddot[2] * n[1];
        let gc = (cp.alphaddot[1] * h.c_x + cp.alphaddot[2] * h.c_y) / cn;
        let (_, thd, _) = ctrl.desired(s.t, &st);
        let aref = match ctrl.law {
            Law::TaskPriority {
                v_ref, alpha_max, ..
            } => alpha_reference(sys.params(0), v_ref, thd, alpha_max),
            Law::HeadingBySpeed { alpha_hold, .. } => alpha_hold,
            Law::Paper | Law::Pursuit { .. } => f64::NAN,
        };
        println!(
            "t={:6.2} th_err={:+.2e} alpha={:+.3} v={:+.3} |c|={:.3e} g.n={:+.3e} g.c^={:+.3e} alpha_ref={:+.3} Phi={:+.3e}",
            s.t, st.theta - s.command.unwrap().theta_des, st.alpha, st.v, cn, gn, gc, aref, h.Phi_theta
        );
    }
}
