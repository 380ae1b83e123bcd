//! The sensors' error curves: polynomial fits and the compensation tables
//! applied to readings.

pub mod compensation;
pub mod polyfit;
