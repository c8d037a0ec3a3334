//! A self-contained `animation.html`: the platform as a moving rectangle in the inertial frame,
//! the robots as links and wheels, their trails; play/pause, a speed control and a time
//! slider. No network, no external scripts.

use std::fmt::Write as _;

use crate::dynamics::driver::RunResult;
use crate::dynamics::system::System;

/// The HTML page for one run. Each frame holds `t, X, Y`, then per robot its reference point and
/// the points of its model's `draw` kernel (relative to the platform); the page draws the
/// model's links and wheels between them.
pub fn animation_html(name: &str, sys: &System, res: &RunResult) -> String {
    let n = sys.robots.len();
    let mut frames = String::from("[");
    for (k, s) in res.samples.iter().enumerate() {
        if k > 0 {
            frames.push(',');
        }
        let _ = write!(frames, "[{:.4},{:.5},{:.5}", s.t, s.y[0], s.y[1]);
        for i in 0..n {
            let p = sys.position(&s.y, i);
            let _ = write!(frames, ",{:.5},{:.5}", p[0], p[1]);
            for (x, y) in sys.points(s.t, &s.y, i) {
                let _ = write!(frames, ",{x:.5},{y:.5}");
            }
        }
        frames.push(']');
    }
    frames.push(']');
    let mut off = 3;
    let robots: Vec<String> = (0..n)
        .map(|i| {
            let d = sys.descriptor(i);
            let segs = |v: &[(usize, usize)]| {
                v.iter()
                    .map(|(a, b)| format!("[{a},{b}]"))
                    .collect::<Vec<_>>()
                    .join(",")
            };
            let r = format!(
                "{{off:{off},links:[{}],wheels:[{}]}}",
                segs(d.links),
                segs(d.wheels)
            );
            off += 2 + 2 * d.points.len();
            r
        })
        .collect();
    let title = name.replace(['<', '>', '&', '"'], "_");
    format!(
        r#"<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8"><title>{title}: shoal animation</title>
<style>body{{font-family:sans-serif;margin:12px}}canvas{{border:1px solid #888;background:#fff}}#bar{{margin:8px 0}}</style>
</head><body>
<h3>{title}</h3>
<canvas id="c" width="800" height="600"></canvas>
<div id="bar"><button id="play">play</button>
speed <select id="speed"><option value="0.25">0.25x</option><option value="1" selected>1x</option><option value="4">4x</option><option value="16">16x</option></select>
<input id="slider" type="range" min="0" max="1000" value="0" style="width:500px">
<span id="time">t = 0.00 s</span></div>
<p>Inertial frame. Grey rectangle: the platform; coloured: robots (links, and wheels in black, as their model files draw them) and their trails.</p>
<script>
const F = {frames};
const R = [{robots}];
const N = R.length, T0 = F[0][0], T1 = F[F.length - 1][0];
const cv = document.getElementById('c'), g = cv.getContext('2d');
const col = ['#1f77b4', '#d62728', '#2ca02c', '#9467bd', '#ff7f0e', '#17becf'];
let xmin = 1e300, xmax = -1e300, ymin = 1e300, ymax = -1e300, rxmin = 1e300, rxmax = -1e300, rymin = 1e300, rymax = -1e300;
for (const f of F) {{
  for (let i = 0; i < N; i++) {{
    const x = f[R[i].off], y = f[R[i].off + 1];
    rxmin = Math.min(rxmin, x); rxmax = Math.max(rxmax, x); rymin = Math.min(rymin, y); rymax = Math.max(rymax, y);
    xmin = Math.min(xmin, f[1] + x); xmax = Math.max(xmax, f[1] + x); ymin = Math.min(ymin, f[2] + y); ymax = Math.max(ymax, f[2] + y);
  }}
  xmin = Math.min(xmin, f[1] + rxmin); xmax = Math.max(xmax, f[1] + rxmax); ymin = Math.min(ymin, f[2] + rymin); ymax = Math.max(ymax, f[2] + rymax);
}}
const pad = 3, span = Math.max(xmax - xmin, ymax - ymin, 1) + 2 * pad;
const sc = Math.min(cv.width, cv.height) / span, cx = (xmin + xmax) / 2, cy = (ymin + ymax) / 2;
const px = x => cv.width / 2 + (x - cx) * sc, py = y => cv.height / 2 - (y - cy) * sc;
function frameAt(t) {{
  let lo = 0, hi = F.length - 1;
  while (hi - lo > 1) {{ const m = (lo + hi) >> 1; if (F[m][0] <= t) lo = m; else hi = m; }}
  return lo;
}}
function seg(a, b, c, w) {{ g.strokeStyle = c; g.lineWidth = w; g.beginPath(); g.moveTo(px(a[0]), py(a[1])); g.lineTo(px(b[0]), py(b[1])); g.stroke(); }}
function draw(t) {{
  const k = frameAt(t), f = F[k];
  g.fillStyle = '#ffffff'; g.fillRect(0, 0, cv.width, cv.height);
  g.fillStyle = '#e6e6e6'; g.strokeStyle = '#777'; g.lineWidth = 1;
  const X = f[1], Y = f[2];
  g.fillRect(px(X + rxmin - pad), py(Y + rymax + pad), (rxmax - rxmin + 2 * pad) * sc, (rymax - rymin + 2 * pad) * sc);
  g.strokeRect(px(X + rxmin - pad), py(Y + rymax + pad), (rxmax - rxmin + 2 * pad) * sc, (rymax - rymin + 2 * pad) * sc);
  for (let i = 0; i < N; i++) {{
    const o = R[i].off;
    g.strokeStyle = col[i % col.length]; g.globalAlpha = 0.5; g.lineWidth = 1; g.beginPath();
    for (let j = 0; j <= k; j++) {{ const q = F[j]; const x = q[1] + q[o], y = q[2] + q[o + 1]; if (j == 0) g.moveTo(px(x), py(y)); else g.lineTo(px(x), py(y)); }}
    g.stroke(); g.globalAlpha = 1;
    const pt = a => [X + f[o + 2 + 2 * a], Y + f[o + 3 + 2 * a]];
    for (const [a, b] of R[i].links) seg(pt(a), pt(b), col[i % col.length], 3);
    for (const [a, b] of R[i].wheels) seg(pt(a), pt(b), '#000', 6);
  }}
  document.getElementById('time').textContent = 't = ' + f[0].toFixed(2) + ' s';
}}
let t = T0, playing = false, last = null;
const slider = document.getElementById('slider'), btn = document.getElementById('play');
slider.addEventListener('input', () => {{ t = T0 + (T1 - T0) * slider.value / 1000; draw(t); }});
btn.addEventListener('click', () => {{ playing = !playing; btn.textContent = playing ? 'pause' : 'play'; last = null; }});
function tick(now) {{
  if (playing) {{
    if (last !== null) t += (now - last) / 1000 * parseFloat(document.getElementById('speed').value);
    last = now;
    if (t > T1) {{ t = T1; playing = false; btn.textContent = 'play'; }}
    slider.value = Math.round(1000 * (t - T0) / Math.max(T1 - T0, 1e-9));
    draw(t);
  }}
  requestAnimationFrame(tick);
}}
// Read-only introspection for tests and the console: time, view transform, robot positions.
window.shoal = {{
  time: () => t, t0: T0, t1: T1, playing: () => playing,
  toCanvas: (x, y) => [px(x), py(y)],
  tailWheel: i => {{ const f = F[frameAt(t)]; return [f[1] + f[R[i].off], f[2] + f[R[i].off + 1]]; }},
}};
draw(t); requestAnimationFrame(tick);
</script></body></html>
"#,
        robots = robots.join(",")
    )
}
