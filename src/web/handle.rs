//! `WebHandle` and `prepare_model`: the wasm-bindgen boundary of `docs/web-api.md`, one-line
//! delegations to the session, the camera and the renderer. Every failure reaches JavaScript as an
//! `Error` with a message; nothing here panics on user data.

use std::collections::BTreeMap;

use js_sys::{Float64Array, Uint8Array};
use serde_json::json;
use wasm_bindgen::prelude::*;
use wasm_bindgen::JsCast;

use super::camera::{Camera, StandardView};
use super::now_ms;
use super::render::{FrameCamera, Mode, PartMesh, Renderer};
use super::session::{self, Session};
use crate::smoothing::all_runs;

/// Colour of the worst-element marker (sRGB, opaque magenta).
const MARKER_RGBA: [f32; 4] = [1.0, 0.2, 0.9, 1.0];

fn js_err(message: impl AsRef<str>) -> JsError {
    JsError::new(message.as_ref())
}

/// A JS `Map` name -> `Uint8Array` (or `ArrayBuffer`) as owned bytes.
fn files_from_map(files: &js_sys::Map) -> Result<BTreeMap<String, Vec<u8>>, JsError> {
    let mut out = BTreeMap::new();
    let mut bad: Option<String> = None;
    files.for_each(&mut |value, key| {
        let Some(name) = key.as_string() else {
            bad.get_or_insert_with(|| "a file name is not a string".to_string());
            return;
        };
        let bytes = if let Some(a) = value.dyn_ref::<Uint8Array>() {
            a.to_vec()
        } else if value.is_instance_of::<js_sys::ArrayBuffer>() {
            Uint8Array::new(&value).to_vec()
        } else {
            bad.get_or_insert_with(|| format!("{name}: the file's content is not a Uint8Array"));
            return;
        };
        out.insert(name, bytes);
    });
    match bad {
        Some(e) => Err(js_err(e)),
        None => Ok(out),
    }
}

/// Prepares the blend table of a model in the worker: see `docs/web-api.md`.
#[wasm_bindgen]
pub fn prepare_model(
    kind: String,
    files: js_sys::Map,
    main: String,
    binding: Option<String>,
    progress: &js_sys::Function,
) -> Result<Uint8Array, JsError> {
    let files = files_from_map(&files)?;
    let mut report = |done: usize, total: usize| {
        // A throwing progress callback does not stop the preparation.
        let _ = progress.call2(
            &JsValue::NULL,
            &JsValue::from_f64(done as f64),
            &JsValue::from_f64(total as f64),
        );
    };
    let bytes = session::prepare_model(&kind, files, &main, binding.as_deref(), &mut report)
        .map_err(js_err)?;
    Ok(Uint8Array::from(bytes.as_slice()))
}

/// Refines a posture for export in the worker (stepped posing and untangling): see
/// `docs/web-api.md`. Returns `{positions: Float64Array, summary: string}`.
#[wasm_bindgen]
#[allow(clippy::too_many_arguments)]
pub fn refine_model(
    kind: String,
    files: js_sys::Map,
    main: String,
    binding: Option<String>,
    prepared: Option<Vec<u8>>,
    posture: String,
    rotation_aware: bool,
    max_step_deg: f64,
) -> Result<js_sys::Object, JsError> {
    let files = files_from_map(&files)?;
    let (positions, summary) = session::refine_model(
        &kind,
        files,
        &main,
        binding.as_deref(),
        prepared.as_deref(),
        &posture,
        rotation_aware,
        max_step_deg,
    )
    .map_err(js_err)?;
    let out = js_sys::Object::new();
    let set = |k: &str, v: &JsValue| {
        js_sys::Reflect::set(&out, &JsValue::from_str(k), v)
            .map(|_| ())
            .map_err(|_| js_err("cannot build the refine result"))
    };
    set(
        "positions",
        &Float64Array::from(positions.as_slice()).into(),
    )?;
    set("summary", &JsValue::from_str(&summary))?;
    Ok(out)
}

/// The page's one handle on the model, its posture and its view.
#[wasm_bindgen]
pub struct WebHandle {
    renderer: Renderer,
    camera: Camera,
    session: Option<Session>,
    /// Heat-map metric shown, `""` for part colours.
    heat_metric: String,
    teaching_motion: String,
    /// The worst element's centre and size (mm) while its marker is shown.
    marker: Option<([f64; 3], f64)>,
    positions: Vec<f32>,
}

fn to_f32(p: [f64; 3]) -> [f32; 3] {
    p.map(|c| c as f32)
}

/// A box of half-size `h` about `c` and a cross through it, as line-list vertices.
fn marker_lines(c: [f64; 3], size: f64) -> Vec<([f32; 3], [f32; 4])> {
    let h = size.max(1.0);
    let corner = |i: usize| {
        [
            c[0] + if i & 1 == 0 { -h } else { h },
            c[1] + if i & 2 == 0 { -h } else { h },
            c[2] + if i & 4 == 0 { -h } else { h },
        ]
    };
    let mut out = Vec::with_capacity(30);
    for i in 0..8usize {
        for bit in [1usize, 2, 4] {
            if i & bit == 0 {
                out.push((to_f32(corner(i)), MARKER_RGBA));
                out.push((to_f32(corner(i | bit)), MARKER_RGBA));
            }
        }
    }
    for axis in 0..3 {
        let mut a = c;
        let mut b = c;
        a[axis] -= 3.0 * h;
        b[axis] += 3.0 * h;
        out.push((to_f32(a), MARKER_RGBA));
        out.push((to_f32(b), MARKER_RGBA));
    }
    out
}

impl WebHandle {
    fn session(&self) -> Result<&Session, JsError> {
        self.session
            .as_ref()
            .ok_or_else(|| js_err("no model is loaded"))
    }

    fn session_mut(&mut self) -> Result<&mut Session, JsError> {
        self.session
            .as_mut()
            .ok_or_else(|| js_err("no model is loaded"))
    }

    /// Uploads the positions of the nodes that changed since the last upload.
    fn upload_positions(&mut self) {
        if let Some(s) = &mut self.session {
            let n = s.positions().len();
            let mut runs = s.take_changed();
            if self.positions.len() != 3 * n {
                self.positions.resize(3 * n, 0.0);
                runs = all_runs(n);
            }
            for nodes in runs {
                let Some(xyz) = self.positions.get_mut(3 * nodes.start..3 * nodes.end) else {
                    continue;
                };
                s.positions_f32(nodes.clone(), xyz);
                self.renderer.set_positions(nodes.start, xyz);
            }
        }
    }

    fn refresh_heat(&mut self) -> Result<String, String> {
        let Some(s) = self.session.as_mut() else {
            return Ok("null".into());
        };
        if self.heat_metric.is_empty() {
            self.renderer.set_heat(None);
            return Ok("null".into());
        }
        let (values, scale) = s.heat_values(&self.heat_metric)?;
        if !self.renderer.set_heat(Some(&values)) {
            return Err(format!(
                "heat map {}: {} values for {} nodes",
                self.heat_metric,
                values.len(),
                s.positions().len()
            ));
        }
        Ok(scale)
    }

    /// Teaching lines and the worst-element marker, uploaded as one overlay.
    fn refresh_overlay(&mut self) {
        let mut lines = Vec::new();
        if let Some(s) = &self.session {
            if !self.teaching_motion.is_empty() {
                if let Some(t) = s.teaching(&self.teaching_motion) {
                    lines = t.lines;
                }
            }
        }
        if let Some((c, size)) = self.marker {
            lines.extend(marker_lines(c, size));
        }
        self.renderer.set_lines(&lines);
    }

    fn fit_view(&mut self) {
        if let Some(s) = &self.session {
            let (lo, hi) = s.bounds();
            self.camera.fit(to_f32(lo), to_f32(hi));
        }
    }
}

#[wasm_bindgen]
impl WebHandle {
    /// Creates the renderer on `canvas`; `backend` `"auto"` (WebGPU, else WebGL2) or `"webgl"`.
    pub async fn create(
        canvas: web_sys::HtmlCanvasElement,
        backend: String,
    ) -> Result<WebHandle, JsError> {
        let force_gl = match backend.as_str() {
            "auto" | "" | "webgpu" => false,
            "webgl" => true,
            other => return Err(js_err(format!("unknown backend '{other}' (auto or webgl)"))),
        };
        let dpr = web_sys::window().map_or(1.0, |w| w.device_pixel_ratio()) as f32;
        let (css_w, css_h) = match (canvas.client_width(), canvas.client_height()) {
            (w, h) if w > 0 && h > 0 => (w as f32, h as f32),
            _ => (
                canvas.width().max(1) as f32 / dpr,
                canvas.height().max(1) as f32 / dpr,
            ),
        };
        let mut camera = Camera::new();
        camera.resize(css_w, css_h, dpr);
        let (w, h) = camera.physical_size(8192);
        let renderer = Renderer::new(canvas, force_gl, w, h)
            .await
            .map_err(js_err)?;
        Ok(WebHandle {
            renderer,
            camera,
            session: None,
            heat_metric: String::new(),
            teaching_motion: String::new(),
            marker: None,
            positions: Vec::new(),
        })
    }

    /// `"webgpu"` or `"webgl"`.
    pub fn backend(&self) -> String {
        self.renderer.backend_name().to_string()
    }

    /// Reads a model, uploads its surfaces and fits the view; returns the info JSON.
    pub fn load(
        &mut self,
        kind: String,
        files: js_sys::Map,
        main: String,
        binding: Option<String>,
    ) -> Result<String, JsError> {
        let files = files_from_map(&files)?;
        let session = Session::load(&kind, files, &main, binding.as_deref()).map_err(js_err)?;
        let parts: Vec<PartMesh<'_>> = session
            .parts()
            .iter()
            .map(|p| PartMesh {
                kind: p.kind,
                triangles: &p.triangles,
            })
            .collect();
        self.renderer
            .set_mesh(session.positions().len(), &parts)
            .map_err(|e| js_err(format!("{main}: {e}")))?;
        let info = session.info_json();
        self.session = Some(session);
        self.heat_metric.clear();
        self.teaching_motion.clear();
        self.marker = None;
        self.upload_positions();
        self.refresh_overlay();
        self.fit_view();
        Ok(info)
    }

    /// Takes the worker's prepared blend table.
    pub fn adopt_prepared(&mut self, bytes: &[u8]) -> Result<(), JsError> {
        self.session_mut()?.adopt_prepared(bytes).map_err(js_err)
    }

    pub fn prepared(&self) -> bool {
        self.session.as_ref().is_some_and(|s| s.prepared())
    }

    /// The prepared blend table's bytes (for the worker's refinement), `undefined` before.
    pub fn prepared_bytes(&self) -> Option<Uint8Array> {
        self.session
            .as_ref()
            .and_then(Session::prepared_bytes)
            .map(|b| Uint8Array::from(b.as_slice()))
    }

    /// Takes the worker's refined positions for the current posture and draws them; they stay
    /// until the next pose.
    pub fn adopt_positions(&mut self, positions: &[f64]) -> Result<(), JsError> {
        self.session_mut()?
            .adopt_positions(positions)
            .map_err(js_err)?;
        self.marker = None;
        self.upload_positions();
        self.refresh_overlay();
        Ok(())
    }

    /// Sets one motion (deg); JSON `{warnings}`.
    pub fn set_angle(&mut self, motion: &str, deg: f64) -> Result<String, JsError> {
        self.session_mut()?.set_angle(motion, deg).map_err(js_err)
    }

    /// Replaces the posture; JSON `{warnings, errors}`.
    pub fn set_posture(&mut self, json: &str) -> Result<String, JsError> {
        Ok(self.session_mut()?.set_posture(json))
    }

    /// Replaces the posture from `#pose=...`; JSON `{warnings, errors}`.
    pub fn set_fragment(&mut self, fragment: &str) -> Result<String, JsError> {
        Ok(self.session_mut()?.set_fragment(fragment))
    }

    pub fn posture(&self) -> Result<String, JsError> {
        Ok(self.session()?.posture_json())
    }

    pub fn fragment(&self) -> Result<String, JsError> {
        Ok(self.session()?.fragment())
    }

    pub fn coupled(&self) -> Result<String, JsError> {
        Ok(self.session()?.coupled_json())
    }

    pub fn set_rotation_aware(&mut self, on: bool) -> Result<(), JsError> {
        self.session_mut()?.set_rotation_aware(on);
        Ok(())
    }

    /// Poses the model and uploads the positions; ms spent on that. Then refreshes the teaching
    /// overlay (not counted). The heat map and the worst-element marker need the quality report,
    /// which costs far more than a pose: they follow on [`WebHandle::refresh_quality_views`].
    pub fn pose(&mut self) -> Result<f64, JsError> {
        let t0 = now_ms();
        self.session_mut()?.pose().map_err(js_err)?;
        self.upload_positions();
        let ms = now_ms() - t0;
        self.refresh_overlay();
        Ok(ms)
    }

    /// Recolours the heat map and moves the worst-element marker to the current positions (what the
    /// page runs with its debounced quality update); the heat scale as JSON (`null` for none).
    pub fn refresh_quality_views(&mut self) -> Result<String, JsError> {
        let scale = self.refresh_heat().map_err(js_err)?;
        if self.marker.is_some() {
            self.marker = self
                .session_mut()?
                .worst()
                .map(|(_, centre, size)| (centre, size));
            self.refresh_overlay();
        }
        Ok(scale)
    }

    /// Removes the worst-element marker.
    pub fn clear_marker(&mut self) {
        self.marker = None;
        self.refresh_overlay();
    }

    /// Draws a frame; ms of its CPU side. Throws once the GPU device reported an error or was lost.
    pub fn render(&mut self) -> Result<f64, JsError> {
        if let Some(e) = self.renderer.error() {
            return Err(js_err(e));
        }
        let t0 = now_ms();
        let camera = FrameCamera {
            clip_from_world: self.camera.view_proj(),
            eye: self.camera.eye(),
        };
        self.renderer.render(&camera).map_err(js_err)?;
        Ok(now_ms() - t0)
    }

    /// The canvas's size in CSS px and the device pixel ratio.
    pub fn resize(&mut self, css_width: f32, css_height: f32, device_pixel_ratio: f32) {
        self.camera
            .resize(css_width, css_height, device_pixel_ratio);
        let (w, h) = self.camera.physical_size(self.renderer.max_dimension());
        self.renderer.resize(w, h);
    }

    pub fn orbit(&mut self, dx: f32, dy: f32) {
        self.camera.orbit(dx, dy);
    }

    pub fn pan(&mut self, dx: f32, dy: f32) {
        self.camera.pan(dx, dy);
    }

    /// Above 1 zooms in.
    pub fn zoom(&mut self, factor: f32) {
        self.camera.zoom(factor);
    }

    /// Fits the posed model into the view.
    pub fn fit(&mut self) {
        self.fit_view();
    }

    /// `front`, `back`, `left`, `right` or `top`, then fits.
    pub fn view(&mut self, name: &str) -> Result<(), JsError> {
        let v = StandardView::from_name(name).ok_or_else(|| {
            js_err(format!(
                "unknown view '{name}' (front, back, left, right, top)"
            ))
        })?;
        self.camera.set_view(v);
        self.fit_view();
        Ok(())
    }

    /// `normal`, `xray` or `bones`.
    pub fn set_mode(&mut self, name: &str) -> Result<(), JsError> {
        let m = Mode::from_name(name)
            .ok_or_else(|| js_err(format!("unknown mode '{name}' (normal, xray, bones)")))?;
        self.renderer.set_mode(m);
        Ok(())
    }

    pub fn set_part_visible(&mut self, index: usize, visible: bool) -> Result<(), JsError> {
        if self.renderer.set_part_visible(index, visible) {
            Ok(())
        } else {
            Err(js_err(format!("no part number {index}")))
        }
    }

    /// Heat map of `metric` (`""`: part colours); the colour scale as JSON (`null` for none).
    pub fn set_heatmap(&mut self, metric: &str) -> Result<String, JsError> {
        self.session()?;
        let previous = std::mem::replace(&mut self.heat_metric, metric.to_string());
        match self.refresh_heat() {
            Ok(scale) => Ok(scale),
            Err(e) => {
                self.heat_metric = previous;
                let _ = self.refresh_heat();
                Err(js_err(e))
            }
        }
    }

    /// Centres the view on the worst element and marks it; its JSON (`null` when there is none).
    pub fn focus_worst(&mut self) -> Result<String, JsError> {
        match self.session_mut()?.worst() {
            Some((j, centre, size)) => {
                self.camera
                    .look_at(to_f32(centre), (size as f32 * 6.0).max(20.0));
                self.marker = Some((centre, size));
                self.refresh_overlay();
                Ok(j)
            }
            None => {
                self.marker = None;
                self.refresh_overlay();
                Ok("null".into())
            }
        }
    }

    /// Draws the teaching overlay of `motion` (`""` clears it).
    pub fn set_teaching(&mut self, motion: &str) -> Result<(), JsError> {
        self.session()?;
        self.teaching_motion = motion.to_string();
        self.refresh_overlay();
        Ok(())
    }

    /// JSON `[{name, x, y}]`: the teaching landmarks in CSS px; off-screen ones left out.
    pub fn teaching_labels(&self) -> Result<String, JsError> {
        let s = self.session()?;
        let mut out = Vec::new();
        if !self.teaching_motion.is_empty() {
            if let Some(t) = s.teaching(&self.teaching_motion) {
                for (name, p) in t.labels {
                    if let Some([x, y]) = self.camera.project(p) {
                        out.push(json!({"name": name, "x": x, "y": y}));
                    }
                }
            }
        }
        Ok(serde_json::Value::Array(out).to_string())
    }

    /// The live quality figures as JSON.
    pub fn quality(&mut self) -> Result<String, JsError> {
        Ok(self.session_mut()?.quality_json())
    }

    /// x, y, z per node in model node order (mm).
    pub fn node_positions(&self) -> Result<Float64Array, JsError> {
        let s = self.session()?;
        let flat: Vec<f64> = s.positions().iter().flatten().copied().collect();
        Ok(Float64Array::from(flat.as_slice()))
    }

    pub fn export_glb(&self) -> Result<Uint8Array, JsError> {
        let bytes = self.session()?.export_glb().map_err(js_err)?;
        Ok(Uint8Array::from(bytes.as_slice()))
    }

    pub fn export_nodes_k(&self) -> Result<String, JsError> {
        self.session()?.export_nodes_k().map_err(js_err)
    }

    /// `Map` name -> `Uint8Array` of the whole deck, or `null` for a model not read from a deck.
    pub fn export_deck(&self) -> Result<JsValue, JsError> {
        match self.session()?.export_deck().map_err(js_err)? {
            None => Ok(JsValue::NULL),
            Some(files) => {
                let map = js_sys::Map::new();
                for (name, bytes) in files {
                    map.set(
                        &JsValue::from_str(&name),
                        &Uint8Array::from(bytes.as_slice()),
                    );
                }
                Ok(map.into())
            }
        }
    }

    pub fn export_posture(&self) -> Result<String, JsError> {
        Ok(self.session()?.export_posture())
    }

    pub fn export_quality_csv(&mut self) -> Result<String, JsError> {
        Ok(self.session_mut()?.export_quality_csv())
    }
}
