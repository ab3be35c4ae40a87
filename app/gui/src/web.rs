//! The browser build: the same app as the desktop, started on the page's canvas (`web/index.html`)
//! by `eframe::WebRunner`, without the Rerun SDK and libtorch, which do not exist in a browser.
//!
//! The page may name a EuRoC zip or an evaluation report to open instead of the synthetic flights,
//! `index.html?open=<url>`, a view to start in, `?view=<key>` (`signals`, `teaching`,
//! `calibrators`, …), and a figure to download as PNG once loaded, `?export=<figure>`
//! (`signals`, `density`, `drift`, `position`, `trajectory`, `biases`). The app publishes how far
//! it got on the page, as `data-*` attributes of the element `#driftlab-status` (time to the
//! first frame, to the first loaded sequence and to the first frame drawing NN, how long the
//! bundled networks' weights took to fetch (they are files beside the app), the loaded
//! sequences, whether it is busy, errors, how smoothly the page drew while it was: frames drawn
//! and the longest pause between two of them; and NN of the selected sequence: the networks'
//! sources and weights, its AOE and AVE), for tests and for anyone curious.
//!
//! The calibrators run here as on the desktop (the engine's pure-Rust networks, the bundled set
//! for each kind of data); a model folder dropped or picked as a zip or loose files replaces them.

use std::fmt::Write as _;

use driftlab_engine::dataset::synthetic::SyntheticConfig;
use driftlab_engine::{Sensor, Variant};
use wasm_bindgen::JsCast as _;

use crate::model::state;
use crate::platform::inbox::{self, FileBytes};
use crate::{app, DriftlabApp};

/// Id of the canvas the app draws on.
pub const CANVAS_ID: &str = "driftlab-canvas";
/// Id of the element that says "loading" until the first frame (and why, if the app cannot start).
pub const LOADING_ID: &str = "driftlab-loading";
/// Id of the element whose `data-*` attributes say how far the app got.
pub const STATUS_ID: &str = "driftlab-status";

/// Starts the app on the page (the binary's `main` in the browser build).
pub fn start() {
    eframe::WebLogger::init(log::LevelFilter::Warn).ok();
    wasm_bindgen_futures::spawn_local(async {
        if let Err(e) = run().await {
            show_loading_text(&format!("driftlab could not start: {e}"));
        }
    });
}

async fn run() -> Result<(), String> {
    let window = web_sys::window().ok_or("no window")?;
    let document = window.document().ok_or("no document")?;
    let canvas = document
        .get_element_by_id(CANVAS_ID)
        .ok_or_else(|| format!("the page has no canvas #{CANVAS_ID}"))?
        .dyn_into::<web_sys::HtmlCanvasElement>()
        .map_err(|_| format!("#{CANVAS_ID} is not a canvas"))?;
    let open_url = query_parameter(&window, "open");
    let export = query_parameter(&window, "export");
    let view = query_parameter(&window, "view").and_then(|v| state::ViewKind::from_key(&v));
    let fetch_url = open_url.clone();
    // Before the app exists, so that nothing asks for the bundled sets first; where the weights
    // cannot be fetched, NN says so and the rest runs.
    let started = now_ms();
    let weights_ms = match fetch_bundled_weights(&window).await {
        Ok(weights) => {
            driftlab_engine::calib::inference::provide_bundled_weights(weights);
            Some(now_ms() - started)
        }
        Err(e) => {
            inbox::push_error(format!(
                "the bundled networks' weights could not be fetched ({e}): NN stays empty until a model folder is opened"
            ));
            None
        }
    };
    eframe::WebRunner::new()
        .start(
            canvas,
            eframe::WebOptions::default(),
            Box::new(move |cc| {
                let settings: state::Settings = cc.storage.and_then(|s| eframe::get_value(s, app::SETTINGS_KEY)).unwrap_or_default();
                let mut app = DriftlabApp::new(settings);
                if let Some(view) = view {
                    app.settings.view = view;
                }
                app.set_repaint(cc.egui_ctx.clone());
                inbox::set_repaint(&cc.egui_ctx);
                Ok(Box::new(WebApp {
                    app,
                    frames: 0,
                    load_default: open_url.is_none(),
                    default_rest: Vec::new(),
                    status: String::new(),
                    shown: None,
                    settle_frames: 0,
                    busy: BusyFrames::default(),
                    export: export.as_deref().and_then(state::ViewKind::from_key),
                    nn_drawn: false,
                    weights_ms,
                }))
            }),
        )
        .await
        .map_err(|e| format!("{e:?} (the browser needs WebGL2 or WebGPU)"))?;
    if let Some(url) = fetch_url {
        match fetch_bytes(&window, &url).await {
            Ok(bytes) => inbox::push(FileBytes { name: file_name(&url), bytes }),
            Err(e) => inbox::push_error(format!("{url}: could not fetch: {e}")),
        }
    }
    Ok(())
}

/// The app as the page runs it: draws the first frame before generating the synthetic flights
/// (which runs on the page's only thread), and publishes its progress on the page.
struct WebApp {
    app: DriftlabApp,
    frames: u64,
    load_default: bool,
    /// The default flights after the first, opened once it is drawn.
    default_rest: Vec<SyntheticConfig>,
    status: String,
    /// What was drawn: the view, the selected sequence and a sum of the loaded sequences' ids.
    shown: Option<(state::ViewKind, usize, u64)>,
    /// Frames still to draw after `shown` changed.
    settle_frames: u8,
    busy: BusyFrames,
    /// The figure `?export=` asks for, until it is exported.
    export: Option<state::ViewKind>,
    /// Whether a frame has drawn NN yet (`data-nn-ms` says when).
    nn_drawn: bool,
    /// How long fetching the bundled weights took, ms (`None`: it failed).
    weights_ms: Option<f64>,
}

/// Frames drawn while the app was busy (loading, evaluating), and the longest pause between two:
/// the page's one thread runs each step of the work between frames.
#[derive(Default)]
struct BusyFrames {
    frames: u64,
    longest_gap_ms: f64,
    last_ms: Option<f64>,
}

fn now_ms() -> f64 {
    web_sys::window().and_then(|w| w.performance()).map_or(0.0, |p| p.now())
}

impl eframe::App for WebApp {
    fn ui(&mut self, ui: &mut egui::Ui, frame: &mut eframe::Frame) {
        if self.frames == 1 && self.load_default {
            // The first flight alone, then the rest: its figures (NN included) show after one
            // flight's work rather than five on the page's one thread.
            let mut first = SyntheticConfig::default_set();
            self.default_rest = first.split_off(1);
            self.app.open_synthetic(first);
        }
        eframe::App::ui(&mut self.app, ui, frame);
        // In the frame that took the first flight in, so that the page never looks idle between.
        if !self.default_rest.is_empty() && self.app.job.is_none() {
            self.app.open_synthetic(std::mem::take(&mut self.default_rest));
        }
        self.frames += 1;
        if !self.app.busy() && !self.app.workspace.is_empty() {
            if let Some(figure) = self.export.take() {
                let name = self.app.selected_name().unwrap_or("figure").to_string();
                self.app.export.png(figure, &name, &mut self.app.settings);
            }
        }
        let now = now_ms();
        if self.app.busy() {
            self.busy.frames += 1;
            if let Some(last) = self.busy.last_ms {
                self.busy.longest_gap_ms = self.busy.longest_gap_ms.max(now - last);
            }
            self.busy.last_ms = Some(now);
        } else {
            self.busy.last_ms = None;
        }
        // A plot shown for the first time decimates its lines for last frame's bounds: draw a few
        // more frames after the view or the data changed, so that it settles without waiting
        // for the pointer to move (a browser repaints only on input or request).
        let shown = (self.app.settings.view, self.app.selected, self.app.workspace.entries.iter().map(|e| e.id).sum());
        if self.shown != Some(shown) {
            self.shown = Some(shown);
            self.settle_frames = 3;
        }
        if self.settle_frames > 0 {
            self.settle_frames -= 1;
            ui.ctx().request_repaint();
        }
        if self.frames == 1 {
            ui.ctx().request_repaint();
            if let Some(loading) = element(LOADING_ID) {
                loading.remove();
            }
        }
        self.publish_status();
    }

    fn save(&mut self, storage: &mut dyn eframe::Storage) {
        eframe::App::save(&mut self.app, storage);
    }
}

impl WebApp {
    fn publish_status(&mut self) {
        let names: Vec<&str> = self.app.workspace.entries.iter().map(|e| e.name()).collect();
        let errors = self.app.messages.iter().filter(|m| m.level == app::Level::Error).count();
        let nn = self.selected_nn();
        // This frame drew the selected sequence's NN (in a view that draws it) for the first time.
        let first_nn = !self.nn_drawn && nn.drawn && self.app.settings.view != state::ViewKind::Calibrators;
        self.nn_drawn |= first_nn;
        let loaded: Vec<String> = self
            .app
            .backend
            .loaded()
            .iter()
            .map(|c| {
                let sha = c.details.iter().find(|(k, _)| k == "weights sha256").map_or("", |(_, v)| v.as_str());
                format!("{}:{}", c.sensor.key(), &sha[..sha.len().min(SHA_PREFIX)])
            })
            .collect();
        let loaded = loaded.join(",");
        let mut status = format!("{}|{}|{errors}|{}|{loaded}|{first_nn}", names.join(","), self.app.busy(), nn.summary());
        let _ = write!(status, "|{}|{}", self.frames.min(2), self.busy.frames);
        if status == self.status {
            return;
        }
        self.status = status;
        let Some(el) = element(STATUS_ID) else { return };
        let set = |key: &str, value: &str| {
            let _ = el.set_attribute(key, value);
        };
        if self.frames == 1 {
            set("data-first-frame-ms", &format!("{:.0}", now_ms()));
            set("data-weights-ms", &self.weights_ms.map_or("failed".to_string(), |ms| format!("{ms:.0}")));
        }
        set("data-busy-frames", &self.busy.frames.to_string());
        set("data-longest-busy-frame-ms", &format!("{:.0}", self.busy.longest_gap_ms));
        set("data-sequences", &names.join(","));
        set("data-busy", &self.app.busy().to_string());
        set("data-errors", &errors.to_string());
        let text: Vec<&str> = self.app.messages.iter().filter(|m| m.level == app::Level::Error).map(|m| m.text.as_str()).collect();
        set("data-error-text", &text.join("\n"));
        if !names.is_empty() && el.get_attribute("data-ready-ms").is_none() {
            set("data-ready-ms", &format!("{:.0}", now_ms()));
        }
        if first_nn {
            set("data-nn-ms", &format!("{:.0}", now_ms()));
        }
        set("data-selected", self.app.selected_name().unwrap_or(""));
        set("data-view", self.app.settings.view.key());
        set("data-nn-drawn", &nn.drawn.to_string());
        set("data-nn-weights", &nn.weights);
        set("data-nn-source", &nn.source);
        set("data-nn-aoe-deg", &nn.aoe_deg);
        set("data-nn-ave-m-s", &nn.ave_m_s);
        set("data-nn-missing", &nn.missing);
        set("data-loaded-weights", &loaded);
    }

    /// NN of the selected sequence as its evaluation has it.
    fn selected_nn(&self) -> SelectedNn {
        let Some(data) = self.app.workspace.entries.get(self.app.selected) else { return SelectedNn::default() };
        let e = &data.evaluation;
        let networks = |f: &dyn Fn(&driftlab_engine::provenance::Network) -> String| {
            e.nn_networks.iter().map(|(sensor, n)| format!("{}:{}", sensor.key(), f(n))).collect::<Vec<_>>().join(",")
        };
        // Every digit, so that a test can compare them with the desktop's.
        let number = |v: Option<f64>| v.map_or_else(String::new, |v| format!("{v}"));
        let missing: Vec<String> = Sensor::ALL
            .into_iter()
            .filter_map(|s| crate::views::why_missing(data, s, Variant::Nn).map(|why| format!("{}: {why}", s.key())))
            .collect();
        SelectedNn {
            drawn: data.prepared.as_ref().is_some_and(|p| Sensor::ALL.iter().any(|&s| p.signal(s, Variant::Nn).is_some())),
            weights: networks(&|n| n.weights_sha256.chars().take(SHA_PREFIX).collect()),
            source: networks(&|n| n.source.clone()),
            aoe_deg: number(e.orientation.aoe_deg.nn),
            ave_m_s: number(e.velocity.ave.nn),
            missing: missing.join("; "),
        }
    }
}

/// Hex digits of a weights sha256 the page shows (enough to tell networks apart).
const SHA_PREFIX: usize = 12;

/// What the page says about NN of the selected sequence.
#[derive(Default)]
struct SelectedNn {
    /// Whether the sequence has NN of either sensor (so the views draw it).
    drawn: bool,
    /// `gyro:<sha>,acc:<sha>`: the weights that produced it.
    weights: String,
    /// `gyro:<source>,acc:<source>`.
    source: String,
    /// AOE and AVE of NN, empty when absent.
    aoe_deg: String,
    ave_m_s: String,
    /// Why NN of a sensor is missing, if it is.
    missing: String,
}

impl SelectedNn {
    fn summary(&self) -> String {
        format!("{}|{}|{}|{}|{}", self.drawn, self.weights, self.aoe_deg, self.ave_m_s, self.missing)
    }
}

fn element(id: &str) -> Option<web_sys::Element> {
    web_sys::window()?.document()?.get_element_by_id(id)
}

fn show_loading_text(text: &str) {
    if let Some(el) = element(LOADING_ID) {
        el.set_text_content(Some(text));
    }
}

/// The value of `?name=…` in the page's address, decoded.
fn query_parameter(window: &web_sys::Window, name: &str) -> Option<String> {
    let search = window.location().search().ok()?;
    web_sys::UrlSearchParams::new_with_str(&search).ok()?.get(name).filter(|v| !v.is_empty())
}

/// The last path segment of `url`, without query or fragment (the file's name).
fn file_name(url: &str) -> String {
    let path = url.split(['?', '#']).next().unwrap_or(url);
    path.rsplit('/').find(|s| !s.is_empty()).unwrap_or("download.zip").to_string()
}

/// The bundled sets' weights, fetched side by side (each request starts before any is awaited).
async fn fetch_bundled_weights(window: &web_sys::Window) -> Result<[[Vec<u8>; 2]; 2], String> {
    let urls = driftlab_engine::calib::inference::BUNDLED_WEIGHTS_URLS;
    let pending: Vec<(&str, js_sys::Promise)> = urls.iter().flatten().map(|&url| (url, window.fetch_with_str(url))).collect();
    let mut bytes = Vec::new();
    for (url, promise) in pending {
        bytes.push(response_bytes(promise).await.map_err(|e| format!("{url}: {e}"))?);
    }
    let [gyro, acc, synthetic_gyro, synthetic_acc]: [Vec<u8>; 4] = bytes.try_into().map_err(|_| "four weight files by construction")?;
    Ok([[gyro, acc], [synthetic_gyro, synthetic_acc]])
}

/// GETs `url` (relative to the page) and returns the body.
async fn fetch_bytes(window: &web_sys::Window, url: &str) -> Result<Vec<u8>, String> {
    response_bytes(window.fetch_with_str(url)).await
}

/// The body of a fetch's response, or why not.
async fn response_bytes(fetch: js_sys::Promise) -> Result<Vec<u8>, String> {
    let js = |e: wasm_bindgen::JsValue| e.as_string().unwrap_or_else(|| format!("{e:?}"));
    let response = wasm_bindgen_futures::JsFuture::from(fetch).await.map_err(js)?;
    let response: web_sys::Response = response.dyn_into().map_err(js)?;
    if !response.ok() {
        return Err(format!("HTTP {} {}", response.status(), response.status_text()));
    }
    let buffer = wasm_bindgen_futures::JsFuture::from(response.array_buffer().map_err(js)?).await.map_err(js)?;
    Ok(js_sys::Uint8Array::new(&buffer).to_vec())
}
