//! Readers and writers: bytes in, bytes out.

pub mod keyword;
