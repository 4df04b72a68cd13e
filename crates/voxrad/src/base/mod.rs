//! The base layer: what every other layer uses and nothing of theirs. Errors, the limits
//! every input is checked against, single-value checks, colour encodings, output files
//! written all or nothing, and memory readings.

pub mod check;
pub mod colour;
pub mod error;
pub mod files;
pub mod limits;
pub mod memory;

pub use check::one_line;
pub use error::{Error, Result};
