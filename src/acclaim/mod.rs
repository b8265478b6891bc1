//! The Acclaim ASF/AMC file format: lexer, readers and errors.
//!
//! This layer knows nothing of kinematics or Bevy. It returns values as
//! written (file units), validated against the grammar and the hierarchy.

mod amc;
mod asf;
mod error;
mod lexer;

pub use amc::{Amc, channel_offsets, parse_amc};
pub use asf::{AngleUnit, Asf, AsfBone, AsfRoot, AxisOrder, Channel, UnitValue, Units, Warning, parse_asf};
pub use error::{ParseError, ParseErrorKind};
