//! The browser boundary (`docs/web-api.md`): the session the page works on (every target, tested
//! natively), the camera, and for wasm32 the wgpu renderer and the `WebHandle` wasm-bindgen glue.

pub mod camera;
pub mod session;

#[cfg(target_arch = "wasm32")]
pub mod handle;
#[cfg(target_arch = "wasm32")]
pub mod render;
