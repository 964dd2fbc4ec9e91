//! repose: reposition human body finite-element models.
//!
//! The core (model, io, quality, ...) is plain Rust that builds natively and for wasm32; it takes bytes
//! and returns bytes and never touches the filesystem. The CLI in `src/main.rs` is the only code that does.

pub mod anatomy;
pub mod body;
pub mod io;
pub mod kinematics;
pub mod model;
pub mod quality;
pub mod smoothing;
pub mod web;

pub use model::FeModel;
