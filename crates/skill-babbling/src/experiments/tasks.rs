//! The task settings of the via-point and bin-picking experiments (`[via]`, `[bin]`) and the
//! tasks they build.

use crate::core::SoftmaxNorm;
use crate::dmp::DmpParams;
use crate::error::{Error, Result};
use crate::tasks::bin_picking::BinPicking;
use crate::tasks::lasa;
use crate::tasks::via_points::ViaPointTask;
use crate::tasks::via_points::{Shape, builtin_demo};
use serde::{Deserialize, Serialize};
use std::path::PathBuf;

/// Settings of the via-point task (`[via]`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ViaSettings {
    /// Built-in demonstration: "arc", "s" or "m" (used unless `lasa_shape` is set).
    pub shape: String,
    /// Folder of the LASA MAT files (see scripts/fetch-lasa.sh).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub lasa_dir: Option<PathBuf>,
    /// LASA shape name (e.g. "Angle", "Sshape", "WShape").
    #[serde(skip_serializing_if = "Option::is_none")]
    pub lasa_shape: Option<String>,
    /// Which LASA demonstration (0-6).
    pub demo: usize,
    /// Mirror the demonstration (y → −y).
    pub mirror: bool,
    /// Number of via points V (default: 1 for arc/Angle, 2 for s/Sshape, 3 for m/WShape).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub count: Option<usize>,
    /// Moving-average window of the speed before its minima are taken (recorded data: 5).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub smoothing: Option<usize>,
    /// α of the minimum-jerk criterion (14); 0 switches it off.
    pub jerk_alpha: f64,
    /// Normalisation of the softmax: "max" (best rollout gets 1) or "sum" (as printed in (14)).
    pub jerk_norm: SoftmaxNorm,
    /// Radius of the task regions around the demonstration's via points (15).
    pub region_radius: f64,
    /// Samples of the demonstration after resampling (K).
    pub samples: usize,
}

impl Default for ViaSettings {
    fn default() -> Self {
        ViaSettings {
            shape: "arc".into(),
            lasa_dir: None,
            lasa_shape: None,
            demo: 0,
            mirror: false,
            count: None,
            smoothing: None,
            jerk_alpha: 100.0,
            jerk_norm: SoftmaxNorm::Max,
            region_radius: 0.3,
            samples: 150,
        }
    }
}

impl crate::core::Check for ViaSettings {
    /// Checks the settings of the via-point task, each under its name in the file.
    fn check_ref(&self) -> Result<()> {
        use crate::error::check;
        check::level("via.jerk_alpha", self.jerk_alpha)?;
        check::scale("via.region_radius", self.region_radius)?;
        if !(10..=10_000).contains(&self.samples) {
            return Err(Error::setting(
                "via.samples",
                self.samples,
                "an integer in [10, 10000]",
            ));
        }
        if let Some(w) = self.smoothing {
            let max = self.samples / 5;
            if w > max {
                return Err(Error::setting(
                    "via.smoothing",
                    w,
                    format!(
                        "an integer in [0, {max}] (a fifth of the {} samples)",
                        self.samples
                    ),
                ));
            }
        }
        if let Some(c) = self.count {
            check::at_least("via.count", c, 1)?;
        }
        if self.lasa_shape.is_none() && self.demo != 0 {
            return Err(Error::setting(
                "via.demo",
                self.demo,
                "0 for a built-in shape (`demo` chooses among the 7 demonstrations of a LASA \
                 shape: set `lasa_shape`)",
            ));
        }
        if self.lasa_shape.is_some() && self.demo > 6 {
            return Err(Error::setting(
                "via.demo",
                self.demo,
                "an integer in [0, 6] (a LASA shape has 7 demonstrations)",
            ));
        }
        Ok(())
    }
}

/// Settings of the bin-picking task (`[bin]`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct BinSettings {
    /// α of the path-length softmax over the joint-space path of each rollout; 0 switches it off.
    pub path_alpha: f64,
    /// Normalisation of that softmax: "max" (best rollout gets 1) or "sum".
    pub path_norm: SoftmaxNorm,
    /// Exploration noise of each shape weight relative to std(ω) of the demonstration.
    pub weight_noise: f64,
    /// Exploration noise of each goal joint, radians.
    pub goal_noise: f64,
    /// Scale the ELM's inputs to the bin ((x − centre) / 0.15 m), docs/design.md §2; false feeds
    /// raw metres.
    pub scale_inputs: bool,
}

impl Default for BinSettings {
    fn default() -> Self {
        use crate::tasks::bin_picking::{GOAL_NOISE, WEIGHT_NOISE};
        BinSettings {
            path_alpha: 1.0,
            path_norm: SoftmaxNorm::Max,
            weight_noise: WEIGHT_NOISE,
            goal_noise: GOAL_NOISE,
            scale_inputs: true,
        }
    }
}

/// The bin-picking task of the paper: its cell, robot, demonstration and DMP (G = 10).
pub fn bin_task() -> Result<BinPicking> {
    BinPicking::paper(&DmpParams::default())
}

/// Built-in shape names and the LASA shapes of the paper, with their numbers of via points.
const VIA_COUNTS: [(&str, usize); 6] = [
    ("arc", 1),
    ("s", 2),
    ("m", 3),
    ("Angle", 1),
    ("Sshape", 2),
    ("WShape", 3),
];

/// The via-point task of `via`: a built-in or LASA demonstration, its DMP and via points.
pub fn via_task(via: &ViaSettings) -> Result<ViaPointTask> {
    let (demo, name, smoothing) = match &via.lasa_shape {
        Some(shape) => {
            let Some(dir) = &via.lasa_dir else {
                return Err(Error::Config(
                    "setting `via.lasa_shape` needs `via.lasa_dir`, the folder of the LASA files (scripts/fetch-lasa.sh DIR)".into()
                ));
            };
            let data = lasa::load(dir, shape)?;
            let demo = lasa::preprocess(data.demo(via.demo)?, via.samples, via.mirror)?;
            (demo, shape.clone(), via.smoothing.unwrap_or(5))
        }
        None => {
            let shape: Shape = via.shape.parse()?;
            if via.samples != 150 {
                return Err(Error::setting(
                    "via.samples",
                    via.samples,
                    "150 (the built-in demonstrations have 150 samples)",
                ));
            }
            let demo = builtin_demo(shape);
            (
                if via.mirror {
                    demo.into_iter().map(|p| vec![p[0], -p[1]]).collect()
                } else {
                    demo
                },
                via.shape.clone(),
                via.smoothing.unwrap_or(0),
            )
        }
    };
    let count = match via.count {
        Some(c) => c,
        None => VIA_COUNTS.iter().find(|(n, _)| *n == name).map(|c| c.1).ok_or_else(|| {
            Error::Config(format!("set `via.count`, the number of via points of `{name}` (known: arc/Angle 1, s/Sshape 2, m/WShape 3)"))
        })?,
    };
    ViaPointTask::new(demo, count, smoothing, &DmpParams::default())
}
