//! The plane's rigid motions in the coordinates `(x, y, theta)`.

/// `a b`: first `a`, then `b` in `a`'s frame.
pub fn compose(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    let (s, c) = a[2].sin_cos();
    [
        a[0] + c * b[0] - s * b[1],
        a[1] + s * b[0] + c * b[1],
        a[2] + b[2],
    ]
}

/// `a^-1 b`: `b` seen from `a`'s frame.
pub fn relative(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    let (s, c) = a[2].sin_cos();
    let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
    [c * dx + s * dy, -s * dx + c * dy, b[2] - a[2]]
}

/// The body velocity that, held for unit time, moves the identity to `g` (the inverse of the
/// exponential map; `theta` in (-pi, pi) as given).
pub fn log(g: [f64; 3]) -> [f64; 3] {
    let th = g[2];
    // [x; y] = V [u; v], V = [[sin th, -(1 - cos th)], [1 - cos th, sin th]] / th
    let (a, b) = if th.abs() < 1e-8 {
        (1.0 - th * th / 6.0, th / 2.0)
    } else {
        (th.sin() / th, (1.0 - th.cos()) / th)
    };
    let det = a * a + b * b;
    [
        (a * g[0] + b * g[1]) / det,
        (-b * g[0] + a * g[1]) / det,
        th,
    ]
}
