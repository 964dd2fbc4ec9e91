//! The wgpu renderer of the web viewer (WebGPU, WebGL2 fallback).
//!
//! Draws the model's part surfaces from one buffer of node positions (the FE-glTF surface triangles
//! index FE nodes directly), flat shaded from screen-space derivatives with a headlight, coloured by part
//! kind or by a per-node heat value, plus overlay lines on top. The renderer never touches the canvas
//! beyond creating its surface: the caller passes sizes in device pixels and the camera matrices.

use std::sync::{Arc, Mutex};

use glam::{Mat4, Vec3};
use wgpu::util::DeviceExt;

use crate::model::PartKind;

mod palette;

pub use palette::part_color_srgb;

/// Background clear colour (sRGB).
const BACKGROUND_SRGB: [f32; 3] = [0.11, 0.12, 0.14];
/// Opacity of the skin in X-ray mode.
const XRAY_ALPHA: f32 = 0.25;
/// Ambient fraction of the headlight model.
const AMBIENT: f32 = 0.22;
const DEPTH_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Depth24Plus;
/// Bytes of the `Globals` uniform (mat4 + 2 vec4).
const GLOBALS_SIZE: u64 = 96;
/// Bytes of the per-draw uniform (one vec4).
const DRAW_SIZE: u64 = 16;
/// Bytes of an overlay line vertex: position (3 f32) + rgba (4 f32).
const LINE_VERTEX_SIZE: u64 = 28;

/// What the surfaces show.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Mode {
    /// Every visible part, opaque.
    Normal,
    /// Skin translucent over the opaque other parts.
    XRay,
    /// Bones only.
    Bones,
}

impl Mode {
    /// `normal`, `xray` or `bones`.
    pub fn from_name(name: &str) -> Option<Mode> {
        match name {
            "normal" => Some(Mode::Normal),
            "xray" => Some(Mode::XRay),
            "bones" => Some(Mode::Bones),
            _ => None,
        }
    }
}

/// One part's triangles for [`Renderer::set_mesh`].
pub struct PartMesh<'a> {
    pub kind: PartKind,
    pub triangles: &'a [[u32; 3]],
}

struct PartDraw {
    kind: PartKind,
    first_index: u32,
    index_count: u32,
    visible: bool,
    color_linear: [f32; 3],
}

/// Depth (and multisampled colour) targets of one surface size.
struct Targets {
    depth: wgpu::TextureView,
    msaa: Option<wgpu::TextureView>,
}

/// Camera inputs of one frame.
#[derive(Clone, Copy, Debug)]
pub struct FrameCamera {
    pub clip_from_world: Mat4,
    pub eye: Vec3,
}

/// What [`Renderer::render`] did.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FrameOutcome {
    Presented,
    /// The surface was not ready (timeout, occluded, reconfigured); draw again next frame.
    Skipped,
}

pub struct Renderer {
    device: wgpu::Device,
    queue: wgpu::Queue,
    surface: wgpu::Surface<'static>,
    config: wgpu::SurfaceConfiguration,
    /// Format the frame is rendered through.
    view_format: wgpu::TextureFormat,
    backend: wgpu::Backend,
    sample_count: u32,
    max_dimension: u32,
    opaque_pipeline: wgpu::RenderPipeline,
    translucent_pipeline: wgpu::RenderPipeline,
    line_pipeline: wgpu::RenderPipeline,
    bind_group_layout: wgpu::BindGroupLayout,
    globals: wgpu::Buffer,
    draws: wgpu::Buffer,
    draw_stride: u64,
    draw_slots: usize,
    bind_group: wgpu::BindGroup,
    positions: wgpu::Buffer,
    heat: wgpu::Buffer,
    indices: wgpu::Buffer,
    node_count: usize,
    parts: Vec<PartDraw>,
    lines: wgpu::Buffer,
    line_vertices: u32,
    heat_on: bool,
    /// The target is linear: the shaders write sRGB-encoded values.
    encode_srgb: bool,
    mode: Mode,
    draws_dirty: bool,
    targets: Targets,
    error: Arc<Mutex<Option<String>>>,
    scratch: Vec<u8>,
}

fn srgb_to_linear(c: f32) -> f32 {
    if c <= 0.04045 {
        c / 12.92
    } else {
        ((c + 0.055) / 1.055).powf(2.4)
    }
}

fn push_f32s(out: &mut Vec<u8>, values: &[f32]) {
    out.reserve(values.len() * 4);
    for v in values {
        out.extend_from_slice(&v.to_le_bytes());
    }
}

fn console_error(message: &str) {
    web_sys::console::error_1(&message.into());
}

fn record(error: &Arc<Mutex<Option<String>>>, message: String) {
    console_error(&message);
    if let Ok(mut slot) = error.lock() {
        // Keep the first: later ones are usually consequences.
        if slot.is_none() {
            *slot = Some(message);
        }
    }
}

impl Renderer {
    /// Creates the surface on `canvas`, then the adapter and device. `force_gl` restricts wgpu to WebGL2.
    /// `width`/`height` are the first surface size in device pixels.
    pub async fn new(
        canvas: web_sys::HtmlCanvasElement,
        force_gl: bool,
        width: u32,
        height: u32,
    ) -> Result<Renderer, String> {
        let mut desc = wgpu::InstanceDescriptor::new_without_display_handle();
        desc.backends = if force_gl {
            wgpu::Backends::GL
        } else {
            wgpu::Backends::BROWSER_WEBGPU | wgpu::Backends::GL
        };
        let instance = wgpu::util::new_instance_with_webgpu_detection(desc).await;
        // The surface first: WebGL2 needs it to create the adapter.
        let surface = instance
            .create_surface(wgpu::SurfaceTarget::Canvas(canvas))
            .map_err(|e| format!("cannot create a surface on the canvas: {e}"))?;
        let adapter = instance
            .request_adapter(&wgpu::RequestAdapterOptions {
                power_preference: wgpu::PowerPreference::HighPerformance,
                force_fallback_adapter: false,
                compatible_surface: Some(&surface),
                apply_limit_buckets: false,
            })
            .await
            .map_err(|e| format!("no graphics adapter (WebGPU or WebGL2): {e}"))?;
        let info = adapter.get_info();
        let backend = info.backend;
        let base_limits = if backend == wgpu::Backend::Gl {
            wgpu::Limits::downlevel_webgl2_defaults()
        } else {
            wgpu::Limits::default()
        };
        let (device, queue) = adapter
            .request_device(&wgpu::DeviceDescriptor {
                label: Some("repose"),
                required_features: wgpu::Features::empty(),
                required_limits: base_limits.using_resolution(adapter.limits()),
                experimental_features: wgpu::ExperimentalFeatures::disabled(),
                memory_hints: wgpu::MemoryHints::MemoryUsage,
                trace: wgpu::Trace::Off,
            })
            .await
            .map_err(|e| format!("cannot create the graphics device: {e}"))?;

        let error: Arc<Mutex<Option<String>>> = Arc::new(Mutex::new(None));
        {
            let error = error.clone();
            device.on_uncaptured_error(Arc::new(move |e: wgpu::Error| {
                record(&error, format!("graphics error: {e}"));
            }));
        }
        {
            let error = error.clone();
            device.set_device_lost_callback(move |reason, message| {
                // Destroyed is our own drop of the device, not an error.
                if reason != wgpu::DeviceLostReason::Destroyed {
                    record(&error, format!("graphics device lost: {message}"));
                }
            });
        }

        let caps = surface.get_capabilities(&adapter);
        // An 8-bit linear format, written sRGB-encoded by the shader: the same colours on both
        // backends, with and without MSAA (an MSAA resolve into the sRGB view of a WebGPU canvas
        // texture skips the encoding in Chromium's SwiftShader). Only an sRGB format where no linear one
        // is offered.
        let base = caps
            .formats
            .iter()
            .copied()
            .find(|f| {
                matches!(
                    f,
                    wgpu::TextureFormat::Rgba8Unorm | wgpu::TextureFormat::Bgra8Unorm
                )
            })
            .or_else(|| caps.formats.first().copied())
            .ok_or("the canvas surface offers no format")?;
        let view_format = base;
        let encode_srgb = !base.is_srgb();
        let limits = device.limits();
        let max_dimension = limits.max_texture_dimension_2d;
        let (width, height) = (
            width.clamp(1, max_dimension),
            height.clamp(1, max_dimension),
        );
        let alpha_mode = if caps.alpha_modes.contains(&wgpu::CompositeAlphaMode::Opaque) {
            wgpu::CompositeAlphaMode::Opaque
        } else {
            wgpu::CompositeAlphaMode::Auto
        };
        let config = wgpu::SurfaceConfiguration {
            usage: wgpu::TextureUsages::RENDER_ATTACHMENT,
            format: base,
            color_space: wgpu::SurfaceColorSpace::Auto,
            width,
            height,
            present_mode: wgpu::PresentMode::Fifo,
            desired_maximum_frame_latency: 2,
            alpha_mode,
            view_formats: vec![],
        };
        surface.configure(&device, &config);

        let msaa_ok = |format: wgpu::TextureFormat| {
            adapter
                .get_texture_format_features(format)
                .flags
                .sample_count_supported(4)
        };
        // 4x MSAA on GPUs; none on software rasterisers (SwiftShader: three times the frame time).
        let software = info.device_type == wgpu::DeviceType::Cpu;
        let sample_count = if !software && msaa_ok(view_format) && msaa_ok(DEPTH_FORMAT) {
            4
        } else {
            1
        };

        let bind_group_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("repose globals + draw"),
            entries: &[
                wgpu::BindGroupLayoutEntry {
                    binding: 0,
                    visibility: wgpu::ShaderStages::VERTEX_FRAGMENT,
                    ty: wgpu::BindingType::Buffer {
                        ty: wgpu::BufferBindingType::Uniform,
                        has_dynamic_offset: false,
                        min_binding_size: wgpu::BufferSize::new(GLOBALS_SIZE),
                    },
                    count: None,
                },
                wgpu::BindGroupLayoutEntry {
                    binding: 1,
                    visibility: wgpu::ShaderStages::VERTEX_FRAGMENT,
                    ty: wgpu::BindingType::Buffer {
                        ty: wgpu::BufferBindingType::Uniform,
                        has_dynamic_offset: true,
                        min_binding_size: wgpu::BufferSize::new(DRAW_SIZE),
                    },
                    count: None,
                },
            ],
        });
        let layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("repose"),
            bind_group_layouts: &[Some(&bind_group_layout)],
            immediate_size: 0,
        });
        let shader = device.create_shader_module(wgpu::include_wgsl!("shader.wgsl"));
        let pipelines = Pipelines {
            device: &device,
            layout: &layout,
            shader: &shader,
            format: view_format,
            sample_count,
        };
        let opaque_pipeline = pipelines.surface(false);
        let translucent_pipeline = pipelines.surface(true);
        let line_pipeline = pipelines.lines();

        let draw_stride = u64::from(limits.min_uniform_buffer_offset_alignment).max(DRAW_SIZE);
        let globals = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("repose globals"),
            size: GLOBALS_SIZE,
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let draws = Self::draw_buffer(&device, draw_stride, 1);
        let bind_group = Self::make_bind_group(&device, &bind_group_layout, &globals, &draws);
        let empty = |label: &str, usage: wgpu::BufferUsages| {
            device.create_buffer(&wgpu::BufferDescriptor {
                label: Some(label),
                size: 16,
                usage: usage | wgpu::BufferUsages::COPY_DST,
                mapped_at_creation: false,
            })
        };
        let positions = empty("repose positions", wgpu::BufferUsages::VERTEX);
        let heat = empty("repose heat", wgpu::BufferUsages::VERTEX);
        let indices = empty("repose indices", wgpu::BufferUsages::INDEX);
        let lines = empty("repose lines", wgpu::BufferUsages::VERTEX);
        let targets = Self::make_targets(&device, view_format, sample_count, width, height);

        Ok(Renderer {
            device,
            queue,
            surface,
            config,
            view_format,
            backend,
            sample_count,
            max_dimension,
            opaque_pipeline,
            translucent_pipeline,
            line_pipeline,
            bind_group_layout,
            globals,
            draws,
            draw_stride,
            draw_slots: 1,
            bind_group,
            positions,
            heat,
            indices,
            node_count: 0,
            parts: Vec::new(),
            lines,
            line_vertices: 0,
            heat_on: false,
            encode_srgb,
            mode: Mode::Normal,
            draws_dirty: true,
            targets,
            error,
            scratch: Vec::new(),
        })
    }

    fn draw_buffer(device: &wgpu::Device, stride: u64, slots: usize) -> wgpu::Buffer {
        device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("repose part draws"),
            size: stride * slots.max(1) as u64,
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        })
    }

    fn make_bind_group(
        device: &wgpu::Device,
        layout: &wgpu::BindGroupLayout,
        globals: &wgpu::Buffer,
        draws: &wgpu::Buffer,
    ) -> wgpu::BindGroup {
        device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("repose"),
            layout,
            entries: &[
                wgpu::BindGroupEntry {
                    binding: 0,
                    resource: globals.as_entire_binding(),
                },
                wgpu::BindGroupEntry {
                    binding: 1,
                    resource: wgpu::BindingResource::Buffer(wgpu::BufferBinding {
                        buffer: draws,
                        offset: 0,
                        size: wgpu::BufferSize::new(DRAW_SIZE),
                    }),
                },
            ],
        })
    }

    fn make_targets(
        device: &wgpu::Device,
        format: wgpu::TextureFormat,
        sample_count: u32,
        width: u32,
        height: u32,
    ) -> Targets {
        let size = wgpu::Extent3d {
            width,
            height,
            depth_or_array_layers: 1,
        };
        let texture = |label: &str, format: wgpu::TextureFormat| {
            device
                .create_texture(&wgpu::TextureDescriptor {
                    label: Some(label),
                    size,
                    mip_level_count: 1,
                    sample_count,
                    dimension: wgpu::TextureDimension::D2,
                    format,
                    usage: wgpu::TextureUsages::RENDER_ATTACHMENT,
                    view_formats: &[],
                })
                .create_view(&wgpu::TextureViewDescriptor::default())
        };
        Targets {
            depth: texture("repose depth", DEPTH_FORMAT),
            msaa: (sample_count > 1).then(|| texture("repose msaa colour", format)),
        }
    }

    /// `"webgpu"` or `"webgl"`.
    pub fn backend_name(&self) -> &'static str {
        match self.backend {
            wgpu::Backend::BrowserWebGpu => "webgpu",
            wgpu::Backend::Gl => "webgl",
            _ => "other",
        }
    }

    /// MSAA sample count in use (1 or 4).
    pub fn sample_count(&self) -> u32 {
        self.sample_count
    }

    /// The first graphics error or device loss reported since creation, if any.
    pub fn error(&self) -> Option<String> {
        self.error.lock().ok().and_then(|slot| slot.clone())
    }

    /// Largest surface side in device pixels.
    pub fn max_dimension(&self) -> u32 {
        self.max_dimension
    }

    /// Replaces the mesh: `node_count` nodes (positions follow with [`Renderer::set_positions`]) and the
    /// parts' triangles, which must index nodes below `node_count`. Parts start visible; the heat map is
    /// cleared.
    pub fn set_mesh(&mut self, node_count: usize, parts: &[PartMesh<'_>]) -> Result<(), String> {
        let node_limit = u32::try_from(node_count).map_err(|_| "too many nodes to draw")?;
        let mut indices: Vec<u8> = Vec::new();
        let mut draws = Vec::with_capacity(parts.len());
        let mut first = 0u32;
        for (i, part) in parts.iter().enumerate() {
            for tri in part.triangles {
                if let Some(bad) = tri.iter().find(|&&n| n >= node_limit) {
                    return Err(format!(
                        "part {i}: triangle names node index {bad}, the model has {node_count} nodes"
                    ));
                }
                for n in tri {
                    indices.extend_from_slice(&n.to_le_bytes());
                }
            }
            let count =
                u32::try_from(part.triangles.len() * 3).map_err(|_| "too many triangles")?;
            let srgb = part_color_srgb(part.kind, i);
            draws.push(PartDraw {
                kind: part.kind,
                first_index: first,
                index_count: count,
                visible: true,
                color_linear: srgb.map(srgb_to_linear),
            });
            first = first.checked_add(count).ok_or("too many triangles")?;
        }
        let max_buffer = self.device.limits().max_buffer_size;
        let position_bytes = (node_count as u64 * 12).max(16);
        if position_bytes > max_buffer || indices.len() as u64 > max_buffer {
            return Err(format!(
                "the model is too large for this GPU ({node_count} nodes, {} triangles)",
                first / 3
            ));
        }
        self.indices = self
            .device
            .create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some("repose indices"),
                contents: if indices.is_empty() {
                    &[0; 16]
                } else {
                    &indices
                },
                usage: wgpu::BufferUsages::INDEX,
            });
        let vertex_buffer = |label: &str, size: u64| {
            self.device.create_buffer(&wgpu::BufferDescriptor {
                label: Some(label),
                size,
                usage: wgpu::BufferUsages::VERTEX | wgpu::BufferUsages::COPY_DST,
                mapped_at_creation: false,
            })
        };
        self.positions = vertex_buffer("repose positions", position_bytes);
        self.heat = vertex_buffer("repose heat", (node_count as u64 * 4).max(16));
        self.node_count = node_count;
        self.parts = draws;
        self.heat_on = false;
        if self.parts.len() > self.draw_slots {
            self.draw_slots = self.parts.len();
            self.draws = Self::draw_buffer(&self.device, self.draw_stride, self.draw_slots);
            self.bind_group = Self::make_bind_group(
                &self.device,
                &self.bind_group_layout,
                &self.globals,
                &self.draws,
            );
        }
        self.draws_dirty = true;
        Ok(())
    }

    /// Uploads the positions of the nodes from `first` on, x, y, z per node (mm); refused (false)
    /// unless they are whole nodes within `node_count`, at least one.
    pub fn set_positions(&mut self, first: usize, xyz: &[f32]) -> bool {
        if xyz.is_empty() || !xyz.len().is_multiple_of(3) || first + xyz.len() / 3 > self.node_count
        {
            return false;
        }
        self.scratch.clear();
        push_f32s(&mut self.scratch, xyz);
        // 12 bytes a node: offsets and sizes stay multiples of wgpu's copy alignment (4).
        self.queue
            .write_buffer(&self.positions, (first * 12) as u64, &self.scratch);
        true
    }

    /// Per-node heat values in [0, 1] (below 0: not evaluated, grey) replacing part colours, or `None` for
    /// part colours. Values of the wrong length are refused (false).
    pub fn set_heat(&mut self, values: Option<&[f32]>) -> bool {
        match values {
            None => {
                self.heat_on = false;
                true
            }
            Some(v) if v.len() == self.node_count && !v.is_empty() => {
                self.scratch.clear();
                push_f32s(&mut self.scratch, v);
                self.queue.write_buffer(&self.heat, 0, &self.scratch);
                self.heat_on = true;
                true
            }
            Some(_) => false,
        }
    }

    pub fn set_mode(&mut self, mode: Mode) {
        if self.mode != mode {
            self.mode = mode;
            self.draws_dirty = true;
        }
    }

    pub fn mode(&self) -> Mode {
        self.mode
    }

    /// Shows or hides part `index` (in [`Renderer::set_mesh`] order); false if there is no such part.
    pub fn set_part_visible(&mut self, index: usize, visible: bool) -> bool {
        match self.parts.get_mut(index) {
            Some(part) => {
                part.visible = visible;
                true
            }
            None => false,
        }
    }

    /// Replaces the overlay: line-list vertices (position mm, sRGB rgba), drawn over everything.
    pub fn set_lines(&mut self, vertices: &[([f32; 3], [f32; 4])]) {
        let count = vertices.len() - vertices.len() % 2;
        let Ok(count_u32) = u32::try_from(count) else {
            return;
        };
        self.scratch.clear();
        for (p, c) in &vertices[..count] {
            push_f32s(&mut self.scratch, p);
            let linear = [
                srgb_to_linear(c[0]),
                srgb_to_linear(c[1]),
                srgb_to_linear(c[2]),
                c[3],
            ];
            push_f32s(&mut self.scratch, &linear);
        }
        let bytes = self.scratch.len() as u64;
        if bytes > self.lines.size() {
            self.lines = self.device.create_buffer(&wgpu::BufferDescriptor {
                label: Some("repose lines"),
                size: bytes.next_power_of_two(),
                usage: wgpu::BufferUsages::VERTEX | wgpu::BufferUsages::COPY_DST,
                mapped_at_creation: false,
            });
        }
        if bytes > 0 {
            self.queue.write_buffer(&self.lines, 0, &self.scratch);
        }
        self.line_vertices = count_u32;
    }

    /// Resizes the surface and its depth/MSAA targets (device pixels, clamped to 1..=max_dimension).
    pub fn resize(&mut self, width: u32, height: u32) {
        let width = width.clamp(1, self.max_dimension);
        let height = height.clamp(1, self.max_dimension);
        if width == self.config.width && height == self.config.height {
            return;
        }
        self.config.width = width;
        self.config.height = height;
        self.surface.configure(&self.device, &self.config);
        self.targets = Self::make_targets(
            &self.device,
            self.view_format,
            self.sample_count,
            width,
            height,
        );
    }

    /// Surface size in device pixels.
    pub fn size(&self) -> (u32, u32) {
        (self.config.width, self.config.height)
    }

    fn write_draws(&mut self) {
        if !self.draws_dirty {
            return;
        }
        let stride = self.draw_stride as usize;
        let mut bytes = vec![0u8; stride * self.parts.len().max(1)];
        for (i, part) in self.parts.iter().enumerate() {
            let alpha = if self.mode == Mode::XRay && part.kind == PartKind::Skin {
                XRAY_ALPHA
            } else {
                1.0
            };
            let [r, g, b] = part.color_linear;
            let mut slot = Vec::with_capacity(16);
            push_f32s(&mut slot, &[r, g, b, alpha]);
            bytes[i * stride..i * stride + 16].copy_from_slice(&slot);
        }
        self.queue.write_buffer(&self.draws, 0, &bytes);
        self.draws_dirty = false;
    }

    fn write_globals(&mut self, camera: &FrameCamera) {
        self.scratch.clear();
        push_f32s(&mut self.scratch, &camera.clip_from_world.to_cols_array());
        push_f32s(
            &mut self.scratch,
            &[camera.eye.x, camera.eye.y, camera.eye.z, 1.0],
        );
        let heat = if self.heat_on { 1.0 } else { 0.0 };
        let encode = if self.encode_srgb { 1.0 } else { 0.0 };
        push_f32s(&mut self.scratch, &[heat, AMBIENT, encode, 0.0]);
        self.queue.write_buffer(&self.globals, 0, &self.scratch);
    }

    /// Draws one frame and presents it.
    pub fn render(&mut self, camera: &FrameCamera) -> Result<FrameOutcome, String> {
        let frame = match self.surface.get_current_texture() {
            wgpu::CurrentSurfaceTexture::Success(t)
            | wgpu::CurrentSurfaceTexture::Suboptimal(t) => t,
            wgpu::CurrentSurfaceTexture::Timeout | wgpu::CurrentSurfaceTexture::Occluded => {
                return Ok(FrameOutcome::Skipped)
            }
            wgpu::CurrentSurfaceTexture::Outdated | wgpu::CurrentSurfaceTexture::Lost => {
                self.surface.configure(&self.device, &self.config);
                return Ok(FrameOutcome::Skipped);
            }
            wgpu::CurrentSurfaceTexture::Validation => {
                return Err("the canvas surface could not give a frame".into())
            }
        };
        self.write_globals(camera);
        self.write_draws();
        let view = frame.texture.create_view(&wgpu::TextureViewDescriptor {
            format: Some(self.view_format),
            ..Default::default()
        });
        let mut encoder = self
            .device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                label: Some("repose frame"),
            });
        {
            // Clear values are stored as given: sRGB into a linear target, linear into an sRGB one.
            let [r, g, b] = BACKGROUND_SRGB.map(|c| {
                f64::from(if self.encode_srgb {
                    c
                } else {
                    srgb_to_linear(c)
                })
            });
            let (target, resolve) = match &self.targets.msaa {
                Some(msaa) => (msaa, Some(&view)),
                None => (&view, None),
            };
            let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
                label: Some("repose scene"),
                color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                    view: target,
                    depth_slice: None,
                    resolve_target: resolve,
                    ops: wgpu::Operations {
                        load: wgpu::LoadOp::Clear(wgpu::Color { r, g, b, a: 1.0 }),
                        store: if resolve.is_some() {
                            wgpu::StoreOp::Discard
                        } else {
                            wgpu::StoreOp::Store
                        },
                    },
                })],
                depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                    view: &self.targets.depth,
                    depth_ops: Some(wgpu::Operations {
                        load: wgpu::LoadOp::Clear(1.0),
                        store: wgpu::StoreOp::Discard,
                    }),
                    stencil_ops: None,
                }),
                timestamp_writes: None,
                occlusion_query_set: None,
                multiview_mask: None,
            });
            if !self.parts.is_empty() && self.node_count > 0 {
                pass.set_vertex_buffer(0, self.positions.slice(..));
                pass.set_vertex_buffer(1, self.heat.slice(..));
                pass.set_index_buffer(self.indices.slice(..), wgpu::IndexFormat::Uint32);
                let shown = |part: &PartDraw| {
                    part.visible
                        && part.index_count > 0
                        && (self.mode != Mode::Bones || part.kind == PartKind::Bone)
                };
                let translucent =
                    |part: &PartDraw| self.mode == Mode::XRay && part.kind == PartKind::Skin;
                for pass_translucent in [false, true] {
                    pass.set_pipeline(if pass_translucent {
                        &self.translucent_pipeline
                    } else {
                        &self.opaque_pipeline
                    });
                    for (i, part) in self.parts.iter().enumerate() {
                        if !shown(part) || translucent(part) != pass_translucent {
                            continue;
                        }
                        let offset = (i as u64 * self.draw_stride) as u32;
                        pass.set_bind_group(0, &self.bind_group, &[offset]);
                        let range = part.first_index..part.first_index + part.index_count;
                        pass.draw_indexed(range, 0, 0..1);
                    }
                }
            }
            if self.line_vertices > 0 {
                pass.set_pipeline(&self.line_pipeline);
                pass.set_bind_group(0, &self.bind_group, &[0]);
                pass.set_vertex_buffer(0, self.lines.slice(..));
                pass.draw(0..self.line_vertices, 0..1);
            }
        }
        self.queue.submit(Some(encoder.finish()));
        self.queue.present(frame);
        Ok(FrameOutcome::Presented)
    }
}

/// Pipeline construction shared by the three pipelines.
struct Pipelines<'a> {
    device: &'a wgpu::Device,
    layout: &'a wgpu::PipelineLayout,
    shader: &'a wgpu::ShaderModule,
    format: wgpu::TextureFormat,
    sample_count: u32,
}

impl Pipelines<'_> {
    fn multisample(&self) -> wgpu::MultisampleState {
        wgpu::MultisampleState {
            count: self.sample_count,
            mask: !0,
            alpha_to_coverage_enabled: false,
        }
    }

    fn surface(&self, translucent: bool) -> wgpu::RenderPipeline {
        let position = [wgpu::VertexAttribute {
            format: wgpu::VertexFormat::Float32x3,
            offset: 0,
            shader_location: 0,
        }];
        let heat = [wgpu::VertexAttribute {
            format: wgpu::VertexFormat::Float32,
            offset: 0,
            shader_location: 1,
        }];
        self.device
            .create_render_pipeline(&wgpu::RenderPipelineDescriptor {
                label: Some(if translucent {
                    "repose translucent surfaces"
                } else {
                    "repose opaque surfaces"
                }),
                layout: Some(self.layout),
                vertex: wgpu::VertexState {
                    module: self.shader,
                    entry_point: Some("vs_surface"),
                    compilation_options: Default::default(),
                    buffers: &[
                        Some(wgpu::VertexBufferLayout {
                            array_stride: 12,
                            step_mode: wgpu::VertexStepMode::Vertex,
                            attributes: &position,
                        }),
                        Some(wgpu::VertexBufferLayout {
                            array_stride: 4,
                            step_mode: wgpu::VertexStepMode::Vertex,
                            attributes: &heat,
                        }),
                    ],
                },
                primitive: wgpu::PrimitiveState {
                    topology: wgpu::PrimitiveTopology::TriangleList,
                    cull_mode: None,
                    ..Default::default()
                },
                depth_stencil: Some(wgpu::DepthStencilState {
                    format: DEPTH_FORMAT,
                    depth_write_enabled: Some(!translucent),
                    depth_compare: Some(wgpu::CompareFunction::LessEqual),
                    stencil: Default::default(),
                    bias: Default::default(),
                }),
                multisample: self.multisample(),
                fragment: Some(wgpu::FragmentState {
                    module: self.shader,
                    entry_point: Some("fs_surface"),
                    compilation_options: Default::default(),
                    targets: &[Some(wgpu::ColorTargetState {
                        format: self.format,
                        blend: translucent.then_some(wgpu::BlendState::ALPHA_BLENDING),
                        write_mask: wgpu::ColorWrites::ALL,
                    })],
                }),
                multiview_mask: None,
                cache: None,
            })
    }

    fn lines(&self) -> wgpu::RenderPipeline {
        let attributes = [
            wgpu::VertexAttribute {
                format: wgpu::VertexFormat::Float32x3,
                offset: 0,
                shader_location: 0,
            },
            wgpu::VertexAttribute {
                format: wgpu::VertexFormat::Float32x4,
                offset: 12,
                shader_location: 1,
            },
        ];
        self.device
            .create_render_pipeline(&wgpu::RenderPipelineDescriptor {
                label: Some("repose overlay lines"),
                layout: Some(self.layout),
                vertex: wgpu::VertexState {
                    module: self.shader,
                    entry_point: Some("vs_line"),
                    compilation_options: Default::default(),
                    buffers: &[Some(wgpu::VertexBufferLayout {
                        array_stride: LINE_VERTEX_SIZE,
                        step_mode: wgpu::VertexStepMode::Vertex,
                        attributes: &attributes,
                    })],
                },
                primitive: wgpu::PrimitiveState {
                    topology: wgpu::PrimitiveTopology::LineList,
                    cull_mode: None,
                    ..Default::default()
                },
                depth_stencil: Some(wgpu::DepthStencilState {
                    format: DEPTH_FORMAT,
                    depth_write_enabled: Some(false),
                    depth_compare: Some(wgpu::CompareFunction::Always),
                    stencil: Default::default(),
                    bias: Default::default(),
                }),
                multisample: self.multisample(),
                fragment: Some(wgpu::FragmentState {
                    module: self.shader,
                    entry_point: Some("fs_line"),
                    compilation_options: Default::default(),
                    targets: &[Some(wgpu::ColorTargetState {
                        format: self.format,
                        blend: Some(wgpu::BlendState::ALPHA_BLENDING),
                        write_mask: wgpu::ColorWrites::ALL,
                    })],
                }),
                multiview_mask: None,
                cache: None,
            })
    }
}
