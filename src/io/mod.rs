//! Readers and writers: bytes in, bytes out.

pub mod fegltf;
pub mod keyword;
