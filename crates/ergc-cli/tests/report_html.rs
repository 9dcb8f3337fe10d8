//! `report.html` in a real browser: headless Chromium loads the page `ergc simulate`, `compare`
//! and `sweep` wrote, driven over the DevTools protocol. The tests move the slider by real key
//! presses and by setting its value, press play and pause with real mouse clicks, and check that
//! the agent's and governor's markers are drawn where `trace.csv` (read here, not from the page)
//! puts them at the time the page shows; that the page shows `report.json`'s verdict; that the
//! console has no errors; and that nothing but the file itself is requested.
//!
//! The browser: `$ERGC_CHROMIUM`, else `chromium`, `chromium-headless-shell`, `google-chrome` on
//! `PATH` (or `/usr/bin/chromium`); if there is none and the test runs as root with `apt-get`, it
//! installs Debian's `chromium` package itself (once, under a lock). Without a browser the tests
//! fail, saying why — they never pass silently.
//!
//! The protocol runs over `--remote-debugging-pipe` (NUL-terminated JSON messages, the browser
//! reading fd 3 and writing fd 4). `std::process` cannot place a pipe on fd 3 without `unsafe`
//! code, so the browser is started through `sh -c 'exec … 3<&0 4>&1 </dev/null >/dev/null'`: the
//! shell moves the child's stdin and stdout pipes to fds 3 and 4 before it becomes the browser.
//! No crate and no other language is needed.

mod common;

use std::collections::HashMap;
use std::io::{BufRead, BufReader, Write};
use std::path::{Path, PathBuf};
use std::process::{Child, ChildStdin, Command, Stdio};
use std::sync::mpsc::{Receiver, RecvTimeoutError};
use std::sync::{Mutex, OnceLock};
use std::time::{Duration, Instant};

use serde_json::{json, Value};

use common::{ergc, status, stderr};

/// How long one protocol call or awaited event may take.
const TIMEOUT: Duration = Duration::from_secs(20);

/// Held by each test while its browser runs: one Chromium at a time (CI has two cores), and the
/// one installation, if any, happens under it.
static BROWSER: Mutex<()> = Mutex::new(());
static FOUND: OnceLock<Result<PathBuf, String>> = OnceLock::new();

fn on_path(name: &str) -> Option<PathBuf> {
    let path = std::env::var_os("PATH")?;
    std::env::split_paths(&path).map(|d| d.join(name)).find(|p| p.is_file())
}

fn find_chromium() -> Option<PathBuf> {
    if let Some(p) = std::env::var_os("ERGC_CHROMIUM").filter(|p| !p.is_empty()) {
        let p = PathBuf::from(p);
        assert!(p.is_file(), "ERGC_CHROMIUM={} is not a file", p.display());
        return Some(p);
    }
    ["chromium", "chromium-headless-shell", "google-chrome"]
        .iter()
        .find_map(|n| on_path(n))
        .or_else(|| Some(PathBuf::from("/usr/bin/chromium")).filter(|p| p.is_file()))
}

/// The browser, found or installed (`apt-get install chromium` as root); the reason otherwise.
fn chromium() -> PathBuf {
    let found = FOUND.get_or_init(|| {
        if let Some(p) = find_chromium() {
            return Ok(p);
        }
        let root = Command::new("id").arg("-u").output().is_ok_and(|o| String::from_utf8_lossy(&o.stdout).trim() == "0");
        if !root || on_path("apt-get").is_none() {
            return Err("no Chromium found (set ERGC_CHROMIUM, or install the `chromium` package); \
                        the test installs it only as root with apt-get"
                .into());
        }
        eprintln!("report_html: installing chromium with apt-get (no browser found)");
        let install = Command::new("sh")
            .args(["-c", "apt-get update && DEBIAN_FRONTEND=noninteractive apt-get install -y --no-install-recommends chromium"])
            .status();
        match install {
            Ok(s) if s.success() => find_chromium().ok_or_else(|| "apt-get installed chromium, but it is not on PATH".into()),
            Ok(s) => Err(format!("apt-get install chromium failed ({s})")),
            Err(e) => Err(format!("cannot run apt-get: {e}")),
        }
    });
    match found {
        Ok(p) => p.clone(),
        Err(why) => panic!("report.html needs a browser to be tested: {why}"),
    }
}

/// A fresh directory for one test.
fn scratch(name: &str) -> PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("report_html").join(name);
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// Headless Chromium on a DevTools pipe, with one page attached.
struct Browser {
    child: Child,
    input: ChildStdin,
    messages: Receiver<Value>,
    next: u64,
    /// Every event received, in order.
    events: Vec<Value>,
    session: String,
    log: PathBuf,
    _profile: PathBuf,
}

impl Browser {
    fn start(dir: &Path) -> Browser {
        let exe = chromium();
        let profile = dir.join("chromium-profile");
        let log = dir.join("chromium.log");
        let mut child = Command::new("sh")
            .arg("-c")
            .arg(r#"exec "$0" "$@" 3<&0 4>&1 </dev/null >/dev/null"#)
            .arg(&exe)
            .args([
                "--headless",
                "--no-sandbox",
                "--disable-gpu",
                "--disable-quic",
                "--no-first-run",
                "--disable-background-networking",
                "--disable-component-update",
                "--disable-sync",
                "--remote-debugging-pipe",
                "--window-size=1200,900",
            ])
            .arg(format!("--user-data-dir={}", profile.display()))
            .stdin(Stdio::piped())
            .stdout(Stdio::piped())
            .stderr(std::fs::File::create(&log).unwrap())
            .spawn()
            .unwrap_or_else(|e| panic!("cannot start {}: {e}", exe.display()));
        let input = child.stdin.take().unwrap();
        let output = child.stdout.take().unwrap();
        let (send, messages) = std::sync::mpsc::channel();
        std::thread::spawn(move || {
            let mut reader = BufReader::new(output);
            let mut buf = Vec::new();
            while reader.read_until(0, &mut buf).is_ok_and(|n| n > 0) {
                if buf.last() == Some(&0) {
                    buf.pop();
                }
                if let Ok(v) = serde_json::from_slice::<Value>(&buf) {
                    if send.send(v).is_err() {
                        return;
                    }
                }
                buf.clear();
            }
        });
        let mut b = Browser { child, input, messages, next: 0, events: Vec::new(), session: String::new(), log, _profile: profile };
        let target = b.call_on(None, "Target.createTarget", json!({ "url": "about:blank" }));
        let target = target["targetId"].as_str().unwrap_or_else(|| b.fail(&format!("no target: {target}"))).to_string();
        let attached = b.call_on(None, "Target.attachToTarget", json!({ "targetId": target, "flatten": true }));
        b.session = attached["sessionId"].as_str().unwrap().to_string();
        for domain in ["Runtime.enable", "Log.enable", "Network.enable", "Page.enable"] {
            b.call(domain, json!({}));
        }
        b
    }

    fn fail(&self, why: &str) -> ! {
        let log = std::fs::read_to_string(&self.log).unwrap_or_default();
        let tail: String = log.lines().rev().take(30).collect::<Vec<_>>().into_iter().rev().collect::<Vec<_>>().join("\n");
        panic!("{why}\nChromium's log ({}), last lines:\n{tail}", self.log.display());
    }

    fn receive(&mut self, deadline: Instant) -> Value {
        match self.messages.recv_timeout(deadline.saturating_duration_since(Instant::now())) {
            Ok(v) => v,
            Err(RecvTimeoutError::Timeout) => self.fail("the browser did not answer in time"),
            Err(RecvTimeoutError::Disconnected) => self.fail("the browser closed the DevTools pipe"),
        }
    }

    fn call_on(&mut self, session: Option<&str>, method: &str, params: Value) -> Value {
        self.next += 1;
        let id = self.next;
        let mut msg = json!({ "id": id, "method": method, "params": params });
        if let Some(s) = session {
            msg["sessionId"] = json!(s);
        }
        let mut bytes = serde_json::to_vec(&msg).unwrap();
        bytes.push(0);
        if let Err(e) = self.input.write_all(&bytes).and_then(|_| self.input.flush()) {
            self.fail(&format!("cannot write to the browser: {e}"));
        }
        let deadline = Instant::now() + TIMEOUT;
        loop {
            let v = self.receive(deadline);
            if v["id"].as_u64() == Some(id) {
                if let Some(e) = v.get("error") {
                    self.fail(&format!("{method} failed: {e}"));
                }
                return v["result"].clone();
            }
            self.events.push(v);
        }
    }

    fn call(&mut self, method: &str, params: Value) -> Value {
        let session = self.session.clone();
        self.call_on(Some(&session), method, params)
    }

    /// Waits for event `method` (or finds it among those received).
    fn wait_for(&mut self, method: &str) -> Value {
        if let Some(e) = self.events.iter().find(|e| e["method"] == method) {
            return e.clone();
        }
        let deadline = Instant::now() + TIMEOUT;
        loop {
            let v = self.receive(deadline);
            self.events.push(v.clone());
            if v["method"] == method {
                return v;
            }
        }
    }

    /// The value of a JavaScript expression in the page (an exception fails the test).
    fn eval(&mut self, expression: &str) -> Value {
        let r = self.call("Runtime.evaluate", json!({ "expression": expression, "returnByValue": true }));
        if let Some(e) = r.get("exceptionDetails") {
            self.fail(&format!("`{expression}` threw: {e}"));
        }
        r["result"]["value"].clone()
    }

    fn open(&mut self, file: &Path) -> String {
        let url = format!("file://{}", file.canonicalize().unwrap().display());
        self.call("Page.navigate", json!({ "url": url }));
        self.wait_for("Page.loadEventFired");
        url
    }

    fn key(&mut self, key: &str, code: u32) {
        for kind in ["rawKeyDown", "keyUp"] {
            self.call(
                "Input.dispatchKeyEvent",
                json!({ "type": kind, "key": key, "code": key, "windowsVirtualKeyCode": code, "nativeVirtualKeyCode": code }),
            );
        }
    }

    /// A real mouse click at the centre of the element `selector`.
    fn click(&mut self, selector: &str) {
        let r = self.eval(&format!(
            "(() => {{ const e = document.querySelector('{selector}'); e.scrollIntoView({{block: 'center'}}); const r = e.getBoundingClientRect(); return [r.x + r.width / 2, r.y + r.height / 2]; }})()"
        ));
        let (x, y) = (r[0].as_f64().unwrap(), r[1].as_f64().unwrap());
        for kind in ["mousePressed", "mouseReleased"] {
            self.call("Input.dispatchMouseEvent", json!({ "type": kind, "x": x, "y": y, "button": "left", "clickCount": 1 }));
        }
    }

    /// Polls `expression` until it is true (at most [`TIMEOUT`]).
    fn until(&mut self, expression: &str) {
        let deadline = Instant::now() + TIMEOUT;
        while self.eval(expression) != json!(true) {
            if Instant::now() > deadline {
                self.fail(&format!("`{expression}` did not become true"));
            }
            std::thread::sleep(Duration::from_millis(20));
        }
    }

    /// No console error, no exception, no error in the log, and no request but `url`'s.
    fn assert_clean(&mut self, url: &str) {
        // A round trip, so that events the page produced so far have arrived.
        self.eval("1");
        let mut problems = Vec::new();
        for e in &self.events {
            let p = &e["params"];
            match e["method"].as_str() {
                Some("Runtime.consoleAPICalled") if matches!(p["type"].as_str(), Some("error" | "assert")) => {
                    problems.push(format!("console error: {}", p["args"]))
                }
                Some("Runtime.exceptionThrown") => problems.push(format!("exception: {}", p["exceptionDetails"])),
                Some("Log.entryAdded") if p["entry"]["level"] == "error" => problems.push(format!("log error: {}", p["entry"])),
                Some("Network.requestWillBeSent") if p["request"]["url"] != url => {
                    problems.push(format!("network request: {}", p["request"]["url"]))
                }
                _ => {}
            }
        }
        let requests = self.events.iter().filter(|e| e["method"] == "Network.requestWillBeSent").count();
        assert_eq!(requests, 1, "the page itself is the only request: {problems:?}");
        assert!(problems.is_empty(), "the page is not clean:\n{}", problems.join("\n"));
    }
}

impl Drop for Browser {
    fn drop(&mut self) {
        // Asked to close without waiting for the answer (a panic here, during a failed test's
        // unwinding, would abort the test binary); killed if it has not exited in 5 s.
        self.next += 1;
        if let Ok(mut bytes) = serde_json::to_vec(&json!({ "id": self.next, "method": "Browser.close" })) {
            bytes.push(0);
            let _ = self.input.write_all(&bytes).and_then(|_| self.input.flush());
        }
        let deadline = Instant::now() + Duration::from_secs(5);
        while Instant::now() < deadline {
            if let Ok(Some(_)) = self.child.try_wait() {
                return;
            }
            std::thread::sleep(Duration::from_millis(20));
        }
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

/// `trace.csv` as columns by name.
fn read_csv(path: &Path) -> HashMap<String, Vec<f64>> {
    let text = std::fs::read_to_string(path).unwrap();
    let mut lines = text.lines();
    let names: Vec<String> = lines.next().unwrap().split(',').map(str::to_string).collect();
    let mut cols: Vec<Vec<f64>> = vec![Vec::new(); names.len()];
    for line in lines {
        for (c, cell) in cols.iter_mut().zip(line.split(',')) {
            c.push(cell.parse().unwrap_or(f64::NAN));
        }
    }
    names.into_iter().zip(cols).collect()
}

/// Runs `ergc ARGS… --out DIR` and expects it to finish (0 or 3: a verdict either way).
fn run_ergc(args: &[&str], dir: &Path) {
    let mut all = args.to_vec();
    all.extend(["--out", dir.to_str().unwrap(), "--force"]);
    let o = ergc(&all);
    assert!(matches!(status(&o), 0 | 3), "ergc {all:?}: {}", stderr(&o));
    assert!(dir.join("report.html").is_file(), "ergc {all:?} wrote no report.html");
}

/// Where the page's state is read: the time shown, the slider, every marker with its view's
/// mapping (px = ox + sx·u, py = oy − sy·v), and the start rings.
const STATE: &str = r#"(() => {
  const view = e => { const s = e.ownerSVGElement; return { u: s.dataset.u, v: s.dataset.v, ox: +s.dataset.ox, oy: +s.dataset.oy,
    sx: +s.dataset.sx, sy: +s.dataset.sy, w: s.viewBox.baseVal.width, h: s.viewBox.baseVal.height }; };
  const time = document.getElementById('time');
  return {
    t: +time.dataset.t, index: +time.dataset.index, slider: +document.getElementById('slider').value,
    max: +document.getElementById('slider').max, text: time.textContent,
    markers: [...document.querySelectorAll('circle.marker')].map(m => Object.assign(view(m), { run: +m.dataset.run, who: m.dataset.who,
      cx: +m.getAttribute('cx'), cy: +m.getAttribute('cy'), visible: m.getAttribute('visibility') })),
    starts: [...document.querySelectorAll('circle.start')].map(m => Object.assign(view(m), { cx: +m.getAttribute('cx'), cy: +m.getAttribute('cy') })),
  };
})()"#;

/// The value of view axis `axis` ("t" or an output index) for the agent (`y`) or governor (`g`)
/// at row `row` of the trace.
fn world(csv: &HashMap<String, Vec<f64>>, who: &str, axis: &str, row: usize) -> f64 {
    if axis == "t" {
        return csv["t"][row];
    }
    let prefix = if who == "agent" { "y" } else { "g" };
    csv[&format!("{prefix}{axis}")][row]
}

/// Checks the page's state against `trace.csv`: the slider's index is the time shown, which is
/// the time of trace row `index·k` (the last row for the last index), and every marker is drawn
/// at the trace's position at that row, through its view's mapping, inside the view.
fn check_markers(b: &mut Browser, csv: &HashMap<String, Vec<f64>>, every: usize, views: usize, governor: bool) -> Value {
    let s = b.eval(STATE);
    let n = csv["t"].len();
    let index = s["slider"].as_u64().unwrap() as usize;
    assert_eq!(s["index"].as_u64(), Some(index as u64), "the page shows the slider's sample: {s}");
    let row = if index as u64 == s["max"].as_u64().unwrap() { n - 1 } else { index * every };
    let t = s["t"].as_f64().unwrap();
    assert!((t - csv["t"][row]).abs() <= 1e-6 * csv["t"][row].abs().max(1.0), "time shown {t}, trace row {row} is at {}", csv["t"][row]);
    // The readout, `t = 12.80 s of 80 s`, to two decimals.
    let text = s["text"].as_str().unwrap();
    let shown: f64 = text.strip_prefix("t = ").and_then(|r| r.split(' ').next()).and_then(|v| v.parse().ok()).unwrap_or(f64::NAN);
    assert!((shown - csv["t"][row]).abs() <= 0.005 + 1e-9, "the readout `{text}` is not t = {}", csv["t"][row]);
    let markers = s["markers"].as_array().unwrap();
    let per_view = 1 + usize::from(governor);
    assert_eq!(markers.len(), views * per_view, "one agent (and governor) marker per view: {s}");
    for m in markers {
        let who = m["who"].as_str().unwrap();
        let (u, v) = (world(csv, who, m["u"].as_str().unwrap(), row), world(csv, who, m["v"].as_str().unwrap(), row));
        let (ox, oy, sx, sy) = (m["ox"].as_f64().unwrap(), m["oy"].as_f64().unwrap(), m["sx"].as_f64().unwrap(), m["sy"].as_f64().unwrap());
        let (cx, cy) = (m["cx"].as_f64().unwrap(), m["cy"].as_f64().unwrap());
        let tolerance = 0.05 + 1e-5 * (sx * u.abs()).max(sy * v.abs());
        assert!((cx - (ox + sx * u)).abs() <= tolerance, "{who} marker at x {cx}, trace {u} at t = {t} maps to {}: {m}", ox + sx * u);
        assert!((cy - (oy - sy * v)).abs() <= tolerance, "{who} marker at y {cy}, trace {v} at t = {t} maps to {}: {m}", oy - sy * v);
        assert!(cx >= 0.0 && cx <= m["w"].as_f64().unwrap() && cy >= 0.0 && cy <= m["h"].as_f64().unwrap(), "marker outside its view: {m}");
        assert_eq!(m["visible"], "visible", "{m}");
    }
    // The start ring (drawn once, not moved) is at the trace's first row through the same mapping.
    for m in s["starts"].as_array().unwrap() {
        let (u, v) = (world(csv, "agent", m["u"].as_str().unwrap(), 0), world(csv, "agent", m["v"].as_str().unwrap(), 0));
        assert!((m["cx"].as_f64().unwrap() - (m["ox"].as_f64().unwrap() + m["sx"].as_f64().unwrap() * u)).abs() < 0.1, "{m}");
        assert!((m["cy"].as_f64().unwrap() - (m["oy"].as_f64().unwrap() - m["sy"].as_f64().unwrap() * v)).abs() < 0.1, "{m}");
    }
    s
}

/// One run's page: loaded clean, its verdict and numbers the report's, the markers at the
/// trace's positions after key presses, a set value, and play then pause.
fn check_run_page(spec: &str, name: &str, views: usize) {
    let dir = scratch(name);
    run_ergc(&["simulate", spec], &dir);
    let csv = read_csv(&dir.join("trace.csv"));
    let report: Value = serde_json::from_slice(&std::fs::read(dir.join("report.json")).unwrap()).unwrap();
    let _one = BROWSER.lock().unwrap_or_else(|e| e.into_inner());
    let mut b = Browser::start(&dir);
    let url = b.open(&dir.join("report.html"));
    b.assert_clean(&url);

    let verdict =
        b.eval("[...document.querySelectorAll('#verdict .verdict')].map(e => [e.textContent, e.dataset.safe, e.dataset.satisfied])");
    let v = &report["verdict"];
    assert_eq!(verdict, json!([[v["summary"], v["safe"].to_string(), v["satisfied"].to_string()]]), "the page's verdict");
    let robustness = b.eval(
        "[...document.querySelectorAll('#numbers tr')].find(r => r.cells[0].textContent === 'robustness (agent)').cells[1].textContent",
    );
    let shown: f64 = robustness.as_str().unwrap().parse().unwrap();
    let want = report["agent"]["robustness"].as_f64().unwrap();
    assert!((shown - want).abs() <= 1e-3 * want.abs().max(1e-3), "robustness shown {shown}, report.json {want}");
    // The gains K of the loop and their source, as report.json has them.
    let gains =
        b.eval("[...document.querySelectorAll('#numbers tr')].find(r => r.cells[0].textContent === 'gains K').cells[1].textContent");
    let source = report["gains"]["source"].as_str().unwrap();
    assert!(gains.as_str().unwrap().contains(&format!("({source}")), "{gains}");

    let decimation =
        b.eval("[+document.getElementById('decimation').dataset.every, +document.getElementById('decimation').dataset.samples]");
    let every = decimation[0].as_u64().unwrap() as usize;
    assert_eq!(decimation[1].as_u64(), Some(csv["t"].len() as u64), "the page counts trace.csv's samples");
    let text = b.eval("document.getElementById('decimation').textContent");
    assert!(text.as_str().unwrap().contains(&format!("every {every}-th of {}", csv["t"].len())) || every == 1, "{text}");
    let governor = csv.contains_key("g0");

    b.eval("document.getElementById('slider').focus()");
    check_markers(&mut b, &csv, every, views, governor);
    for _ in 0..3 {
        b.key("ArrowRight", 39);
    }
    let s = check_markers(&mut b, &csv, every, views, governor);
    assert_eq!(s["slider"], 3, "three arrow presses move the slider three samples");
    b.key("End", 35);
    let s = check_markers(&mut b, &csv, every, views, governor);
    assert_eq!(s["slider"], s["max"]);
    b.key("Home", 36);
    b.eval("(() => { const s = document.getElementById('slider'); s.value = Math.round(0.37 * s.max); s.dispatchEvent(new Event('input')); })()");
    let s = check_markers(&mut b, &csv, every, views, governor);
    assert!(s["slider"].as_u64().unwrap() > 3);
    let before = s["index"].as_u64().unwrap();
    b.click("#play");
    b.until(&format!("+document.getElementById('time').dataset.index > {}", before + 5));
    b.click("#play");
    let paused = b.eval("document.getElementById('play').textContent");
    assert!(paused.as_str().unwrap().contains("play"), "the button pauses: {paused}");
    check_markers(&mut b, &csv, every, views, governor);
    // The time plots' cursors follow the slider: each is at the time shown.
    let cursors = b.eval(
        "[...document.querySelectorAll('#plots svg.plot')].map(s => { const c = s.querySelector('.cursor'); return (+c.getAttribute('x1') - +s.dataset.ox) / +s.dataset.sx - +document.getElementById('time').dataset.t; })",
    );
    let cursors = cursors.as_array().unwrap();
    assert!(
        cursors.len() >= 2 + report["agent"]["conjuncts"].as_array().unwrap().len().min(1),
        "Δ, clearance and conjunct panels: {cursors:?}"
    );
    assert!(cursors.iter().all(|d| d.as_f64().unwrap().abs() < 1e-6), "a cursor is not at the time shown: {cursors:?}");
    b.assert_clean(&url);
}

#[test]
fn the_planar_run_replays_under_the_slider() {
    check_run_page("specs/paper/double_integrator.stl", "planar", 1);
}

#[test]
fn a_three_dimensional_run_replays_in_three_views() {
    check_run_page("specs/examples/double_integrator_3d.stl", "three_d", 3);
}

#[test]
fn the_quadrotor_replays_in_three_views() {
    check_run_page("specs/paper/quadrotor.stl", "quadrotor", 3);
}

#[test]
fn a_one_output_run_replays_over_time() {
    check_run_page("specs/examples/linear_rail.stl", "one_output", 1);
}

#[test]
fn the_comparison_page_has_one_path_and_marker_per_controller() {
    let dir = scratch("compare");
    run_ergc(&["compare", "specs/paper/double_integrator.stl"], &dir);
    let compare: Value = serde_json::from_slice(&std::fs::read(dir.join("compare.json")).unwrap()).unwrap();
    let runs = compare["runs"].as_array().unwrap();
    assert_eq!(runs.len(), 2, "ERG and HOCBF");
    let _one = BROWSER.lock().unwrap_or_else(|e| e.into_inner());
    let mut b = Browser::start(&dir);
    let url = b.open(&dir.join("report.html"));
    b.assert_clean(&url);
    let verdicts = b.eval("[...document.querySelectorAll('#verdict .verdict')].map(e => e.textContent)");
    let want: Vec<String> = runs
        .iter()
        .map(|r| format!("{}: {}", r["controller"].as_str().unwrap().to_uppercase(), r["report"]["verdict"]["summary"].as_str().unwrap()))
        .collect();
    assert_eq!(verdicts, json!(want), "one verdict per controller, compare.json's");
    let agents = b.eval("[...document.querySelectorAll('circle.marker[data-who=agent]')].map(m => +m.dataset.run)");
    assert_eq!(agents, json!([1, 0]), "one agent marker per controller (the ERG's on top)");
    let governors = b.eval("document.querySelectorAll('circle.marker[data-who=governor]').length");
    assert_eq!(governors, 1, "the ERG's governor only");
    let paths = b.eval("document.querySelectorAll('#scene path.path').length");
    assert_eq!(paths, 3, "two agents' paths and the ERG governor's");
    let columns = b.eval("[...document.querySelectorAll('#numbers tr:first-child th')].slice(1).map(e => e.textContent)");
    assert_eq!(columns, json!(["ERG (erg)", "HOCBF (hocbf)"]));
    b.eval("document.getElementById('slider').focus()");
    b.key("End", 35);
    // At the end each agent marker sits on its own run's last sample (a run that stopped early
    // holds its last position), visible.
    let ends = b.eval("[...document.querySelectorAll('circle.marker[data-who=agent]')].map(m => [+m.dataset.run, m.getAttribute('visibility'), +m.dataset.t])");
    for e in ends.as_array().unwrap() {
        let report = &runs[e[0].as_u64().unwrap() as usize]["report"];
        let last = (report["samples"].as_f64().unwrap() - 1.0) * report["dt"].as_f64().unwrap();
        assert_eq!(e[1], "visible", "{e}");
        assert!((e[2].as_f64().unwrap() - last).abs() < 1e-6, "marker at t = {}, the run's last sample at {last}", e[2]);
    }
    b.assert_clean(&url);
}

#[test]
fn the_sweep_page_has_one_line_per_grid_point() {
    let dir = scratch("sweep");
    run_ergc(&["sweep", "specs/paper/narrow_passage.stl", "--param", "gap=0.4:2.0:4", "--controller", "both"], &dir);
    let csv = std::fs::read_to_string(dir.join("sweep.csv")).unwrap();
    let rows: Vec<&str> = csv.lines().skip(1).collect();
    assert_eq!(rows.len(), 8, "4 widths × 2 controllers: {csv}");
    let _one = BROWSER.lock().unwrap_or_else(|e| e.into_inner());
    let mut b = Browser::start(&dir);
    let url = b.open(&dir.join("report.html"));
    b.assert_clean(&url);
    // The headline counts sweep.csv's grid points, controllers and its safe-and-satisfied rows.
    let header: Vec<&str> = csv.lines().next().unwrap().split(',').collect();
    let col = |name: &str| header.iter().position(|h| *h == name).unwrap();
    let cells: Vec<Vec<&str>> = rows.iter().map(|r| r.split(',').collect()).collect();
    let distinct = |c: usize| cells.iter().map(|f| f[c]).collect::<std::collections::BTreeSet<_>>().len();
    let ok = cells.iter().filter(|f| f[col("safe")] == "true" && f[col("satisfied")] == "true").count();
    let (points, controllers) = (distinct(col("gap")), distinct(col("controller")));
    assert_eq!((points, controllers), (4, 2));
    let headline = b.eval("(() => { const h = document.getElementById('headline'); return [h.textContent, +h.dataset.points, +h.dataset.controllers, +h.dataset.runs, +h.dataset.ok]; })()");
    let counts: Vec<u64> = (1..5).map(|k| headline[k].as_u64().unwrap()).collect();
    assert_eq!(counts, [points, controllers, rows.len(), ok].map(|n| n as u64), "{headline}");
    assert_eq!(
        headline[0],
        json!(format!(
            "{points} grid points × {controllers} controllers (erg, hocbf) = {} runs: {ok} safe and satisfied, {} not",
            rows.len(),
            rows.len() - ok
        ))
    );
    // A completion time only for a satisfied run (the 0.4 m gap's HOCBF run reaches its goals
    // and violates the spec).
    assert!(cells.iter().any(|f| f[col("satisfied")] == "false"), "{csv}");
    for f in &cells {
        assert_eq!(f[col("t_a")].is_empty(), f[col("satisfied")] != "true", "t_a only for satisfied runs: {f:?}");
    }
    // One table line per row of sweep.csv, with its parameter, controller and robustness.
    let shown = b.eval("[...document.querySelectorAll('#points tr.point')].map(r => [...r.cells].map(c => c.textContent))");
    let shown = shown.as_array().unwrap();
    assert_eq!(shown.len(), rows.len(), "one line per grid point and controller");
    for (line, cells) in rows.iter().zip(shown) {
        let f: Vec<&str> = line.split(',').collect();
        let gap: f64 = f[col("gap")].parse().unwrap();
        // The page rounds the parameter to 6 significant digits.
        assert!((cells[0].as_str().unwrap().parse::<f64>().unwrap() - gap).abs() <= 1e-5 * gap.abs(), "{cells:?} vs {line}");
        assert_eq!(cells[1], f[col("controller")], "{cells:?} vs {line}");
        let rho: f64 = f[col("robustness")].parse().unwrap();
        let page: f64 = cells[6].as_str().unwrap().parse().unwrap();
        assert!((page - rho).abs() <= 1e-3 * rho.abs().max(1e-6), "robustness {page} vs {rho}");
    }
    // One line per controller in each plot over the parameter.
    let series = b.eval("[...document.querySelectorAll('[data-plot=robustness] path.series')].map(p => p.dataset.series)");
    assert_eq!(series, json!(["erg", "hocbf"]));
    // The slider steps through the grid points, highlighting the current line.
    b.eval("document.getElementById('slider').focus()");
    b.key("ArrowRight", 39);
    b.key("ArrowRight", 39);
    let current = b.eval("[...document.querySelectorAll('#points tr.current')].map(r => +r.dataset.index)");
    assert_eq!(current, json!([2]));
    b.key("End", 35);
    let current = b.eval("[...document.querySelectorAll('#points tr.current')].map(r => +r.dataset.index)");
    assert_eq!(current, json!([rows.len() - 1]));
    b.assert_clean(&url);
}

/// Every dashed boundary the page draws for a half-plane (`line.boundary`), sampled at 21 points
/// and mapped back through its view, against the constraints written in the spec: each sample
/// within a pixel of the line of exactly one of `expected` — (u axis, v axis, a, b, c) for
/// a·u + b·v = c — and each end on the edge of the plotting area (clipped to the view, not to a
/// data box); and every expected line that crosses a view's plotting area is drawn in it, once.
/// The shaded sides are never stroked, so no other line is drawn for a half-plane. Returns how
/// many views drew each expected constraint.
fn check_boundaries(b: &mut Browser, expected: &[(u64, u64, f64, f64, f64)]) -> Vec<usize> {
    let views = b.eval(
        r#"[...document.querySelectorAll('svg.view')].map(s => { const box = s.querySelector('rect.box');
          return { u: +s.dataset.u, v: +s.dataset.v, ox: +s.dataset.ox, oy: +s.dataset.oy, sx: +s.dataset.sx, sy: +s.dataset.sy,
            box: [+box.getAttribute('x'), +box.getAttribute('y'), +box.getAttribute('width'), +box.getAttribute('height')],
            lines: [...s.querySelectorAll('line.boundary')].map(l => [+l.getAttribute('x1'), +l.getAttribute('y1'), +l.getAttribute('x2'), +l.getAttribute('y2')]) }; })"#,
    );
    let strokes = b.eval("[...document.querySelectorAll('polygon.plane-side')].map(p => p.getAttribute('stroke'))");
    assert!(strokes.as_array().unwrap().iter().all(|s| s == "none"), "a half-plane's side is stroked: {strokes}");
    let outside =
        b.eval("document.querySelectorAll('line.boundary').length - [...document.querySelectorAll('svg.view line.boundary')].length");
    assert_eq!(outside, 0);
    let mut total = vec![0; expected.len()];
    for view in views.as_array().unwrap() {
        let g = |k: &str| view[k].as_f64().unwrap();
        let (u, v) = (view["u"].as_u64().unwrap(), view["v"].as_u64().unwrap());
        let world = |px: f64, py: f64| ((px - g("ox")) / g("sx"), (g("oy") - py) / g("sy"));
        let (bx, by, bw, bh) = (
            view["box"][0].as_f64().unwrap(),
            view["box"][1].as_f64().unwrap(),
            view["box"][2].as_f64().unwrap(),
            view["box"][3].as_f64().unwrap(),
        );
        // Pixels from the line a·u + b·v = c (equal scales on both axes).
        let off = |e: &(u64, u64, f64, f64, f64), (wu, wv): (f64, f64)| (e.2 * wu + e.3 * wv - e.4) / e.2.hypot(e.3) * g("sx");
        let mut drawn = vec![0; expected.len()];
        for l in view["lines"].as_array().unwrap() {
            let (x1, y1, x2, y2) = (l[0].as_f64().unwrap(), l[1].as_f64().unwrap(), l[2].as_f64().unwrap(), l[3].as_f64().unwrap());
            let samples: Vec<(f64, f64)> =
                (0..=20).map(|k| k as f64 / 20.0).map(|s| world(x1 + s * (x2 - x1), y1 + s * (y2 - y1))).collect();
            let on: Vec<usize> = expected
                .iter()
                .enumerate()
                .filter(|(_, e)| e.0 == u && e.1 == v && samples.iter().all(|&w| off(e, w).abs() <= 1.0))
                .map(|(k, _)| k)
                .collect();
            assert_eq!(on.len(), 1, "a drawn boundary lies on no constraint of the spec (or on several): {l} in {view}");
            drawn[on[0]] += 1;
            for (x, y) in [(x1, y1), (x2, y2)] {
                let edge = (x - bx).abs().min((x - bx - bw).abs()).min((y - by).abs()).min((y - by - bh).abs());
                assert!(edge <= 1.0, "a boundary ends {edge} px inside the view, not at its edge: {l} in {view}");
            }
        }
        // A line that crosses the plotting area (its corners on both sides, by more than a
        // pixel) is drawn there once; one that misses it is not drawn.
        let corners = [world(bx, by), world(bx + bw, by), world(bx + bw, by + bh), world(bx, by + bh)];
        for (k, e) in expected.iter().enumerate() {
            if e.0 != u || e.1 != v {
                assert_eq!(drawn[k], 0);
                continue;
            }
            let sides: Vec<f64> = corners.iter().map(|&w| off(e, w)).collect();
            let crosses = sides.iter().any(|&s| s > 1.0) && sides.iter().any(|&s| s < -1.0);
            assert_eq!(drawn[k], usize::from(crosses), "constraint {e:?} in view {view}: corners at {sides:?} px");
            total[k] += drawn[k];
        }
    }
    total
}

#[test]
fn half_planes_are_drawn_as_their_lines_clipped_to_the_view() {
    let dir = scratch("half_planes");
    let spec = dir.join("half_planes.stl");
    std::fs::write(
        &spec,
        "plant double_integrator {\n    dim = 2\n    kp = -6\n    kd = -4\n    start = (0, 0)\n}\n\n\
         simulate { dt = 0.01, horizon = 20 }\n\n\
         region goal = circle((4, 1), 0.5)\n\
         obstacle rock = circle((2, 0.3), 0.4)\n\n\
         spec F[5, 15] in(goal) & G[0, 20] y <= 2.5 & G[0, 20] x - y >= -1.5\n",
    )
    .unwrap();
    run_ergc(&["simulate", spec.to_str().unwrap()], &dir);
    let _one = BROWSER.lock().unwrap_or_else(|e| e.into_inner());
    let mut b = Browser::start(&dir);
    let url = b.open(&dir.join("report.html"));
    b.assert_clean(&url);
    // y = 2.5 and x − y = −1.5, both crossing the one x-y view.
    let drawn = check_boundaries(&mut b, &[(0, 1, 0.0, 1.0, 2.5), (0, 1, 1.0, -1.0, -1.5)]);
    assert_eq!(drawn, vec![1, 1], "each half-plane's line is drawn once");
    b.assert_clean(&url);
}

#[test]
fn a_three_dimensional_band_is_two_lines_in_the_side_and_front_views() {
    let dir = scratch("band_3d");
    let spec = dir.join("band_3d.stl");
    std::fs::write(
        &spec,
        "plant double_integrator {\n    dim = 3\n    kp = -6\n    kd = -4\n    start = (0, 0, 2)\n}\n\n\
         simulate { dt = 0.01, horizon = 30 }\n\n\
         region goal  = ball((4, 2, 2), 0.5)\n\
         obstacle column = box((1.5, -0.5, 0), (2.5, 0.5, 3))\n\n\
         spec F[5, 25] in(goal) & G[0, 30] z >= 0.4 & G[0, 30] z <= 3.5\n",
    )
    .unwrap();
    run_ergc(&["simulate", spec.to_str().unwrap()], &dir);
    let _one = BROWSER.lock().unwrap_or_else(|e| e.into_inner());
    let mut b = Browser::start(&dir);
    let url = b.open(&dir.join("report.html"));
    b.assert_clean(&url);
    // z = 0.4 and z = 3.5 in the side (x-z) and front (y-z) views where they cross them; nothing in
    // the top view.
    let drawn = check_boundaries(&mut b, &[(0, 2, 0.0, 1.0, 0.4), (0, 2, 0.0, 1.0, 3.5), (1, 2, 0.0, 1.0, 0.4), (1, 2, 0.0, 1.0, 3.5)]);
    // Both in the side view (wide in x, so tall in z); the front view's z range may stop short
    // of 3.5, where the shaded side alone fills it.
    assert_eq!(drawn[..3], [1, 1, 1], "{drawn:?}");
    b.assert_clean(&url);
}

#[test]
fn the_compilers_warnings_are_in_report_json_and_on_the_page() {
    let dir = scratch("compile_warnings");
    run_ergc(&["simulate", "specs/errors/W0311-unreachable-deadline.stl"], &dir);
    let report: Value = serde_json::from_slice(&std::fs::read(dir.join("report.json")).unwrap()).unwrap();
    let said = report["compile_events"].as_array().unwrap_or_else(|| panic!("no compile_events: {report}"));
    assert_eq!(said.len(), 1, "{said:?}");
    assert_eq!(said[0]["code"], "W0311");
    assert_eq!(said[0]["severity"], "warning");
    let source =
        std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/../../specs/errors/W0311-unreachable-deadline.stl")).unwrap();
    // Where the spec's header says: `// expect: W0311 @ LINE:COL`.
    let at = source.lines().find_map(|l| l.strip_prefix("// expect: W0311 @ ")).expect("the spec's expect header").trim();
    let (line, column): (u64, u64) = at.split_once(':').map(|(l, c)| (l.parse().unwrap(), c.parse().unwrap())).unwrap();
    assert_eq!(said[0]["start"], json!({ "line": line, "column": column }));
    let (a, z) = (said[0]["span"]["start"].as_u64().unwrap() as usize, said[0]["span"]["end"].as_u64().unwrap() as usize);
    assert!(source[a..z].starts_with("F[0, "), "the span is the task: {:?}", &source[a..z]);
    assert!(said[0]["help"].as_str().is_some_and(|h| !h.is_empty()), "{said:?}");
    let _one = BROWSER.lock().unwrap_or_else(|e| e.into_inner());
    let mut b = Browser::start(&dir);
    let url = b.open(&dir.join("report.html"));
    b.assert_clean(&url);
    let shown = b.eval("[...document.querySelectorAll('#compile-events li')].map(e => [e.dataset.code, e.textContent])");
    assert_eq!(shown.as_array().unwrap().len(), 1, "{shown}");
    assert_eq!(shown[0][0], "W0311");
    let text = shown[0][1].as_str().unwrap();
    assert!(text.contains(&format!("line {at}")) && text.contains(said[0]["message"].as_str().unwrap()), "{text}");
    let row =
        b.eval("[...document.querySelectorAll('#numbers tr')].find(r => r.cells[0].textContent === 'before the run').cells[1].textContent");
    assert!(row.as_str().unwrap().starts_with(&format!("W0311 (line {at}): ")), "{row}");
    b.assert_clean(&url);
}

/// The names a spec declares with `region NAME` or `obstacle NAME`.
fn declared_regions(spec: &str) -> Vec<String> {
    let text = std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("../..").join(spec)).unwrap();
    text.lines()
        .filter_map(|l| l.strip_prefix("region ").or_else(|| l.strip_prefix("obstacle ")))
        .filter_map(|rest| rest.split(|c: char| !(c.is_alphanumeric() || c == '_')).next().map(str::to_string))
        .collect()
}

/// At a 1400 px window: no horizontal scrolling, the verdict and numbers above the scene, the
/// scene and the time plots side by side filling the width, and every region and obstacle of the
/// spec named in the scene.
fn check_wide_page(spec: &str, name: &str) {
    let dir = scratch(name);
    run_ergc(&["simulate", spec], &dir);
    let _one = BROWSER.lock().unwrap_or_else(|e| e.into_inner());
    let mut b = Browser::start(&dir);
    b.call("Emulation.setDeviceMetricsOverride", json!({ "width": 1400, "height": 900, "deviceScaleFactor": 1, "mobile": false }));
    let url = b.open(&dir.join("report.html"));
    b.assert_clean(&url);
    let layout = b.eval(
        r#"(() => { const r = id => document.getElementById(id).getBoundingClientRect();
          return { inner: window.innerWidth, scroll: document.documentElement.scrollWidth, scene: [r('scene').left, r('scene').right, r('scene').top],
            plots: [r('plots').left, r('plots').right, r('plots').top], numbers: r('numbers').bottom, verdict: r('verdict').bottom }; })()"#,
    );
    let v = |k: &str, i: usize| layout[k][i].as_f64().unwrap();
    assert_eq!(layout["inner"], 1400, "{layout}");
    assert!(layout["scroll"].as_f64().unwrap() <= 1400.0, "the page scrolls sideways: {layout}");
    assert!(v("plots", 0) >= v("scene", 1), "the time plots are beside the scene, not below it: {layout}");
    assert!((v("plots", 2) - v("scene", 2)).abs() < 1.0, "scene and plots start at the same height: {layout}");
    assert!(v("plots", 1) >= 0.9 * 1400.0, "the plots reach the window's right side: {layout}");
    assert!(layout["numbers"].as_f64().unwrap() <= v("scene", 2) + 1.0, "the numbers are above the scene: {layout}");
    assert!(layout["verdict"].as_f64().unwrap() <= v("scene", 2) + 1.0);
    let names = b.eval("[...document.querySelectorAll('#scene text.name')].map(e => e.textContent)");
    let names: Vec<String> = names.as_array().unwrap().iter().map(|n| n.as_str().unwrap().to_string()).collect();
    let declared = declared_regions(spec);
    assert!(!declared.is_empty());
    for d in &declared {
        assert!(names.contains(d), "`{d}` is not named in the scene: {names:?}");
    }
    // Legends list only what is drawn: no slack patch where no slack was used.
    let report: Value = serde_json::from_slice(&std::fs::read(dir.join("report.json")).unwrap()).unwrap();
    let legends = b.eval("[...document.querySelectorAll('#plots .legend .item')].map(e => e.textContent)");
    let slack = legends.as_array().unwrap().iter().any(|l| l == "slack used");
    assert_eq!(slack, report["slack"]["samples"].as_u64().unwrap() > 0, "{legends}");
    let labels = b.eval("[...document.querySelectorAll('#plots svg.plot text.label')].map(e => e.textContent)");
    assert!(!labels.as_array().unwrap().iter().any(|l| l == "value"), "a y axis without its quantity: {labels}");
    let (names, _, times) = check_labels(&mut b, spec);
    assert!(names >= declared_regions(spec).len() && times >= 3, "{spec}: {names} names, {times} time labels");
    // Each legend swatch has its series' dash pattern: a line swatch that of every element drawn
    // for the series it names (in the same scene or panel), a patch that of some region outline or
    // boundary drawn in its colour (the scene's patches; a time panel's are fills).
    let swatches = b.eval(
        r#"(() => { const out = [], dash = e => e.getAttribute('stroke-dasharray');
          for (const box of [document.getElementById('scene'), ...document.querySelectorAll('#plots .panel')]) {
            const drawn = [...box.querySelectorAll('svg.plot *')];
            for (const item of box.querySelectorAll('.legend .item')) {
              const line = item.querySelector('svg line'), patch = item.querySelector('svg rect');
              if (line) out.push({ label: item.dataset.series, kind: 'line', swatch: dash(line),
                drawn: drawn.filter(e => e.dataset.series === item.dataset.series).map(dash) });
              else if (patch && box.id === 'scene') out.push({ label: item.dataset.series, kind: 'patch', swatch: dash(patch),
                drawn: drawn.filter(e => e.matches('.region, .boundary, .inflated') && e.getAttribute('stroke') === patch.getAttribute('stroke')).map(dash) });
            } }
          return out; })()"#,
    );
    let swatches = swatches.as_array().unwrap();
    assert!(swatches.iter().any(|s| s["kind"] == "line" && s["swatch"].is_string()), "no dashed line in a legend: {swatches:?}");
    for s in swatches {
        let drawn = s["drawn"].as_array().unwrap();
        assert!(!drawn.is_empty(), "the legend's {s} names nothing drawn");
        if s["kind"] == "line" {
            assert!(drawn.iter().all(|d| *d == s["swatch"]), "a swatch's dashes differ from its series': {s}");
        } else {
            assert!(drawn.contains(&s["swatch"]), "a patch's dashes are no outline's: {s}");
        }
    }
    b.assert_clean(&url);
}

/// The scene's labels (region names, waypoints' t*, time marks) as the browser lays them out:
/// no two boxes of one view overlap (half a pixel of touching allowed) and each lies inside its
/// view's data area. Returns how many labels of each kind were checked.
fn check_labels(b: &mut Browser, what: &str) -> (usize, usize, usize) {
    let views = b.eval(
        r#"[...document.querySelectorAll('#scene svg.plot')].map(s => {
          const r = e => { const b = e.getBoundingClientRect(); return [b.left, b.top, b.right, b.bottom]; };
          return { area: r(s.querySelector('rect.box')),
            labels: [...s.querySelectorAll('text.name, text.plan-label, text.time-label')].map(e => ({ text: e.textContent, kind: e.getAttribute('class'), box: r(e) })) }; })"#,
    );
    let mut counts = (0, 0, 0);
    for v in views.as_array().unwrap() {
        let area: Vec<f64> = v["area"].as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect();
        let labels = v["labels"].as_array().unwrap();
        let boxes: Vec<(String, [f64; 4])> = labels
            .iter()
            .map(|l| {
                let q: Vec<f64> = l["box"].as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect();
                (l["text"].as_str().unwrap().to_string(), [q[0] + 0.5, q[1] + 0.5, q[2] - 0.5, q[3] - 0.5])
            })
            .collect();
        for l in labels {
            match l["kind"].as_str().unwrap() {
                "name" => counts.0 += 1,
                "plan-label" => counts.1 += 1,
                _ => counts.2 += 1,
            }
        }
        for (k, (ta, a)) in boxes.iter().enumerate() {
            assert!(
                a[0] >= area[0] - 1.0 && a[1] >= area[1] - 1.0 && a[2] <= area[2] + 1.0 && a[3] <= area[3] + 1.0,
                "{what}: label {ta:?} {a:?} leaves the data area {area:?}"
            );
            for (tb, c) in &boxes[k + 1..] {
                let overlap = a[0] < c[2] && c[0] < a[2] && a[1] < c[3] && c[1] < a[3];
                assert!(!overlap, "{what}: labels {ta:?} {a:?} and {tb:?} {c:?} overlap");
            }
        }
    }
    counts
}

#[test]
fn the_scenes_labels_do_not_collide() {
    // The slalom (a waypoint among pylons), the patrol (waypoints at one place, a stand-still) and
    // a boulder field (many names): names, t* and time labels placed apart inside each view.
    for (spec, name) in [
        ("specs/examples/slalom.stl", "labels_slalom"),
        ("specs/examples/patrol.stl", "labels_patrol"),
        ("specs/examples/boulder_field.stl", "labels_boulders"),
    ] {
        let dir = scratch(name);
        run_ergc(&["simulate", spec], &dir);
        let _one = BROWSER.lock().unwrap_or_else(|e| e.into_inner());
        let mut b = Browser::start(&dir);
        b.call("Emulation.setDeviceMetricsOverride", json!({ "width": 1400, "height": 900, "deviceScaleFactor": 1, "mobile": false }));
        let url = b.open(&dir.join("report.html"));
        b.assert_clean(&url);
        let (names, waypoints, times) = check_labels(&mut b, spec);
        assert_eq!(names, declared_regions(spec).len(), "{spec}: every region named once");
        assert!(waypoints >= 1 && times >= 3, "{spec}: {waypoints} waypoint and {times} time labels");
        b.assert_clean(&url);
    }
}

#[test]
fn the_planar_page_fills_a_wide_window_and_names_every_region() {
    check_wide_page("specs/paper/double_integrator.stl", "wide_planar");
}

#[test]
fn the_quadrotor_page_fills_a_wide_window_and_names_every_region() {
    check_wide_page("specs/paper/quadrotor.stl", "wide_quadrotor");
}
