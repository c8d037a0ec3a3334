//! A self-contained `animation.html`: the platform as a moving rectangle in the inertial frame,
//! the robots as links and wheels, their trails; play/pause, a speed control and a time
//! slider. No network, no external scripts.

use std::fmt::Write as _;

use crate::sim::RunResult;
use crate::system::{System, PLATFORM_DOF, ROBOT_DOF};

/// The HTML page for one run.
pub fn animation_html(name: &str, sys: &System, res: &RunResult) -> String {
    let n = sys.robots.len();
    // frames: t, X, Y, then per robot x, y, theta, alpha (relative to the platform)
    let mut frames = String::from("[");
    for (k, s) in res.samples.iter().enumerate() {
        if k > 0 {
            frames.push(',');
        }
        let _ = write!(frames, "[{:.4},{:.5},{:.5}", s.t, s.y[0], s.y[1]);
        for i in 0..n {
            let o = PLATFORM_DOF + ROBOT_DOF * i;
            let _ = write!(
                frames,
                ",{:.5},{:.5},{:.5},{:.5}",
                s.y[o],
                s.y[o + 1],
                s.y[o + 2],
                s.y[o + 3]
            );
        }
        frames.push(']');
    }
    frames.push(']');
    let links: Vec<String> = sys
        .robots
        .iter()
        .map(|r| format!("[{},{}]", r.tail.length, r.head.length))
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
<p>Inertial frame. Grey rectangle: the platform; coloured: robots (tail link, head link, wheels) and their trails.</p>
<script>
const F = {frames};
const L = [{links}];
const N = L.length, T0 = F[0][0], T1 = F[F.length - 1][0];
const cv = document.getElementById('c'), g = cv.getContext('2d');
const col = ['#1f77b4', '#d62728', '#2ca02c', '#9467bd', '#ff7f0e', '#17becf'];
let xmin = 1e300, xmax = -1e300, ymin = 1e300, ymax = -1e300, rxmin = 1e300, rxmax = -1e300, rymin = 1e300, rymax = -1e300;
for (const f of F) {{
  for (let i = 0; i < N; i++) {{
    const x = f[3 + 4 * i], y = f[4 + 4 * i];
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
    g.strokeStyle = col[i % col.length]; g.globalAlpha = 0.5; g.lineWidth = 1; g.beginPath();
    for (let j = 0; j <= k; j++) {{ const q = F[j]; const x = q[1] + q[3 + 4 * i], y = q[2] + q[4 + 4 * i]; if (j == 0) g.moveTo(px(x), py(y)); else g.lineTo(px(x), py(y)); }}
    g.stroke(); g.globalAlpha = 1;
    const x = X + f[3 + 4 * i], y = Y + f[4 + 4 * i], th = f[5 + 4 * i], al = f[6 + 4 * i];
    const lt = L[i][0], lh = L[i][1], et = [Math.cos(th), Math.sin(th)], eh = [Math.cos(th + al), Math.sin(th + al)];
    const j0 = [x + lt / 2 * et[0], y + lt / 2 * et[1]], t0 = [x - lt / 2 * et[0], y - lt / 2 * et[1]];
    const h1 = [j0[0] + lh * eh[0], j0[1] + lh * eh[1]], hw = [j0[0] + lh / 2 * eh[0], j0[1] + lh / 2 * eh[1]];
    seg(t0, j0, col[i % col.length], 3); seg(j0, h1, col[i % col.length], 3);
    const w = 0.2 * Math.min(lt, lh);
    seg([x - w * et[0], y - w * et[1]], [x + w * et[0], y + w * et[1]], '#000', 6);
    seg([hw[0] - w * eh[0], hw[1] - w * eh[1]], [hw[0] + w * eh[0], hw[1] + w * eh[1]], '#000', 6);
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
  tailWheel: i => {{ const f = F[frameAt(t)]; return [f[1] + f[3 + 4 * i], f[2] + f[4 + 4 * i]]; }},
}};
draw(t); requestAnimationFrame(tick);
</script></body></html>
"#,
        links = links.join(",")
    )
}
