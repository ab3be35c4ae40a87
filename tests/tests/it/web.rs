//! The browser build end to end: `web/build.sh` builds `web/dist/`, a loopback HTTP server serves
//! it, and headless Chromium (Debian's `chromium`, software WebGL2) loads the page, draws the app,
//! opens a EuRoC zip dropped on the page, and a zip and an evaluation report through `?open=<url>`;
//! NN from the bundled networks (pure Rust, in WebAssembly) in the signals and teaching views, and
//! a model folder dropped as a zip replacing them, with the drift figures following.
//!
//! Chromium is driven through the DevTools protocol over a pipe, so the page runs in real time.
//! The page publishes how far the app got as `data-*` attributes of `#driftlab-status`, which the
//! tests read; the screenshot test checks the pixels the app drew.
//!
//! Without Chromium, or with `DRIFTLAB_SKIP_WEB=1`, each test prints SKIPPED with the reason.
//! The wasm build goes to `$DRIFTLAB_WASM_TARGET_DIR`, else `wasm/` inside the target directory
//! (a directory of its own: the outer `cargo test` holds the lock of the usual one).

use std::collections::{HashMap, HashSet};
use std::io::{BufRead as _, BufReader, Write as _};
use std::net::{SocketAddr, TcpListener, TcpStream};
use std::path::{Path, PathBuf};
use std::process::{Child, ChildStdin, Command, Stdio};
use std::sync::mpsc::{self, Receiver};
use std::sync::{Mutex, OnceLock};
use std::time::{Duration, Instant};

use driftlab_engine::dataset::synthetic::{self, SyntheticConfig};
use driftlab_engine::report::{evaluate, EvalOptions, Report};
use driftlab_engine::{Prepared, Variant};
use serde_json::{json, Value};

fn workspace_root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("..")
}

/// Chromium, or `None` with the reason printed.
fn chromium() -> Option<PathBuf> {
    if std::env::var_os("DRIFTLAB_SKIP_WEB").is_some_and(|v| v != "0") {
        eprintln!("SKIPPED: DRIFTLAB_SKIP_WEB is set");
        return None;
    }
    let candidates = std::env::var_os("DRIFTLAB_CHROMIUM")
        .map(PathBuf::from)
        .into_iter()
        .chain(["/usr/bin/chromium", "/usr/bin/chromium-browser", "/usr/bin/google-chrome"].into_iter().map(PathBuf::from));
    for c in candidates {
        if c.is_file() {
            return Some(c);
        }
    }
    eprintln!("SKIPPED: no Chromium (install Debian's `chromium`, or set DRIFTLAB_CHROMIUM)");
    None
}

/// Builds `web/dist` once for all tests (panics with the build's output when it fails).
fn web_dist() -> PathBuf {
    static BUILT: OnceLock<Result<PathBuf, String>> = OnceLock::new();
    let built = BUILT.get_or_init(|| {
        let root = workspace_root();
        let target = match std::env::var_os("DRIFTLAB_WASM_TARGET_DIR") {
            Some(d) => PathBuf::from(d),
            None => std::env::var_os("CARGO_TARGET_DIR").map_or_else(|| root.join("target"), PathBuf::from).join("wasm"),
        };
        let output = Command::new("bash")
            .arg(root.join("web/build.sh"))
            .env("CARGO_TARGET_DIR", &target)
            .current_dir(&root)
            .output()
            .map_err(|e| format!("cannot run web/build.sh: {e}"))?;
        if !output.status.success() {
            return Err(format!(
                "web/build.sh failed ({}):\n{}\n{}",
                output.status,
                String::from_utf8_lossy(&output.stdout),
                String::from_utf8_lossy(&output.stderr)
            ));
        }
        eprintln!("{}", String::from_utf8_lossy(&output.stdout));
        Ok(root.join("web/dist"))
    });
    match built {
        Ok(dir) => dir.clone(),
        Err(e) => panic!("{e}"),
    }
}

/// Serves `web_dist` at `/` and `fixtures` at `/fixtures/` on a loopback port, until the process ends.
fn serve(web_dist: PathBuf, fixtures: PathBuf) -> SocketAddr {
    let listener = TcpListener::bind("127.0.0.1:0").expect("a loopback port");
    let addr = listener.local_addr().expect("bound");
    std::thread::spawn(move || {
        for stream in listener.incoming().flatten() {
            let (web_dist, fixtures) = (web_dist.clone(), fixtures.clone());
            std::thread::spawn(move || {
                let _ = respond(stream, &web_dist, &fixtures);
            });
        }
    });
    addr
}

/// Answers one GET with a file, or 404.
fn respond(mut stream: TcpStream, web_dist: &Path, fixtures: &Path) -> std::io::Result<()> {
    let mut reader = BufReader::new(stream.try_clone()?);
    let mut request = String::new();
    reader.read_line(&mut request)?;
    // Skip the headers.
    let mut line = String::new();
    while reader.read_line(&mut line)? > 2 {
        line.clear();
    }
    let path = request.split_whitespace().nth(1).unwrap_or("/");
    let path = path.split('?').next().unwrap_or("/");
    let file = match path.strip_prefix("/fixtures/") {
        Some(rel) => fixtures.join(rel),
        None if path == "/" => web_dist.join("index.html"),
        None => web_dist.join(path.trim_start_matches('/')),
    };
    let safe = !path.contains("..");
    match std::fs::read(&file) {
        Ok(body) if safe => {
            let mime = match file.extension().and_then(|e| e.to_str()) {
                Some("html") => "text/html; charset=utf-8",
                Some("js") => "text/javascript",
                Some("wasm") => "application/wasm",
                Some("json") => "application/json",
                Some("zip") => "application/zip",
                _ => "application/octet-stream",
            };
            write!(stream, "HTTP/1.1 200 OK\r\nContent-Type: {mime}\r\nContent-Length: {}\r\nConnection: close\r\n\r\n", body.len())?;
            stream.write_all(&body)
        }
        _ => stream.write_all(b"HTTP/1.1 404 Not Found\r\nContent-Length: 0\r\nConnection: close\r\n\r\n"),
    }
}

/// Headless Chromium driven through the DevTools protocol over a pipe (`--remote-debugging-pipe`:
/// NUL-terminated JSON on file descriptors 3 and 4), so the page runs in real time with real
/// animation frames, as in a user's browser.
struct Browser {
    child: Child,
    to_browser: ChildStdin,
    from_browser: Receiver<Value>,
    next_id: u64,
    session: String,
    _profile: tempfile::TempDir,
}

impl Browser {
    fn launch(chromium: &Path) -> Browser {
        let profile = tempfile::tempdir().expect("a profile folder");
        // bash hands the pipes to Chromium as descriptors 3 (commands in) and 4 (answers out).
        let mut child = Command::new("bash")
            .arg("-c")
            .arg("exec \"$0\" \"$@\" 3<&0 4>&1 </dev/null >/dev/null 2>/dev/null")
            .arg(chromium)
            .args([
                "--headless",
                "--no-sandbox",
                "--disable-gpu",
                "--enable-unsafe-swiftshader",
                "--disable-background-networking",
                "--disable-component-update",
                "--disable-sync",
                "--no-first-run",
                "--hide-scrollbars",
                "--window-size=1280,800",
                "--remote-debugging-pipe",
            ])
            .arg(format!("--user-data-dir={}", profile.path().display()))
            .stdin(Stdio::piped())
            .stdout(Stdio::piped())
            .spawn()
            .expect("Chromium starts");
        let to_browser = child.stdin.take().expect("piped");
        let mut out = BufReader::new(child.stdout.take().expect("piped"));
        let (tx, from_browser) = mpsc::channel();
        std::thread::spawn(move || loop {
            let mut message = Vec::new();
            match out.read_until(0, &mut message) {
                Ok(0) | Err(_) => return,
                Ok(_) => {
                    message.pop();
                    if let Ok(v) = serde_json::from_slice::<Value>(&message) {
                        if tx.send(v).is_err() {
                            return;
                        }
                    }
                }
            }
        });
        let mut browser = Browser { child, to_browser, from_browser, next_id: 0, session: String::new(), _profile: profile };
        let target = browser.call(None, "Target.createTarget", json!({ "url": "about:blank" }));
        let target_id = target["targetId"].as_str().expect("a target").to_string();
        let attached = browser.call(None, "Target.attachToTarget", json!({ "targetId": target_id, "flatten": true }));
        browser.session = attached["sessionId"].as_str().expect("a session").to_string();
        browser
    }

    /// Sends `method` (to the page when `session` is given) and waits for its answer.
    fn call(&mut self, session: Option<&str>, method: &str, params: Value) -> Value {
        self.next_id += 1;
        let id = self.next_id;
        let mut message = json!({ "id": id, "method": method, "params": params });
        if let Some(s) = session {
            message["sessionId"] = json!(s);
        }
        let mut bytes = serde_json::to_vec(&message).expect("JSON");
        bytes.push(0);
        self.to_browser.write_all(&bytes).and_then(|()| self.to_browser.flush()).expect("Chromium reads its pipe");
        loop {
            let answer = self.from_browser.recv_timeout(Duration::from_secs(120)).unwrap_or_else(|e| panic!("no answer to {method}: {e}"));
            if answer["id"].as_u64() == Some(id) {
                assert!(answer.get("error").is_none(), "{method} failed: {}", answer["error"]);
                return answer["result"].clone();
            }
        }
    }

    fn page(&mut self, method: &str, params: Value) -> Value {
        let session = self.session.clone();
        self.call(Some(&session), method, params)
    }

    fn navigate(&mut self, url: &str) {
        // The page's viewport exactly 1280 × 800 CSS pixels at scale 1 (the window has a frame).
        self.page("Emulation.setDeviceMetricsOverride", json!({ "width": 1280, "height": 800, "deviceScaleFactor": 1, "mobile": false }));
        self.page("Page.enable", json!({}));
        self.page("Page.navigate", json!({ "url": url }));
    }

    /// The `data-*` attributes of `#driftlab-status`, as the page has them now.
    fn status(&mut self) -> HashMap<String, String> {
        let expression = "JSON.stringify(Object.assign({}, document.getElementById('driftlab-status')?.dataset ?? {}))";
        let result = self.page("Runtime.evaluate", json!({ "expression": expression, "returnByValue": true }));
        let text = result["result"]["value"].as_str().unwrap_or("{}").to_string();
        serde_json::from_str(&text).unwrap_or_default()
    }

    /// Polls the page until the app has loaded something and is idle, or reported an error.
    fn wait_until_ready(&mut self, timeout: Duration) -> HashMap<String, String> {
        self.wait_for(timeout, |status| {
            let loaded = status.get("sequences").is_some_and(|s| !s.is_empty()) && status.get("busy").is_some_and(|b| b == "false");
            loaded || status.get("errors").is_some_and(|e| e != "0")
        })
    }

    /// Drags `file` over the page and drops it on the canvas, as a user does from a file manager.
    fn drop_file(&mut self, file: &Path) {
        let data = json!({ "items": [], "files": [file.display().to_string()], "dragOperationsMask": 1 });
        for kind in ["dragEnter", "dragOver", "drop"] {
            self.page("Input.dispatchDragEvent", json!({ "type": kind, "x": 640, "y": 400, "data": data }));
        }
    }

    /// Polls the page until `done` holds for its status, or `timeout` passes.
    fn wait_for(&mut self, timeout: Duration, done: impl Fn(&HashMap<String, String>) -> bool) -> HashMap<String, String> {
        let start = Instant::now();
        loop {
            let status = self.status();
            if done(&status) || start.elapsed() > timeout {
                return status;
            }
            std::thread::sleep(Duration::from_millis(200));
        }
    }

    /// A PNG of the page as it is now.
    fn screenshot(&mut self) -> Vec<u8> {
        let shot = self.page("Page.captureScreenshot", json!({ "format": "png" }));
        base64_decode(shot["data"].as_str().expect("PNG data"))
    }
}

impl Drop for Browser {
    fn drop(&mut self) {
        let _ = self.to_browser.write_all(b"{\"id\":0,\"method\":\"Browser.close\"}\0");
        let _ = self.to_browser.flush();
        std::thread::sleep(Duration::from_millis(300));
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

fn base64_decode(text: &str) -> Vec<u8> {
    let value = |c: u8| match c {
        b'A'..=b'Z' => c - b'A',
        b'a'..=b'z' => c - b'a' + 26,
        b'0'..=b'9' => c - b'0' + 52,
        b'+' => 62,
        _ => 63,
    };
    let digits: Vec<u8> = text.bytes().filter(|&c| c != b'=' && !c.is_ascii_whitespace()).map(value).collect();
    let mut out = Vec::with_capacity(digits.len() * 3 / 4);
    for chunk in digits.chunks(4) {
        let n = chunk.iter().enumerate().fold(0u32, |acc, (i, &d)| acc | (u32::from(d) << (18 - 6 * i)));
        out.extend_from_slice(&n.to_be_bytes()[1..chunk.len()]);
    }
    out
}

/// One browser at a time: each wants the CPU for software rendering.
fn one_browser() -> std::sync::MutexGuard<'static, ()> {
    static ONE_AT_A_TIME: Mutex<()> = Mutex::new(());
    ONE_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner())
}

/// Opens `url` in a fresh browser (one at a time: each wants the CPU for software rendering) and
/// waits until the app is ready; returns its status and, with `screenshot`, a PNG.
fn open_page(chromium: &Path, url: &str, screenshot: bool) -> (HashMap<String, String>, Option<Vec<u8>>) {
    let _guard = one_browser();
    let mut browser = Browser::launch(chromium);
    browser.navigate(url);
    let status = browser.wait_until_ready(Duration::from_secs(300));
    let png = screenshot.then(|| {
        // A few more frames, so that the plots have settled their bounds.
        std::thread::sleep(Duration::from_millis(1500));
        browser.screenshot()
    });
    (status, png)
}

/// The calibrators' model folder `assets/calib/<set>` (`gyro/` and `acc/`) as the zip a user
/// makes of it, entries under `folder/`.
fn model_zip(set: &str, folder: &str, path: &Path) {
    let assets = workspace_root().join("assets/calib").join(set);
    let mut writer = zip::ZipWriter::new(std::fs::File::create(path).expect("create zip"));
    for rel in ["gyro/model.json", "gyro/weights.safetensors", "acc/model.json", "acc/weights.safetensors"] {
        writer.start_file(format!("{folder}/{rel}"), zip::write::SimpleFileOptions::default()).expect("zip entry");
        writer.write_all(&std::fs::read(assets.join(rel)).expect("the bundled networks")).expect("zip write");
    }
    writer.finish().expect("zip finish");
}

/// `gyro:<sha>,acc:<sha>` of the networks in `assets/calib/<set>`, as the page shows them.
fn weights_of(set: &str) -> String {
    let assets = workspace_root().join("assets/calib").join(set);
    let sha = |sensor: &str| {
        let meta: Value = serde_json::from_slice(&std::fs::read(assets.join(sensor).join("model.json")).expect("metadata")).expect("JSON");
        format!("{sensor}:{}", &meta["weights_sha256"].as_str().expect("the weights' checksum")[..12])
    };
    format!("{},{}", sha("gyro"), sha("acc"))
}

/// The page's `key` as a number.
fn number(status: &HashMap<String, String>, key: &str) -> f64 {
    status.get(key).and_then(|s| s.parse().ok()).unwrap_or_else(|| panic!("no number {key}: {status:?}"))
}

/// Waits until NN of the selected sequence is drawn and the app is idle (or an error shows).
fn wait_for_nn(browser: &mut Browser) -> HashMap<String, String> {
    browser.wait_for(Duration::from_secs(300), |s| {
        let nn = s.get("nnDrawn").is_some_and(|d| d == "true") && s.get("busy").is_some_and(|b| b == "false");
        nn || s.get("errors").is_some_and(|e| e != "0")
    })
}

/// Keeps a screenshot where `DRIFTLAB_WEB_SHOTS` names a folder (to look at).
fn keep_shot(png: &[u8], name: &str) {
    if let Some(dir) = std::env::var_os("DRIFTLAB_WEB_SHOTS") {
        std::fs::create_dir_all(&dir).expect("the screenshots folder");
        std::fs::write(Path::new(&dir).join(name), png).expect("keep the screenshot");
    }
}

fn fixtures() -> (tempfile::TempDir, String) {
    let dir = tempfile::tempdir().expect("a fixtures folder");
    let config = SyntheticConfig::default_set().remove(0);
    let seq = synthetic::generate(&config);
    // A EuRoC-layout zip of one synthetic flight, the way EuRoC ships them: a folder holding mav0/.
    let flight = dir.path().join("unzipped");
    driftlab_engine::dataset::write_euroc(&seq, &flight).expect("write EuRoC");
    let mut writer = zip::ZipWriter::new(std::fs::File::create(dir.path().join("web_flight.zip")).expect("create zip"));
    for rel in ["mav0/imu0/data.csv", "mav0/state_groundtruth_estimate0/data.csv"] {
        writer.start_file(format!("web_flight/{rel}"), zip::write::SimpleFileOptions::default()).expect("zip entry");
        writer.write_all(&std::fs::read(flight.join(rel)).expect("written above")).expect("zip write");
    }
    writer.finish().expect("zip finish");
    // An evaluation report as `driftlab eval --json` writes it.
    let prepared = Prepared::new(&seq).expect("synthetic flights prepare");
    let report = Report { sequences: vec![evaluate(&seq, &prepared, &EvalOptions::default())], ..Report::default() };
    std::fs::write(dir.path().join("report.json"), serde_json::to_vec_pretty(&report).expect("serialise")).expect("write report");
    (dir, seq.name)
}

/// Colours within `tolerance` of `target` per channel.
fn count_near(image: &image::RgbaImage, target: [u8; 3], tolerance: i32) -> usize {
    image.pixels().filter(|p| (0..3).all(|c| (i32::from(p[c]) - i32::from(target[c])).abs() <= tolerance)).count()
}

/// Every variant drawn in its colour: RAW, PB, PGT, and NN from the bundled networks.
fn assert_signals_drawn(image: &image::RgbaImage, otherwise: &str) {
    for v in Variant::ALL {
        let n = count_near(image, driftlab_engine::style::variant_rgb_on(v, false), 12);
        assert!(n > 200, "{} drawn in {n} pixels only: {otherwise}", v.label());
    }
}

#[test]
fn the_web_app_draws_the_synthetic_flights() {
    let Some(chromium) = chromium() else { return };
    let (fixture_dir, _) = fixtures();
    let addr = serve(web_dist(), fixture_dir.path().to_path_buf());
    let (status, png) = open_page(&chromium, &format!("http://{addr}/index.html"), true);
    assert_eq!(status.get("errors").map(String::as_str), Some("0"), "errors in the app: {status:?}");
    let names: Vec<&str> = status.get("sequences").map(|s| s.split(',').collect()).unwrap_or_default();
    assert_eq!(names.len(), 5, "the default is five synthetic flights: {status:?}");
    let first_frame_ms: f64 = status.get("firstFrameMs").and_then(|s| s.parse().ok()).expect("a first frame");
    eprintln!("first frame {first_frame_ms} ms after navigation; flights evaluated and drawn at {:?} ms", status.get("readyMs"));
    // The page's one thread generates and evaluates the flights in steps and draws between them:
    // the progress bar moves (a load and an evaluation per flight, each a frame of its own).
    let busy_frames: u64 = status.get("busyFrames").and_then(|s| s.parse().ok()).expect("busy frames counted");
    let longest: f64 = status.get("longestBusyFrameMs").and_then(|s| s.parse().ok()).expect("the longest pause measured");
    eprintln!("while loading: {busy_frames} frames drawn, the longest pause between two {longest} ms");
    assert!(busy_frames >= 5, "only {busy_frames} frames drawn while loading five flights: the page froze");

    // The screenshot shows the app, not a blank page: many colours, and the variants' own.
    let png = png.expect("a screenshot");
    if let Some(keep) = std::env::var_os("DRIFTLAB_WEB_SCREENSHOT") {
        std::fs::write(keep, &png).expect("keep the screenshot");
    }
    let image = image::load_from_memory(&png).expect("Chromium's screenshot is a PNG").to_rgba8();
    assert_eq!((image.width(), image.height()), (1280, 800));
    let colours: HashSet<[u8; 3]> = image.pixels().map(|p| [p[0] >> 3, p[1] >> 3, p[2] >> 3]).collect();
    assert!(colours.len() > 100, "only {} distinct colours: a blank or unstyled page", colours.len());
    assert_signals_drawn(&image, "the signals figure is missing");
}

#[test]
fn the_web_app_opens_a_euroc_zip_from_the_page() {
    let Some(chromium) = chromium() else { return };
    let (fixture_dir, _) = fixtures();
    let addr = serve(web_dist(), fixture_dir.path().to_path_buf());
    let (status, _) = open_page(&chromium, &format!("http://{addr}/index.html?open=/fixtures/web_flight.zip"), false);
    assert_eq!(status.get("errors").map(String::as_str), Some("0"), "errors in the app: {status:?}");
    assert_eq!(status.get("sequences").map(String::as_str), Some("web_flight"), "{status:?}");
}

#[test]
fn a_euroc_zip_dropped_on_the_page_opens() {
    let Some(chromium) = chromium() else { return };
    let (fixture_dir, _) = fixtures();
    let addr = serve(web_dist(), fixture_dir.path().to_path_buf());
    let _guard = one_browser();
    let mut browser = Browser::launch(&chromium);
    browser.navigate(&format!("http://{addr}/index.html"));
    let status = browser.wait_until_ready(Duration::from_secs(300));
    assert_eq!(status.get("errors").map(String::as_str), Some("0"), "errors in the app: {status:?}");
    browser.drop_file(&fixture_dir.path().join("web_flight.zip"));
    let status = browser.wait_for(Duration::from_secs(300), |s| {
        s.get("sequences").is_some_and(|n| n.split(',').any(|n| n == "web_flight")) || s.get("errors").is_some_and(|e| e != "0")
    });
    assert_eq!(status.get("errors").map(String::as_str), Some("0"), "errors in the app: {status:?}");
    let names: Vec<&str> = status.get("sequences").map(|s| s.split(',').collect()).unwrap_or_default();
    assert_eq!(names.len(), 6, "the dropped flight joins the five synthetic ones: {status:?}");
}

#[test]
fn a_figure_downloads_as_png_from_the_page() {
    let Some(chromium) = chromium() else { return };
    let (fixture_dir, _) = fixtures();
    let addr = serve(web_dist(), fixture_dir.path().to_path_buf());
    let _guard = one_browser();
    let mut browser = Browser::launch(&chromium);
    let downloads = tempfile::tempdir().expect("a downloads folder");
    browser.call(None, "Browser.setDownloadBehavior", json!({ "behavior": "allow", "downloadPath": downloads.path() }));
    browser.navigate(&format!("http://{addr}/index.html?export=signals"));
    let file = downloads.path().join("synthetic_01_signals.png");
    let start = Instant::now();
    while !file.is_file() && start.elapsed() < Duration::from_secs(300) {
        std::thread::sleep(Duration::from_millis(250));
    }
    let status = browser.status();
    assert_eq!(status.get("errors").map(String::as_str), Some("0"), "errors in the app: {status:?}");
    let bytes = std::fs::read(&file).unwrap_or_else(|e| panic!("no {} downloaded: {e}; {status:?}", file.display()));
    if let Some(keep) = std::env::var_os("DRIFTLAB_WEB_EXPORT") {
        std::fs::write(keep, &bytes).expect("keep the export");
    }
    let image = image::load_from_memory(&bytes).expect("a PNG").to_rgba8();
    // The figure's panel of a 1280 × 800 page, without the menus and the sequence list.
    assert!(image.width() > 800 && image.width() < 1280 && image.height() > 500 && image.height() < 800, "{:?}", image.dimensions());
    assert_signals_drawn(&image, "the exported figure is not the signals");
}

#[test]
fn the_web_app_opens_an_evaluation_report() {
    let Some(chromium) = chromium() else { return };
    let (fixture_dir, name) = fixtures();
    let addr = serve(web_dist(), fixture_dir.path().to_path_buf());
    let (status, _) = open_page(&chromium, &format!("http://{addr}/index.html?open=/fixtures/report.json"), false);
    assert_eq!(status.get("errors").map(String::as_str), Some("0"), "errors in the app: {status:?}");
    assert_eq!(status.get("sequences").map(String::as_str), Some(name.as_str()), "{status:?}");
}

#[test]
fn a_missing_file_is_reported_on_the_page() {
    let Some(chromium) = chromium() else { return };
    let (fixture_dir, _) = fixtures();
    let addr = serve(web_dist(), fixture_dir.path().to_path_buf());
    let (status, _) = open_page(&chromium, &format!("http://{addr}/index.html?open=/fixtures/absent.zip"), false);
    assert_eq!(status.get("errors").map(String::as_str), Some("1"), "{status:?}");
    assert!(status.get("errorText").is_some_and(|t| t.contains("absent.zip") && t.contains("404")), "{status:?}");
}

#[test]
fn the_download_is_under_4_mb_gzipped_and_the_weights_are_beside_it() {
    if chromium().is_none() {
        return;
    }
    let dist = web_dist();
    let wasm = dist.join("driftlab_bg.wasm");
    let gzip = Command::new("gzip").args(["-9", "-c"]).arg(&wasm).output().expect("gzip runs");
    assert!(gzip.status.success());
    let (raw, gz) = (std::fs::metadata(&wasm).expect("the wasm").len(), gzip.stdout.len());
    eprintln!("driftlab_bg.wasm: {raw} bytes, {gz} gzipped");
    assert!(gz < 4_000_000, "the wasm is {gz} bytes gzipped, over 4 MB");
    for url in driftlab_engine::calib::inference::BUNDLED_WEIGHTS_URLS.iter().flatten() {
        let path = workspace_root().join("assets").join(url);
        assert_eq!(std::fs::read(dist.join(url)).ok(), std::fs::read(&path).ok(), "{url} is not {} beside the app", path.display());
    }
}

#[test]
fn without_its_weights_the_page_opens_and_says_why_nn_is_empty() {
    let Some(chromium) = chromium() else { return };
    // The app without calib/ beside it.
    let bare = tempfile::tempdir().expect("temp dir");
    for name in ["index.html", "driftlab.js", "driftlab_bg.wasm"] {
        std::fs::copy(web_dist().join(name), bare.path().join(name)).expect("copy the app");
    }
    let (fixture_dir, _) = fixtures();
    let addr = serve(bare.path().to_path_buf(), fixture_dir.path().to_path_buf());
    let _guard = one_browser();
    let mut browser = Browser::launch(&chromium);
    browser.navigate(&format!("http://{addr}/index.html"));
    // The fetch's error is there from the first frame; the flights come after it.
    let status = browser.wait_for(Duration::from_secs(300), |s| {
        s.get("sequences").is_some_and(|s| !s.is_empty()) && s.get("busy").is_some_and(|b| b == "false")
    });
    assert_eq!(status.get("weightsMs").map(String::as_str), Some("failed"), "{status:?}");
    assert!(status.get("sequences").is_some_and(|s| s.contains("synthetic_01")), "the flights open without NN: {status:?}");
    let text = status.get("errorText").cloned().unwrap_or_default();
    assert!(text.contains("calib/gyro/weights.safetensors") && text.contains("404"), "the error names the file and why: {text}");
    let missing = status.get("nnMissing").cloned().unwrap_or_default();
    assert!(missing.contains("has not given this build its weights"), "NN says why it is empty: {status:?}");
}

#[test]
fn the_web_app_draws_nn_from_the_bundled_networks() {
    let Some(chromium) = chromium() else { return };
    let (fixture_dir, _) = fixtures();
    let addr = serve(web_dist(), fixture_dir.path().to_path_buf());
    let _guard = one_browser();
    let mut browser = Browser::launch(&chromium);
    browser.navigate(&format!("http://{addr}/index.html"));
    let status = wait_for_nn(&mut browser);
    assert_eq!(status.get("errors").map(String::as_str), Some("0"), "errors in the app: {status:?}");
    // The synthetic flights get the synthetic set, by the engine's one rule (as on the desktop).
    assert_eq!(status.get("nnWeights"), Some(&weights_of("synthetic")), "{status:?}");
    assert!(status.get("nnSource").is_some_and(|s| s.contains("synthetic")), "{status:?}");
    assert_eq!(status.get("nnMissing").map(String::as_str), Some(""), "{status:?}");
    let (first_frame, ready, nn) = (number(&status, "firstFrameMs"), number(&status, "readyMs"), number(&status, "nnMs"));
    // The weights are fetched beside the app, before its first frame.
    let weights = number(&status, "weightsMs");
    eprintln!("after navigation: weights fetched in {weights} ms, first frame {first_frame} ms, flights in the workspace {ready} ms, NN drawn {nn} ms");
    // Loose: 3.9 s to 7.7 s on this 2-core machine, shared with builds (goal: under 1 s).
    assert!(nn < 20_000.0, "NN took {nn} ms to appear");
    // The page's networks (WebAssembly with SIMD, the weights fetched) compute what the
    // desktop's do. Not to the last bit: the page's sine, cosine and atan2 are Rust's libm, the
    // desktop's the C library's, and their last bits integrate into AOE (4e-9 relative).
    let first = synthetic::generate(&SyntheticConfig::default_set()[0]);
    let desktop =
        driftlab_engine::pipeline::evaluate_one(first, &driftlab_engine::calib::sets::CalibratorSets::bundled(), &EvalOptions::default())
            .evaluation;
    assert_eq!(status.get("selected").map(String::as_str), Some(desktop.name.as_str()), "{status:?}");
    for (key, want) in [("nnAoeDeg", desktop.orientation.aoe_deg.nn), ("nnAveMS", desktop.velocity.ave.nn)] {
        let (page, want) = (number(&status, key), want.expect("the desktop's NN"));
        let relative = (page - want).abs() / want.abs();
        eprintln!("{key}: page {page}, desktop {want}, relative difference {relative:.1e}");
        assert!(relative < 1e-6, "{key}: the page's {page} is not the desktop's {want}");
    }

    std::thread::sleep(Duration::from_millis(1500));
    let png = browser.screenshot();
    keep_shot(&png, "web_nn_signals.png");
    let image = image::load_from_memory(&png).expect("a PNG").to_rgba8();
    let nn_pixels = count_near(&image, driftlab_engine::style::variant_rgb_on(Variant::Nn, false), 12);
    eprintln!("NN drawn in {nn_pixels} pixels of the signals view");
    assert_signals_drawn(&image, "the signals view lacks a variant");
}

#[test]
fn a_model_folder_dropped_on_the_page_replaces_the_networks() {
    let Some(chromium) = chromium() else { return };
    let (fixture_dir, _) = fixtures();
    // EuRoC's networks for the synthetic flights: not the bundled set they get, so NN changes.
    let zip = fixture_dir.path().join("euroc_model.zip");
    model_zip("", "euroc_model", &zip);
    let addr = serve(web_dist(), fixture_dir.path().to_path_buf());
    let _guard = one_browser();
    let mut browser = Browser::launch(&chromium);
    browser.navigate(&format!("http://{addr}/index.html"));
    let before = wait_for_nn(&mut browser);
    assert_eq!(before.get("errors").map(String::as_str), Some("0"), "errors in the app: {before:?}");
    std::thread::sleep(Duration::from_millis(1500));
    let shot_before = browser.screenshot();

    browser.drop_file(&zip);
    let euroc = weights_of("");
    let after = browser.wait_for(Duration::from_secs(300), |s| {
        let done = s.get("nnWeights") == Some(&euroc) && s.get("busy").is_some_and(|b| b == "false");
        done || s.get("errors").is_some_and(|e| e != "0")
    });
    assert_eq!(after.get("errors").map(String::as_str), Some("0"), "errors in the app: {after:?}");
    assert_eq!(after.get("nnWeights"), Some(&euroc), "NN of the selected flight is not from the dropped networks: {after:?}");
    assert_eq!(after.get("loadedWeights"), Some(&euroc), "the loaded networks are the dropped ones only: {after:?}");
    assert!(after.get("nnSource").is_some_and(|s| s.contains("euroc_model.zip")), "{after:?}");
    assert_eq!(after.get("sequences"), before.get("sequences"), "the same flights, evaluated again");
    // The drift figures follow: other networks, other orientation and velocity errors.
    for key in ["nnAoeDeg", "nnAveMS"] {
        let (was, is) = (number(&before, key), number(&after, key));
        eprintln!("{key}: {was} with the bundled networks, {is} with the dropped ones");
        assert!((was - is).abs() > 1e-6 * was.abs().max(1e-9), "{key} did not change: {was}");
    }
    std::thread::sleep(Duration::from_millis(1500));
    let shot_after = browser.screenshot();
    keep_shot(&shot_after, "web_nn_signals_dropped_model.png");
    let (a, b) =
        (image::load_from_memory(&shot_before).expect("PNG").to_rgba8(), image::load_from_memory(&shot_after).expect("PNG").to_rgba8());
    let changed = a.pixels().zip(b.pixels()).filter(|(p, q)| (0..3).any(|c| p[c].abs_diff(q[c]) > 24)).count();
    eprintln!("{changed} pixels changed in the signals view");
    assert!(changed > 500, "the signals view hardly changed ({changed} pixels)");
    assert_signals_drawn(&b, "a variant vanished with the new networks");
}

#[test]
fn a_torchscript_model_dropped_on_the_page_is_explained() {
    let Some(chromium) = chromium() else { return };
    let (fixture_dir, _) = fixtures();
    let zip = fixture_dir.path().join("scripted.zip");
    let mut writer = zip::ZipWriter::new(std::fs::File::create(&zip).expect("create zip"));
    writer.start_file("scripted/gyro/model.pt", zip::write::SimpleFileOptions::default()).expect("zip entry");
    writer.write_all(b"not really TorchScript").expect("zip write");
    writer.finish().expect("zip finish");
    let addr = serve(web_dist(), fixture_dir.path().to_path_buf());
    let _guard = one_browser();
    let mut browser = Browser::launch(&chromium);
    browser.navigate(&format!("http://{addr}/index.html"));
    let status = wait_for_nn(&mut browser);
    assert_eq!(status.get("errors").map(String::as_str), Some("0"), "errors in the app: {status:?}");
    browser.drop_file(&zip);
    let status = browser.wait_for(Duration::from_secs(60), |s| s.get("errors").is_some_and(|e| e != "0"));
    assert_eq!(status.get("errors").map(String::as_str), Some("1"), "{status:?}");
    let text = status.get("errorText").cloned().unwrap_or_default();
    assert!(text.contains("scripted.zip") && text.contains("libtorch") && text.contains("desktop app"), "{text}");
    // The bundled networks still serve.
    assert_eq!(status.get("nnWeights"), Some(&weights_of("synthetic")), "{status:?}");
}

#[test]
fn the_teaching_mode_draws_nn_in_the_browser() {
    let Some(chromium) = chromium() else { return };
    let (fixture_dir, _) = fixtures();
    let addr = serve(web_dist(), fixture_dir.path().to_path_buf());
    let _guard = one_browser();
    let mut browser = Browser::launch(&chromium);
    browser.navigate(&format!("http://{addr}/index.html?view=teaching"));
    let status = browser.wait_for(Duration::from_secs(300), |s| {
        let teaching = s.get("selected").is_some_and(|n| n.starts_with("teaching"));
        let nn = s.get("nnDrawn").is_some_and(|d| d == "true") && s.get("busy").is_some_and(|b| b == "false");
        (teaching && nn) || s.get("errors").is_some_and(|e| e != "0")
    });
    assert_eq!(status.get("errors").map(String::as_str), Some("0"), "errors in the app: {status:?}");
    assert_eq!(status.get("view").map(String::as_str), Some("teaching"), "{status:?}");
    assert!(status.get("selected").is_some_and(|n| n.starts_with("teaching")), "{status:?}");
    assert_eq!(status.get("nnWeights"), Some(&weights_of("synthetic")), "{status:?}");
    std::thread::sleep(Duration::from_millis(1500));
    let png = browser.screenshot();
    keep_shot(&png, "web_nn_teaching.png");
    let image = image::load_from_memory(&png).expect("a PNG").to_rgba8();
    let nn_pixels = count_near(&image, driftlab_engine::style::variant_rgb_on(Variant::Nn, false), 12);
    assert!(nn_pixels > 200, "NN drawn in {nn_pixels} pixels only in teaching mode");
}

#[test]
fn the_calibrators_panel_opens_in_the_browser() {
    let Some(chromium) = chromium() else { return };
    let (fixture_dir, _) = fixtures();
    let addr = serve(web_dist(), fixture_dir.path().to_path_buf());
    let _guard = one_browser();
    let mut browser = Browser::launch(&chromium);
    browser.navigate(&format!("http://{addr}/index.html?view=calibrators"));
    let status = browser.wait_until_ready(Duration::from_secs(300));
    assert_eq!(status.get("errors").map(String::as_str), Some("0"), "errors in the app: {status:?}");
    assert_eq!(status.get("view").map(String::as_str), Some("calibrators"), "{status:?}");
    // Both bundled sets are loaded, and nothing has been drawn with NN in this view.
    let loaded = status.get("loadedWeights").cloned().unwrap_or_default();
    assert!(loaded.contains(&weights_of("")) && loaded.contains(&weights_of("synthetic")), "{status:?}");
    std::thread::sleep(Duration::from_millis(1000));
    keep_shot(&browser.screenshot(), "web_calibrators.png");
}
