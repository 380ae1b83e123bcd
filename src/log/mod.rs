//! The log: MCAP messages, the writer, the reader, stationary windows and
//! the CSV import of a real rig's data.

pub(crate) mod background;
pub mod import;
pub mod messages;
pub mod points_csv;
pub mod reader;
pub mod ros2;
pub mod windows;
pub mod writer;

pub use messages::*;
pub use reader::*;
pub use windows::*;
pub use writer::*;
