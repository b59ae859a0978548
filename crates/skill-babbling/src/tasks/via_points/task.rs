//! The via-point task as a registered [`Task`] (`via-points`, Sect. 5.2): its settings
//! (`[via]`), the demonstration they choose (built in or from the LASA data set) and the run
//! it sets up.

use super::{Shape, ViaPointTask, builtin_demo};
use crate::core::{Check, Monitor, Plant, SoftmaxNorm};
use crate::dmp::DmpParams;
use crate::error::{Error, Result};
use crate::evaluation::{MetricKey, RolloutMetric};
use crate::learners::LearnerKind;
use crate::tasks::task::{
    FlagKind, Resolved, RunPreset, RunView, Sizes, Task, TaskFlag, TaskSetup,
};
use serde::{Deserialize, Serialize};
use std::path::PathBuf;
use std::sync::Arc;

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
    /// Number of via points V, an override: the V most prominent minima of the speed. Unset,
    /// the via points are the minima more prominent than 4 % of the peak speed
    /// ([`PROMINENCE_FRACTION`](crate::tasks::via_points::PROMINENCE_FRACTION), docs/design.md
    /// §4.5): 1, 2, 3 for arc/Angle, s/Sshape, m/WShape, and every LASA shape gets at least one.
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
            crate::tasks::via_points::check_count(c)?;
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

/// The via-point task of `via`: a built-in or LASA demonstration, its DMP and via points.
pub fn via_task(via: &ViaSettings) -> Result<ViaPointTask> {
    let (demo, smoothing) = match &via.lasa_shape {
        Some(shape) => {
            let Some(dir) = &via.lasa_dir else {
                return Err(Error::Config(
                    "setting `via.lasa_shape` needs `via.lasa_dir`, the folder of the LASA files (scripts/fetch-lasa.sh DIR)".into()
                ));
            };
            (lasa_demo(dir, shape, via)?, via.smoothing.unwrap_or(5))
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
                via.smoothing.unwrap_or(0),
            )
        }
    };
    ViaPointTask::new(demo, via.count, smoothing, &DmpParams::default())
}

/// Demonstration `via.demo` of the LASA shape `shape` in `dir`, resampled and mirrored.
#[cfg(feature = "lasa")]
fn lasa_demo(dir: &std::path::Path, shape: &str, via: &ViaSettings) -> Result<Vec<Vec<f64>>> {
    use crate::tasks::lasa;
    let data = lasa::load(dir, shape)?;
    lasa::preprocess(data.demo(via.demo)?, via.samples, via.mirror)
}

/// Without the `lasa` feature there is no MAT-file reader.
#[cfg(not(feature = "lasa"))]
fn lasa_demo(_dir: &std::path::Path, _shape: &str, _via: &ViaSettings) -> Result<Vec<Vec<f64>>> {
    Err(Error::Config(
        "setting `via.lasa_shape` needs the LASA reader: build skill-babbling with the `lasa` \
         feature"
            .into(),
    ))
}

/// Sect. 5.2: DMP handwriting motions through parameterized via points.
pub struct ViaPointsTask;

/// The settings of `via-points`: the `[via]` table.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ViaPointsSettings {
    /// The demonstration and criteria (`[via]`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub via: Option<ViaSettings>,
}

impl Task for ViaPointsTask {
    type Settings = ViaPointsSettings;

    fn name(&self) -> &'static str {
        "via-points"
    }

    fn about(&self) -> &'static str {
        "Sect. 5.2: DMP handwriting motions through parameterized via points"
    }

    fn preset(&self) -> (RunPreset, ViaPointsSettings) {
        // Sect. 5.2: R = 20, γ = 0.1, 5000 episodes (Fig. 11); σ_act = 0.1·std(y_ini) and the
        // ELM input range 2/V are resolved from the demonstration.
        let run = RunPreset {
            episodes: 5000,
            rollouts: 20,
            gamma: 0.1,
            eval_every: 50,
            checkpoint_every: 500,
            // The paper's ELM, not the hybrid: over the preset's 5000 episodes the hybrid's
            // residual grows to about 11,000 local models and its episode to 4.3 times the
            // ELM's (3.67 against 0.86 ms, shape M, seed 1, AMD EPYC AVX2), for a median error
            // of 0.01 cm against 0.02 cm, both a hundred times below what handwriting needs.
            learner: LearnerKind::Elm,
            ..RunPreset::default()
        };
        (
            run,
            ViaPointsSettings {
                via: Some(ViaSettings::default()),
            },
        )
    }

    fn resolve(&self, s: &mut ViaPointsSettings, _run: &RunView) -> Result<Resolved> {
        let via = s.via.get_or_insert_with(ViaSettings::default);
        via.check_ref()?;
        let task = via_task(via)?;
        let count = task.via_points().len();
        via.count = Some(count);
        Ok(Resolved {
            outcome_points: count,
            ..Resolved::isotropic(task.paper_sigma_act())
        })
    }

    fn sizes(&self, s: &ViaPointsSettings) -> Sizes {
        // The actions are DMP weights (about 100 numbers); the outcomes, 2 per via point, have
        // no known region.
        let points = s.via.as_ref().and_then(|v| v.count).unwrap_or(3);
        Sizes {
            action_dim: 100,
            outcome_dim: 2 * points,
            outcome_ball: None,
        }
    }

    fn plant(&self, s: &ViaPointsSettings) -> Result<Arc<dyn Plant>> {
        Ok(Arc::new(via_task(&s.via.clone().unwrap_or_default())?))
    }

    fn setup(&self, s: &ViaPointsSettings, _monitor: &dyn Monitor) -> Result<TaskSetup> {
        let via = s.via.clone().unwrap_or_default();
        let task = via_task(&via)?;
        let mut criteria: Vec<Arc<dyn crate::core::Criterion>> = Vec::new();
        if via.jerk_alpha > 0.0 {
            criteria.push(Arc::new(
                task.jerk_criterion(via.jerk_alpha, via.jerk_norm)?,
            ));
        }
        criteria.push(Arc::new(task.region_criterion(via.region_radius)?));
        let jerk = task.rollout_jerk();
        let demo_jerk = task.demo_jerk();
        let y_ini = task.initial_action();
        let sets = vec![task.test_set()];
        let mut setup = TaskSetup::new(Arc::new(task), y_ini, sets);
        setup.criteria = criteria;
        // The jerk of each test motion relative to the demonstration's.
        setup
            .rollout_metrics
            .push(RolloutMetric::new(MetricKey::RELATIVE_JERK, move |r| {
                jerk(r) / demo_jerk
            }));
        Ok(setup)
    }

    fn label(&self, s: &ViaPointsSettings) -> String {
        let v = s.via.clone().unwrap_or_default();
        format!("-{}", v.lasa_shape.as_deref().unwrap_or(&v.shape))
    }

    fn point_dim(&self, s: &ViaPointsSettings) -> Result<Option<usize>> {
        Ok(via_task(&s.via.clone().unwrap_or_default())?
            .test_set()
            .point_dim)
    }

    fn flags(&self) -> Vec<TaskFlag> {
        let flag = |flag, setting, kind, help, clears| TaskFlag {
            flag,
            setting,
            kind,
            help,
            clears,
        };
        vec![
            flag(
                "shape",
                "via.shape",
                FlagKind::Text,
                "Built-in demonstration of via-points: arc, s or m",
                &["via.lasa_shape"],
            ),
            flag(
                "lasa-dir",
                "via.lasa_dir",
                FlagKind::Text,
                "Folder of the LASA data set's MAT files (via-points; see scripts/fetch-lasa.sh)",
                &[],
            ),
            flag(
                "lasa-shape",
                "via.lasa_shape",
                FlagKind::Text,
                "LASA shape, e.g. Angle, Sshape or WShape (via-points)",
                &[],
            ),
            flag(
                "demo",
                "via.demo",
                FlagKind::Integer,
                "Which demonstration of the LASA shape (0-6)",
                &[],
            ),
            flag(
                "mirror",
                "via.mirror",
                FlagKind::Switch,
                "Mirror the demonstration (y → −y), e.g. to turn LASA's WShape into the paper's M",
                &[],
            ),
        ]
    }
}

#[cfg(all(test, feature = "experiments"))]
mod tests {
    use super::*;
    use crate::core::{Check, Observers, Plant, StopRule};
    use crate::experiments::Experiment;
    use crate::experiments::config::Config;
    use crate::tasks::lasa;
    use crate::tasks::via_points::MAX_VIA_POINTS;

    #[test]
    fn builtin_shapes_need_no_count_and_a_count_overrides() {
        for (shape, v) in [("arc", 1), ("s", 2), ("m", 3)] {
            let mut via = ViaSettings {
                shape: shape.into(),
                ..ViaSettings::default()
            };
            assert_eq!(via_task(&via).unwrap().via_points().len(), v, "{shape}");
            via.count = Some(1);
            assert_eq!(via_task(&via).unwrap().via_points().len(), 1, "{shape}");
            via.count = Some(v + 1);
            let err = via_task(&via).unwrap_err().to_string();
            assert!(
                err.contains("`via.count`") && err.contains("at most"),
                "{err}"
            );
        }
        for bad in [0, MAX_VIA_POINTS + 1] {
            let via = ViaSettings {
                count: Some(bad),
                ..ViaSettings::default()
            };
            let err = via.check_ref().unwrap_err().to_string();
            assert!(err.contains(&format!("`via.count` = {bad}")), "{err}");
        }
    }

    /// The LASA data folder from `LASA_DIR` (fill it with `scripts/fetch-lasa.sh DIR`).
    fn lasa_dir() -> PathBuf {
        PathBuf::from(
            std::env::var_os("LASA_DIR")
                .expect("set LASA_DIR to the directory filled by scripts/fetch-lasa.sh DIR"),
        )
    }

    fn lasa_settings(dir: &std::path::Path, shape: &str) -> ViaSettings {
        ViaSettings {
            lasa_dir: Some(dir.to_path_buf()),
            lasa_shape: Some(shape.into()),
            ..ViaSettings::default()
        }
    }

    /// The paper's three LASA motions get their counts from the prominence rule, at the same
    /// steps as asking for that many of the most prominent minima.
    #[test]
    #[ignore = "needs the LASA data: LASA_DIR=DIR after scripts/fetch-lasa.sh DIR"]
    fn the_papers_lasa_shapes_keep_their_via_points() {
        let dir = lasa_dir();
        for (shape, v) in [("Angle", 1), ("Sshape", 2), ("WShape", 3)] {
            let mut via = lasa_settings(&dir, shape);
            let by_rule = via_task(&via).unwrap().via_points().to_vec();
            via.count = Some(v);
            let by_count = via_task(&via).unwrap().via_points().to_vec();
            assert_eq!(by_rule, by_count, "{shape}");
        }
    }

    /// Every LASA shape builds its via-point task without `via.count` and babbles 50 episodes.
    /// `LASA_DIR=DIR cargo test -p skill-babbling --lib every_lasa_shape -- --ignored --nocapture`
    /// prints each shape's via points and its error after the short run.
    #[test]
    #[ignore = "needs the LASA data: LASA_DIR=DIR after scripts/fetch-lasa.sh DIR"]
    fn every_lasa_shape_runs_without_via_count() {
        let dir = lasa_dir();
        for shape in lasa::SHAPES {
            let via = lasa_settings(&dir, shape);
            let task = via_task(&via).unwrap_or_else(|e| panic!("{shape}: {e}"));
            let points = task.via_points();
            assert!(
                !points.is_empty() && points.len() <= MAX_VIA_POINTS,
                "{shape}"
            );
            for p in points {
                assert!(p.step > 0 && p.step < via.samples - 1, "{shape}: {p:?}");
                assert!(p.position.iter().all(|x| x.is_finite()), "{shape}: {p:?}");
            }
            let y = task.initial_action();
            assert!(y.iter().all(|w| w.is_finite()), "{shape}");
            assert!(
                task.rollout(&y).outcome.iter().all(|x| x.is_finite()),
                "{shape}"
            );

            let mut config = Config::preset("via-points").unwrap();
            config
                .set_task_setting("via", toml::Value::try_from(&via).unwrap())
                .unwrap();
            config.episodes = 50;
            config.eval_every = 50;
            let config = config.resolve().unwrap_or_else(|e| panic!("{shape}: {e}"));
            assert_eq!(
                config.task_setting("via.count"),
                Some(&toml::Value::Integer(points.len() as i64)),
                "{shape}"
            );
            let exp = Experiment::new(config).unwrap();
            let mut b = exp.babbler().unwrap();
            let mut eval = exp.evaluator().unwrap();
            let freq = eval.frequency();
            b.run(
                &**exp.plant(),
                &StopRule::after(50),
                &mut Observers::new().with(&mut eval, freq),
            )
            .unwrap_or_else(|e| panic!("{shape}: {e}"));
            let error = &eval.latest().unwrap().sets[0].error;
            assert!(error.mean.is_finite() && error.max.is_finite(), "{shape}");
            let steps: Vec<usize> = points.iter().map(|p| p.step).collect();
            eprintln!(
                "{shape}: {} via points at steps {steps:?}, mean error after 50 episodes {:.3} cm",
                points.len(),
                100.0 * error.mean
            );
        }
    }
}
