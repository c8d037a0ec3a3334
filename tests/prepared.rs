//! Claim: a kernel split at its parameters (`prepare_<kernel>` once, then `<kernel>_prepared`
//! per call) gives bit for bit the plain kernel's outputs: the same statements on the same
//! operands, only computed in two parts. Checked at random points for the kernels on the hot
//! path of the paper's runs and for a geometric one.

use shoal::generated::three_link as th;
use shoal::generated::two_link as tl;

struct Lcg(u64);
impl Lcg {
    fn next(&mut self) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((self.0 >> 11) as f64) / ((1u64 << 53) as f64) * 2.0 - 1.0
    }
}

#[test]
fn prepared_kernels_equal_the_plain_ones_bit_for_bit() {
    let mut r = Lcg(5);
    for _ in 0..200 {
        let mut p = tl::Params::TYPICAL;
        p.m_h += r.next().abs();
        p.lambda_t += 0.5 * r.next().abs();
        p.c = r.next().abs();
        let i = tl::PaperPdotOnlyIn {
            x: r.next(),
            y: r.next(),
            theta: r.next(),
            alpha: r.next(),
            alphadot: r.next(),
            p: r.next(),
        };
        let a = tl::paper_pdot_only(&p, &i);
        let b = tl::paper_pdot_only_prepared(&p, &tl::prepare_paper_pdot_only(&p), &i);
        assert_eq!(a.pdot.to_bits(), b.pdot.to_bits());
        let i = tl::PaperPdotIn {
            x: r.next(),
            y: r.next(),
            theta: r.next(),
            alpha: r.next(),
            alphadot: r.next(),
            p: r.next(),
        };
        let (a, b) = (
            tl::paper_pdot(&p, &i),
            tl::paper_pdot_prepared(&p, &tl::prepare_paper_pdot(&p), &i),
        );
        for (x, y) in [
            (a.pdot, b.pdot),
            (a.xdot, b.xdot),
            (a.ydot, b.ydot),
            (a.thetadot, b.thetadot),
        ] {
            assert_eq!(x.to_bits(), y.to_bits());
        }
        let i = tl::RegularSpringIn {
            x: r.next(),
            y: r.next(),
            theta: r.next(),
            alpha: r.next(),
            alphadot: r.next(),
            v: r.next(),
            Xdot: r.next(),
            Ydot: r.next(),
            Xddot: r.next(),
            Yddot: r.next(),
        };
        let (a, b) = (
            tl::regular_spring(&p, &i),
            tl::regular_spring_prepared(&p, &tl::prepare_regular_spring(&p), &i),
        );
        for (x, y) in [
            (a.vdot, b.vdot),
            (a.alphaddot, b.alphaddot),
            (a.xdot, b.xdot),
            (a.thetadot, b.thetadot),
        ] {
            assert_eq!(x.to_bits(), y.to_bits());
        }
        let q = th::Params::TYPICAL;
        let i = th::ConnectionIn {
            a1: r.next(),
            a2: r.next(),
        };
        let (a, b) = (
            th::connection(&q, &i),
            th::connection_prepared(&q, &th::prepare_connection(&q), &i),
        );
        for (x, y) in [
            (a.A_x_a1, b.A_x_a1),
            (a.A_x_a2, b.A_x_a2),
            (a.A_theta_a1, b.A_theta_a1),
            (a.A_theta_a2, b.A_theta_a2),
        ] {
            assert_eq!(x.to_bits(), y.to_bits());
        }
    }
}
