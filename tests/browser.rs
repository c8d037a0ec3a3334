//! `animation.html` in a real browser (headless Chromium, driven over the DevTools protocol).
//!
//! Claims, for the page written for the school of two:
//! - loading it, playing it and scrubbing it raise no console error and no exception (the
//!   listener itself is checked: a deliberate `console.error` at the end must be seen);
//! - after clicking play and waiting one second, the time has advanced, and the screenshot has
//!   dark (wheel) pixels at the canvas position of robot 0's tail wheel;
//! - clicking the slider at 75% of its width moves the time to about 75% of the run, and the
//!   robot is drawn at its new position there.
//!
//! Needs Chromium (`apt-get install chromium`; `./run-tests` installs it). Set `CHROMIUM` to use
//! another binary. Without one, the test fails with that message; `SHOAL_SKIP_BROWSER=1` skips
//! it on a machine that cannot have a browser.

use std::io::{BufRead, BufReader};
use std::net::TcpStream;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use serde_json::{json, Value};
use shoal::scenario::Scenario;
use tungstenite::{Message, WebSocket};

fn chromium() -> Option<PathBuf> {
    if let Ok(p) = std::env::var("CHROMIUM") {
        return Some(PathBuf::from(p));
    }
    let path = std::env::var("PATH").unwrap_or_default();
    for name in ["chromium", "chromium-browser", "google-chrome", "chrome"] {
        for dir in std::env::split_paths(&path) {
            let p = dir.join(name);
            if p.is_file() {
                return Some(p);
            }
        }
    }
    None
}

struct Browser {
    child: Child,
    ws: WebSocket<TcpStream>,
    next_id: u64,
    session: String,
    events: Vec<Value>,
    _profile: TempDir,
}

struct TempDir(PathBuf);
impl Drop for TempDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

impl Drop for Browser {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

impl Browser {
    fn launch(exe: &Path, tag: &str) -> Browser {
        let profile =
            std::env::temp_dir().join(format!("shoal-chromium-{tag}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&profile);
        std::fs::create_dir_all(&profile).unwrap();
        let mut child = Command::new(exe)
            .args([
                "--headless",
                "--no-sandbox",
                "--disable-gpu",
                "--disable-quic",
                "--no-first-run",
                "--disable-background-networking",
                "--disable-component-update",
                "--disable-sync",
                "--hide-scrollbars",
                "--force-device-scale-factor=1",
                "--window-size=1000,900",
                "--remote-debugging-port=0",
            ])
            .arg(format!("--user-data-dir={}", profile.display()))
            .arg("about:blank")
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap_or_else(|e| panic!("cannot start {}: {e}", exe.display()));
        // Chromium prints "DevTools listening on ws://127.0.0.1:PORT/devtools/browser/ID".
        let stderr = child.stderr.take().unwrap();
        let (tx, rx) = std::sync::mpsc::channel();
        std::thread::spawn(move || {
            for line in BufReader::new(stderr).lines().map_while(Result::ok) {
                if let Some(i) = line.find("ws://") {
                    let _ = tx.send(line[i..].trim().to_string());
                }
            }
        });
        let url = rx
            .recv_timeout(Duration::from_secs(60))
            .expect("Chromium did not print its DevTools address within 60 s");
        let hostport = url
            .trim_start_matches("ws://")
            .split('/')
            .next()
            .unwrap()
            .to_string();
        let stream = TcpStream::connect(&hostport).unwrap();
        stream
            .set_read_timeout(Some(Duration::from_secs(30)))
            .unwrap();
        let (ws, _) = tungstenite::client(url.as_str(), stream).expect("websocket handshake");
        Browser {
            child,
            ws,
            next_id: 0,
            session: String::new(),
            events: Vec::new(),
            _profile: TempDir(profile),
        }
    }

    /// Send one command (to the page's session once attached) and wait for its answer.
    fn call(&mut self, method: &str, params: Value) -> Value {
        self.next_id += 1;
        let id = self.next_id;
        let mut msg = json!({ "id": id, "method": method, "params": params });
        if !self.session.is_empty() && !method.starts_with("Target.") {
            msg["sessionId"] = json!(self.session);
        }
        self.ws.send(Message::text(msg.to_string())).unwrap();
        let deadline = Instant::now() + Duration::from_secs(60);
        loop {
            assert!(Instant::now() < deadline, "no answer to {method}");
            let m = self.ws.read().unwrap_or_else(|e| panic!("{method}: {e}"));
            let Message::Text(txt) = m else { continue };
            let v: Value = serde_json::from_str(txt.as_str()).unwrap();
            if v["id"] == json!(id) {
                if let Some(err) = v.get("error") {
                    panic!("{method}: {err}");
                }
                return v["result"].clone();
            }
            if v.get("method").is_some() {
                self.events.push(v);
            }
        }
    }

    /// Evaluate a JS expression in the page and return its value.
    fn eval(&mut self, expr: &str) -> Value {
        let r = self.call(
            "Runtime.evaluate",
            json!({ "expression": expr, "returnByValue": true, "awaitPromise": true }),
        );
        if let Some(ex) = r.get("exceptionDetails") {
            panic!("`{expr}` threw: {ex}");
        }
        r["result"]["value"].clone()
    }

    /// A real mouse click at page coordinates.
    fn click(&mut self, x: f64, y: f64) {
        for kind in ["mouseMoved", "mousePressed", "mouseReleased"] {
            self.call(
                "Input.dispatchMouseEvent",
                json!({ "type": kind, "x": x, "y": y, "button": "left", "clickCount": 1 }),
            );
        }
    }

    fn rect(&mut self, sel: &str) -> [f64; 4] {
        let v = self.eval(&format!(
            "(() => {{ const r = document.querySelector('{sel}').getBoundingClientRect(); return [r.left, r.top, r.width, r.height]; }})()"
        ));
        let a: Vec<f64> = v
            .as_array()
            .unwrap()
            .iter()
            .map(|x| x.as_f64().unwrap())
            .collect();
        [a[0], a[1], a[2], a[3]]
    }

    fn screenshot(&mut self) -> resvg::tiny_skia::Pixmap {
        let r = self.call("Page.captureScreenshot", json!({ "format": "png" }));
        let b64 = r["data"].as_str().unwrap();
        resvg::tiny_skia::Pixmap::decode_png(&base64_decode(b64)).unwrap()
    }

    /// Console errors and exceptions seen so far.
    fn errors(&self) -> Vec<String> {
        self.events
            .iter()
            .filter_map(|e| {
                let m = e["method"].as_str().unwrap_or("");
                let p = &e["params"];
                match m {
                    "Runtime.exceptionThrown" => {
                        Some(format!("exception: {}", p["exceptionDetails"]))
                    }
                    "Runtime.consoleAPICalled"
                        if matches!(p["type"].as_str(), Some("error" | "assert")) =>
                    {
                        Some(format!("console.{}: {}", p["type"], p["args"]))
                    }
                    "Log.entryAdded" if p["entry"]["level"] == json!("error") => {
                        Some(format!("log: {}", p["entry"]))
                    }
                    _ => None,
                }
            })
            .collect()
    }
}

fn base64_decode(s: &str) -> Vec<u8> {
    let val = |c: u8| -> Option<u32> {
        Some(match c {
            b'A'..=b'Z' => c - b'A',
            b'a'..=b'z' => c - b'a' + 26,
            b'0'..=b'9' => c - b'0' + 52,
            b'+' => 62,
            b'/' => 63,
            _ => return None,
        } as u32)
    };
    let mut out = Vec::with_capacity(s.len() * 3 / 4);
    let (mut acc, mut bits) = (0u32, 0);
    for c in s.bytes() {
        let Some(v) = val(c) else { continue };
        acc = (acc << 6) | v;
        bits += 6;
        if bits >= 8 {
            bits -= 8;
            out.push((acc >> bits) as u8);
            acc &= (1 << bits) - 1;
        }
    }
    out
}

/// Darkest pixel (r+g+b) within `radius` of (x, y) in the screenshot.
fn darkest_near(img: &resvg::tiny_skia::Pixmap, x: f64, y: f64, radius: i32) -> u32 {
    let mut best = u32::MAX;
    for dy in -radius..=radius {
        for dx in -radius..=radius {
            let (px, py) = (x.round() as i32 + dx, y.round() as i32 + dy);
            if px < 0 || py < 0 {
                continue;
            }
            if let Some(c) = img.pixel(px as u32, py as u32) {
                let c = c.demultiply();
                best = best.min(c.red() as u32 + c.green() as u32 + c.blue() as u32);
            }
        }
    }
    best
}

fn write_page(dir: &Path) -> PathBuf {
    let file = "scenarios/paper/school_of_two.toml";
    let sc = Scenario::load(Path::new(file)).unwrap();
    let setup = sc.setup(file).unwrap();
    let res = shoal::dynamics::driver::run(&setup.system, None, &setup.options, |_| {}).unwrap();
    std::fs::create_dir_all(dir).unwrap();
    let page = dir.join("animation.html");
    std::fs::write(
        &page,
        shoal::output::animate::animation_html(&sc.name, &setup.system, &res),
    )
    .unwrap();
    page
}

/// Canvas position of robot 0's tail wheel, in page coordinates.
fn wheel_on_page(b: &mut Browser) -> (f64, f64) {
    let c = b.rect("#c");
    let v =
        b.eval("(() => { const w = shoal.tailWheel(0); return shoal.toCanvas(w[0], w[1]); })()");
    let (cx, cy) = (v[0].as_f64().unwrap(), v[1].as_f64().unwrap());
    // 1 px border; the canvas is drawn at its own size (800 x 600).
    let sx = (c[2] - 2.0) / 800.0;
    (c[0] + 1.0 + cx * sx, c[1] + 1.0 + cy * sx)
}

#[test]
fn animation_plays_and_scrubs_in_chromium() {
    let Some(exe) = chromium() else {
        if std::env::var("SHOAL_SKIP_BROWSER").is_ok_and(|v| v == "1") {
            eprintln!("SHOAL_SKIP_BROWSER=1: browser test skipped");
            return;
        }
        panic!("no Chromium found (apt-get install chromium, or set CHROMIUM=/path/to/chrome)");
    };
    let dir = std::env::temp_dir().join(format!("shoal-anim-{}", std::process::id()));
    let page = write_page(&dir);
    let _cleanup = TempDir(dir);

    let mut b = Browser::launch(&exe, "anim");
    let target = b.call("Target.createTarget", json!({ "url": "about:blank" }));
    let tid = target["targetId"].as_str().unwrap().to_string();
    let att = b.call(
        "Target.attachToTarget",
        json!({ "targetId": tid, "flatten": true }),
    );
    b.session = att["sessionId"].as_str().unwrap().to_string();
    b.call("Runtime.enable", json!({}));
    b.call("Log.enable", json!({}));
    b.call("Page.enable", json!({}));
    let url = format!("file://{}", page.canonicalize().unwrap().display());
    b.call("Page.navigate", json!({ "url": url }));
    // Wait for the script to have run.
    let t0 = Instant::now();
    while b.eval("typeof window.shoal === 'object' && document.readyState === 'complete'")
        != json!(true)
    {
        assert!(t0.elapsed() < Duration::from_secs(30), "page did not load");
        std::thread::sleep(Duration::from_millis(50));
    }
    assert_eq!(b.eval("shoal.time()"), json!(b.eval("shoal.t0")));

    // Play for one second (a real click on the button).
    let r = b.rect("#play");
    b.click(r[0] + r[2] / 2.0, r[1] + r[3] / 2.0);
    std::thread::sleep(Duration::from_secs(1));
    assert_eq!(b.eval("shoal.playing()"), json!(true));
    let r = b.rect("#play");
    b.click(r[0] + r[2] / 2.0, r[1] + r[3] / 2.0);
    assert_eq!(b.eval("shoal.playing()"), json!(false));
    let t_play = b.eval("shoal.time()").as_f64().unwrap();
    assert!(
        t_play > 0.3 && t_play < 5.0,
        "after 1 s of play at 1x, t = {t_play}"
    );
    let label = b.eval("document.getElementById('time').textContent");
    let shown: f64 = label
        .as_str()
        .and_then(|l| l.strip_prefix("t = "))
        .and_then(|l| l.strip_suffix(" s"))
        .and_then(|l| l.parse().ok())
        .unwrap_or_else(|| panic!("time label {label}"));
    // The label shows the output sample at or before t (samples 0.05 s apart).
    assert!(
        shown > 0.0 && (t_play - shown).abs() <= 0.051,
        "label {shown} vs t {t_play}"
    );
    let (wx, wy) = wheel_on_page(&mut b);
    let img = b.screenshot();
    let dark = darkest_near(&img, wx, wy, 3);
    assert!(
        dark < 150,
        "no robot pixels at the tail wheel ({wx:.1}, {wy:.1}) after 1 s of play: darkest r+g+b = {dark}"
    );
    // Far from every robot (a canvas corner) the frame is background.
    let c = b.rect("#c");
    let corner = darkest_near(&img, c[0] + 6.0, c[1] + 6.0, 2);
    assert!(corner > 600, "canvas corner is not background: {corner}");

    // The slider: a real click at 75% of its width.
    let s = b.rect("#slider");
    b.click(s[0] + 0.75 * s[2], s[1] + s[3] / 2.0);
    let (t0v, t1v) = (
        b.eval("shoal.t0").as_f64().unwrap(),
        b.eval("shoal.t1").as_f64().unwrap(),
    );
    let t_slide = b.eval("shoal.time()").as_f64().unwrap();
    let frac = (t_slide - t0v) / (t1v - t0v);
    assert!(
        (0.65..0.85).contains(&frac),
        "slider at 75% gave t = {t_slide} ({frac:.3} of the run)"
    );
    let label2 = b.eval("document.getElementById('time').textContent");
    assert_ne!(label2, label, "the time label did not change");
    let (wx2, wy2) = wheel_on_page(&mut b);
    assert!(
        (wx2 - wx).hypot(wy2 - wy) > 5.0,
        "robot did not move on the canvas"
    );
    let img2 = b.screenshot();
    let dark2 = darkest_near(&img2, wx2, wy2, 3);
    assert!(dark2 < 150, "no robot pixels at the slider's time: {dark2}");

    // No errors so far; then prove the listener hears one.
    let errs = b.errors();
    assert!(errs.is_empty(), "console errors: {errs:#?}");
    b.eval("console.error('shoal-probe'), 1");
    b.eval("1");
    let errs = b.errors();
    assert!(
        errs.iter().any(|e| e.contains("shoal-probe")),
        "the console listener missed a deliberate error: {errs:?}"
    );
}
