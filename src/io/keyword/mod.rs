//! LS-DYNA keyword decks: reader (fixed columns, free format, long format, includes) and writers
//! (a `*NODE` include; the whole deck with only node coordinates changed; a model as one deck).

mod contacts;
mod degenerate;
mod expr;
mod fields;
mod joints;
mod read;
mod write;

pub use contacts::{contact_sides, ContactSides};
pub use fields::{format_real, parse_real, Format};
pub use joints::{joint_node_pairs, JointPair};
pub use read::{read_deck, read_model, Deck, DeckFile, Loader, ReadOptions, Warning};
pub use write::{write_deck, write_node_include};

/// A reading error: the file, the 1-based line, and what is wrong there.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{file}:{line}: {kind}")]
pub struct KeywordError {
    pub file: String,
    pub line: usize,
    pub kind: KeywordErrorKind,
}

#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum KeywordErrorKind {
    #[error("{keyword} {field} ({place}): '{text}' is not an integer")]
    NotInteger {
        keyword: String,
        field: &'static str,
        place: String,
        text: String,
    },
    #[error("{keyword} {field} ({place}): '{text}' is not a number")]
    NotNumber {
        keyword: String,
        field: &'static str,
        place: String,
        text: String,
    },
    #[error("{keyword} {field} ({place}): parameter &{name} is not defined")]
    UnknownParameter {
        keyword: String,
        field: &'static str,
        place: String,
        name: String,
    },
    #[error("{keyword} {field} ({place}) is missing")]
    Missing {
        keyword: String,
        field: &'static str,
        place: String,
    },
    #[error("{keyword}: {what}")]
    Unsupported { keyword: String, what: String },
    #[error("{keyword}: the card ends early ({what})")]
    Truncated { keyword: String, what: String },
    #[error("include file '{name}' not found (tried {})", tried.join(", "))]
    IncludeNotFound { name: String, tried: Vec<String> },
    #[error("include file '{name}' includes itself")]
    IncludeCycle { name: String },
    #[error("include file '{name}': {why}")]
    IncludeOutside { name: String, why: String },
    #[error("{what}")]
    Write { what: String },
}
