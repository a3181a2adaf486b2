//! The leaf every stage stands on: atomic file writes, reading images within a size limit, angles and azimuth/elevation, small
//! matrices, the random generator. It imports nothing of umbra but its error type, so any stage
//! may use it without tying itself to another stage.

pub mod angles;
pub mod files;
pub mod images;
pub mod matrix;
pub mod random;
pub mod units;

pub use angles::{angle_between, azimuth_elevation_deg};
pub use files::write_atomic;
pub use matrix::{mat3_from_rows, mat3_rows, orthonormalize, solve_n};
pub use random::SplitMix64;
