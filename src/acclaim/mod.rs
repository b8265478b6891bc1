//! The Acclaim ASF/AMC file format: lexer, readers and errors.
//!
//! The readers return values as written (file units), validated against the grammar and
//! the hierarchy; [`skeleton_from_asf`] and
//! [`motion_from_amc`] turn them into the model.

mod amc;
mod asf;
mod error;
mod lexer;
mod model;
mod write;

pub use amc::{Amc, channel_offsets, parse_amc};
pub use asf::{AngleUnit, Asf, AsfBone, AsfRoot, UnitValue, Units, Warning, parse_asf};
pub use error::{ParseError, ParseErrorKind};
pub use model::{motion_from_amc, skeleton_from_asf};
pub(crate) use write::push_number;
pub use write::write_amc;
