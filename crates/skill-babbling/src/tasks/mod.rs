//! The paper's tasks: plants with their criteria, test sets and evaluation.

#[cfg(feature = "bin-picking")]
pub mod bin_picking;
#[cfg(feature = "lasa")]
pub mod lasa;
pub mod planar_arm;
pub mod via_points;
