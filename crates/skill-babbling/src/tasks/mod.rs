//! The paper's tasks: plants with their criteria, test sets and evaluation.

pub mod bin_picking;
pub mod lasa;
pub mod planar_arm;
pub mod via_points;
